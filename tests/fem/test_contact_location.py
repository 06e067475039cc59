"""Closing pressures between the steps of a contact sweep (fem.contact_location): the touch
pressure and a transition located by bisection inside the step bracket, and the options'
validation."""

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem.contact import ContactSystem, Plane
from fem.contact_location import TransitionOptions, locate_transition, touch_pressure
from fem.contact_sweep import ContactOptions, sweep_contact
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)
T = 40e-6


@pytest.fixture(scope="module")
def swept():
    S = ContactSystem(quarter_box(4, 3, 2), MAT, surface=Plane(top_m=T, depth_m=8e-6))
    return S, sweep_contact(S, 14e3, 2e3)


def test_touch_and_first_contact_area_lie_in_the_step_bracket(swept):
    """The first contact (free gap = 0) and the first load with a contact area > 0 both lie
    between the last step without and the first step with contact; the bisection ends on a
    bracket no wider than its tolerance, and the multipliers are restored."""
    S, r = swept
    i = next(k for k, s in enumerate(r.states) if s.contact_area_m2 > 0)
    assert i > 0
    lo, hi = float(r.dp_pa[i - 1]), float(r.dp_pa[i])
    touch = touch_pressure(S, r)
    assert lo < touch <= hi
    lam = S._lam.copy()
    t = locate_transition(
        S, r, i, lambda x: 1.0 if S.contact.contact_area(x) > 0 else -1.0, TransitionOptions(tol_pa=100.0)
    )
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
    ],
)
def test_transition_options_refuse_a_bad_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        TransitionOptions(**{field: value})


def test_transition_options_defaults():
    o = TransitionOptions()
    assert (o.method, o.tol_pa, o.max_trials, o.contact) == ("bisection", 10.0, 40, ContactOptions())
