"""Poppet-valve surrogate: limits, an independent series solve, monotonicity, calibration.

Every reference here is computed in the test from the textbook relation (isentropic nozzle,
laminar disc gap, Bruus/White), or by an independent root find with a different unknown.
"""

import functools
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from cfd_surrogate.calibration import calibrate_valve
from cfd_surrogate.channel import RI_PAPER_PA_S_PER_M3, channel_resistance
from cfd_surrogate.gas import P_ATM_PA, Gas
from cfd_surrogate.valve import PoppetValve

# pytest.approx has a default absolute tolerance of 1e-12, which would make every comparison of
# a mass flow (1e-13..1e-8 kg/s) vacuous: compare relatively only.
approx = functools.partial(pytest.approx, abs=0.0)

GAS = Gas()
RT = GAS.r_specific_j_kg_k * GAS.temperature_k
G = GAS.gamma
RI_EQ2 = channel_resistance(3e-3, 1e-4, 1e-4, GAS.viscosity_pa_s)
# a MEMS-scale valve of the size the paper's Rw implies (physics.md §4.1); not a calibration result
VALVE = PoppetValve(port_diameter_m=4e-6, stroke_max_m=1.8e-6)


def cda(valve, s):
    """C_d·A of curtain and port in series, from the geometry (physics.md §4.1)."""
    ac = math.pi * valve.port_diameter_m * s * valve.stroke_max_m
    ap = math.pi * valve.port_diameter_m**2 / 4
    return valve.discharge_coefficient / math.sqrt(1 / ac**2 + 1 / ap**2)


def r_gap(valve, s):
    """Laminar radial flow between parallel discs: 6 μ ln(r_o/r_i)/(π x³)."""
    x = s * valve.stroke_max_m
    return 6 * GAS.viscosity_pa_s * math.log(valve.land_ratio) / (math.pi * x**3)


def nozzle(cd_a, p_u, p_b):
    """Isentropic nozzle mass flow (White, Fluid Mechanics, ch. 9), choked below p*/p0."""
    pr_star = (2 / (G + 1)) ** (G / (G - 1))
    if p_b / p_u <= pr_star:
        return cd_a * p_u * math.sqrt(G / RT) * (2 / (G + 1)) ** ((G + 1) / (2 * (G - 1)))
    pr = p_b / p_u
    return cd_a * p_u / math.sqrt(RT) * math.sqrt(2 * G / (G - 1) * (pr ** (2 / G) - pr ** ((G + 1) / G)))


# --------------------------------------------------------------------------- geometry and limits


def test_critical_pressure_ratio():
    assert GAS.critical_pressure_ratio == approx(0.5283, abs=5e-5)


def test_effective_area_is_curtain_and_port_in_series():
    for s in (0.05, 0.3, 1.0):
        assert VALVE.effective_area_m2(s) == approx(cda(VALVE, s), rel=1e-14)
    # curtain = port at x = d/4: C_dA = C_d A_p/√2
    s_eq = VALVE.port_diameter_m / 4 / VALVE.stroke_max_m
    assert VALVE.effective_area_m2(s_eq) == approx(0.7 * VALVE.port_area_m2 / math.sqrt(2), rel=1e-14)


@pytest.mark.parametrize("p_down", [101325.0, 120e3, 150e3, 175e3, 180.9e3])
def test_pure_orifice_limit(p_down):
    """A vanishing land (r_o/r_i → 1, R_gap → 0) leaves the isentropic nozzle alone."""
    v = PoppetValve(4e-6, 1.8e-6, land_ratio=1 + 1e-10)
    p_up = 181325.0
    for s in (0.3, 1.0):
        assert v.mass_flow_kg_s(p_up, p_down, s) == approx(nozzle(cda(v, s), p_up, p_down), rel=1e-6)
        q_ref = cda(v, s) * math.sqrt(2 * (p_up - p_down) / GAS.density_ref_kg_m3)  # eq 3 alone
        assert v.volume_flow_incompressible_m3_s(p_up - p_down, s) == approx(q_ref, rel=1e-6)


