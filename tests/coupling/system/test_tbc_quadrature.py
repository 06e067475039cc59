"""The quadrature form of the TBC transient (coupling/system/tbc_quadrature.py).

The rule against integrals known in closed form (smooth, singular at an end, a slope kink), its
dense output against the inverse of a known t(s); the transient it gives against an independent
time stepper (scipy's LSODA at tight tolerances) with the compressible valve and a tabulated
membrane curve, which no closed form covers; and the end of a run at t_max.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from coupling.build import channel_resistance_of, system_model_of
from coupling.design import preset
from coupling.system.compliance import FemCurveLaw
from coupling.system.flow import FlowFamily, LinearFlow
from coupling.system.tbc import simulate_transient
from coupling.system.tbc_quadrature import QuadratureError, QuadratureSolution, graded_breakpoints, integrate_panels
from fem.curve import MembraneCurve


def _integrate(fun, singular=(), rtol=1e-10):
    bp = np.unique(np.concatenate([graded_breakpoints(list(singular)), np.linspace(0, 1, 17)]))
    return integrate_panels(lambda s: np.atleast_2d(fun(s)), bp, rtol=rtol)


@pytest.mark.parametrize(
    "fun, exact, singular",
    [
        (np.exp, math.e - 1.0, ()),
        # a singularity just beyond each end (the membrane's C0 ΔP^(-2/3) near ΔP = 0; 1/(P1 − P2) at the supply)
        (lambda s: (s + 1e-7) ** (-2.0 / 3.0), 3.0 * ((1 + 1e-7) ** (1 / 3) - 1e-7 ** (1 / 3)), (-1e-7,)),
        (lambda s: 1.0 / (1.001 - s), math.log(1.001 / 0.001), (1.001,)),
        # an integrable singularity on the end itself
        (lambda s: s**-0.5, 2.0, (0.0,)),
        # a slope kink inside a panel (bisection finds it)
        (lambda s: 1.0 + np.abs(s - 0.3137), 1.0 + (0.3137**2 + 0.6863**2) / 2, ()),
    ],
)
def test_rule_meets_its_tolerance(fun, exact, singular):
    p = _integrate(fun, singular)
    assert p.cumulative[0, -1] == pytest.approx(exact, rel=1e-9)


def test_graded_breakpoints_double_no_faster_than_the_ratio():
    bp = graded_breakpoints([-1e-6, 1.01])
    assert bp[0] == 0.0 and bp[-1] == 1.0 and np.all(np.diff(bp) > 0)
    near0 = bp[bp < 0.5] + 1e-6  # distances from the singular point beyond 0
    assert near0[1] / near0[0] == pytest.approx(1.5)
    assert np.all(near0[1:] / near0[:-1] <= 1.5 + 1e-9)
    assert bp[1] == pytest.approx(0.5e-6)  # the first panel: distance 1e-6 to 1.5e-6
    # no singular point near an end: no grading
    assert graded_breakpoints([-3.0, 4.0]).tolist() == [0.0, 1.0]


def test_dense_output_inverts_t_of_s():
    # dt/ds = 1/(1.001 − s) has t(s) = ln(1.001/(1.001 − s)), so s(t) = 1.001 (1 − e^(−t))
    p = _integrate(lambda s: np.stack([1.0 / (1.001 - s), 2.0 + 0 * s]), (1.001,))
    sol = QuadratureSolution(p, a=0.0, b=1.0, p_scale=1.0, m_scale=1.0)
    t = np.linspace(0.0, sol.t_total, 501)
    y = sol(t)
    np.testing.assert_allclose(y[0], 1.001 * (1.0 - np.exp(-t)), rtol=0, atol=1e-10)
    np.testing.assert_allclose(sol.t_at_s(y[0]), t, rtol=1e-10, atol=1e-12)
    # the second integrand, m = 2 s, read at the same times
    np.testing.assert_allclose(y[1], 2.0 * y[0], rtol=0, atol=1e-10)
    assert sol(0.5 * sol.t_total).shape == (2,)


@pytest.mark.parametrize("rtol", [1e-6, 1e-8])
def test_rule_refines_until_the_dense_output_is_good(rtol):
    # an integrand Gauss integrates on few panels whose interpolant is still poor there: the
    # rule also splits until the panels' interpolants are good (without that test the dense
    # output was off by 1.3e-7 at rtol 1e-6 and 1.0e-8 at 1e-8; with it, 4e-11 and 2e-11)
    def f(s):
        return np.stack([np.exp(3.0 * np.sin(12.0 * s)), 1.0 + 0.0 * s])

    p = integrate_panels(f, np.array([0.0, 0.5, 1.0]), rtol=rtol)
    fine = integrate_panels(f, np.linspace(0.0, 1.0, 401), rtol=1e-14)
    s = np.linspace(0.001, 0.999, 2001)
    exact = QuadratureSolution(fine, 0.0, 1.0, 1.0, 1.0).t_at_s(s)
    got = QuadratureSolution(p, 0.0, 1.0, 1.0, 1.0).t_at_s(s)
    assert np.max(np.abs(got - exact)) <= 0.01 * rtol * exact[-1]


def test_unresolvable_integrand_raises():
    # a non-integrable 1/s on the end: the panels at 0 never converge
    with pytest.raises(QuadratureError, match="did not converge"):
        integrate_panels(lambda s: np.atleast_2d(1.0 / s), np.array([0.0, 1.0]), rtol=1e-10, max_rounds=20)


# ---------------------------------------------------------------------------------------------
# the transient against an independent time stepper

PHYSICAL = system_model_of(preset())
RI = channel_resistance_of(preset())


def _curve_law():
    dp = np.linspace(0.0, 200e3, 41)
    d = 1.6e-9 * dp / (1 + dp / 150e3)  # a stiffening membrane, tabulated (C has kinks at the knots)
    return FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=d, swept_volume_m3=0.45e-7 * d))


@pytest.fixture(scope="module")
def valve_family():
    from cfd_surrogate.calibration import calibrate_valve

    return FlowFamily.from_valve(
        calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=RI), "compressible", ri_pa_s_per_m3=RI
    )


@pytest.fixture(scope="module")
def flows(valve_family):
    """The flow laws a design can use, at opening 0.6: the compressible valve (a mass flow with
    choking), the incompressible valve and a tabulated valve map (volume flows, each solved by a
    scalar root find per pressure; the map holds Rv below its first ΔP: a slope kink)."""
    from cfd_surrogate.calibration import calibrate_valve

    inc = calibrate_valve("A", variant="incompressible", ri_pa_s_per_m3=RI)
    vmap = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=RI).table()
    return {
        "compressible": valve_family(0.6),
        "incompressible": FlowFamily.from_valve(inc, "incompressible", ri_pa_s_per_m3=RI)(0.6),
        "valve map": FlowFamily.from_valve_map(vmap, "valve map", ri_pa_s_per_m3=RI)(0.6),
    }


@pytest.mark.parametrize("direction", ["inflate", "deflate"])
@pytest.mark.parametrize(
    "gas, flow_name",
    [
        ("isothermal", "compressible"),
        ("adiabatic", "compressible"),
        ("isothermal", "incompressible"),
        ("isothermal", "valve map"),
    ],
)
def test_quadrature_matches_lsoda(flows, direction, gas, flow_name):
    law, flow = _curve_law(), flows[flow_name]
    model = replace(PHYSICAL, gas_capacitance=gas)
    levels = (
        {"a": 0.3 * 60e3, "b": 0.632 * 60e3, "c": 0.9 * 60e3}
        if direction == "inflate"
        else {"a": 0.7 * 60e3, "b": 0.368 * 60e3, "c": 0.1 * 60e3}
    )
    q = simulate_transient(law, flow, model, supply_pa=60e3, direction=direction, levels_pa=levels)
    ref = simulate_transient(
        law,
        flow,
        replace(model, method="LSODA", rtol=1e-11, atol=1e-14),
        supply_pa=60e3,
        direction=direction,
        levels_pa=levels,
    )
    assert q.stats["njev"] == 0 and ref.stats["njev"] >= 0
    for k in levels:
        assert q.crossings_s[k] == pytest.approx(ref.crossings_s[k], rel=1e-8)
    assert q.t_end_s == pytest.approx(ref.t_end_s, rel=1e-8)
    t = ref.t_s[ref.t_s <= q.t_end_s]
    np.testing.assert_allclose(q.p2_at(t), ref.p2_gauge_pa[: t.size], rtol=0, atol=1e-8 * 60e3)
    m = ref.mass_in_kg[: t.size]
    np.testing.assert_allclose(q.mass_in_at(t), m, rtol=0, atol=1e-8 * np.max(np.abs(m)))
    assert q.p2_gauge_pa[0] == q.p2_initial_pa and q.stop_reason == ref.stop_reason == "settled"


def test_reaching_t_max_ends_the_run_there():
    law = _curve_law()
    rw = 3e16  # a very slow fill: 1 kPa after 0.23 s, half the supply after 8.5 s, settled after 67 s
    model = replace(PHYSICAL, t_max_s=1.0)
    tr = simulate_transient(law, LinearFlow(rw), model, supply_pa=60e3, levels_pa={"half": 30e3, "low": 1e3})
    assert tr.stop_reason == "reached t_max"
    assert tr.t_end_s == 1.0 and tr.t_s[-1] == 1.0
    full = simulate_transient(
        law, LinearFlow(rw), replace(model, t_max_s=1e3), supply_pa=60e3, levels_pa={"half": 30e3, "low": 1e3}
    )
    assert full.stop_reason == "settled" and full.t_end_s > 1.0
    assert full.crossings_s["half"] > 1.0 and tr.crossings_s["half"] is None
    assert tr.crossings_s["low"] == pytest.approx(full.crossings_s["low"], rel=1e-10)
    assert tr.crossings_s["low"] < 1.0
    np.testing.assert_allclose(tr.p2_gauge_pa, full.p2_at(tr.t_s), rtol=1e-9)
