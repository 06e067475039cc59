"""ISO 6358-1:2013 flow law against the standard's formulas (hand-evaluated) and against the
isentropic nozzle it idealises."""

import math

import pytest

from cfd_surrogate.iso6358 import DM3_S_BAR, LAMINAR_RATIO, RHO0_KG_M3, T0_K, Iso6358Valve


def test_choked_formula_by_hand():
    v = Iso6358Valve(1.0 * DM3_S_BAR, critical_ratio=0.3)
    # q = C ρ0 p1 sqrt(T0/T1): 1 dm³/(s·bar) = 1e-8 m³/(s·Pa); 6 bar abs; T1 = T0
    assert v.mass_flow_kg_s(6e5, 1e5, temperature_k=T0_K) == pytest.approx(1e-8 * 1.185 * 6e5, rel=1e-14)
    # a hotter upstream gas passes less mass: × sqrt(293.15/333.15)
    assert v.mass_flow_kg_s(6e5, 1e5, temperature_k=333.15) == pytest.approx(
        7.11e-3 * math.sqrt(293.15 / 333.15), rel=1e-12
    )
    # choked: independent of p2 below b p1
    assert v.mass_flow_kg_s(6e5, 0.2 * 6e5, T0_K) == v.mass_flow_kg_s(6e5, 0.3 * 6e5, T0_K)


@pytest.mark.parametrize("m", [0.5, 0.6])
def test_subsonic_formula_by_hand(m):
    v = Iso6358Valve(0.5 * DM3_S_BAR, critical_ratio=0.3, subsonic_index=m)
    p1 = 4e5
    q_star = 0.5e-8 * RHO0_KG_M3 * p1
    # r = 0.65: (r − b)/(1 − b) = 0.5, 1 − 0.25 = 0.75
    assert v.mass_flow_kg_s(p1, 0.65 * p1, T0_K) == pytest.approx(q_star * 0.75**m, rel=1e-13)
    # laminar branch: linear in (1 − r), joins the subsonic branch at r = 0.999
    x = (0.999 - 0.3) / 0.7
    q999 = q_star * (1 - x * x) ** m
    assert v.mass_flow_kg_s(p1, 0.999 * p1, T0_K) == pytest.approx(q999, rel=1e-12)
    assert v.mass_flow_kg_s(p1, 0.9995 * p1, T0_K) == pytest.approx(0.5 * q999, rel=1e-9)
    assert v.mass_flow_kg_s(p1, p1, T0_K) == 0.0


def test_continuous_monotone_and_signed():
    v = Iso6358Valve(0.05 * DM3_S_BAR, critical_ratio=0.35)
    p1 = 2e5
    rs = [i / 2000 for i in range(1, 2000)]
    q = [v.mass_flow_kg_s(p1, r * p1, T0_K) for r in rs]
    assert all(a >= b for a, b in zip(q, q[1:]))  # non-increasing in p2
    for r in (0.35, LAMINAR_RATIO):  # the branches join without a jump
        lo, hi = v.mass_flow_kg_s(p1, (r - 1e-10) * p1, T0_K), v.mass_flow_kg_s(p1, (r + 1e-10) * p1, T0_K)
        assert hi == pytest.approx(lo, rel=1e-5)
    assert v.mass_flow_kg_s(1.5e5, 2e5, T0_K) == pytest.approx(-v.mass_flow_kg_s(2e5, 1.5e5, T0_K), rel=1e-15)


def test_isentropic_nozzle_is_the_ideal_case():
    """An ideal convergent nozzle (γ = 1.4) has b = 0.528 and C = A sqrt(γ/(R T0)) (2/(γ+1))^3 / ρ0
    (White, Fluid Mechanics ch. 9); the ellipse approximates its subsonic curve within 1 %."""
    g, R, A = 1.4, 287.0, 1e-6
    b = (2 / (g + 1)) ** (g / (g - 1))
    q_noz = lambda p1, r: (
        A
        * p1
        * math.sqrt(
            2
            * g
            / ((g - 1) * R * T0_K)
            * (
                max(r, b) ** (2 / g)  # noqa: E731
                - max(r, b) ** ((g + 1) / g)
            )
        )
    )
    C = q_noz(1e5, 0.0) / (RHO0_KG_M3 * 1e5)
    choked_closed_form = A * 1e5 * math.sqrt(g / (R * T0_K)) * (2 / (g + 1)) ** ((g + 1) / (2 * (g - 1)))
    assert q_noz(1e5, 0.0) == pytest.approx(choked_closed_form, rel=1e-12)
    v = Iso6358Valve(C, critical_ratio=b)
    for r in (0.6, 0.7, 0.8, 0.9, 0.95):
        assert v.mass_flow_kg_s(5e5, r * 5e5, T0_K) == pytest.approx(q_noz(5e5, r), rel=0.01)


def test_bad_rating_is_a_one_line_error():
    with pytest.raises(ValueError, match="critical_ratio"):
        Iso6358Valve(1e-8, critical_ratio=LAMINAR_RATIO)
    with pytest.raises(ValueError, match="sonic_conductance"):
        Iso6358Valve(0.0)