def test_pure_laminar_gap_at_tiny_openings():
    """As s → 0, R_gap ∝ s⁻³ outgrows the orifice (∝ s⁻¹ in Rv); the orifice share of the
    pressure drop is a Q/b ∝ s⁴, so halving s shrinks the deviation ≈ 16×."""
    p_up, p_down = 181325.0, P_ATM_PA
    dev_c, dev_i = [], []
    for s in (0.04, 0.02, 0.01):
        m_gap = (p_up**2 - p_down**2) / (2 * RT * r_gap(VALVE, s))  # isothermal (p²) law
        dev_c.append(1 - VALVE.mass_flow_kg_s(p_up, p_down, s) / m_gap)
        dev_i.append(1 - VALVE.volume_flow_incompressible_m3_s(80e3, s) / (80e3 / r_gap(VALVE, s)))
    for dev in (dev_c, dev_i):
        assert all(d > 0 for d in dev)
        rates = [a / b for a, b in zip(dev, dev[1:])]
        assert all(12 < r < 20 for r in rates), rates
    assert dev_c[-1] < 1e-6


def test_slip_gap_matches_integrated_local_law():
    """First-order slip: the local conductance ρ(p)(1 + 6 λ(p)/x) integrated over the gap's
    pressure range (quad) equals the closed form the valve uses (pure-gap limit, tiny s)."""
    v = PoppetValve(4e-6, 1.8e-6, slip=True)
    s, p_up, p_down = 0.005, 181325.0, P_ATM_PA
    x = s * v.stroke_max_m
    integral, _ = quad(lambda p: p / RT * (1 + 6 * GAS.mean_free_path_m(p) / x), p_down, p_up)
    m_ref = integral / r_gap(v, s)
    assert v.mass_flow_kg_s(p_up, p_down, s) == approx(m_ref, rel=1e-5)


@pytest.mark.parametrize("s, p_up", [(0.3, 1e6), (0.5, 1e6), (1.0, 500e3)])
def test_choked_flow_is_independent_of_p_down(s, p_up):
    """Once the orifice exit is below the critical ratio (the gap drop grows as s falls, so
    small openings need a higher supply), ṁ = C_dA p_u sqrt(γ/RT)(2/(γ+1))^((γ+1)/(2(γ−1)))
    whatever p_down."""
    m_star = nozzle(cda(VALVE, s), p_up, 0.1 * p_up)
    flows = [VALVE.mass_flow_kg_s(p_up, p_d, s) for p_d in (101325.0, 130e3, 150e3)]
    assert flows == approx([m_star] * 3, rel=1e-12)
    # with a downstream pressure above the critical one the flow must fall
    assert VALVE.mass_flow_kg_s(p_up, 0.8 * p_up, s) < 0.9 * m_star


def test_flow_is_c1_through_choking():
    """ψ'(pr*) = 0: the one-sided slope dṁ/dp_down just above the choking point vanishes."""
    v = PoppetValve(4e-6, 1.8e-6, land_ratio=1 + 1e-10)
    p_up = 300e3
    p_star = GAS.critical_pressure_ratio * p_up
    h = 1.0
    slopes = []
    for off in (4e3, 1e3, 250.0):
        p = p_star + off
        slopes.append((v.mass_flow_kg_s(p_up, p + h, 1.0) - v.mass_flow_kg_s(p_up, p - h, 1.0)) / (2 * h))
    m = v.mass_flow_kg_s(p_up, p_star, 1.0)
    scaled = [abs(sl) * p_up / m for sl in slopes]
    assert scaled[0] > scaled[1] > scaled[2]
    assert scaled[2] < 0.1


# --------------------------------------------------------------------------- series solve


def _independent_forward(valve, p_up, p_down, s, ri):
    """Forward flow, supply → orifice → gap → channel → chamber, solved on the orifice exit
    pressure p_m (a different unknown from the code's ṁ): the laminar gap + channel in series
    obey (p_m² − p_down²) = 2 RT (R_gap + Ri) ṁ when there is no slip."""
    c, rg = cda(valve, s), r_gap(valve, s)

    def f(pm):
        return nozzle(c, p_up, pm) - (pm**2 - p_down**2) / (2 * RT * (rg + ri))

    pm = brentq(f, p_down, p_up, xtol=1e-12, rtol=1e-15)
    return (pm**2 - p_down**2) / (2 * RT * (rg + ri))


def _independent_reverse(valve, p_up, p_down, s, ri):
    """Reverse flow (p_down > p_up): chamber → channel → gap → orifice → supply."""
    c, rg = cda(valve, s), r_gap(valve, s)

    def f(pm):
        return (p_down**2 - pm**2) / (2 * RT * (rg + ri)) - nozzle(c, pm, p_up)

    pm = brentq(f, p_up, p_down, xtol=1e-12, rtol=1e-15)
    return -nozzle(c, pm, p_up)


