"""Can a two-coefficient law reproduce the paper's bulge-test fit (eq 12) on 0–110 kPa?

Yeoh with c30 = 0: the shape r = c20/c10 by FEM solves (one per value of r, at the reference
modulus E_ref = 0.75 MPa, swept to ``--dp-max-kpa``), the modulus by the exact scaling
(fem.bulge_fit.fit_shape_and_modulus, Brent on r). The neo-Hookean row (r = 0) is the
inverse fit of summary.md. Printed: every solve (r, RMS residual), the best (r, E, RMS, max
residual), the time, and the load average (the machine may be shared).

Run::

    python benchmarks/bench_eq12_shape_fit.py [--level 1] [--rmin 0] [--rmax 0.3] [--dp-max-kpa 250]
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
    ap.add_argument("--level", type=int, default=1)
    ap.add_argument("--rmin", type=float, default=0.0)
    ap.add_argument("--rmax", type=float, default=0.3)
    ap.add_argument("--dp-max-kpa", type=float, default=250.0)
    ap.add_argument("--cache", default=str(ROOT / "meshes"))
    args = ap.parse_args(argv)

    from coupling.system.compliance import bulge_fit_delta_max_m
    from fem.bulge_fit import fit_shape_and_modulus
    from fem.material import kappa_from_poisson
    from fem.material_laws import Yeoh
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh
    from fem.sweep import SweepOptions, sweep_membrane

    print(f"load average before: {os.getloadavg()}")
    mesh = build_mesh(MembraneGeometry(500e-6, 200e-6, 40e-6), MeshSettings(level=args.level), cache_dir=args.cache)
    e_ref, nu = 0.75e6, 0.499
    mu = e_ref / (2 * (1 + nu))
    dp = np.arange(0.0, 110e3 + 1.0, 1e3)
    data = bulge_fit_delta_max_m(dp)
    t0 = time.perf_counter()

    def solve(r):
        t = time.perf_counter()
        c = sweep_membrane(
            mesh,
            Yeoh(mu / 2, r * mu / 2, 0.0, kappa_from_poisson(mu, nu)),
            SweepOptions(dp_max_pa=args.dp_max_kpa * 1e3, dp_step_pa=5e3),
        ).curve
        print(
            f"  r = c20/c10 = {r:.4f}: curve to {c.dp_max_pa / 1e3:.4g} kPa ({c.stop_reason}), "
            f"δmax end {c.delta_max_m[-1] * 1e6:.4g} µm, {time.perf_counter() - t:.1f} s",
            flush=True,
        )
        return c

    fit = fit_shape_and_modulus(solve, dp, data, (args.rmin, args.rmax), xatol=5e-3)
    m = fit.modulus
    print(f"\nmesh level {args.level}; {fit.n_solves} FEM solves in {time.perf_counter() - t0:.1f} s")
    for r, rms in fit.evaluated:
        print(f"  r = {r:.4f}: RMS {rms * 1e6:.3g} µm")
    print(
        f"best: c20/c10 = {fit.shape:.4f}, E = {m.scale * e_ref / 1e6:.4g} MPa (c10 = {m.scale * mu / 2 / 1e6:.4g} "
        f"MPa), RMS {m.rms_residual_m * 1e6:.3g} µm, max {m.max_abs_residual_m * 1e6:.3g} µm"
        f"{' (modulus at its bound)' if m.at_bound else ''}"
    )
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
