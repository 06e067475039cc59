"""The seal and hydraulic closing pressures are located between the load steps (issue 11), so
they do not depend on the step: halving the step of the push-up valve's sweep (a coarse mesh of
its geometry) moves the hydraulic pressure by < 0.05 % and the seal (open area ≤ 1 % of the
undeformed section, its trial states solved to a penetration of 0.06 % of the depth) by < 0.1 %
(it moved by 1.4 % with the sweep's own tolerance, coupling.stages.closing); the step-grid values they replace moved by
up to a whole step (R/R_open rises ~100× in one 2.5 kPa step, the seal was the first sealed
step). Each located value lies inside its bracket, which is inside the step interval."""

from __future__ import annotations

import dataclasses

import pytest
from _paths import ROOT

from coupling.build import fem_inputs
from coupling.design import load_design, with_changes
from coupling.stages.closing import closing_of, solve_with_contact
from fem.mesh import build_mesh

ROOT = ROOT


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    design = load_design(ROOT / "examples" / "pushup_valve.toml")
    geometry, settings, material = fem_inputs(with_changes(design, "fem", level=0))
    coarse = dataclasses.replace(
        settings,
        centre_size_x_rel=2 * settings.centre_size_x_rel,
        centre_size_y_rel=2 * settings.centre_size_y_rel,
        layers=2,
    )
    mm = build_mesh(geometry, coarse, cache_dir=tmp_path_factory.mktemp("mesh"))
    out = {}
    for step in (2.5e3, 1.25e3):
        d = with_changes(design, "fem", dp_max_pa=17.5e3, dp_step_pa=step)
        curve, _ = solve_with_contact(d, mm, material)
        out[step] = (curve, closing_of(d, curve))
    return out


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


def test_the_crown_contact_is_located_and_follows_the_first_contact_at_the_wall(runs):
    """Over the rounded channel the first contact is at the side-wall corner (touch); the crown
    contact (the membrane centre reaching the channel's centreline) comes later. It is located
    inside the step interval where the centre's top deflection crosses the 10 µm depth, in a
    bracket of ≤ 0.1 %, and does not depend on the load step (0.05 %)."""
    (c1, k1), (c2, k2) = runs[2.5e3], runs[1.25e3]
    assert k1.crown_pa == pytest.approx(k2.crown_pa, rel=5e-4)
    for curve, k in ((c1, k1), (c2, k2)):
        lo, hi = curve.provenance["crown_bracket_pa"]
        assert lo <= k.crown_pa <= hi and hi - lo <= 1e-3 * hi
        assert k.touch_pa < k.crown_pa
        assert "crown" in k.notes["crown"]
        # the centre's top deflection crosses the 10 µm depth inside the bracket's step interval
        d_top = curve.delta_max_top_m
        steps = curve.dp_pa
        j = next(i for i, v in enumerate(d_top) if v >= 10e-6)
        assert steps[j - 1] <= k.crown_pa <= steps[j]
