"""Mesh convergence of the bonded membrane (issue 11): how far each mesh level's sweep gets
with ``support = "bonded"`` (against the clamped box, whose level 2 stops at 134 kPa), and
δmax, V with their GCI at 20/80/150 kPa (Celik et al. 2008 three-grid procedure).

The membrane is the default design's (the paper's 500 × 200 × 40 µm, E = 0.75 MPa, ν = 0.499,
``pneumact run``'s material) with ``support = "bonded"`` and its default margin (2 × thickness).
Whether a level's end is the membrane's physical pressure maximum (a neo-Hookean inflated
membrane has one) or a numerical failure is judged from the path itself: at a fold dV/dΔP → ∞,
so g = (dV/dΔP)⁻² falls linearly to 0 (:func:`fem.newton.fold_pressure`) and its zero, the fold
extrapolated from the last two steps, lies at the end of the path; and a physical fold converges
with the mesh (the levels' folds approach one value), a local failure does not (each finer level
stops earlier, below its own extrapolated fold). The script prints both and its verdict.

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
    ap.add_argument("--margin-um", type=float, default=80.0, help="default: 2 x thickness, the design default")
    ap.add_argument("--dp-max-kpa", type=float, default=200.0)
    ap.add_argument("--dp-step-kpa", type=float, default=5.0, help="output spacing (the design default)")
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
    from fem.newton import fold_pressure

    folds, ends = [], []
    for k in levels:
        c = res.curves[k]
        rate = c.dswept_volume_ddp
        fold = None
        if rate is not None and len(c.dp_pa) > 2:
            fold = fold_pressure(float(c.dp_pa[-2]), float(rate[-2]), float(c.dp_pa[-1]), float(rate[-1]))
        g_end = (float(rate[-1]) / float(rate[1])) ** -2 if rate is not None else float("nan")
        folds.append(fold)
        ends.append(c.dp_max_pa)
        print(f"level {k}: end {c.dp_max_pa / 1e3:.2f} kPa, fold extrapolated from dV/dΔP "
              f"{'—' if fold is None else f'{fold / 1e3:.2f} kPa'}, (dV/dΔP)⁻² at the end / at the first step "
              f"{g_end:.3g}, min det F {float(c.diagnostics['min_det_F'][-1]):.3f}")
    d_end = np.diff(ends)
    shrinking = len(d_end) >= 2 and abs(d_end[-1]) < abs(d_end[-2]) and np.all(np.sign(d_end) == np.sign(d_end[0]))
    print("ends per level " + " / ".join(f"{e / 1e3:.2f}" for e in ends) + " kPa: differences "
          + " / ".join(f"{x / 1e3:+.2f}" for x in d_end) + " kPa")
    if all(f is not None for f in folds):
        print("extrapolated folds per level " + " / ".join(f"{f / 1e3:.2f}" for f in folds) + " kPa")
    at_fold = all(f is not None and abs(f - e) <= 0.02 * e for f, e in zip(folds, ends))
    if shrinking and at_fold:
        print("verdict: the ends converge with the level and sit at their extrapolated folds: a physical "
              "pressure maximum of the inflated membrane")
    else:
        print("verdict: not a converged physical fold: " + ("the ends do not converge with the level (each finer "
              "level stops earlier by more)" if not shrinking else "the ends converge") + "; "
              + ("each end lies at its extrapolated fold" if at_fold else "the path ends short of its extrapolated "
                 "fold (dV/dΔP still finite): a local failure of the Newton iterations, not the fold"))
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
