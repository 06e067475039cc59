"""The key declarations (coupling.design.keys / sections): every key's check refuses values
outside its rule, with the loader's message; TOML names carry the unit their factor converts."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from coupling.design import DESIGN_KEYS, SECTIONS, DesignError, design_from_mapping, preset
from coupling.design.keys import Choice, Integer, Values, Within, key, keys_of

ALL_KEYS = [pytest.param(sec, k, id=f"{sec}.{k.toml}") for sec, keys in DESIGN_KEYS.items() for k in keys]

#: display unit suffix of a TOML name -> (SI suffix of the attribute, factor)
UNITS = {
    "_upa_s": ("_pa_s", 1e-6),
    "_mpa_s": ("_pa_s", 1e-3),
    "_um": ("_m", 1e-6),
    "_kpa": ("_pa", 1e3),
    "_mpa": ("_pa", 1e6),
    "_nl": ("_m3", 1e-12),
}


def _outside(check) -> list:
    """Values outside the rule of ``check``, derived from its bounds where it has them."""
    if isinstance(check, Within):
        span = check.hi - check.lo
        bad = [check.lo - 0.01 * span - 1e-9, check.hi + 0.01 * span + 1e-9, "1"]
        return bad + ([check.lo] if check.lo_open else [])
    if isinstance(check, Integer):
        return [check.lo - 1, check.hi + 1, float(check.lo), True]
    if isinstance(check, Choice):
        return ["no such choice", 1]
    if isinstance(check, Values):
        return [[], [float("nan")], [_outside(check.item)[0]], [0.5] * (check.max_len + 1)]
    return ["not a value", [[1]], {"a": 1}]


@pytest.mark.parametrize("sec, k", ALL_KEYS)
def test_every_check_refuses_a_value_outside_its_rule(sec, k):
    for bad in _outside(k.check):
        if k.none_as is not None and bad == k.none_as:
            continue
        assert not k.check(bad), (sec, k.toml, bad)
        if isinstance(bad, dict) and (sec, k.toml) == ("material", "young_mpa"):
            continue  # a table is the band form of young_mpa (tests/coupling/design/test_design_material.py)
        with pytest.raises(DesignError, match=rf"`{sec}\.{k.toml}` = .* is outside the allowed range: .*"):
            design_from_mapping({sec: {k.toml: bad}})


def _spellings(x: float) -> set[str]:
    out = {f"{x:g}", f"{x:.0e}".replace("e+0", "e").replace("e-0", "e-")}
    return out | ({str(int(x))} if float(x).is_integer() else set())


@pytest.mark.parametrize("sec, k", [p for p in ALL_KEYS if isinstance(p.values[1].check, (Within, Integer))])
def test_the_rule_states_the_bounds_of_the_check(sec, k):
    for bound in (k.check.lo, k.check.hi):
        assert any(s in k.rule for s in _spellings(bound)), (sec, k.toml, k.rule, bound)


@pytest.mark.parametrize("sec, k", ALL_KEYS)
def test_every_default_passes_its_check_and_round_trips_its_unit(sec, k):
    d = preset()
    shown = d.to_dict()[sec].get(k.toml)
    if shown is not None and not (k.none_as is not None and shown == k.none_as):
        assert k.check(shown), (sec, k.toml, shown)
    if k.factor in (None, 1.0):
        return
    suffix = next(s for s in UNITS if k.toml.endswith(s))
    si_suffix, factor = UNITS[suffix]
    assert k.attr == k.toml[: -len(suffix)] + si_suffix and k.factor == factor, (k.toml, k.attr, k.factor)


def test_keys_follow_the_field_order_and_carry_the_default():
    for sec, cls in SECTIONS.items():
        fields = [f for f in dataclasses.fields(cls) if f.metadata]
        assert [f.name for f in fields] == [k.attr for k in DESIGN_KEYS[sec]]
        assert cls.section_doc and "issue" not in cls.section_doc


def test_a_declared_key_is_a_field_with_its_metadata():
    @dataclasses.dataclass(frozen=True)
    class Probe:
        size_m: float = key(2e-6, "size_um", 1e-6, lambda v: v > 0, "> 0", "a size", fem_input=True)
        plain: int = 3

    (k,) = keys_of(Probe)
    assert (k.attr, k.toml, k.factor, k.rule, k.doc) == ("size_m", "size_um", 1e-6, "> 0", "a size")
    assert k.in_fem(None) and Probe().size_m == 2e-6


def test_the_keys_page_lists_every_key():
    """docs/design-keys.md has a table row for every declared key, under its section."""
    text = (Path(__file__).resolve().parents[3] / "docs" / "design-keys.md").read_text(encoding="utf-8")
    listed: dict[str, list[str]] = {}
    section = None
    for line in text.splitlines():
        if line.startswith("### ["):
            section = listed.setdefault(line[5:].rstrip("]"), [])
        elif section is not None and line.startswith("| `"):
            section.append(line.split("`")[1])
    assert listed == {sec: [k.toml for k in keys] for sec, keys in DESIGN_KEYS.items()}
