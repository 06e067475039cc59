"""The step-length rule of the contact Newton (fem.contact_step) on given gaps: the deepest
entering point stops at the depth b, points already deeper than b are not limited, no correction
is cut below MIN_STEP_FRACTION, and the ratio's validation."""

import numpy as np
import pytest

from fem.contact_step import MIN_STEP_FRACTION, check_step_pressure_ratio, step_fraction

B = 1e-8


def test_the_first_point_to_pass_the_depth_sets_the_fraction():
    g0 = np.array([[5e-6, 0.5 * B, -2 * B]])
    g1 = np.array([[-B, -3 * B, -9 * B]])  # the first ends exactly at −b: not past it
    assert step_fraction(g0, g1, B) == pytest.approx(1.5 / 3.5)
    g1 = np.array([[-4 * B, -3 * B, -9 * B]])
    assert step_fraction(g0, g1, B) == pytest.approx(min(1.5 / 3.5, (5e-6 + B) / (5e-6 + 4 * B)))


def test_a_point_already_deeper_than_the_depth_is_not_limited():
    g0 = np.array([[1e-6, -2 * B]])
    assert step_fraction(g0, np.array([[0.0, -50 * B]]), B) == 1.0


def test_the_fraction_has_a_floor():
    g0 = np.array([[0.0, 1e-6]])
    assert step_fraction(g0, np.array([[-1e3 * B, 0.0]]), B) == MIN_STEP_FRACTION


@pytest.mark.parametrize("value", [0.5, 0.0, -1.0, 2e6, float("nan"), float("inf"), "x"])
def test_a_bad_ratio_is_refused(value):
    with pytest.raises(ValueError, match="`step_pressure_ratio` = .* is outside the allowed range 1 ≤ ratio ≤ 1e6"):
        check_step_pressure_ratio(value)


def test_none_means_no_limit_and_a_number_is_kept():
    assert check_step_pressure_ratio(None) is None
    assert check_step_pressure_ratio(100) == 100.0
