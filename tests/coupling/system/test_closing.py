"""Closing pressures, liquid resistance of a sampled membrane and crossing times
(coupling.system.closing), against closed forms."""

import dataclasses
import functools
import math

import numpy as np
import pytest
from _fem_testmesh import quarter_box
from scipy.optimize import brentq

from cfd_surrogate.channel import channel_resistance
from coupling.system.closing import ChannelSpec, closing_pressures, crossing_time, liquid_resistance, open_resistance
from fem.contact import ContactSystem, Plane
from fem.contact_location import touch_pressure
from fem.contact_sweep import sweep_contact
from fem.convergence import MONOTONE, three_grid_estimate
from fem.material import NeoHooke

approx = functools.partial(pytest.approx, abs=0.0)
MU = 1e-3


def _spec(profile="rectangular"):
    return ChannelSpec(
        width_m=100e-6, depth_m=20e-6, profile=profile, viscosity_pa_s=MU, top_m=40e-6, valved_length_m=300e-6
    )


def test_open_resistance_of_the_rectangular_section_is_eq2():
    assert open_resistance(_spec()) == approx(channel_resistance(300e-6, 100e-6, 20e-6, MU), rel=1e-3)


def test_uniform_lift_of_the_membrane_is_a_shallower_channel():
    """A membrane raised by 5 µm everywhere under a rectangular channel: eq 2 with depth 15 µm."""
    s = _spec()
    lat = np.tile(s.lateral_m(), (s.n_stations, 1))
    r, area = liquid_resistance(s, lat, np.full_like(lat, s.top_m + 5e-6))
    assert r == approx(channel_resistance(300e-6, 100e-6, 15e-6, MU), rel=1e-3)
    assert area == approx(100e-6 * 15e-6, rel=1e-12)


def test_a_station_in_full_contact_closes_the_channel():
    s = _spec("rounded")
    lat = np.tile(s.lateral_m(), (s.n_stations, 1))
    z = np.full_like(lat, s.top_m)
    z[0] = s.ceiling_m(lat[0]) + 1e-8  # the centre station pressed past the ceiling
    r, area = liquid_resistance(s, lat, z)
    assert r == math.inf and area == 0.0


def test_closing_definitions():
    p = np.array([0.0, 10e3, 20e3, 30e3, 40e3])
    r_open = 1e12
    r = r_open * np.array([1.0, 2.0, 100.0, 1e4, math.inf])  # log R linear between 20 and 30 kPa
    area = np.array([5e-10, 3e-10, 1e-10, 1e-12, 0.0])
    c = closing_pressures(p, r, area, r_open, 1000.0, 12e3, 2e3, "rounded")
    assert c.touch_pa == approx(10e3)
    assert c.seal_pa == approx(38e3)  # first step with no open area, minus Pl
    assert c.hydraulic_pa == approx(25e3 - 2e3, rel=1e-12)  # log 1000 halfway between log 100 and log 1e4
    rect = closing_pressures(p[:4], r[:4], area[:4], r_open, 1000.0, None, 0.0, "rectangular")
    assert rect.seal_pa is None and rect.leak_area_m2 == approx(1e-12)
    assert "rectangular" in rect.notes["seal"] and "no contact" in rect.notes["touch"]
    plane = closing_pressures(p, None, None, None, 1000.0, 12e3, 0.0, None)
    assert plane.hydraulic_pa is None and "channel" in plane.notes["hydraulic"]


def test_crossing_time_is_linear_between_samples():
    t = np.linspace(0.0, 1.0, 11)
    p = 100e3 * t
    assert crossing_time(t, p, 55e3, "inflate") == approx(0.55, rel=1e-12)
    assert crossing_time(t, p[::-1], 55e3, "deflate") == approx(0.45, rel=1e-12)
    assert crossing_time(t, p, 200e3, "inflate") is None


