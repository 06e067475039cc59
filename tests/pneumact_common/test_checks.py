"""The shared argument checks: one wording, every non-finite or out-of-range value refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pneumact_common.checks import (
    check_integer,
    check_nonnegative,
    check_open_unit_interval,
    check_positive,
    is_nonnegative,
    is_number,
    is_positive,
)


@pytest.mark.parametrize("value", [1, 2.5, 1e-300, 10**300])
def test_positive_values_pass_as_floats(value):
    assert check_positive("x", value) == float(value)
    assert is_positive(value)


@pytest.mark.parametrize("value", [0, -1.0, math.inf, math.nan, "a", None, True, 10**400])
def test_non_positive_values_name_the_argument_and_range(value):
    with pytest.raises(ValueError, match=r"^`thickness_m` = .* is outside the allowed range: a finite number > 0$"):
        check_positive("thickness_m", value)
    assert not is_positive(value)


def test_unit_is_shown_after_the_value():
    with pytest.raises(ValueError, match=r"`w` = -2.0 m is outside"):
        check_positive("w", -2.0, "m")


def test_nonnegative_allows_zero_only_extra():
    assert check_nonnegative("x", 0) == 0.0
    assert is_nonnegative(0) and not is_positive(0)
    with pytest.raises(ValueError, match=r"a finite number ≥ 0$"):
        check_nonnegative("x", -1e-12)


@pytest.mark.parametrize(
    "value, ok", [(1, True), (1.5, True), (True, False), (math.nan, False), (1j, False), ("1", False), (10**301, False)]
)
def test_is_number(value, ok):
    assert is_number(value) is ok


@pytest.mark.parametrize("value, minimum", [(0, 0), (1, 1), (7, 1), (np.int64(3), 1)])
def test_integers_at_or_above_the_minimum_pass_as_ints(value, minimum):
    assert check_integer("n", value, minimum) == value
    assert type(check_integer("n", value, minimum)) is int


@pytest.mark.parametrize("value, minimum", [(0, 1), (-1, 0), (1.0, 0), (12.0, 1), (True, 0), ("3", 0), (None, 0)])
def test_non_integers_or_too_small_name_the_argument_and_minimum(value, minimum):
    with pytest.raises(
        ValueError, match=rf"^`max_iterations` = .* is outside the allowed range: an integer ≥ {minimum}$"
    ):
        check_integer("max_iterations", value, minimum)


@pytest.mark.parametrize("value", [1e-12, 0.5, 0.999, np.float64(0.25)])
def test_ratios_strictly_inside_the_unit_interval_pass_as_floats(value):
    assert check_open_unit_interval("rtol", value) == float(value)


@pytest.mark.parametrize("value", [0, 1, 0.0, 1.0, -0.1, 1.5, math.nan, math.inf, True, "0.5", None, 0.5j])
def test_ratios_on_or_outside_the_ends_name_the_argument_and_range(value):
    with pytest.raises(ValueError, match=r"^`rtol` = .* is outside the allowed range: a number in \(0, 1\)$"):
        check_open_unit_interval("rtol", value)
