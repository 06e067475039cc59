"""The valve closing curve of the push-up example: the FEM sweep 0 → closed with
contact at the example's mesh level, against the same sweep without the ceiling; wall time,
Newton iterations per step with and without contact, and cross-section (Stokes) solves per
second.

``python benchmarks/bench_valve_closing.py [--design examples/pushup_valve.toml] [--level N]``
prints the figures, the cores and the load average.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from cfd_surrogate.liquid_section import ceiling_profile, section_flow
from coupling.build import fem_inputs
from coupling.design import load_design, with_changes
from coupling.stages.closing import solve_with_contact
from fem.mesh import build_mesh

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default=str(ROOT / "examples" / "pushup_valve.toml"))
    ap.add_argument("--level", type=int, default=None)
    ap.add_argument("--cache", default="meshes")
    args = ap.parse_args(argv)
    design = load_design(args.design)
    if args.level is not None:
        design = with_changes(design, "fem", level=args.level)
    geometry, settings, material = fem_inputs(design)
    mm = build_mesh(geometry, settings, cache_dir=args.cache)
    print(
        f"{design.name}: level {settings.level}, {mm.stats['n_dofs_p2']} P2 displacement DOFs; cores "
        f"{os.cpu_count()}, load average {os.getloadavg()[0]:.2f}"
    )

    from fem.sweep import SweepOptions, sweep_membrane  # heavy

    t0, c0 = time.perf_counter(), time.process_time()
    free = sweep_membrane(mm, material, SweepOptions(dp_max_pa=design.fem.dp_max_pa, dp_step_pa=design.fem.dp_step_pa))
    t_free, c_free = time.perf_counter() - t0, time.process_time() - c0
    ft = free.timings  # the free sweep's default is adaptive steps with dense output: count its steps
    print(
        f"free sweep:    {t_free:7.1f} s wall, {c_free:7.1f} s CPU, {int(ft['load_steps'])} load steps "
        f"(adaptive), Newton iterations/step {ft['newton_iterations'] / max(ft['load_steps'], 1):.2f}, "
        f"{int(ft['factorizations'])} factorisations (load average {os.getloadavg()[0]:.2f})"
    )

    t0, c0 = time.perf_counter(), time.process_time()
    curve, res = solve_with_contact(design, mm, material)
    t_c, c_c = time.perf_counter() - t0, time.process_time() - c0
    d = curve.diagnostics
    it = d["newton_iterations"][1:]
    on = d["contact_area_m2"][1:] > 0
    tm = res.timings
    print(
        f"contact sweep: {t_c:7.1f} s wall, {c_c:7.1f} s CPU (touch search included), {it.size} steps "
        f"({int(on.sum())} in contact, {int(tm.get('cutbacks', 0))} cutbacks, {int(tm.get('uzawa_solves', 0))} "
        f"Uzawa re-solves with {int(tm.get('uzawa_iterations', 0))} iterations; load average "
        f"{os.getloadavg()[0]:.2f})"
    )
    print(
        f"  Newton iterations/step (Uzawa re-solves included) "
        f"{it[~on].mean() if (~on).any() else float('nan'):.2f} before contact, "
        f"{it[on].mean() if on.any() else float('nan'):.2f} in contact; touch at "
        f"{(curve.provenance.get('touch_pa') or float('nan')) / 1e3:.4g} kPa"
    )
    if "R_liquid_pa_s_per_m3" in d:
        r = d["R_liquid_pa_s_per_m3"] / curve.provenance["R_open_pa_s_per_m3"]
        print("R/R_open: " + ", ".join(f"{p / 1e3:.3g} kPa: {x:.3g}" for p, x in zip(curve.dp_pa, r)))

    liq = design.liquid
    y = np.linspace(0.0, liq.width_m / 2, 21)
    top = ceiling_profile(y, liq.width_m, liq.depth_m, liq.profile)
    n = 200
    t0 = time.perf_counter()
    for _ in range(n):
        section_flow(y, np.zeros_like(y), top, symmetric=True, ny=2, nz=6)
    print(f"cross-section solves: {n / (time.perf_counter() - t0):.0f} per second (21 samples, ny=2, nz=6)")


if __name__ == "__main__":
    main()