@pytest.mark.parametrize("s", [0.1, 0.5, 1.0])
@pytest.mark.parametrize("ri", [0.0, RI_EQ2, RI_PAPER_PA_S_PER_M3])
@pytest.mark.parametrize("p_up", [121325.0, 181325.0, 301325.0])
def test_series_solution_against_independent_root_find(s, ri, p_up):
    m = VALVE.mass_flow_kg_s(p_up, P_ATM_PA, s, ri_pa_s_per_m3=ri)
    assert m == approx(_independent_forward(VALVE, p_up, P_ATM_PA, s, ri), rel=1e-9)
    m_rev = VALVE.mass_flow_kg_s(P_ATM_PA, p_up, s, ri_pa_s_per_m3=ri)
    assert m_rev == approx(_independent_reverse(VALVE, P_ATM_PA, p_up, s, ri), rel=1e-9)


def _gap_flow_slip(valve, s, p_in, p_out):
    """Slip gap: ṁ R_gap = ∫ ρ(p)(1 + 6 λ(p)/x) dp with λ = c/p, by its antiderivative
    (p²/2 + 6 c p/x)/RT (checked against quadrature in test_slip_gap_matches_integrated_local_law)."""
    x = s * valve.stroke_max_m
    c = GAS.mean_free_path_m(1.0)  # λ·p
    prim = lambda p: (p * p / 2 + 6 * c * p / x) / RT  # noqa: E731
    return (prim(p_in) - prim(p_out)) / r_gap(valve, s)


def _channel_flow(ri, p_in, p_out):
    return (p_in**2 - p_out**2) / (2 * RT * ri)


@pytest.mark.parametrize("s", [0.2, 0.6, 1.0])
def test_series_with_slip_against_nested_independent_root_finds(s):
    """With slip the order of gap and channel matters (the gap's slip depends on its pressure
    level): forward supply → orifice → gap → channel, reverse chamber → channel → gap →
    orifice, each solved by nested brentq on the junction pressures."""
    v = PoppetValve(4e-6, 1.8e-6, slip=True)
    ri = RI_PAPER_PA_S_PER_M3
    p_hi, p_lo = 181325.0, P_ATM_PA
    c = cda(v, s)

    def p_v_forward(pm):  # gap outlet = channel inlet
        return brentq(
            lambda pv: _gap_flow_slip(v, s, pm, pv) - _channel_flow(ri, pv, p_lo), p_lo, pm, xtol=1e-10, rtol=1e-15
        )

    def f_forward(pm):
        return nozzle(c, p_hi, pm) - _channel_flow(ri, p_v_forward(pm), p_lo)

    pm = brentq(f_forward, p_lo + 1e-6, p_hi, xtol=1e-10, rtol=1e-15)
    m_fwd = _channel_flow(ri, p_v_forward(pm), p_lo)
    assert v.mass_flow_kg_s(p_hi, p_lo, s, ri_pa_s_per_m3=ri) == approx(m_fwd, rel=1e-8)

    def p_v_reverse(pm):  # channel outlet = gap inlet
        return brentq(
            lambda pv: _channel_flow(ri, p_hi, pv) - _gap_flow_slip(v, s, pv, pm), pm, p_hi, xtol=1e-10, rtol=1e-15
        )

    def f_reverse(pm):
        return _channel_flow(ri, p_hi, p_v_reverse(pm)) - nozzle(c, pm, p_lo)

    pm = brentq(f_reverse, p_lo, p_hi - 1e-6, xtol=1e-10, rtol=1e-15)
    m_rev = -nozzle(c, pm, p_lo)
    assert v.mass_flow_kg_s(p_lo, p_hi, s, ri_pa_s_per_m3=ri) == approx(m_rev, rel=1e-8)


def test_channel_position_matters_only_through_the_pressure_level():
    """With the channel upstream of the valve instead of downstream the flow changes only a
    little (the channel carries ~0.05 % of the drop); with Ri = 0 the position is moot."""
    a = VALVE.mass_flow_kg_s(181325.0, P_ATM_PA, 0.8, ri_pa_s_per_m3=RI_EQ2, channel_after=True)
    b = VALVE.mass_flow_kg_s(181325.0, P_ATM_PA, 0.8, ri_pa_s_per_m3=RI_EQ2, channel_after=False)
    assert a == approx(b, rel=1e-3) and a != b
    assert VALVE.mass_flow_kg_s(181325.0, P_ATM_PA, 0.8, channel_after=False) == VALVE.mass_flow_kg_s(
        181325.0, P_ATM_PA, 0.8
    )


