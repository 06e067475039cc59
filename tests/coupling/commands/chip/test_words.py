"""The chip texts' counts (singular for one) and figures (4 significant digits, trailing zeros kept)."""

from __future__ import annotations

import pytest

from coupling.commands.chip.words import counted, four_digits


@pytest.mark.parametrize(
    "n, noun, plural, text",
    [
        (1, "valve", None, "1 valve"),
        (0, "valve", None, "0 valves"),
        (24, "warning", None, "24 warnings"),
        (2, "gas node", None, "2 gas nodes"),
        (3, "bus", "buses", "3 buses"),
        (1, "bus", "buses", "1 bus"),
    ],
)
def test_a_count_is_singular_only_for_one(n, noun, plural, text):
    assert counted(n, noun, plural) == text


@pytest.mark.parametrize(
    "x, text",
    [
        (39.7, "39.70"),
        (32.12, "32.12"),
        (7.39, "7.390"),
        (99, "99.00"),
        (140.5, "140.5"),
        (1234.4, "1234"),
        (0.5, "0.5000"),
        (12345.0, "1.234e+04"),
    ],
)
def test_a_figure_has_four_significant_digits(x, text):
    assert four_digits(x) == text
