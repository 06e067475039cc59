"""The valve closing of a design with a liquid side (coupling.stages.closing).

- The seal and hydraulic closing pressures are located between the load steps, so they do not
  depend on the step: halving the step of the push-up valve's sweep (a coarse mesh of its
  geometry) moves the hydraulic pressure by < 0.05 % and the seal (open area ≤ 1 % of the
  undeformed section, its trial states solved to a penetration of 0.06 % of the depth) by < 0.1 %;
  step-grid values would move by up to a whole step (R/R_open rises ~100× in one 2.5 kPa step).
  Each located value lies inside its bracket, which is inside the step interval.
- The seal is a criterion of the design, not of the discretisation: on the FEM path the located
  seal moves by < 0.1 % when the lateral sampling doubles, and the state at the located pressure
  has, by an independent area (the trapezoid of max(c − b, 0) on a 4× finer resampling of the FEM
  surface), the stated fraction; ``[liquid] seal_area_fraction`` is validated at design load and a
  plane's FEM key does not depend on it.
- t_close / t_open from the response study (valve_times), and a liquid pressure above every supply."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _paths import ROOT
from _valve_testmesh import coarse_valve_mesh

from coupling.build import fem_inputs, liquid_side_of
from coupling.design import DesignError, design_from_mapping, load_design, with_changes
from coupling.stages.closing import (
    CROWN_RTOL,
    _surface,
    channel_spec_of,
    closing_of,
    locate_closing,
    solve_with_contact,
)
from coupling.system.closing import liquid_resistance
from fem.mesh import build_mesh


def _coarse_mesh(design, tmp_path_factory):
    """The coarse mesh of `design` (tests/_valve_testmesh.py) and its material."""
    return coarse_valve_mesh(design, tmp_path_factory.mktemp("mesh"))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    design = load_design(ROOT / "examples" / "pushup_valve.toml")
    mm, material = _coarse_mesh(design, tmp_path_factory)
    out = {}
    for step in (2.5e3, 1.25e3):
        d = with_changes(design, "fem", dp_max_pa=17.5e3, dp_step_pa=step)
        curve, _ = solve_with_contact(d, mm, material)
        out[step] = (curve, closing_of(d, curve))
    d = with_changes(design, "fem", dp_max_pa=17.5e3, dp_step_pa=2.5e3, dp_step_closed_pa=2.5e3)
    curve, _ = solve_with_contact(d, mm, material)
    out["every step"] = (curve, closing_of(d, curve))
    return out


def test_steps_grow_after_the_valve_has_closed_and_nothing_located_moves(runs):
    """With the default ``dp_step_closed_kpa`` the steps grow from the first step past the
    crown, seal and hydraulic pressures; each of them lies below that step, so each is located
    in the same step interval as with every step at ``dp_step_kpa``, to its tolerance, and the
    state at the end of the sweep is the same (the penalty state depends on the pressure only)."""
    (grown, k_grown), (every, k_every) = runs[2.5e3], runs["every step"]
    p_closed = grown.provenance["closed_from_pa"]
    assert "closed_from_pa" not in every.provenance
    for name, rtol in (("crown", CROWN_RTOL), ("seal", 2e-4), ("hydraulic", 1e-4)):
        assert grown.provenance[f"{name}_bracket_pa"][1] <= p_closed
        assert getattr(k_grown, f"{name}_pa") == pytest.approx(getattr(k_every, f"{name}_pa"), rel=rtol), name
    assert k_grown.touch_pa == pytest.approx(k_every.touch_pa, rel=1e-6)
    assert grown.dp_pa.size < every.dp_pa.size
    assert np.diff(grown.dp_pa[grown.dp_pa >= p_closed - 1e-6]).max() > 2.5e3 * (1 + 1e-9)
    for name in ("delta_max_m", "swept_volume_m3"):
        assert getattr(grown, name)[-1] == pytest.approx(getattr(every, name)[-1], rel=1e-5)


def test_closing_pressures_do_not_depend_on_the_load_step(runs):
    (c1, k1), (c2, k2) = runs[2.5e3], runs[1.25e3]
    assert k1.hydraulic_pa == pytest.approx(k2.hydraulic_pa, rel=5e-4)
    assert k1.seal_pa == pytest.approx(k2.seal_pa, rel=1e-3)
    assert k1.touch_pa == pytest.approx(k2.touch_pa, rel=1e-4)
    for curve, k in ((c1, k1), (c2, k2)):
        prov = curve.provenance
        for name, value in (("seal", k.seal_pa), ("hydraulic", k.hydraulic_pa)):
            lo, hi = prov[f"{name}_bracket_pa"]
            assert lo <= value <= hi
            assert "located between the load steps" in k.notes[name]
            # inside one step interval of the sweep, away from the grid
            steps = curve.dp_pa
            assert any(a <= lo and hi <= b for a, b in zip(steps[:-1], steps[1:]))
        assert k.hydraulic_pa < k.seal_pa


def test_the_crown_contact_is_located_where_the_centre_reaches_the_depth(runs):
    """The crown contact (the highest point of the membrane's top along the channel's
    centreline reaching the crown's height) is located after the touch and no later than the
    first step at which the centre's top deflection reaches the 10 µm depth (the centre is on
    the centreline), inside one step interval, and does not depend on the load step beyond its
    final bracket (1 % of P2, ``CROWN_RTOL``). (On this coarse mesh the centreline stays within
    0.3 % of the depth of the crown from 7.5 to 17.5 kPa, the centre a little below it, so the
    step interval the crown falls in is not pinned here.)"""
    (c1, k1), (c2, k2) = runs[2.5e3], runs[1.25e3]
    assert k1.crown_pa == pytest.approx(k2.crown_pa, rel=CROWN_RTOL)
    for curve, k in ((c1, k1), (c2, k2)):
        lo, hi = curve.provenance["crown_bracket_pa"]
        assert lo <= k.crown_pa <= hi
        assert "crown" in k.notes["crown"]
        d_top = curve.delta_max_top_m
        steps = curve.dp_pa
        j = next(i for i, v in enumerate(d_top) if v >= 10e-6)
        assert k.touch_pa <= k.crown_pa <= steps[j]
        assert any(a <= lo and hi <= b for a, b in zip(steps[:-1], steps[1:]))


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
    from fem.contact import ContactSystem
    from fem.contact_sweep import sweep_contact

    design = with_changes(load_design(ROOT / "examples" / "pushup_valve.toml"), "fem", level=0)
    mm, material = _coarse_mesh(design, tmp_path_factory)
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
    from fem.contact_sweep import ContactStart, solve_contact_at

    i = int(np.searchsorted(result.dp_pa, a["seal_pa"]))
    x, _ = solve_contact_at(
        system,
        result,
        i,
        a["seal_pa"],
        start=ContactStart(result.sweep.points[i - 1].state, result.multipliers[i - 1], float(result.dp_pa[i - 1])),
    )
    eta = np.linspace(0.0, 0.5 * spec.width_m, 4 * (spec.n_lateral - 1) + 1)
    lat, z = system.top_profiles(x, np.array([0.0]), eta, side.direction)
    gap = np.clip(spec.ceiling_m(lat[0] - lat[0][0]) - z[0], 0.0, None)
    area = 2.0 * float(np.sum(0.5 * (gap[1:] + gap[:-1]) * np.diff(lat[0])))
    assert area == pytest.approx(spec.seal_area_m2(), rel=2e-2)


def test_valve_times_and_a_liquid_pressure_above_every_supply():
    """t_close / t_open are the crossings of P2_close = Pl + ΔP_hydraulic; with Pl ≥ a supply
    the valve never closes there: said so in the note, not an error."""
    from types import SimpleNamespace

    from coupling.design import design_from_mapping
    from coupling.stages.closing import valve_times
    from coupling.system.closing import ClosingPressures

    t = np.linspace(0.0, 1e-2, 101)
    up = SimpleNamespace(t_s=t, p2_gauge_pa=60e3 * (1 - np.exp(-t / 2e-3)))
    down = SimpleNamespace(t_s=t, p2_gauge_pa=60e3 * np.exp(-t / 2e-3))
    cases = [
        SimpleNamespace(opening=1.0, supply_pa=60e3, direction="inflate", transient=up),
        SimpleNamespace(opening=1.0, supply_pa=60e3, direction="deflate", transient=down),
        SimpleNamespace(opening=1.0, supply_pa=20e3, direction="inflate", transient=up),
    ]

    def case(s, p, d):  # as ResponseStudy.case: KeyError for a case not simulated
        found = [c for c in cases if (c.opening, c.supply_pa, c.direction) == (s, p, d)]
        if not found:
            raise KeyError(d)
        return found[0]

    study = SimpleNamespace(cases=cases, case=case)
    design = design_from_mapping({"liquid": {"kind": "channel", "pressure_kpa": 25}})
    closing = ClosingPressures(touch_pa=5e3, seal_pa=None, hydraulic_pa=5e3, leak_area_m2=None, notes={})
    rows = valve_times(design, closing, study)  # P2_close = 30 kPa: half of the 60 kPa step
    r60 = next(r for r in rows if r["supply_pa"] == 60e3)
    assert r60["t_close_s"] == pytest.approx(2e-3 * np.log(2), rel=2e-3)
    assert r60["t_open_s"] == pytest.approx(2e-3 * np.log(2), rel=2e-3)
    r20 = next(r for r in rows if r["supply_pa"] == 20e3)
    assert r20["t_close_s"] is None and "Pl ≥ supply" in r20["note"]


def test_the_penalty_and_the_augmented_lagrangian_close_the_valve_alike(runs, tmp_path_factory):
    """The default penalty contact against the augmented-Lagrangian solver it replaced (its
    soft penalty, Uzawa re-solves after every step and down to 1.2 δ₀/2 in every trial), on the
    coarse push-up mesh: the same touch (before contact the two are the same free problem; to the
    search's tolerance), the hydraulic closing pressure within 0.1 % and the seal within 2 %,
    later with the penalty (less penetration), the deflection and volume curves within 0.5 %."""
    design = load_design(ROOT / "examples" / "pushup_valve.toml")
    mm, material = _coarse_mesh(design, tmp_path_factory)
    d = with_changes(design, "fem", dp_max_pa=17.5e3, dp_step_pa=2.5e3, dp_step_closed_pa=2.5e3)
    curve_a, _ = solve_with_contact(d, mm, material, formulation="augmented")
    curve_p, k_p = runs["every step"]
    k_a = closing_of(d, curve_a)
    assert k_p.touch_pa == pytest.approx(k_a.touch_pa, rel=1e-4)  # the touch search's tolerance
    assert k_p.hydraulic_pa == pytest.approx(k_a.hydraulic_pa, rel=1e-3)
    # the augmented Lagrangian's floor penetration δ₀/2 = 0.05 % of h (its δ₀ = 1e-3 h) closes the
    # last pockets earlier than the penalty's 0.01 %: its seal is lower, here by ~1 %
    assert k_a.seal_pa <= k_p.seal_pa <= 1.02 * k_a.seal_pa
    both = np.intersect1d(curve_p.dp_pa, curve_a.dp_pa)[1:]  # cutbacks add converged steps between the targets
    assert both.size >= 6
    ip, ia = np.searchsorted(curve_p.dp_pa, both), np.searchsorted(curve_a.dp_pa, both)
    np.testing.assert_allclose(curve_p.delta_max_m[ip], curve_a.delta_max_m[ia], rtol=5e-3)
    np.testing.assert_allclose(curve_p.swept_volume_m3[ip], curve_a.swept_volume_m3[ia], rtol=5e-3)
    assert curve_p.provenance["contact_formulation"] == "penalty"
    assert curve_a.provenance["contact_formulation"] == "augmented"
    print(
        "seal", k_p.seal_pa, k_a.seal_pa, "hyd", k_p.hydraulic_pa, k_a.hydraulic_pa, "crown", k_p.crown_pa, k_a.crown_pa
    )


def test_a_plane_grows_its_steps_from_first_contact(tmp_path):
    """A plane (the doormat's seat) has one closing pressure, the touch, located below the first
    step in contact: the steps grow from that step."""
    design = with_changes(
        load_design(ROOT / "tests" / "data" / "tiny_plane.toml"), "fem", dp_max_pa=40e3, dp_step_pa=2.5e3
    )
    geometry, settings, material = fem_inputs(design)
    mm = build_mesh(geometry, settings, cache_dir=tmp_path)
    curve, _ = solve_with_contact(design, mm, material)
    area = np.asarray(curve.diagnostics["contact_area_m2"])
    first = float(curve.dp_pa[np.flatnonzero(area > 0)[0]])
    assert curve.provenance["closed_from_pa"] == pytest.approx(first)
    assert curve.provenance["touch_pa"] < first
    steps = np.diff(curve.dp_pa)
    assert steps[curve.dp_pa[:-1] < first - 1e-6].max() <= 2.5e3 * (1 + 1e-9)
    assert steps.max() > 2.5e3 * (1 + 1e-9) and curve.dp_pa[-1] == pytest.approx(40e3)
