"""The shared argument checks: one wording, every non-finite or out-of-range value refused."""

from __future__ import annotations

import math

import pytest

from pneumact_common.checks import check_nonnegative, check_positive, is_nonnegative, is_number, is_positive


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