def test_a_membrane_point_past_the_side_wall_is_bounded_by_it():
    """The sample next to a rectangular channel's wall moved 23 nm into the wall (the wall is no
    contact surface of the FEM): it is put on the wall and the bonded wall point below it dropped,
    so the section is the one with the membrane meeting the wall at that height."""
    s = _spec()
    lat = np.tile(s.lateral_m(), (s.n_stations, 1))
    z = np.full_like(lat, s.top_m + 1e-6)  # a uniform 1 µm lift ...
    z[:, -1] = s.top_m  # ... bonded at the wall
    moved = lat.copy()
    moved[:, -2] = 0.5 * s.width_m + 23e-9  # the last inner sample past the wall
    r, area = liquid_resistance(s, moved, z)
    r_ref, area_ref = liquid_resistance(s, lat[:, :-1], z[:, :-1])  # the same section, the wall point left out
    # the reference ends one sample interval short of the wall: the moved one reaches it
    dy = s.lateral_m()[1]
    assert area == approx(2 * (0.5 * s.width_m - dy) * 19e-6 + 2 * dy * 19e-6, rel=1e-9)
    assert area == approx(area_ref + 2 * dy * 19e-6, rel=1e-9)
    assert math.isfinite(r) and r < r_ref


# The seal criterion: open area of the narrowest station ≤ ``[liquid] seal_area_fraction`` × the
# undeformed section. A known answer: a flat membrane lifted by δ under the parabolic (rounded)
# ceiling leaves the open area A(δ) = (2/3) w d (1 − δ/d)^{3/2} (the cap of the parabola above the
# lift), so the seal fraction f is reached with a centre gap of d − δ = d f^{2/3}. The cross-section
# sampling must resolve that sliver: the default (ChannelSpec.n_lateral) gives the gap to < 0.1 %,
# 21 samples miss it by 0.2 … 1.1 % (fractions 0.1 … 0.0075).

W_SEAL, D_SEAL = 100e-6, 10e-6


def _rounded(n_lateral=None, fraction=1e-2):
    kw = {} if n_lateral is None else {"n_lateral": n_lateral}
    return ChannelSpec(
        width_m=W_SEAL,
        depth_m=D_SEAL,
        profile="rounded",
        viscosity_pa_s=1e-3,
        top_m=10e-6,
        valved_length_m=100e-6,
        n_stations=3,
        seal_area_fraction=fraction,
        **kw,
    )


def _lifted_area(spec, lift_m):
    lat = np.tile(spec.lateral_m(), (spec.n_stations, 1))
    return liquid_resistance(spec, lat, np.full_like(lat, spec.top_m + lift_m))[1]


def test_undeformed_areas_are_the_closed_forms():
    assert _rounded().undeformed_area_m2() == pytest.approx(2.0 / 3.0 * W_SEAL * D_SEAL, rel=1e-15)
    rect = dataclasses.replace(_rounded(), profile="rectangular")
    assert rect.undeformed_area_m2() == pytest.approx(W_SEAL * D_SEAL, rel=1e-15)
    # and the sampled section of the undeformed channel agrees with them
    assert _lifted_area(_rounded(), 0.0) == pytest.approx(2.0 / 3.0 * W_SEAL * D_SEAL, rel=1e-3)
    assert _rounded(fraction=1e-2).seal_area_m2() == pytest.approx(1e-2 * 2.0 / 3.0 * W_SEAL * D_SEAL, rel=1e-15)


@pytest.mark.parametrize("fraction", [0.0075, 1e-2, 0.1])
def test_the_seal_sliver_of_a_lifted_membrane_is_resolved_by_the_sampling(fraction):
    def centre_gap_at_seal(spec):
        thr = spec.seal_area_m2()
        lift = brentq(
            lambda d: math.log(_lifted_area(spec, d)) - math.log(thr), 0.5 * D_SEAL, D_SEAL * (1 - 1e-9), xtol=1e-16
        )
        return D_SEAL - lift

    exact = D_SEAL * fraction ** (2.0 / 3.0)
    assert centre_gap_at_seal(_rounded(fraction=fraction)) == pytest.approx(exact, rel=1e-3)
    # 21 samples over the half width miss it by 0.2 … 1.1 %: the test can fail
    assert abs(centre_gap_at_seal(_rounded(21, fraction)) / exact - 1) > 1e-3


