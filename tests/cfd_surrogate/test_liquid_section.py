"""Fully developed Stokes flow on the open liquid cross-section (cfd_surrogate.liquid_section):
against eq 2's series, the lubrication limit, and its own mesh convergence."""

import functools
import math

import numpy as np
import pytest

from cfd_surrogate.channel import channel_resistance
from cfd_surrogate.liquid_section import ceiling_profile, line_resistance, open_pockets, section_flow

approx = functools.partial(pytest.approx, abs=0.0)
MU = 1.0e-3  # water, Pa·s


@pytest.mark.parametrize("w, h", [(100e-6, 20e-6), (100e-6, 100e-6), (30e-6, 90e-6)])
def test_rectangle_matches_eq2_series(w, h):
    """The undeformed rectangular section: R' against eq 2's full series within 0.1 %."""
    y = np.linspace(-w / 2, w / 2, 9)
    s = section_flow(y, np.zeros_like(y), np.full_like(y, h), ny=3, nz=8)
    assert s.resistance_per_length(MU) == approx(channel_resistance(1.0, w, h, MU), rel=1e-3)
    assert s.open_area_m2 == approx(w * h, rel=1e-12)
    assert s.n_pockets == 1


def test_half_section_with_symmetry_plane_equals_full_section():
    w, h = 100e-6, 20e-6
    yf = np.linspace(-w / 2, w / 2, 11)
    full = section_flow(yf, np.zeros_like(yf), np.full_like(yf, h), ny=2, nz=6)
    yh = yf[5:]
    half = section_flow(yh, np.zeros_like(yh), np.full_like(yh, h), ny=2, nz=6, symmetric=True)
    assert half.flow_integral_m4 == approx(full.flow_integral_m4, rel=1e-10)
    # without the symmetry plane the half section is a closed box of half the width
    box = section_flow(yh, np.zeros_like(yh), np.full_like(yh, h), ny=2, nz=6)
    assert box.resistance_per_length(MU) == approx(channel_resistance(1.0, w / 2, h, MU), rel=1e-3)


def test_thin_slowly_varying_gap_tends_to_lubrication_limit():
    """h(y) = h0 (1 − (2y/w)²)(1 + 0.3 cos(2πy/w)) over a wide section: ∫φ dA → ∫h³/12 dy, the
    error falling like (h0/w)² (slope corrections of the Reynolds limit)."""
    w = 1e-3
    y = np.linspace(-w / 2, w / 2, 201)
    shape = (1 - (2 * y / w) ** 2) * (1 + 0.3 * np.cos(2 * np.pi * y / w))
    errors = []
    for h0 in (20e-6, 10e-6):
        gap = h0 * shape
        base = 5e-6 * np.sin(3 * y / w)  # a tilted, curved membrane: only the gap matters
        s = section_flow(y, base, base + gap, ny=1, nz=6)
        yy = np.linspace(-w / 2, w / 2, 20001)
        gg = np.interp(yy, y, gap)  # the same piecewise-linear gap
        lub = np.trapezoid(gg**3 / 12.0, yy)
        errors.append(abs(s.flow_integral_m4 / lub - 1.0))
    assert errors[0] < 5e-3 and errors[1] < 2e-3
    assert 2.5 < errors[0] / errors[1] < 6.0  # second order in h0/w


@pytest.mark.parametrize("profile, p_min", [("rectangular", 3.0), ("rounded", 1.8)])
def test_cross_section_mesh_convergence_order(profile, p_min):
    """Three systematically refined meshes (ratio 2) of the fixed polygon: observed order of
    ∫φ dA. P2 on the rectangle: ≥ 3 (its right-angle corners, φ ~ r² log r, cost a log against
    the smooth 4). The rounded section's sampled ceiling is a polygon with convex corners of
    angle θ just below π at every sample, φ ~ r^(π/θ) there, so the functional converges at
    2π/θ ≈ 2. The finest value lies within 1e-4 of the Richardson limit."""
    w, d = 100e-6, 20e-6
    y = np.linspace(0.0, w / 2, 6)
    top = ceiling_profile(y, w, d, profile)
    if profile == "rounded":
        y = np.linspace(0.0, w / 2, 11)
        top = ceiling_profile(y, w, d, profile)
    q = [section_flow(y, np.zeros_like(y), top, symmetric=True, ny=n, nz=2 * n).flow_integral_m4 for n in (1, 2, 4)]
    p = math.log(abs(q[0] - q[1]) / abs(q[1] - q[2])) / math.log(2.0)
    assert p >= p_min
    q_ext = q[2] + (q[2] - q[1]) / (2.0**p - 1.0)
    assert abs(q[2] / q_ext - 1.0) < 1e-4


def test_pockets_and_closed_station():
    y = np.linspace(-1.0, 1.0, 9)
    bottom = np.array([0, 0, 2, 2, 0, 0, 2, 0, 0], dtype=float)
    pockets = open_pockets(y, bottom, np.ones(9))
    assert [tuple(np.round(p[0][[0, -1]], 12)) for p in pockets] == [(-1.0, -0.625), (-0.125, 0.375), (0.625, 1.0)]
    s = section_flow(y * 1e-4, bottom * 1e-5, np.full(9, 1e-5))
    assert s.n_pockets == 3
    # area of the three polygons: 0.3125 + 0.375 + 0.3125 (in units 1e-4 · 1e-5)
    assert s.open_area_m2 == approx(1.0e-9, rel=1e-12)
    closed = section_flow(y, np.ones(9), np.ones(9))
    assert closed.n_pockets == 0 and closed.resistance_per_length(MU) == math.inf
    assert line_resistance(np.array([0.0, 1.0, 2.0]), np.array([1.0, math.inf, 1.0])) == math.inf


def test_line_resistance_of_a_uniform_channel_is_eq2():
    w, h, length = 100e-6, 20e-6, 300e-6
    y = np.linspace(-w / 2, w / 2, 9)
    rp = section_flow(y, np.zeros_like(y), np.full_like(y, h), ny=3, nz=8).resistance_per_length(MU)
    x = np.linspace(0.0, length, 7)
    assert line_resistance(x, np.full(7, rp)) == approx(channel_resistance(length, w, h, MU), rel=1e-3)


def test_rounded_profile_is_parabolic_and_bad_input():
    y = np.array([-50e-6, -25e-6, 0.0, 25e-6, 50e-6, 60e-6])
    c = ceiling_profile(y, 100e-6, 20e-6, "rounded", base_m=40e-6)
    assert c == approx(40e-6 + 20e-6 * np.array([0.0, 0.75, 1.0, 0.75, 0.0, 0.0]), rel=1e-12)
    with pytest.raises(ValueError, match="profile"):
        ceiling_profile(y, 100e-6, 20e-6, "triangular")
    with pytest.raises(ValueError, match="depth_m"):
        ceiling_profile(y, 100e-6, 0.0, "rounded")
    with pytest.raises(ValueError, match="ascending"):
        section_flow(y[::-1], np.zeros(6), np.ones(6))
    with pytest.raises(ValueError, match="symmetry"):
        section_flow(y, np.zeros(6), np.ones(6), symmetric=True)
