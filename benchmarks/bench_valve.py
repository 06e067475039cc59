"""Timing of the valve surrogate: one ṁ evaluation, a valve-map build, a calibration.

Run: ``python benchmarks/bench_valve.py`` (prints the figures and the machine). The ṁ call
is what the system model's ODE right-hand side pays per evaluation; the cases cover the
paper's operating point (80 kPa, s = 0.8), a choked start (400 kPa), reverse flow (venting),
a tiny difference (1 Pa), a small opening and first-order slip.
"""

from __future__ import annotations

import os
import platform
import sys
import timeit

import numpy as np


def _best_per_call(fn, number: int, repeat: int = 5) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> int:
    from cfd_surrogate.calibration import calibrate_valve
    from cfd_surrogate.channel import channel_resistance
    from cfd_surrogate.gas import P_ATM_PA, Gas

    gas = Gas()
    ri = channel_resistance(3e-3, 100e-6, 100e-6, gas.viscosity_pa_s)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {sys.version.split()[0]}, numpy {np.__version__} (timings under whatever load the box has)"
    )
    t_cal = _best_per_call(lambda: calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=ri), 3, 3)
    print(f"calibration A (compressible, two nested brentq): {t_cal * 1e3:.1f} ms")
    valve = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=ri)
    valve_slip = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=ri, slip=True)
    cases = [
        ("80 kPa, s = 0.8, channel after (paper point)", valve, P_ATM_PA + 80e3, P_ATM_PA, 0.8),
        ("400 kPa, s = 1.0 (choked start)", valve, P_ATM_PA + 400e3, P_ATM_PA, 1.0),
        ("venting 80 kPa -> atm, s = 0.8 (reverse)", valve, P_ATM_PA, P_ATM_PA + 80e3, 0.8),
        ("1 Pa difference, s = 0.8", valve, P_ATM_PA + 1.0, P_ATM_PA, 0.8),
        ("80 kPa, s = 0.05", valve, P_ATM_PA + 80e3, P_ATM_PA, 0.05),
        ("80 kPa, s = 0.8, slip", valve_slip, P_ATM_PA + 80e3, P_ATM_PA, 0.8),
        ("80 kPa, s = 0.05, slip", valve_slip, P_ATM_PA + 80e3, P_ATM_PA, 0.05),
    ]
    print("one compressible mass-flow evaluation (valve + eq-2 channel, scalar call):")
    for label, v, pu, pd, s in cases:
        t = _best_per_call(lambda: v.mass_flow_kg_s(pu, pd, s, ri_pa_s_per_m3=ri), 2000)
        print(f"  {label:<48s} {t * 1e6:6.1f} µs   ṁ = {v.mass_flow_kg_s(pu, pd, s, ri_pa_s_per_m3=ri):.6g} kg/s")
    t = _best_per_call(lambda: valve.volume_flow_incompressible_m3_s(80e3, 0.8, ri_pa_s_per_m3=ri), 2000)
    print(f"one incompressible closed-form Q evaluation (scalar):  {t * 1e6:.1f} µs")
    pu = P_ATM_PA + np.linspace(1e3, 200e3, 1000)
    t = _best_per_call(lambda: valve.mass_flow_kg_s(pu, P_ATM_PA, 0.8, ri_pa_s_per_m3=ri), 3)
    print(
        f"array of 1000 compressible ṁ (loop over the scalar kernel): {t * 1e3:.2f} ms ({t / 1000 * 1e6:.1f} µs each)"
    )
    for variant in ("compressible", "incompressible"):
        t = _best_per_call(lambda: valve.table(variant=variant), 3)
        print(f"valve map 12 openings x 10 ΔP ({variant}): {t * 1e3:.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
