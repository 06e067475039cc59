"""Mesh convergence of the bonded membrane: how far each mesh level gets with
``support = "bonded"``, why it stops, its pressure maximum, and δmax, V with their GCI at
20 / 80 / 150 kPa and at the highest load every level reaches (Celik et al. 2008 three-grid
procedure).

The membrane is the default design's (the paper's 500 × 200 × 40 µm, E = 0.75 MPa, ν = 0.499,
``pneumact run``'s material) with ``support = "bonded"`` and its default margin (2 × thickness).

Per level: the pressure-controlled sweep (``fem.sweep.sweep_membrane``, as ``pneumact run``),
then, from its last converged step, the volume-controlled continuation
(:func:`fem.volume_control.follow_volume`), which passes a pressure maximum as an ordinary
point (dΔp/dV changes sign there). A level whose volume path turns over gives its maximum
located on the path (:func:`fem.volume_control.pressure_maximum`); a level whose path fails
first (why: printed, with min det F) gives the maximum extrapolated from its slopes dΔp/dV
(:func:`fem.volume_control.extrapolated_maximum`), whose error is measured on the coarsest level
that does pass it (its path truncated at the volume where the finest level failed). A load above
the maximum of a level cannot be carried by that membrane (the pressure-controlled path
snaps through), so its δmax, V there do not exist: the script says so.

``python benchmarks/bench_bonded_convergence.py [--levels 0,1,2] [--margin-um 80] [--dv-rel 0.02]``
prints the figures, the wall and CPU seconds per level, the machine's cores and load average.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from fem.convergence import three_grid_estimate
from fem.material import NeoHooke
from fem.mesh import MembraneGeometry, MeshSettings, build_mesh


def _values_at(run: dict, dp_pa: float):
    """(δmax, V) of a level at ``dp_pa`` on its rising branch, or ``None`` above the branch.

    From the pressure-controlled curve where it tabulates ``dp_pa`` (its output pressures, dense
    output within the sweep's tolerance, as ``pneumact run``); between its last output pressures
    and above its end: Newton at fixed pressure from the linear interpolant of the two converged
    states that bracket ``dp_pa`` (the last pressure-controlled steps, the volume path's 2 % of V
    apart)."""
    from fem.newton import NewtonOptions, newton_solve

    c = run["curve"]
    i = int(np.argmin(np.abs(c.dp_pa - dp_pa)))
    if abs(c.dp_pa[i] - dp_pa) <= 1e-6:
        return float(c.delta_max_m[i]), float(c.swept_volume_m3[i])
    pts = run["rising_volume"]
    ps = np.array([p for p, _ in pts])
    j = int(np.searchsorted(ps, dp_pa))
    if j == 0 or j >= ps.size:
        return None
    (p0, x0), (p1, x1) = pts[j - 1], pts[j]
    w = (dp_pa - p0) / (p1 - p0)
    res = newton_solve(run["system"], (1 - w) * x0 + w * x1, dp_pa, NewtonOptions(max_iterations=20))
    if not res.converged:
        return None
    return run["measures"].delta_max_m(res.x), run["measures"].swept_volume_m3(res.x)


def _worst_element(system, x) -> tuple[float, float, float]:
    """Centroid (µm) of the element with the smallest det F at a quadrature point."""
    from fem.material import determinant

    J = determinant(system.deformation_gradient(x))
    e = int(np.argmin(J.min(axis=1)))
    m = system.mesh
    return tuple(float(v) for v in (m.p[:, m.t[:, e]].mean(axis=1) * 1e6).round(1))


def run_level(level: int, geom, mat, args) -> dict:
    from fem.load_path import LoadStepDidNotConverge  # heavy
    from fem.sweep import MembraneMeasures, SweepOptions, sweep_membrane
    from fem.volume_control import VolumeOptions, extrapolated_maximum, follow_volume, pressure_maximum

    t_wall, t_cpu = time.perf_counter(), time.process_time()
    mm = build_mesh(geom, MeshSettings(level=level), cache_dir=args.cache)
    try:
        sr = sweep_membrane(mm, mat, SweepOptions(dp_max_pa=args.dp_max_kpa * 1e3, dp_step_pa=args.dp_step_kpa * 1e3))
        pc_reason = sr.curve.stop_reason
    except LoadStepDidNotConverge as exc:
        sr = exc.partial_result
        pc_reason = f"did not converge: {exc}"
    wall_pc, cpu_pc = time.perf_counter() - t_wall, time.process_time() - t_cpu
    system = sr.system
    meas = MembraneMeasures(system)
    steps = [q for q in sr.points if not q.interpolated]
    last, before = steps[-1], steps[-2]
    v0 = system.swept_volume_quarter(last.state)
    vp = follow_volume(
        system,
        last.state,
        last.dp_pa,
        args.dv_rel * v0,
        VolumeOptions(max_steps=120),
        x_prev=before.state,
        dp_prev_pa=before.dp_pa,
    )
    jm = system.jacobian_measures(vp.points[-1].x)["min_det_F"]
    where = _worst_element(system, vp.points[-1].x)
    top = pressure_maximum(vp.volume_m3, vp.dp_pa, vp.dp_dv)
    # the whole rising path's (quarter V, Δp, dΔp/dV): the curve's output pressures below the
    # pressure-controlled end, then the volume path (for the extrapolation when it fails early)
    c = sr.curve
    below = c.dp_pa < last.dp_pa - 1e-6
    whole = (
        np.concatenate([c.swept_volume_m3[below] / 4, vp.volume_m3]),
        np.concatenate([c.dp_pa[below], vp.dp_pa]),
        np.concatenate([4 / c.dswept_volume_ddp[below], vp.dp_dv]),
    )
    if top is not None:
        v_max, p_max, how = top[0], top[1], "located on the volume path (dΔp/dV changes sign)"
    else:
        ext = extrapolated_maximum(*whole)
        v_max, p_max = (None, None) if ext is None else ext
        how = "extrapolated from (dΔp/dV)² of the last 3 points of the path (it failed before the maximum)"
    i_top = int(np.argmax(vp.dp_pa))
    # the rising branch near the end: the last converged pressure-controlled steps (close together
    # there) and the volume path (its start is the pressure-controlled end)
    rising = [(q.dp_pa, q.state) for q in steps[-4:-1]] + [(q.dp_pa, q.x) for q in vp.points[: i_top + 1]]
    return {
        "level": level,
        "n_dofs": int(system.n_dofs),
        "h_rep_m": float(mm.stats["h_rep_m"]),
        "n_tets": int(mm.stats["n_tets"]),
        "curve": sr.curve,
        "pc_end_pa": float(last.dp_pa),
        "pc_reason": pc_reason,
        "pc_min_det_F": float(sr.curve.diagnostics["min_det_F"][-1]),
        "vc": vp,
        "vc_reason": vp.stop_reason,
        "vc_min_det_F": float(jm),
        "worst_um": where,
        "whole": whole,
        "highest_pa": float(max(vp.dp_pa.max(), last.dp_pa)),
        "p_max_pa": p_max,
        "v_max_m3": None if v_max is None else 4 * v_max,
        "p_max_how": how,
        "system": system,
        "measures": meas,
        "rising_volume": rising,
        "wall_s_sweep": wall_pc,
        "cpu_s_sweep": cpu_pc,
        "wall_s": time.perf_counter() - t_wall,
        "cpu_s": time.process_time() - t_cpu,
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="0,1,2")
    ap.add_argument("--margin-um", type=float, default=80.0, help="default: 2 x thickness, the design default")
    ap.add_argument("--dp-max-kpa", type=float, default=200.0)
    ap.add_argument("--dp-step-kpa", type=float, default=5.0, help="output spacing (the design default)")
    ap.add_argument("--dv-rel", type=float, default=0.02, help="volume step of the continuation / V at its start")
    ap.add_argument("--cache", default="meshes")
    args = ap.parse_args(argv)
    levels = tuple(int(v) for v in args.levels.split(","))
    geom = MembraneGeometry(support="bonded", margin_m=args.margin_um * 1e-6)
    mat = NeoHooke.from_young_poisson(0.75e6, 0.499)
    from fem.volume_control import extrapolated_maximum

    t0, c0 = time.perf_counter(), time.process_time()
    runs = []
    for k in levels:
        runs.append(run_level(k, geom, mat, args))
        r = runs[-1]
        print(
            f"level {k}: done in {r['wall_s']:.0f} s wall, {r['cpu_s']:.0f} s CPU "
            f"(load average {os.getloadavg()[0]:.2f})",
            flush=True,
        )
    print(
        f"\nbonded support, margin {args.margin_um:g} µm; cores {os.cpu_count()}, load average "
        f"{os.getloadavg()[0]:.2f}; total {time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU"
    )
    for r in runs:
        vp = r["vc"]
        print(
            f"level {r['level']}: {r['n_dofs']} DOFs, {r['n_tets']} tets; pressure control to "
            f"{r['pc_end_pa'] / 1e3:.2f} kPa ({r['pc_reason'][:160]}; min det F {r['pc_min_det_F']:.3f}); "
            f"volume control to V = {4 * vp.volume_m3[-1] * 1e12:.3f} nL, highest load "
            f"{r['highest_pa'] / 1e3:.2f} kPa, dΔp/dV at its end {vp.dp_dv[-1] / 4 * 1e-15:.3f} kPa/nL "
            f"({r['vc_reason']}; min det F {r['vc_min_det_F']:.3f} in the element at {r['worst_um']} "
            f"µm); sweep {r['wall_s_sweep']:.0f} s wall / "
            f"{r['cpu_s_sweep']:.0f} s CPU, all {r['wall_s']:.0f} s wall / {r['cpu_s']:.0f} s CPU"
        )
        pm = r["p_max_pa"]
        where = "—" if pm is None else f"{pm / 1e3:.2f} kPa at V = {r['v_max_m3'] * 1e12:.3f} nL"
        print(f"   pressure maximum {where} ({r['p_max_how']})")
        print(
            "   volume path: "
            + ", ".join(
                f"{4 * v * 1e12:.2f} nL {p / 1e3:.2f} kPa {s / 4 * 1e-15:+.2f}"
                for v, p, s in zip(vp.volume_m3[::3], vp.dp_pa[::3], vp.dp_dv[::3])
            )
        )
    # the extrapolation's error, measured on a level that passes its maximum
    located = [r for r in runs if r["p_max_how"].startswith("located")]
    failed = [r for r in runs if not r["p_max_how"].startswith("located")]
    if located and failed:
        ref = located[0]
        v_cut = min(f["vc"].volume_m3[-1] for f in failed)
        v, p, slope = ref["whole"]
        keep = v <= v_cut * (1 + 1e-9)
        ext = extrapolated_maximum(v[keep], p[keep], slope[keep])
        if ext is not None:
            print(
                f"extrapolation check: level {ref['level']}'s path cut at V = {4 * v_cut * 1e12:.3f} nL gives "
                f"{ext[1] / 1e3:.2f} kPa against its located maximum {ref['p_max_pa'] / 1e3:.2f} kPa "
                f"({100 * (ext[1] / ref['p_max_pa'] - 1):+.2f} %)"
            )
    if len(runs) < 3:
        return
    h = [r["h_rep_m"] for r in runs]
    r21, r32 = h[-2] / h[-1], h[-3] / h[-2]
    pmax = [r["p_max_pa"] for r in runs]
    if all(p is not None for p in pmax):
        e = three_grid_estimate(pmax[-1], pmax[-2], pmax[-3], r21, r32)
        print(
            "pressure maximum per level "
            + " / ".join(f"{p / 1e3:.2f}" for p in pmax)
            + f" kPa: GCI {100 * float(e.gci):.3g} % (p = {float(e.order):.2f}, {e.kind}), extrapolated "
            f"{float(e.extrapolated) / 1e3:.2f} kPa"
        )
    common = np.floor(min(r["highest_pa"] for r in runs) / 1e3) * 1e3
    for dp in sorted({20e3, 80e3, common, 150e3}):
        above = [r["level"] for r in runs if r["p_max_pa"] is not None and dp > r["p_max_pa"]]
        if above:
            print(
                f"{dp / 1e3:5.0f} kPa: above the pressure maximum of level(s) {above}: no equilibrium there "
                "(the membrane snaps through under pressure control), no δmax, V, GCI"
            )
            continue
        vals = [_values_at(r, dp) for r in runs]
        if any(v is None for v in vals):
            print(
                f"{dp / 1e3:5.0f} kPa: not reached by every level "
                + str([r["level"] for r, v in zip(runs, vals) if v is None])
            )
            continue
        d = [v[0] for v in vals]
        vol = [v[1] for v in vals]
        ed = three_grid_estimate(d[-1], d[-2], d[-3], r21, r32)
        ev = three_grid_estimate(vol[-1], vol[-2], vol[-3], r21, r32)
        tag = " (highest load all levels reach)" if dp == common else ""
        print(
            f"{dp / 1e3:5.0f} kPa{tag}: δmax "
            + " / ".join(f"{x * 1e6:.3f}" for x in d)
            + f" µm, GCI {100 * float(ed.gci):.3g} % (p = {float(ed.order):.2f}, {ed.kind}); V "
            + " / ".join(f"{x * 1e12:.4f}" for x in vol)
            + f" nL, GCI {100 * float(ev.gci):.3g} % (p = {float(ev.order):.2f}, {ev.kind})"
        )


if __name__ == "__main__":
    main()
