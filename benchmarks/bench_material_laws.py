"""δmax(80 kPa) of the default membrane for each law fitted to the same stress–stretch data,
and the cost of each law (material-point kernels and the FEM sweep).

Each law of fem.material_laws is fitted (fem.material_fit, incompressible closed forms) to the
data file (default: examples/pdms_synthetic.csv, SYNTHETIC two-term Ogden data), turned into the
nearly incompressible FEM material with ν = 0.499, and the default membrane (500 × 200 × 40 µm,
mesh level 1) is swept to 80 kPa. Printed per law: the fitted coefficients, RMS residual of the
fit, small-strain μ and E, δmax and V at 80 kPa, the FEM time and Newton iterations, and the
time of stress + tangent on 10⁵ material points. The machine's load average is printed before
and after (the machine may be shared: timings under load are upper bounds).

Run::

    python benchmarks/bench_material_laws.py [--data FILE] [--level 1] [--dp-kpa 80] [--laws yeoh,ogden]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=str(ROOT / "examples" / "pdms_synthetic.csv"))
    ap.add_argument("--level", type=int, default=1)
    ap.add_argument("--dp-kpa", type=float, default=80.0)
    ap.add_argument("--step-kpa", type=float, default=5.0)
    ap.add_argument("--laws", default="neo_hookean,mooney_rivlin,yeoh,gent,ogden")
    ap.add_argument("--cache", default=str(ROOT / "meshes"))
    args = ap.parse_args(argv)

    from coupling.files.material_fit import read_material_data
    from fem.material_fit import fit_material
    from fem.material_laws import make_material
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh
    from fem.sweep import SweepOptions, sweep_membrane

    print(f"load average before: {os.getloadavg()}")
    modes, lam, P = read_material_data(args.data)
    mesh = build_mesh(MembraneGeometry(500e-6, 200e-6, 40e-6), MeshSettings(level=args.level), cache_dir=args.cache)
    rng = np.random.default_rng(0)
    F = np.eye(3)[:, :, None] + 0.1 * rng.standard_normal((3, 3, 100_000))
    rows = []
    for law in args.laws.split(","):
        fit = fit_material(law, modes, lam, P)
        mat = make_material(law, 0.499, **fit.material_coefficients())
        t0 = time.perf_counter()
        mat.isochoric_stress(F), mat.isochoric_tangent(F)
        t_kernel = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = sweep_membrane(mesh, mat, SweepOptions(dp_max_pa=args.dp_kpa * 1e3, dp_step_pa=args.step_kpa * 1e3))
        t_fem = time.perf_counter() - t0
        c = res.curve
        it = int(res.timings.get("newton_iterations", 0))  # all Newton iterations of the load path
        rows.append((law, fit, mat, c.delta_max_m[-1], c.swept_volume_m3[-1], c.dp_pa[-1], t_fem, it, t_kernel))
        coeffs = ", ".join(f"{n} = {v / 1e6 if n.endswith('_pa') else v:.4g}" for n, v in fit.params.items())
        print(f"{law}: {coeffs} (MPa for *_pa); fit RMS {fit.rms_residual_pa / 1e3:.3g} kPa", flush=True)
    print(f"\nmesh level {args.level}, {mesh.stats.get('n_tets')} tets; data {Path(args.data).name}")
    print(
        "| law | fit RMS [kPa] | μ0 [MPa] | E0 [MPa] | δmax(80 kPa) [µm] | V [nL] | FEM [s] | Newton its | "
        "kernel 1e5 pts [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for law, fit, mat, d, v, dp, t_fem, it, tk in rows:
        reached = "" if abs(dp - args.dp_kpa * 1e3) < 1 else f" (stopped at {dp / 1e3:.4g} kPa)"
        print(
            f"| {law} | {fit.rms_residual_pa / 1e3:.3g} | {mat.mu_pa / 1e6:.4g} | {mat.young_pa / 1e6:.4g} | "
            f"{d * 1e6:.4g}{reached} | {v * 1e12:.4g} | {t_fem:.1f} | {it} | {tk:.2f} |"
        )
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
