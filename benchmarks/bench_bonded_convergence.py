"""Mesh convergence of the bonded membrane (issue 11): how far each mesh level's sweep gets
with ``support = "bonded"`` (against the clamped box, whose level 2 stops at 134 kPa), and
δmax, V with their GCI at 20/80/150 kPa (Celik et al. 2008 three-grid procedure).

``python benchmarks/bench_bonded_convergence.py [--levels 0,1,2] [--margin-um 80] [--dp-max-kpa 200]``
prints the figures, the machine's cores and load average.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from fem.convergence import study_from_values
from fem.material import NeoHooke
from fem.mesh import MembraneGeometry, MeshSettings, build_mesh


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="0,1,2")
    ap.add_argument("--margin-um", type=float, default=80.0)
    ap.add_argument("--dp-max-kpa", type=float, default=200.0)
    ap.add_argument("--dp-step-kpa", type=float, default=10.0)
    ap.add_argument("--cache", default="meshes")
    args = ap.parse_args(argv)
    levels = tuple(int(v) for v in args.levels.split(","))
    geom = MembraneGeometry(support="bonded", margin_m=args.margin_um * 1e-6)
    mat = NeoHooke.from_young_poisson(0.75e6, 0.499)
    from fem.newton import LoadStepDidNotConverge  # heavy
    from fem.sweep import sweep_membrane

    t0 = time.perf_counter()
    curves, seconds, stats = {}, {}, []
    for k in levels:
        t1 = time.perf_counter()
        mm = build_mesh(geom, MeshSettings(level=k), cache_dir=args.cache)
        try:
            curves[k] = sweep_membrane(mm, mat, dp_max_pa=args.dp_max_kpa * 1e3,
                                       dp_step_pa=args.dp_step_kpa * 1e3).curve
        except LoadStepDidNotConverge as exc:
            print(f"level {k}: {exc}")
            curves[k] = exc.partial_result.curve
        seconds[k] = time.perf_counter() - t1
        stats.append((mm.stats["n_tets"], mm.stats["n_dofs_p2"], mm.stats["h_rep_m"]))
    reached = min(c.dp_max_pa for c in curves.values())
    common = np.array([p for p in curves[levels[0]].dp_pa
                       if p <= reached + 1e-6 and all(np.any(np.isclose(c.dp_pa, p)) for c in curves.values())])
    at = lambda c, arr: np.array([arr[np.argmin(np.abs(c.dp_pa - p))] for p in common])  # noqa: E731
    res = study_from_values(levels, n_tets=[s[0] for s in stats], h_rep_m=[s[2] for s in stats], dp_pa=common,
                            delta_max_m=[at(curves[k], curves[k].delta_max_m) for k in levels],
                            volume_m3=[at(curves[k], curves[k].swept_volume_m3) for k in levels],
                            n_dofs=[s[1] for s in stats], curves=curves, seconds=seconds)
    print(f"bonded support, margin {args.margin_um:g} µm; cores {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.2f}; {time.perf_counter() - t0:.0f} s")
    for k in levels:
        c = res.curves[k]
        print(f"level {k}: {res.n_dofs[levels.index(k)]} DOFs, reached {c.dp_max_pa / 1e3:.1f} kPa "
              f"({c.stop_reason}; limit {None if c.limit_pressure_pa is None else round(c.limit_pressure_pa / 1e3, 2)} kPa), "
              f"{res.seconds[k]:.0f} s")
    fine = levels[-1]
    for dp in (20e3, 80e3, 150e3):
        if not np.any(np.isclose(res.dp_pa, dp)):
            print(f"{dp / 1e3:.0f} kPa: not reached by every level")
            continue
        i = res.index_of_pressure(dp)
        d, v = res.delta[fine], res.volume[fine]
        print(f"{dp / 1e3:5.0f} kPa: δmax " + " / ".join(f"{x * 1e6:.3f}" for x in res.delta_max_m[:, i])
              + f" µm, GCI {100 * d.gci[i]:.3g} % (p = {d.order[i]:.2f}, {d.kind[i]}); V "
              + " / ".join(f"{x * 1e12:.4f}" for x in res.volume_m3[:, i])
              + f" nL, GCI {100 * v.gci[i]:.3g} % (p = {v.order[i]:.2f}, {v.kind[i]})")


if __name__ == "__main__":
    main()
