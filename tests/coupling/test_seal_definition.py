"""The seal closing pressure is a criterion of the design, not of the discretisation (issue 11):
open area of the narrowest station ≤ ``[liquid] seal_area_fraction`` × the undeformed section.

- A known answer: a flat membrane lifted by δ under the parabolic (rounded) ceiling leaves the
  open area A(δ) = (2/3) w d (1 − δ/d)^{3/2} (the cap of the parabola above the lift), so the
  seal fraction f is reached with a centre gap of d − δ = d f^{2/3}. The cross-section sampling
  must resolve that sliver: the default (ChannelSpec.n_lateral) gives the gap to < 0.1 %, the
  21 samples of before missed it by 0.2 … 1.1 % (fractions 0.1 … 0.0075).
- On the FEM path (the push-up example, a coarse mesh) the located seal moves by < 0.1 % when
  the lateral sampling doubles, and the state at the located pressure has, by an independent
  area (the trapezoid of max(c − b, 0) on a 4× finer resampling of the FEM surface), the stated
  fraction.
- The key is validated at design load; a plane's FEM key does not depend on it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from _paths import ROOT
from scipy.optimize import brentq

from coupling.build import fem_inputs, liquid_side_of
from coupling.design import DesignError, design_from_mapping, load_design, with_changes
from coupling.stages.closing import _surface, channel_spec_of, locate_closing
from coupling.system.closing import ChannelSpec, liquid_resistance

ROOT = ROOT
W, D = 100e-6, 10e-6


def _rounded(n_lateral=None, fraction=1e-2):
    kw = {} if n_lateral is None else {"n_lateral": n_lateral}
    return ChannelSpec(
        width_m=W,
        depth_m=D,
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
    assert _rounded().undeformed_area_m2() == pytest.approx(2.0 / 3.0 * W * D, rel=1e-15)
    rect = dataclasses.replace(_rounded(), profile="rectangular")
    assert rect.undeformed_area_m2() == pytest.approx(W * D, rel=1e-15)
    # and the sampled section of the undeformed channel agrees with them
    assert _lifted_area(_rounded(), 0.0) == pytest.approx(2.0 / 3.0 * W * D, rel=1e-3)
    assert _rounded(fraction=1e-2).seal_area_m2() == pytest.approx(1e-2 * 2.0 / 3.0 * W * D, rel=1e-15)


@pytest.mark.parametrize("fraction", [0.0075, 1e-2, 0.1])
def test_the_seal_sliver_of_a_lifted_membrane_is_resolved_by_the_sampling(fraction):
    def centre_gap_at_seal(spec):
        thr = spec.seal_area_m2()
        lift = brentq(lambda d: math.log(_lifted_area(spec, d)) - math.log(thr), 0.5 * D, D * (1 - 1e-9), xtol=1e-16)
        return D - lift

    exact = D * fraction ** (2.0 / 3.0)
    assert centre_gap_at_seal(_rounded(fraction=fraction)) == pytest.approx(exact, rel=1e-3)
    # the old sampling (21 samples over the half width) missed it by 0.2 … 1.1 %: the test can fail
    assert abs(centre_gap_at_seal(_rounded(21, fraction)) / exact - 1) > 1e-3


@pytest.mark.parametrize("value", [0, 1e-3, 0.007, 0.2, -1e-2, "0.01", True])
def test_bad_seal_area_fraction(value):
    with pytest.raises(DesignError, match=r"liquid\.seal_area_fraction.*0\.0075 … 0\.1"):
        design_from_mapping({"liquid": {"kind": "channel", "seal_area_fraction": value}})


def test_the_fraction_is_in_a_channel_key_only():
    chan = {"membrane": {"support": "bonded"}, "liquid": {"kind": "channel", "width_um": 100}}
    a = design_from_mapping(chan)
    b = design_from_mapping({**chan, "liquid": {**chan["liquid"], "seal_area_fraction": 2e-2}})
    assert a.fem_key() != b.fem_key()  # the curve carries its located seal
    assert liquid_side_of(b).seal_area_fraction == 2e-2 and liquid_side_of(a).seal_area_fraction == 1e-2
    plane = {"liquid": {"kind": "plane", "depth_um": 20}}
    assert (
        design_from_mapping(plane).fem_key()
        == design_from_mapping({"liquid": {**plane["liquid"], "seal_area_fraction": 2e-2}}).fem_key()
    )


@pytest.fixture(scope="module")
def pushup(tmp_path_factory):
    """The push-up example on a coarse mesh, swept to 17.5 kPa (it seals near 12 kPa)."""
    from fem.contact import ContactSystem, sweep_contact
    from fem.mesh import build_mesh

    design = with_changes(load_design(ROOT / "examples" / "pushup_valve.toml"), "fem", level=0)
    geometry, settings, material = fem_inputs(design)
    coarse = dataclasses.replace(
        settings,
        centre_size_x_rel=2 * settings.centre_size_x_rel,
        centre_size_y_rel=2 * settings.centre_size_y_rel,
        layers=2,
    )
    mm = build_mesh(geometry, coarse, cache_dir=tmp_path_factory.mktemp("mesh"))
    side = liquid_side_of(design)
    system = ContactSystem(mm, material, surface=_surface(side), liquid_pressure_pa=side.pressure_pa)
    result = sweep_contact(system, 17.5e3, 2.5e3)
    return system, result, side


def _located_seal(pushup, spec):
    system, result, side = pushup
    areas, rs = [], []
    for pt in result.sweep.points:
        lat, z = system.top_profiles(pt.state, spec.stations_m(), spec.lateral_m(), side.direction)
        r, a = liquid_resistance(spec, lat, z)
        areas.append(a)
        rs.append(r)
    from coupling.system.closing import open_resistance

    return locate_closing(system, result, spec, side, open_resistance(spec), areas, rs)


def test_the_located_seal_does_not_depend_on_the_lateral_sampling(pushup):
    system, result, side = pushup
    spec = channel_spec_of(side)
    fine = dataclasses.replace(spec, n_lateral=2 * spec.n_lateral - 1)
    a, b = _located_seal(pushup, spec), _located_seal(pushup, fine)
    assert a["seal_pa"] == pytest.approx(b["seal_pa"], rel=1e-3)
    lo, hi = a["seal_bracket_pa"]
    assert lo <= a["seal_pa"] <= hi
    # an independent open area of the state at the located seal: the gap max(c − b, 0) integrated by
    # the trapezoid rule on 4× finer lateral samples of the FEM surface, at the narrowest (centre) station
    from fem.contact import solve_contact_at

    i = int(np.searchsorted(result.dp_pa, a["seal_pa"]))
    x, _ = solve_contact_at(
        system,
        result,
        i,
        a["seal_pa"],
        x0=result.sweep.points[i - 1].state,
        lam0=result.multipliers[i - 1],
        dp0_pa=float(result.dp_pa[i - 1]),
    )
    eta = np.linspace(0.0, 0.5 * spec.width_m, 4 * (spec.n_lateral - 1) + 1)
    lat, z = system.top_profiles(x, np.array([0.0]), eta, side.direction)
    gap = np.clip(spec.ceiling_m(lat[0] - lat[0][0]) - z[0], 0.0, None)
    area = 2.0 * float(np.sum(0.5 * (gap[1:] + gap[:-1]) * np.diff(lat[0])))
    assert area == pytest.approx(spec.seal_area_m2(), rel=2e-2)
