"""How long one TBC transient takes (coupling.system.tbc.simulate_transient via response_times),
by quadrature (the default) and by time stepping (LSODA), and how far apart the two are.

Cases at opening 0.8, P1 = 80 kPa: the paper preset (model (i), linear Rw), model (ii)
(analytic C0 P2^-2/3, no gas), the physical default with the compressible valve A (isothermal
gas, eq 2's Ri) with the linear-fit law and with a tabulated PCHIP curve, inflation and
deflation; then a full default study (5 openings × 6 supplies × 2 directions) each way.

Run:  python benchmarks/bench_transient.py [--repeat N]
Prints per case and method the median wall time per transient, the right-hand-side
evaluations (nfev) and the steps (quadrature: panels); the largest relative difference of the
response times T63 / t90 / t97 between the methods; the machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    from cfd_surrogate.calibration import calibrate_valve
    from coupling.build import channel_resistance_of, system_model_of
    from coupling.design import preset
    from coupling.system.compliance import AnalyticLaw, FemCurveLaw, LinearFitLaw
    from coupling.system.flow import FlowFamily, LinearFlow
    from coupling.system.response import response_times, run_response_study
    from fem.curve import MembraneCurve

    phys = system_model_of(preset())
    ri = channel_resistance_of(preset())
    valve = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=ri)
    fam = FlowFamily.from_valve(valve, "compressible", ri_pa_s_per_m3=ri)
    law = AnalyticLaw()
    rw08 = 0.6 / law.c0_m3_pa13
    dp = np.linspace(0, 200e3, 41)
    d = 1.6e-9 * dp / (1 + dp / 150e3)
    curve = FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=d, swept_volume_m3=0.45 * 1e-7 * d))
    cases = [
        ("paper preset (model i)", law, LinearFlow(rw08), system_model_of(preset("paper"))),
        (
            "model (ii), no gas",
            law,
            LinearFlow(rw08),
            dataclasses.replace(system_model_of(preset("paper")), frozen_compliance=False),
        ),
        ("physical, linear-fit law, valve A", LinearFitLaw(), fam(0.8), phys),
        ("physical, PCHIP curve (41 pts), valve A", curve, fam(0.8), phys),
    ]
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()} (timings under whatever load the machine carries)"
    )
    methods = {"quadrature": lambda m: m, "LSODA": lambda m: dataclasses.replace(m, method="LSODA")}
    print(f"{'case':44s} {'dir':8s} {'method':10s} {'median [ms]':>12s} {'nfev':>6s} {'steps':>6s} {'max |Δt|/t':>11s}")
    for name, lw, fl, model in cases:
        for direction in ("inflate", "deflate"):
            got = {}
            for method, make in methods.items():
                times, tr, rt = [], None, None
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    tr, rt = response_times(lw, fl, make(model), supply_pa=80e3, direction=direction)
                    times.append(time.perf_counter() - t0)
                got[method] = (statistics.median(times), tr, rt)
            (_, _, rq), (_, _, rl) = got["quadrature"], got["LSODA"]
            diff = max(
                abs(a / b - 1.0)
                for a, b in ((rq.t63_s, rl.t63_s), (rq.t90_s, rl.t90_s), (rq.t97_s, rl.t97_s))
                if a and b
            )
            for method, (med, tr, _) in got.items():
                print(
                    f"{name:44s} {direction:8s} {method:10s} {med * 1e3:12.2f} {tr.stats['nfev']:6d} "
                    f"{tr.stats['n_steps']:6d} {diff if method == 'LSODA' else float('nan'):11.1e}"
                )
    for method, make in methods.items():
        t0 = time.perf_counter()
        study = run_response_study(LinearFitLaw(), fam, make(phys))
        wall = time.perf_counter() - t0
        n = len(study.cases)
        print(
            f"default study (physical, valve A, linear-fit law), {method}: {n} transients in {wall:.2f} s "
            f"({wall / n * 1e3:.1f} ms each)"
        )


if __name__ == "__main__":
    main()
