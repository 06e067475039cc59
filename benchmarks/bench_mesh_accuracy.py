"""How accurate is δmax at low loads on each mesh, and which refinement buys the accuracy?

It finds the mesh level whose GCI(δmax) is ≤ 0.5 % at every load from 5 to 130 kPa.
The error is largest at low loads (bending). This script solves the default design (the Table
1-2 membrane, neo-Hookean E = 0.75 MPa, ν = 0.499, follower pressure) to 20 kPa on the uniform
family (levels 0-3, ratio 1.5) and on variants of level 1 (more layers, finer in plane, graded
toward the faces or the clamped edges). It prints δmax at 5 and 20 kPa and the observed order
of levels 0-1-2 and of levels 1-2-3. The reference is the Richardson extrapolation from levels
1-2-3 (Celik et al. 2008, J. Fluids Eng. 130, 078001), and each mesh's error is taken against
it. ``--to-limit`` also sweeps each variant of level 1 to 200 kPa, to show whether it reaches
the limit point.

    python benchmarks/bench_mesh_accuracy.py [--no-level-3] [--to-limit]

Level 3 has 145 065 DOFs and takes about 7 minutes on one thread. Without it
(``--no-level-3``) the reference comes from levels 0-1-2. Run it with
``OMP_NUM_THREADS=1 MKL_NUM_THREADS=1`` on a shared machine.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

LOADS_PA = (5e3, 20e3)

#: name -> MeshSettings fields (level 1 variants: one refinement direction at a time)
VARIANTS = {
    "level 1, 9 layers": {"level": 1, "layers": 6},
    "level 1, in-plane x 1.5": {"level": 1, "centre_size_x_rel": 0.8, "centre_size_y_rel": 0.95 / 1.5},
    "level 1, face_grading 1.5": {"level": 1, "face_grading": 1.5},
    "level 1, clamp_grading 2": {"level": 1, "clamp_grading": 2.0},
    "level 1, clamp_grading 2 + face_grading 1.5": {"level": 1, "clamp_grading": 2.0, "face_grading": 1.5},
}


def solve(fields: dict, dp_max_pa: float):
    """(DOFs, {load: δmax [m]}, highest load reached [Pa], stop reason, seconds)."""
    from fem.load_path import LoadStepDidNotConverge
    from fem.material import NeoHooke
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh
    from fem.sweep import SweepOptions, sweep_membrane

    mm = build_mesh(MembraneGeometry(), MeshSettings(**fields))
    t0 = time.perf_counter()
    try:
        res = sweep_membrane(
            mm, NeoHooke.from_young_poisson(0.75e6, 0.499), SweepOptions(dp_max_pa=dp_max_pa, dp_step_pa=5e3)
        )
    except LoadStepDidNotConverge as exc:
        res = exc.partial_result
    c = res.curve
    at = {float(p): float(d) for p, d in zip(c.dp_pa, c.delta_max_m)}
    return (
        int(res.system.n_dofs),
        {p: at.get(p) for p in LOADS_PA},
        float(c.dp_pa[-1]),
        c.stop_reason or "reached the last load",
        time.perf_counter() - t0,
    )


def order_and_limit(coarse: float, medium: float, fine: float, r: float = 1.5) -> tuple[float, float]:
    """Observed order p and the Richardson limit of three values on grids refined by ``r``."""
    e_cm, e_mf = medium - coarse, fine - medium
    p = math.log(abs(e_cm / e_mf)) / math.log(r)
    return p, fine + e_mf / (r**p - 1.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-level-3", action="store_true", help="reference from levels 0-1-2 (fast)")
    ap.add_argument("--to-limit", action="store_true", help="also sweep the level-1 variants to 200 kPa")
    args = ap.parse_args(argv)
    print(
        f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}, "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}"
    )
    levels = (0, 1, 2) if args.no_level_3 else (0, 1, 2, 3)
    rows = {}
    for lv in levels:
        rows[f"level {lv}"] = solve({"level": lv}, 20e3)
        print(f"  solved level {lv}: {rows[f'level {lv}'][0]} DOFs, {rows[f'level {lv}'][4]:.1f} s", flush=True)
    ref = {}
    for p in LOADS_PA:
        d = [rows[f"level {lv}"][1][p] for lv in levels]
        p012, lim012 = order_and_limit(*d[:3])
        line = f"δmax({p / 1e3:g} kPa): observed order {p012:.2f} (levels 0-1-2)"
        ref[p] = lim012
        if len(d) == 4:
            p123, ref[p] = order_and_limit(*d[1:])
            line += f", {p123:.2f} (levels 1-2-3)"
        print(line + f"; extrapolated {ref[p] * 1e6:.4f} µm")
    for name, fields in VARIANTS.items():
        rows[name] = solve(fields, 200e3 if args.to_limit else 20e3)
        print(f"  solved {name}: {rows[name][0]} DOFs, {rows[name][4]:.1f} s", flush=True)
    print()
    print("| mesh | DOFs | δmax 5 / 20 kPa [µm] | error 5 / 20 kPa | highest load, stop | s |")
    print("|---|---|---|---|---|---|")
    for name, (dofs, d, top, stop, sec) in rows.items():
        vals = " / ".join("—" if d[p] is None else f"{d[p] * 1e6:.4f}" for p in LOADS_PA)
        errs = " / ".join("—" if d[p] is None else f"{100 * abs(ref[p] - d[p]) / ref[p]:.2f} %" for p in LOADS_PA)
        print(f"| {name} | {dofs} | {vals} | {errs} | {top / 1e3:.1f} kPa, {stop[:40]} | {sec:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