# Mesh convergence of the contact quantities: the touch pressure, the contact area and R_liquid
# before and after contact converge monotonically with the mesh, at an observed order that a P2
# discretisation with the clamp-corner singularities can have, and their GCI is small.
#
# The family: the clamped paper-size box (500 × 200 × 40 µm, E = 0.75 MPa) under a rigid plane
# 6 µm above its top face, which is also the ceiling of a rectangular channel as wide as the
# membrane along x (so R_liquid is that channel's resistance over the membrane's length). The
# quarter meshes are uniform, 8 × 4, 12 × 6, 18 × 9 elements in plane (ratio 1.5) with two P2
# layers through the thickness at every level: an in-plane refinement, which is what resolves the
# contact edge and the section (the through-thickness error is a fixed part of all three levels,
# so the GCI is that of the in-plane discretisation). A sweep 0 → 7.5 kPa in steps of 2.5 kPa;
# first contact (at the centre) near 4.8 kPa. What makes this fail: the contact area counted from
# whole quadrature weights (it jumps as the contact edge crosses a point), a cross-section that
# depends on the FEM mesh, or wrong contact physics (no convergence, or an order outside what the
# discretisation gives).

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)
L, W, T, H = 500e-6, 200e-6, 40e-6, 6e-6


RATIO = 1.5


SPEC = ChannelSpec(width_m=W, depth_m=H, profile="rectangular", viscosity_pa_s=1e-3, top_m=T, valved_length_m=L)


@pytest.fixture(scope="module")
def family():
    """Per level: touch [Pa], contact area at 7.5 kPa [m²], R/R_open at 2.5 kPa (before contact)
    and at 7.5 kPa."""
    r_open = open_resistance(SPEC)
    rows = []
    for n in ((8, 4, 2), (12, 6, 2), (18, 9, 2)):
        S = ContactSystem(quarter_box(*n, grade=1.0), MAT, surface=Plane(top_m=T, depth_m=H))
        res = sweep_contact(S, 7.5e3, 2.5e3)
        i = int(np.flatnonzero(np.isclose(res.dp_pa, 2.5e3))[0])  # cutback steps may come between
        assert res.dp_pa[-1] == pytest.approx(7.5e3)
        r = []
        for p in (res.sweep.points[0], res.sweep.points[i], res.sweep.points[-1]):
            lat, z = S.top_profiles(p.state, SPEC.stations_m(), SPEC.lateral_m(), "x")
            r.append(liquid_resistance(SPEC, lat, z)[0] / r_open)
        assert r[0] == pytest.approx(1.0, rel=1e-12)  # the undeformed section is R_open
        assert res.states[i].contact_area_m2 == 0.0  # 2.5 kPa: before contact
        rows.append((touch_pressure(S, res), res.states[-1].contact_area_m2, r[1], r[2]))
    return np.array(rows)


@pytest.mark.parametrize(
    "j, name, order, gci",
    [
        (0, "touch", (1.0, 2.5), 0.02),
        (2, "R_liquid/R_open at 2.5 kPa (before contact)", (1.0, 2.5), 0.02),
        (3, "R_liquid/R_open at 7.5 kPa", (1.0, 2.5), 0.02),
    ],
)
def test_contact_quantities_converge_with_the_mesh(family, j, name, order, gci):
    coarse, medium, fine = family[:, j]
    est = three_grid_estimate(fine, medium, coarse, RATIO)
    assert est.kind == MONOTONE, (name, family[:, j])
    assert order[0] <= float(est.order) <= order[1], (name, float(est.order), family[:, j])
    assert float(est.gci) < gci, (name, float(est.gci), family[:, j])


def test_the_contact_area_converges_with_the_mesh(family):
    """The contact area at 7.5 kPa, just after first contact: on this coarse family (two layers)
    its contact edge crosses element boundaries, so the triple is not in the asymptotic range
    (oscillatory with the penalty); the level-to-level change shrinks by more than 4× and the two
    finer levels agree within 10 %."""
    coarse, medium, fine = family[:, 1]
    assert abs(fine - medium) < 0.25 * abs(medium - coarse), family[:, 1]
    assert fine == pytest.approx(medium, rel=0.10), family[:, 1]
