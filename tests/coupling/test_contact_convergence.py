"""Mesh convergence of the contact quantities (issue 11): the touch pressure, the contact area and
R_liquid before and after contact converge monotonically with the mesh, at an observed order
that a P2 discretisation with the clamp-corner singularities can have, and their GCI is small.

The family: the clamped paper-size box (500 × 200 × 40 µm, E = 0.75 MPa) under a rigid plane
6 µm above its top face, which is also the ceiling of a rectangular channel as wide as the
membrane along x (so R_liquid is that channel's resistance over the membrane's length). The
quarter meshes are uniform, 8 × 4, 12 × 6, 18 × 9 elements in plane (ratio 1.5) with two P2
layers through the thickness at every level: an in-plane refinement, which is what resolves the
contact edge and the section (the through-thickness error is a fixed part of all three levels,
so the GCI is that of the in-plane discretisation). A sweep 0 → 7.5 kPa in steps of 2.5 kPa;
first contact (at the centre) near 4.8 kPa.

What makes this fail: the contact area counted from whole quadrature weights (it jumps as the
contact edge crosses a point: last session's 272 / 222 / 272 µm² on a bonded family), a
cross-section that depends on the FEM mesh, or wrong contact physics (no convergence, or an
order outside what the discretisation gives)."""

from __future__ import annotations

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from coupling.system.closing import ChannelSpec, liquid_resistance, open_resistance
from fem.contact import ContactSystem, Plane
from fem.contact_location import touch_pressure
from fem.contact_sweep import sweep_contact
from fem.convergence import MONOTONE, three_grid_estimate
from fem.material import NeoHooke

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
        (1, "contact area at 7.5 kPa", (1.0, 4.0), 0.10),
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
