"""Closing pressures, liquid resistance of a sampled membrane and crossing times
(coupling.system.closing), against closed forms."""

import functools
import math

import numpy as np
import pytest

from cfd_surrogate.channel import channel_resistance
from coupling.system.closing import ChannelSpec, closing_pressures, crossing_time, liquid_resistance, open_resistance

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