@pytest.mark.parametrize("slip", [False, True])
@pytest.mark.parametrize("channel_after", [True, False])
def test_zero_at_zero_difference_sign_and_monotone(slip, channel_after):
    v = PoppetValve(4e-6, 1.8e-6, slip=slip)
    p_up = 181325.0
    p_down = np.linspace(40e3, 400e3, 73)
    p_down = np.sort(np.r_[p_down, p_up, p_up - 1.0, p_up + 1.0])
    for s in (0.05, 0.5, 1.0):
        m = np.array(
            [
                v.mass_flow_kg_s(p_up, float(p), s, ri_pa_s_per_m3=RI_PAPER_PA_S_PER_M3, channel_after=channel_after)
                for p in p_down
            ]
        )
        # non-increasing everywhere (flat where choked, up to the 1e-13 solver tolerance) ...
        assert np.all(np.diff(m) <= 1e-12 * np.abs(m).max()), "ṁ must not rise with p_down"
        # ... and strictly decreasing where the orifice is not choked in either direction
        band = (p_down[1:] > 0.75 * p_up) & (p_down[:-1] < p_up / 0.75)
        assert np.all(np.diff(m)[band] < 0), "ṁ must fall strictly as p_down rises"
        assert np.all(np.sign(m) == np.sign(p_up - p_down))
        assert v.mass_flow_kg_s(p_up, p_up, s) == 0.0


def test_flow_is_linear_near_zero_difference():
    """The laminar elements dominate at vanishing flow: ṁ/Δp tends to a finite conductance
    (ρ/(R_gap + Ri)), so ṁ is smooth through zero."""
    p = P_ATM_PA
    s = 1.0
    cond = [VALVE.mass_flow_kg_s(p + dp, p, s, ri_pa_s_per_m3=RI_EQ2) / dp for dp in (1e-2, 1e-1, 1.0)]
    cond_ref = GAS.density_kg_m3(p) / (r_gap(VALVE, s) + RI_EQ2)
    assert cond == approx([cond_ref] * 3, rel=2e-3)
    back = VALVE.mass_flow_kg_s(p - 1e-2, p, s, ri_pa_s_per_m3=RI_EQ2) / -1e-2
    assert back == approx(cond[0], rel=1e-3)


@pytest.mark.parametrize("slip", [False, True])
@pytest.mark.parametrize("s", [0.2, 0.8, 1.0])
@pytest.mark.parametrize("ri", [0.0, RI_PAPER_PA_S_PER_M3])
def test_compressible_and_incompressible_agree_at_small_dp(s, ri, slip):
    """At ΔP/p → 0 (p = p_atm) the compressible flow tends to ρ·Q of eq 1–3 with ρ = ρ(p_mean)
    (and, with slip, λ → λ(p_atm) as the incompressible variant assumes); the difference is
    below ΔP/p and shrinks with ΔP (≥ 10× per decade; ≥ 7× with slip, first order)."""
    p = P_ATM_PA
    valve = PoppetValve(VALVE.port_diameter_m, VALVE.stroke_max_m, slip=slip)
    devs = []
    for dp in (10.0, 100.0, 1000.0):
        rho = GAS.density_kg_m3(p + dp / 2)
        m_inc = rho * valve.volume_flow_incompressible_m3_s(dp, s, ri_pa_s_per_m3=ri, rho_kg_m3=rho)
        m_c = valve.mass_flow_kg_s(p + dp, p, s, ri_pa_s_per_m3=ri)
        devs.append(abs(m_c / m_inc - 1))
        assert devs[-1] < dp / p
    # without slip the leading error cancels (ρ at the mean pressure): faster than first order;
    # with slip the incompressible variant holds λ at p_atm, a first-order (∝ ΔP/p) difference
    rate = 7.0 if slip else 10.0
    assert devs[1] < devs[2] / rate and devs[0] < devs[1] / rate, devs


