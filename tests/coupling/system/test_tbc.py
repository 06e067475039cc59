"""TBC transients (coupling/tbc.py) against closed forms, conservation and physics.md §6.

References are analytic (the exponential, the separable integrals of models (ii) and (ii-b),
the algebraic deflation tail) or independently computed values quoted in physics.md §6.
The flow laws here are analytic stand-ins (constant Rw; an isothermal laminar mass flow), so
these tests do not depend on the valve surrogate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from coupling.build import system_model_of
from coupling.design import preset, with_changes
from coupling.reference import PAPER
from coupling.system.compliance import AnalyticLaw, FemCurveLaw, LinearFitLaw
from coupling.system.flow import LinearFlow
from coupling.system.model import SystemModel
from coupling.system.tbc import TransientError, simulate_transient
from fem.curve import MembraneCurve

PAPER_MODEL = system_model_of(preset("paper"))  # model (i): frozen C, no gas, linear flow (physics.md §3.3)
PHYSICAL_MODEL = system_model_of(preset())

P1 = 80e3
LAW = AnalyticLaw()  # E' = E/(1-ν)² = 3 MPa, C0 = 1.900e-14
C0 = LAW.c0_m3_pa13
RW = PAPER["rwc0_08"].value / C0  # RwC0 = 0.6 s·Pa^2/3 (physics.md §2.2: Rw(0.8) = 3.158e13)
X63, X97 = 1 - math.exp(-1), 1 - math.exp(-3.5)
NO_GAS = replace(PAPER_MODEL, frozen_compliance=False)  # model (ii): C0 P2^-2/3, linear, no gas


#: both ways of computing a transient against the closed forms: the quadrature t(P2) = ∫ dP/F
#: (the default) to its tolerance, and the time stepper (LSODA) to its own
METHODS = pytest.mark.parametrize("method, rel", [("quadrature", 1e-9), ("LSODA", 1e-6)])


@METHODS
def test_constant_rc_is_the_exponential(method, rel):
    law = LinearFitLaw()
    c = law.compliance_m3_per_pa(1.0)
    model = replace(PAPER_MODEL, frozen_compliance=False, start_pressure_pa=0.0, method=method)
    rc = RW * c
    levels = {"a": 0.3 * P1, "T63": X63 * P1, "t97": X97 * P1}
    tr = simulate_transient(law, LinearFlow(RW), model, supply_pa=P1, levels_pa=levels)
    exact = P1 * (1 - np.exp(-tr.t_s / rc))
    np.testing.assert_allclose(tr.p2_gauge_pa[1:], exact[1:], rtol=rel)
    for k, x in (("a", 0.3), ("T63", X63), ("t97", X97)):
        assert tr.crossings_s[k] == pytest.approx(-rc * math.log(1 - x), rel=rel)
    # deflation: P2(0) e^(-t/RC)
    tr = simulate_transient(
        law, LinearFlow(RW), model, supply_pa=P1, direction="deflate", levels_pa={"T63": math.exp(-1) * P1}
    )
    np.testing.assert_allclose(tr.p2_gauge_pa, P1 * np.exp(-tr.t_s / rc), rtol=rel)
    assert tr.crossings_s["T63"] == pytest.approx(rc, rel=rel)


def _model_ii_time(x, eps, p1=P1, rwc0=0.6):
    """t(x) of Rw C0 s^(-2/3) ds/(P1 − s) = dt from s = eps to x, in closed form.

    With s = u³ the integral is 3 Rw C0 ∫ du/(a³ − u³), a = P1^(1/3), whose antiderivative is
    F(u) = [ln((u² + a u + a²)/(a − u)²)/(6a²) + arctan((2u + a)/(√3 a))/(√3 a²)].
    """
    a = p1 ** (1 / 3)

    def F(u):
        return math.log((u * u + a * u + a * a) / (a - u) ** 2) / (6 * a * a) + math.atan(
            (2 * u + a) / (math.sqrt(3) * a)
        ) / (math.sqrt(3) * a * a)

    return 3 * rwc0 * (F(x ** (1 / 3)) - F(eps ** (1 / 3)))


@METHODS
def test_model_ii_closed_form(method, rel):
    # the constants, derived here from the closed form with eps -> 0 (a check of the
    # derivation): T63 = 3.2609·RwC0·P1^(-2/3), t97 = 6.0344·RwC0·P1^(-2/3)
    scale = 0.6 * P1 ** (-2 / 3)
    assert _model_ii_time(X63 * P1, 0.0) / scale == pytest.approx(3.2609, abs=1e-4)
    assert _model_ii_time(X97 * P1, 0.0) / scale == pytest.approx(6.0344, abs=1e-4)
    eps = NO_GAS.start_pressure_pa
    tr = simulate_transient(
        LAW,
        LinearFlow(RW),
        replace(NO_GAS, method=method),
        supply_pa=P1,
        levels_pa={"T63": X63 * P1, "t97": X97 * P1, "x": 0.1 * P1},
    )
    assert tr.p2_initial_pa == eps == 0.01 and "P2(0) = 0.01 Pa" in tr.model
    for k, x in (("T63", X63), ("t97", X97), ("x", 0.1)):
        assert tr.crossings_s[k] == pytest.approx(_model_ii_time(x * P1, eps), rel=rel), k
    # the whole curve: t(P2) along the samples (t is flat in P2 near the supply: compared where
    # a relative error of P2 does not amplify much)
    sel = (tr.p2_gauge_pa > 1.0) & (tr.p2_gauge_pa < 0.999 * P1)
    t_ref = np.array([_model_ii_time(p, eps) for p in tr.p2_gauge_pa[sel]])
    np.testing.assert_allclose(tr.t_s[sel], t_ref, rtol=10 * rel)


@METHODS
def test_p1_minus_p2_reading_closed_form(method, rel):
    # C0 (P1 − P2)^(-2/3) dP2/dt = (P1 − P2)/Rw  =>  t(x) = 1.5 RwC0 (x^(-2/3) − x0^(-2/3)), x = P1 − P2
    model = replace(PAPER_MODEL, frozen_compliance=False, compliance_argument="P1-P2", method=method)
    tr = simulate_transient(LAW, LinearFlow(RW), model, supply_pa=P1, levels_pa={"T63": X63 * P1, "t97": X97 * P1})
    x0 = P1 - tr.p2_initial_pa
    t_of = lambda x: 1.5 * 0.6 * (x ** (-2 / 3) - x0 ** (-2 / 3))  # noqa: E731
    assert tr.crossings_s["T63"] == pytest.approx(t_of((1 - X63) * P1), rel=rel)
    assert tr.crossings_s["t97"] == pytest.approx(t_of((1 - X97) * P1), rel=rel)
    sel = tr.t_s > 0
    x = P1 - tr.p2_gauge_pa[sel]
    np.testing.assert_allclose(tr.t_s[sel], t_of(x), rtol=10 * rel)
    # physics.md §6 (ii-b): 0.4594 / 4.514 ms
    assert tr.crossings_s["T63"] == pytest.approx(0.4594e-3, rel=5e-3)
    assert tr.crossings_s["t97"] == pytest.approx(4.514e-3, rel=5e-3)


@dataclass(frozen=True)
class LaminarMassFlow:
    """Isothermal compressible laminar duct, ṁ = (p_a² − p_b²)/(2 R_s T R) (a stand-in for the
    valve: an exact closed-form mass-flow law)."""

    r_pa_s_per_m3: float
    rt: float = 296.8 * 298.15
    kind: str = "mass"
    flow_model: str = "compressible"
    description: str = "laminar isothermal duct"

    def mass_flow_kg_s(self, p_from, p_to):
        return (p_from**2 - p_to**2) / (2 * self.rt * self.r_pa_s_per_m3)


def _stiffening_curve_law():
    dp = np.linspace(0, 200e3, 41)
    d = 1.6e-9 * dp / (1 + dp / 150e3)
    return FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=d, swept_volume_m3=0.45 * 500e-6 * 200e-6 * d))


@pytest.mark.parametrize("law", [LAW, _stiffening_curve_law()], ids=["analytic", "curve"])
@pytest.mark.parametrize("direction", ["inflate", "deflate"])
def test_gas_mass_is_conserved_isothermal(law, direction):
    model = system_model_of(with_changes(preset(), "chamber", dead_volume_m3=2e-12))
    tr = simulate_transient(law, LaminarMassFlow(RW), model, supply_pa=P1, direction=direction)
    rt = model.gas.r_specific_j_kg_k * model.gas.temperature_k
    p2 = tr.p2_gauge_pa + model.p_atm_pa
    vg = model.fixed_gas_volume_m3 + tr.volume_m3
    m_chamber = p2 * vg / rt  # chamber gas + the gas in the membrane-swept volume
    dm = m_chamber - m_chamber[0]
    scale = abs(dm[-1])
    np.testing.assert_allclose(tr.mass_in_kg, dm, rtol=0, atol=1e-6 * scale)
    # and the mass-flow output integrates to the same (Simpson on the samples; coarse check)
    from scipy.integrate import simpson

    assert simpson(tr.mass_flow_kg_s, x=tr.t_s) == pytest.approx(dm[-1], rel=2e-3)


def test_gas_mass_is_conserved_adiabatic_deflation():
    # venting: the gas left behind expands isentropically, m = p Vg / (R_s T (p/p0)^((γ-1)/γ))
    model = replace(PHYSICAL_MODEL, gas_capacitance="adiabatic")
    tr = simulate_transient(LAW, LaminarMassFlow(RW), model, supply_pa=P1, direction="deflate")
    g = model.gas.gamma
    p2 = tr.p2_gauge_pa + model.p_atm_pa
    t_gas = model.gas.temperature_k * (p2 / p2[0]) ** ((g - 1) / g)
    m = p2 * (model.fixed_gas_volume_m3 + tr.volume_m3) / (model.gas.r_specific_j_kg_k * t_gas)
    np.testing.assert_allclose(tr.mass_in_kg, m - m[0], rtol=0, atol=1e-6 * abs(m[-1] - m[0]))


def test_paper_preset_reproduces_printed_times():
    # physics.md §6: T = 0.477 ms and t = 3.5T = 1.67 ms need ΔP* = 44.6 kPa; T = 0.3232 ms at 80 kPa
    levels = {"T63": X63 * P1, "t97": X97 * P1}
    tr = simulate_transient(
        LAW, LinearFlow(RW), replace(PAPER_MODEL, dp_eval_pa=44.6e3), supply_pa=P1, levels_pa=levels
    )
    assert tr.crossings_s["T63"] == pytest.approx(PAPER["t63_08"].value, rel=1e-3)
    assert tr.crossings_s["t97"] == pytest.approx(PAPER["t_08"].value, rel=1e-3)
    tr = simulate_transient(LAW, LinearFlow(RW), PAPER_MODEL, supply_pa=P1, levels_pa=levels)
    assert tr.crossings_s["T63"] == pytest.approx(RW * C0 * P1 ** (-2 / 3), rel=1e-3)  # eq 10: 0.3232 ms
    assert tr.stats["dp_eval_pa"] == P1  # ΔP_eval defaults to the supply
    assert tr.stats["c_frozen_m3_per_pa"] == pytest.approx(1.023e-17, rel=1e-3)


def test_isothermal_gas_model_iii_a():
    # physics.md §3.3 (iii-a): (ii) + isothermal gas over chamber + channel, Rw(0.8): T63 = 11.2 ms, t97 = 31.8 ms
    model = replace(PAPER_MODEL, frozen_compliance=False, gas_capacitance="isothermal")
    tr = simulate_transient(LAW, LinearFlow(RW), model, supply_pa=P1, levels_pa={"T63": X63 * P1, "t97": X97 * P1})
    assert tr.crossings_s["T63"] == pytest.approx(11.2e-3, rel=0.02)
    assert tr.crossings_s["t97"] == pytest.approx(31.8e-3, rel=0.02)


def test_deflation_algebraic_tail():
    # no gas, C = C0 P^(-2/3), linear Rw: dP/dt = −P^(5/3)/(RwC0) => P^(-2/3) = P0^(-2/3) + 2t/(3RwC0)
    tr = simulate_transient(LAW, LinearFlow(RW), NO_GAS, supply_pa=P1, direction="deflate")
    y = tr.p2_gauge_pa ** (-2 / 3)
    tail = tr.t_s > 0.5 * tr.t_end_s
    slope = np.polyfit(tr.t_s[tail], y[tail], 1)[0]
    assert slope == pytest.approx(2 / (3 * 0.6), rel=1e-5), "asymptotic slope of P^(-2/3) against t"
    np.testing.assert_allclose(y, P1 ** (-2 / 3) + 2 * tr.t_s / (3 * 0.6), rtol=1e-6)
    # not the exponential: the step is far from symmetric (physics.md §5, item 14)
    inf = simulate_transient(LAW, LinearFlow(RW), NO_GAS, supply_pa=P1, levels_pa={"T63": X63 * P1})
    dfl = simulate_transient(
        LAW, LinearFlow(RW), NO_GAS, supply_pa=P1, direction="deflate", levels_pa={"T63": (1 - X63) * P1}
    )
    assert dfl.crossings_s["T63"] < 0.5 * inf.crossings_s["T63"]


@dataclass(frozen=True)
class RunawayFlow:
    """dP2/dt ∝ P2²: blows up in finite time; the solver must fail loudly."""

    kind: str = "volume"
    flow_model: str = "linear"
    description: str = "runaway"

    def volume_flow_m3_s(self, p_from, p_to):
        return 1e-12 * ((p_to - 101325.0) / 1e3) ** 2


@pytest.mark.parametrize(
    "method, message", [("quadrature", "cannot get from 80000 Pa to 80 Pa"), ("LSODA", "left the band")]
)
def test_runaway_raises_instead_of_returning_nonsense(method, message):
    # a flow that speeds up as the chamber empties: the quadrature sees dP2/dt of the wrong
    # sign (the chamber would fill while venting), the time stepper P2 leaving the band
    with pytest.raises(TransientError, match=message):
        simulate_transient(
            LinearFitLaw(),
            RunawayFlow(),
            replace(PAPER_MODEL, frozen_compliance=False, method=method),
            supply_pa=P1,
            direction="deflate",
        )


def test_solver_failure_raises_with_solver_message(monkeypatch):
    import scipy.integrate  # tbc imports solve_ivp from it where it integrates

    class Failed:
        success, status, message = False, -1, "Required step size is less than spacing between numbers."
        t = np.array([0.0, 1e-6])
        y = np.zeros((2, 2))

    monkeypatch.setattr(scipy.integrate, "solve_ivp", lambda *a, **k: Failed())
    with pytest.raises(TransientError, match="Required step size") as info:
        simulate_transient(LAW, LinearFlow(RW), replace(NO_GAS, method="LSODA"), supply_pa=P1)
    assert info.value.t_s is not None  # what was computed is kept


def test_input_validation():
    with pytest.raises(ValueError, match=r"`gas_capacitance` = 'iso'"):
        SystemModel(fixed_gas_volume_m3=4e-11, gas_capacitance="iso")
    with pytest.raises(ValueError, match=r"`fixed_gas_volume_m3` = -1"):
        replace(PHYSICAL_MODEL, fixed_gas_volume_m3=-1.0)
    with pytest.raises(ValueError, match="infinite compliance"):
        simulate_transient(
            LAW, LinearFlow(RW), replace(PAPER_MODEL, frozen_compliance=False, start_pressure_pa=0.0), supply_pa=P1
        )
    with pytest.raises(ValueError, match=r"supply P1 = 250 kPa exceeds the range"):
        simulate_transient(_stiffening_curve_law(), LinearFlow(RW), PHYSICAL_MODEL, supply_pa=250e3)
    with pytest.raises(ValueError, match="`direction`"):
        simulate_transient(LAW, LinearFlow(RW), NO_GAS, supply_pa=P1, direction="up")


def test_gas_capacitance_closed_form():
    # C_gas isothermal at 1 atm and 80 kPa gauge, chamber + channel + bulge (physics.md §6)
    from coupling.system.model import gas_capacitance_m3_per_pa

    assert gas_capacitance_m3_per_pa(4e-11, 101325.0, 1.0) == pytest.approx(3.95e-16, rel=5e-3)
    vg = 4e-11 + LAW.volume_m3(80e3)
    assert gas_capacitance_m3_per_pa(vg, 181325.0, 1.0) == pytest.approx(2.34e-16, rel=5e-3)


@pytest.mark.parametrize("gas", ["isothermal", "adiabatic"])
def test_gas_only_capacitor_closed_form(gas):
    # a (nearly) rigid membrane: V/(n p) dp/dt = (p1 − p)/Rw  =>
    # t(p) = Rw V/(n p1) · ln[p (p1 − p0) / (p0 (p1 − p))]   (absolute pressures)
    rigid = LinearFitLaw(slope_m_per_pa=1e-24)
    model = replace(PHYSICAL_MODEL, gas_capacitance=gas, start_pressure_pa=0.0)
    n = 1.0 if gas == "isothermal" else model.gas.gamma
    v = model.fixed_gas_volume_m3
    pa = model.p_atm_pa
    tr = simulate_transient(rigid, LinearFlow(RW), model, supply_pa=P1, levels_pa={"T63": X63 * P1, "t97": X97 * P1})
    p0, p1 = pa, pa + P1
    t_of = lambda p: RW * v / (n * p1) * math.log(p * (p1 - p0) / (p0 * (p1 - p)))  # noqa: E731
    assert tr.crossings_s["T63"] == pytest.approx(t_of(pa + X63 * P1), rel=1e-6)
    assert tr.crossings_s["t97"] == pytest.approx(t_of(pa + X97 * P1), rel=1e-6)


@pytest.mark.parametrize("gas,direction", [("isothermal", "inflate"), ("adiabatic", "deflate")])
def test_sampled_flows_equal_the_right_hand_side_pieces(gas, direction):
    # the output samples evaluate the compressible valve on the whole P2 array at once
    # (_Rhs.flows); they must be the numbers the ODE's right-hand side uses at those pressures
    from cfd_surrogate.calibration import calibrate_valve
    from coupling.system.flow import CompressibleValveFlow
    from coupling.system.tbc import _Rhs

    valve = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=1.5e10)
    flow = CompressibleValveFlow(valve, 0.6, ri_pa_s_per_m3=1.5e10)
    model = replace(PHYSICAL_MODEL, gas_capacitance=gas)
    tr = simulate_transient(LAW, flow, model, supply_pa=P1, direction=direction)
    rhs = _Rhs(LAW, flow, model, P1 if direction == "inflate" else 0.0, tr.p2_initial_pa, direction)
    ref = np.array([rhs.pieces(float(p))[2:] for p in tr.p2_gauge_pa])
    np.testing.assert_allclose(tr.volume_flow_m3_s, ref[:, 0], rtol=1e-14, atol=0)
    np.testing.assert_allclose(tr.mass_flow_kg_s, ref[:, 1], rtol=1e-14, atol=0)


@pytest.mark.parametrize("variant", ["physical", "adiabatic-deflate", "no-gas", "frozen", "P1-P2"])
def test_vectorised_rate_is_the_scalar_right_hand_side(variant):
    # the quadrature evaluates dP2/dt with _Rhs.rates on arrays, the time stepper with the
    # scalar _Rhs.dp2_dt: two codings of one right-hand side, which must give the same numbers
    from coupling.system.tbc import _Rhs

    law = _stiffening_curve_law()
    model, direction = {
        "physical": (PHYSICAL_MODEL, "inflate"),
        "adiabatic-deflate": (replace(PHYSICAL_MODEL, gas_capacitance="adiabatic"), "deflate"),
        "no-gas": (replace(PAPER_MODEL, frozen_compliance=False), "inflate"),
        "frozen": (PAPER_MODEL, "inflate"),
        "P1-P2": (replace(PAPER_MODEL, frozen_compliance=False, compliance_argument="P1-P2"), "inflate"),
    }[variant]
    p_sup, p2_0 = (P1, 0.01) if direction == "inflate" else (0.0, P1)
    rhs = _Rhs(law, LinearFlow(RW), model, p_sup, p2_0, direction)
    p2 = np.linspace(0.02, 0.98, 25) * P1
    rate, mdot = rhs.rates(p2)
    scalar = np.array([rhs.dp2_dt(float(p)) for p in p2])
    np.testing.assert_allclose(rate, scalar[:, 0], rtol=1e-13, atol=0)
    np.testing.assert_allclose(mdot, scalar[:, 1], rtol=1e-13, atol=0)
