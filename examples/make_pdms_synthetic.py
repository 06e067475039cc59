"""Write examples/pdms_synthetic.csv: SYNTHETIC stress–stretch data of a PDMS-like solid.

No published PDMS data set with a licence that allows redistribution was at hand, so this file
is generated from a known law (a two-term Ogden solid, Abaqus convention, the form Kim et al.
2011 found to fit PDMS best) with E = 2 μ (1 + ν) ≈ 1.8 MPa, in the 1.3–3 MPa range of
Sylgard 184 (Johnston et al. 2014), plus seeded Gaussian noise (1.5 % of the stress + 3 kPa).
The coefficients are *not* a measurement; they exist to exercise `pneumact fit-material`.

    python examples/make_pdms_synthetic.py   # rewrites examples/pdms_synthetic.csv
"""

from pathlib import Path

import numpy as np

from fem.material_fit import nominal_stress_pa

#: the generating law: mu_p [Pa], alpha_p
OGDEN = [0.60e6, 0.002e6, 1.5, 8.0]
RANGES = {"uniaxial": (1.05, 1.9, 18), "equibiaxial": (1.03, 1.45, 12), "pure_shear": (1.04, 1.7, 12)}


def main(path=Path(__file__).with_name("pdms_synthetic.csv"), seed=2014):
    rng = np.random.default_rng(seed)
    lines = [
        "# SYNTHETIC data (not measured): two-term Ogden mu = [0.60, 0.002] MPa, alpha = [1.5, 8.0], "
        "noise 1.5 % + 3 kPa, seed 2014; see examples/make_pdms_synthetic.py",
        "mode,stretch [-],stress [kPa]",
    ]
    for mode, (lo, hi, n) in RANGES.items():
        lam = np.linspace(lo, hi, n)
        P = nominal_stress_pa("ogden", OGDEN, mode, lam)
        P = P * (1 + 0.015 * rng.standard_normal(n)) + 3e3 * rng.standard_normal(n)
        lines += [f"{mode},{l:.4f},{p / 1e3:.3f}" for l, p in zip(lam, P)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


if __name__ == "__main__":
    print(f"wrote {main()}")