def test_incompressible_closed_form_satisfies_the_quadratic():
    """Q solves ΔP = (Ri + R_gap) Q + ρ Q²/(2 C_dA²) (eq 1–3) for both signs of ΔP."""
    for s in (0.1, 0.6, 1.0):
        for dp in (5e3, 80e3, -80e3):
            q = VALVE.volume_flow_incompressible_m3_s(dp, s, ri_pa_s_per_m3=RI_PAPER_PA_S_PER_M3)
            lhs = (RI_PAPER_PA_S_PER_M3 + r_gap(VALVE, s)) * q + GAS.density_ref_kg_m3 * q * abs(q) / (
                2 * cda(VALVE, s) ** 2
            )
            assert lhs == approx(dp, rel=1e-12)


def test_arrays_broadcast_like_scalars():
    p_up = np.array([150e3, 181325.0, 300e3])
    s = np.array([[0.2], [1.0]])
    m = VALVE.mass_flow_kg_s(p_up, P_ATM_PA, s)
    assert m.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            assert m[i, j] == VALVE.mass_flow_kg_s(float(p_up[j]), P_ATM_PA, float(s[i, 0]))
    assert isinstance(VALVE.mass_flow_kg_s(np.float32(2e5), P_ATM_PA, np.array(0.5)), float)
    for valve in (VALVE, PoppetValve(4e-6, 1.8e-6, slip=True)):
        q = valve.volume_flow_incompressible_m3_s(np.array([1e3, -8e4]), np.array([0.5, 0.05]))
        assert q[0] == approx(valve.volume_flow_incompressible_m3_s(1e3, 0.5), rel=1e-14)
        assert q[1] == approx(valve.volume_flow_incompressible_m3_s(-8e4, 0.05), rel=1e-14)


def test_resistance_definitions_and_table():
    """Rv is valve-only ΔP/Q with Q = ṁ/ρ_ref (compressible: p_atm + ΔP → p_atm), and it
    falls with opening at fixed ΔP; the table holds exactly these values."""
    dp = 80e3
    rv_c = VALVE.resistance_pa_s_per_m3(0.8, dp)
    assert rv_c == approx(dp * GAS.density_ref_kg_m3 / VALVE.mass_flow_kg_s(P_ATM_PA + dp, P_ATM_PA, 0.8), rel=1e-14)
    rv_i = VALVE.resistance_pa_s_per_m3(0.8, dp, variant="incompressible")
    assert rv_i == approx(dp / VALVE.volume_flow_incompressible_m3_s(dp, 0.8), rel=1e-14)
    # floats take the scalar root find, arrays the vectorised one: the same resistances
    s, d = np.meshgrid([0.05, 0.3, 0.8, 1.0], [1e2, 5e3, 80e3, 3e5])
    rv_array = VALVE.resistance_pa_s_per_m3(s, d)
    rv_scalar = [VALVE.resistance_pa_s_per_m3(float(a), float(b)) for a, b in zip(s.ravel(), d.ravel())]
    assert all(isinstance(r, float) for r in rv_scalar)
    np.testing.assert_allclose(rv_scalar, rv_array.ravel(), rtol=1e-12)
    for variant in ("compressible", "incompressible"):
        vm = VALVE.table([0.1, 0.5, 1.0], [5e3, 80e3, 200e3], variant)
        assert vm.rv(0.5, 80e3) == VALVE.resistance_pa_s_per_m3(0.5, 80e3, variant=variant)
        assert np.all(np.diff(vm.rv_pa_s_per_m3, axis=0) < 0)
        assert vm.provenance["variant"] == variant


# --------------------------------------------------------------------------- calibration


def rw_from_flow(valve, s, ri, variant, dp=80e3):
    """Rw = Ri + Rv(s, ΔP) with Rv from the valve's own flow function (eq 1)."""
    if variant == "compressible":
        q = valve.mass_flow_kg_s(P_ATM_PA + dp, P_ATM_PA, s) / GAS.density_ref_kg_m3
    else:
        q = valve.volume_flow_incompressible_m3_s(dp, s)
    return ri + dp / q


@pytest.mark.parametrize("variant", ["compressible", "incompressible"])
@pytest.mark.parametrize("ri", [RI_EQ2, RI_PAPER_PA_S_PER_M3])
def test_calibration_a_meets_both_targets(variant, ri):
    v = calibrate_valve("A", variant=variant, ri_pa_s_per_m3=ri)
    assert rw_from_flow(v, 1.0, ri, variant) == approx(2.87e13, rel=5e-3)
    assert rw_from_flow(v, 0.8, ri, variant) == approx(3.158e13, rel=5e-3)
    assert v.provenance["preset"] == "A"


