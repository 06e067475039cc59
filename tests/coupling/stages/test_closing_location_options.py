"""The non-default location options of fem.contact_location / fem.contact_sweep for the augmented
Lagrangian, against its default location, on the coarse push-up mesh of
tests/coupling/stages/test_closing.py: the lower end of each bracket augmented once
(``TransitionOptions.reuse_lower_end``) and the re-solves stopped where the largest penetration
no longer falls (``ContactOptions.uzawa_stall``) locate the crown, seal and hydraulic pressures
within each one's location tolerance of the default, with at most 5 % more Newton iterations (the
crown is bisected, so its lower end, which the first option reuses, moves at about every other
trial)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from _valve_testmesh import coarse_valve_mesh

import fem.contact_location as loc
import fem.contact_sweep as csw
import fem.load_path_state as lps
from coupling.design import load_design, with_changes
from coupling.stages import closing as valve_closing
from coupling.stages.closing import closing_of, solve_with_contact

ROOT = Path(__file__).resolve().parents[3]


def _run(design, mm, material, monkeypatch, options: dict | None):
    """The closing pressures and the Newton iterations of the location (touch excluded)."""
    iterations = []
    phase = {"on": False}

    def counted(fn):
        def wrapped(*args, **kw):
            res = fn(*args, **kw)
            if phase["on"]:
                iterations.append(res.iterations)
            return res

        return wrapped

    inner = loc.locate_transition

    def located(system, result, index, value, topts=None, **kw):
        if options is not None:
            contact = dataclasses.replace(topts.contact, uzawa_stall=options["uzawa_stall"])
            topts = dataclasses.replace(topts, reuse_lower_end=options["reuse_lower_end"], contact=contact)
        phase["on"] = True
        try:
            return inner(system, result, index, value, topts, **kw)
        finally:
            phase["on"] = False

    with monkeypatch.context() as m:
        m.setattr(csw, "newton_solve", counted(csw.newton_solve))
        m.setattr(lps, "newton_solve", counted(lps.newton_solve))
        m.setattr(loc, "locate_transition", located)
        curve, _ = solve_with_contact(design, mm, material, formulation="augmented")
    return closing_of(design, curve), sum(iterations)


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    design = load_design(ROOT / "examples" / "pushup_valve.toml")
    mm, material = coarse_valve_mesh(design, tmp_path_factory.mktemp("mesh"))
    return with_changes(design, "fem", dp_max_pa=17.5e3, dp_step_pa=2.5e3), mm, material


@pytest.mark.parametrize(
    "options",
    [{"reuse_lower_end": True, "uzawa_stall": None}, {"reuse_lower_end": True, "uzawa_stall": 0.999}],
)
def test_the_options_locate_the_default_closing_pressures(coarse, monkeypatch, options):
    design, mm, material = coarse
    k0, n0 = _run(design, mm, material, monkeypatch, None)
    k1, n1 = _run(design, mm, material, monkeypatch, options)
    tolerances = {
        "crown": valve_closing.CROWN_RTOL,
        "seal": valve_closing.SEAL_RTOL,
        "hydraulic": valve_closing.HYDRAULIC_RTOL,
    }
    for name, rtol in tolerances.items():
        v0, v1 = getattr(k0, f"{name}_pa"), getattr(k1, f"{name}_pa")
        assert v0 is not None and v1 is not None
        assert abs(v1 - v0) <= rtol * v0, name
    assert k1.touch_pa == k0.touch_pa
    assert 0 < n1 <= 1.05 * n0
