"""Closing pressures between the steps of a contact sweep (fem.contact_location): the touch
pressure and a transition located by bisection inside the step bracket, and the options'
validation."""

import dataclasses

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem import contact_sweep, load_path_state
from fem.contact import ContactSettings, ContactSystem, Plane
from fem.contact_location import TransitionOptions, locate_transition, touch_pressure
from fem.contact_sweep import ContactOptions, ContactStart, augmented_options, solve_contact_at, sweep_contact
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)
T = 40e-6


@pytest.fixture(scope="module")
def swept():
    S = ContactSystem(quarter_box(4, 3, 2), MAT, surface=Plane(top_m=T, depth_m=8e-6))
    return S, sweep_contact(S, 14e3, 2e3)


#: The augmented-Lagrangian formulation with its soft penalty (ζ = 1e-2, δ₀ = 1e-3 h, as
#: coupling.stages.closing solves it), whose options these tests check.
AUGMENTED = augmented_options()
TIGHT = augmented_options(uzawa_target=0.6e-3, max_uzawa=60)


@pytest.fixture(scope="module")
def augmented():
    S = ContactSystem(
        quarter_box(4, 3, 2),
        MAT,
        surface=Plane(top_m=T, depth_m=8e-6),
        settings=ContactSettings(penetration_target=1e-2, ramp_fraction=1e-3),
    )
    return S, sweep_contact(S, 14e3, 2e3, AUGMENTED)


def test_touch_and_first_contact_area_lie_in_the_step_bracket(swept):
    """The first contact (free gap = 0) and the first load with a point of the top face below
    the plane both lie between the last step without and the first step with contact; the
    bisection ends on a bracket no wider than its tolerance, and the multipliers are restored.
    (Not the contact area: on this 4 × 3 × 2 box a penetration at a quadrature point between the
    area's lattice points gives steps with contact and zero area.)"""
    S, r = swept
    i = next(k for k, s in enumerate(r.states) if s.penetration_max_m > 0)
    assert i > 0
    lo, hi = float(r.dp_pa[i - 1]), float(r.dp_pa[i])
    touch = touch_pressure(S, r)
    assert lo < touch <= hi
    lam = S._lam.copy()
    t = locate_transition(S, r, i, lambda x: 1.0 if S.gap(x).min() < 0 else -1.0, TransitionOptions(tol_pa=100.0))
    assert lo <= t.low_pa < t.high_pa <= hi and t.high_pa - t.low_pa <= 100.0
    assert t.dp_pa == pytest.approx(0.5 * (t.low_pa + t.high_pa)) and t.trials >= 1
    np.testing.assert_array_equal(S._lam, lam)


def test_a_measure_that_does_not_cross_is_refused(swept):
    S, r = swept
    with pytest.raises(ValueError, match="does not cross 0"):
        locate_transition(S, r, 1, lambda x: 1.0)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("method", "secant", "`method` = 'secant' is not one of \\('bisection', 'regula_falsi'\\)"),
        ("tol_pa", 0.0, "`tol_pa` = 0.0 Pa is outside the allowed range: a finite number > 0"),
        ("tol_pa", float("inf"), "`tol_pa` = inf Pa is outside the allowed range"),
        ("max_trials", 0, "`max_trials` = 0 is outside the allowed range: an integer ≥ 1"),
        ("contact", {"max_uzawa": 1}, "`contact` = .* must be a ContactOptions"),
        ("reuse_lower_end", 1, "`reuse_lower_end` = 1 must be True or False"),
    ],
)
def test_transition_options_refuse_a_bad_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        TransitionOptions(**{field: value})


def test_transition_options_defaults():
    o = TransitionOptions()
    assert (o.method, o.tol_pa, o.max_trials, o.contact, o.reuse_lower_end) == (
        "bisection",
        10.0,
        40,
        ContactOptions(),
        False,
    )


def _located(S, r, options):
    """The transition of the contact area through the mean of steps i − 1 and i (the first two
    in contact), each trial's re-solves to 0.06 % of the depth as for the closing pressures,
    and the Newton iterations of the location (the trial solves and their re-solves)."""
    i = next(k for k, s in enumerate(r.states) if s.contact_area_m2 > 0) + 1
    level = 0.5 * (r.states[i - 1].contact_area_m2 + r.states[i].contact_area_m2)
    calls = []
    inner = contact_sweep.newton_solve, load_path_state.newton_solve

    def counted(fn):
        def wrapped(*args, **kw):
            res = fn(*args, **kw)
            calls.append(res.iterations)
            return res

        return wrapped

    contact_sweep.newton_solve, load_path_state.newton_solve = (counted(f) for f in inner)
    try:
        t = locate_transition(S, r, i, lambda x: S.contact.contact_area(x) - level, options)
    finally:
        contact_sweep.newton_solve, load_path_state.newton_solve = inner
    return t, sum(calls)


@pytest.mark.parametrize("reuse, stall", [(True, None), (True, 0.999), (False, 0.999)])
def test_reused_lower_ends_and_the_stall_stop_locate_the_same_pressure(augmented, reuse, stall):
    """The non-default location options of the augmented Lagrangian against its default one on a
    coarse mesh: the same transition to the tolerance (1 Pa), each trial's re-solves to 0.06 %
    of the depth."""
    S, r = augmented
    tight = TIGHT
    t0, n0 = _located(S, r, TransitionOptions(method="regula_falsi", tol_pa=1.0, contact=tight))
    other = TransitionOptions(
        method="regula_falsi",
        tol_pa=1.0,
        contact=dataclasses.replace(tight, uzawa_stall=stall),
        reuse_lower_end=reuse,
    )
    t1, n1 = _located(S, r, other)
    assert t1.dp_pa == pytest.approx(t0.dp_pa, abs=1.0)
    assert n0 > 0 and n1 > 0


def test_a_start_taken_as_it_is_is_not_augmented(augmented):
    """``solve_contact_at`` (augmented Lagrangian) at the start's own pressure: augmented by
    default (the penetration falls to the target), solved with the start's multipliers only (no
    update, the penetration stays) with ``augment_start=False``. The start: the first step
    that penetrates deeper than the tight target."""
    S, r = augmented
    i = next(k for k, s in enumerate(r.states) if s.penetration_max_m > 0.6e-3 * S.surface.depth_m)
    p, x, lam = float(r.dp_pa[i]), r.sweep.points[i].state, r.multipliers[i]
    tight = TIGHT
    start = ContactStart(x, lam, p)
    saved = S._lam
    try:
        xs, ls = solve_contact_at(S, r, i, p, tight, start=start, augment_start=False)
        np.testing.assert_array_equal(ls, lam)
        xa, la = solve_contact_at(S, r, i, p, tight, start=start)
    finally:
        S._lam = saved
    h = S.surface.depth_m
    assert max(-S.gap(xs).min(), 0.0) > 0.6e-3 * h
    assert max(-S.gap(xa).min(), 0.0) <= 0.6e-3 * h
    assert not np.array_equal(la, lam)