@pytest.mark.parametrize("variant", ["compressible", "incompressible"])
@pytest.mark.parametrize("ri", [RI_EQ2, RI_PAPER_PA_S_PER_M3])
def test_calibration_b_meets_its_targets(variant, ri):
    v = calibrate_valve("B", variant=variant, ri_pa_s_per_m3=ri)
    curtain_at_02 = math.pi * v.port_diameter_m * 0.2 * v.stroke_max_m
    assert curtain_at_02 == approx(math.pi * v.port_diameter_m**2 / 4, rel=1e-12)
    assert rw_from_flow(v, 1.0, ri, variant) == approx(2.87e13, rel=5e-3)
    # a plateau: above 20 % opening Rw changes by far less than in calibration A
    assert rw_from_flow(v, 0.5, ri, variant) / rw_from_flow(v, 1.0, ri, variant) < 1.2


def test_calibration_at_another_ambient_pressure():
    """A site at 85 kPa: the compressible targets hold with that downstream pressure."""
    p_atm = 85e3
    v = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=RI_EQ2, p_atm_pa=p_atm)
    for s, target in ((1.0, 2.87e13), (0.8, 3.158e13)):
        q = v.mass_flow_kg_s(p_atm + 80e3, p_atm, s) / GAS.density_ref_kg_m3
        assert RI_EQ2 + 80e3 / q == approx(target, rel=5e-3)
    assert v.table([0.8, 1.0], [20e3, 80e3], p_atm_pa=p_atm).rv(1.0, 80e3) == approx(2.87e13 - RI_EQ2, rel=5e-3)


def test_calibration_with_slip():
    v = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=RI_EQ2, slip=True)
    assert v.slip
    assert rw_from_flow(v, 1.0, RI_EQ2, "compressible") == approx(2.87e13, rel=5e-3)
    assert rw_from_flow(v, 0.8, RI_EQ2, "compressible") == approx(3.158e13, rel=5e-3)


def test_calibration_rejects_impossible_targets():
    with pytest.raises(ValueError, match="ri_pa_s_per_m3"):
        calibrate_valve("A", ri_pa_s_per_m3=3e13)
    with pytest.raises(ValueError, match="preset"):
        calibrate_valve("C", ri_pa_s_per_m3=RI_EQ2)
    with pytest.raises(ValueError, match="variant"):
        calibrate_valve("A", variant="sonic", ri_pa_s_per_m3=RI_EQ2)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(port_diameter_m=-4e-6, stroke_max_m=1e-6), "port_diameter_m"),
        (dict(port_diameter_m=4e-6, stroke_max_m=0.0), "stroke_max_m"),
        (dict(port_diameter_m=4e-6, stroke_max_m=1e-6, discharge_coefficient=1.2), "discharge_coefficient"),
        (dict(port_diameter_m=4e-6, stroke_max_m=1e-6, land_ratio=0.9), "land_ratio"),
    ],
)
def test_bad_valve_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PoppetValve(**kwargs)


def test_bad_gas():
    with pytest.raises(ValueError, match="viscosity_pa_s"):
        Gas(viscosity_pa_s=-1.0)
    with pytest.raises(ValueError, match="gamma"):
        Gas(gamma=1.0)


@pytest.mark.parametrize("s", [0.0, -0.1, 1.2, float("nan")])
def test_opening_outside_range(s):
    with pytest.raises(ValueError, match="opening"):
        VALVE.mass_flow_kg_s(181325.0, P_ATM_PA, s)
    with pytest.raises(ValueError, match="opening"):
        VALVE.volume_flow_incompressible_m3_s(80e3, s)
    with pytest.raises(ValueError, match="opening"):
        VALVE.resistance_pa_s_per_m3(s, 80e3)


def test_bad_pressures_and_resistance():
    with pytest.raises(ValueError, match="p_up_pa"):
        VALVE.mass_flow_kg_s(-1.0, P_ATM_PA, 0.5)
    with pytest.raises(ValueError, match="p_down_pa"):
        VALVE.mass_flow_kg_s(181325.0, float("inf"), 0.5)
    with pytest.raises(ValueError, match="ri_pa_s_per_m3"):
        VALVE.mass_flow_kg_s(181325.0, P_ATM_PA, 0.5, ri_pa_s_per_m3=-1.0)
    with pytest.raises(ValueError, match="dp_pa"):
        VALVE.resistance_pa_s_per_m3(0.5, 0.0)
