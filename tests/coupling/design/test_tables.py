"""Section tables of command files: required, unknown and out-of-range keys, SI conversion, template lines."""

from __future__ import annotations

import pytest

from coupling.design.tables import REQUIRED, TableKey, read_table, show_value, template_line


class Bad(ValueError):
    pass


def _pos(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0


KEYS = [
    TableKey("name", None, REQUIRED, "a name", lambda v: isinstance(v, str), "its name"),
    TableKey("length_mm", 1e-3, 2.0, "> 0", _pos, "a length"),
    TableKey("times_ms", 1e-3, [], "a list of times", lambda v: isinstance(v, list), "times"),
    TableKey("thickness_um", 1e-6, "auto", '"auto" or > 0', lambda v: v == "auto" or _pos(v), "a thickness"),
]


def test_values_in_si_with_defaults_filled():
    out = read_table({"name": "a", "times_ms": [1, 2.5], "thickness_um": 15}, KEYS, "sec", error=Bad)
    assert out["name"] == "a"
    assert out["length_mm"] == pytest.approx(2e-3)
    assert out["times_ms"] == pytest.approx([1e-3, 2.5e-3])
    assert out["thickness_um"] == pytest.approx(15e-6)
    assert read_table({"name": "a"}, KEYS, "sec", error=Bad)["thickness_um"] == "auto"


def test_without_fill_only_the_keys_given():
    assert read_table({"length_mm": 4}, KEYS, "item.x", error=Bad, fill=False) == {"length_mm": pytest.approx(4e-3)}


@pytest.mark.parametrize(
    "table, message",
    [
        ({}, "`sec.name` is required (a name)"),
        ({"name": "a", "lenght_mm": 1}, "`sec.lenght_mm` is not a known key; allowed: name, length_mm, times_ms, "),
        ({"name": "a", "length_mm": -1}, "`sec.length_mm` = -1 is outside the allowed range: > 0"),
        ([1], "`sec` must be a table"),
    ],
)
def test_one_line_errors_of_the_callers_class(table, message):
    with pytest.raises(Bad) as exc:
        read_table(table, KEYS, "sec", error=Bad)
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)


def test_template_lines():
    assert [show_value(v) for v in ("x", True, [1.0, 2], 0.5)] == ['"x"', "true", "[1.0, 2]", "0.5"]
    assert template_line(KEYS[1], "2.0", "default 2.0; ") == "length_mm = 2.0  # a length (default 2.0; > 0)"
