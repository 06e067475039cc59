"""The FEM's keys derived from the key declarations: two designs that differ only in a key the
FEM does not read share every FEM key; a change of any key declared ``fem_input`` (where its
condition holds) changes the design's FEM key and its state key."""

from __future__ import annotations

import copy
import math

import pytest

from coupling.build import fem_cache_key, fem_state_key, gci_key
from coupling.design import DESIGN_KEYS, MEMBRANE_LAWS, DesignError, design_from_mapping, fem_payload

#: Designs on which each FEM-input key is read: the conditional keys (bonded margin, the liquid
#: side, the closing criterion) and each law's coefficients; and one with a convergence study
#: (a shorter list of levels is the other value of the key).
BASES = {
    "physical": {},
    "bonded_channel": {
        "membrane": {"support": "bonded", "margin_um": 60},
        "liquid": {"kind": "channel", "width_um": 100, "pressure_kpa": 5},
    },
    "mooney_rivlin": {"material": {"law": "mooney_rivlin", "c10_mpa": 0.1, "c01_mpa": 0.02}},
    "yeoh": {"material": {"law": "yeoh", "c10_mpa": 0.1, "c20_mpa": 0.01, "c30_mpa": 0.001}},
    "gent": {"material": {"law": "gent", "mu_mpa": 0.25, "jm": 80}},
    "ogden": {"material": {"law": "ogden", "mu_mpa": [0.2, 0.05], "alpha": [1.5, 5.0]}},
    "study": {"fem": {"study_levels": [0, 1, 2, 3]}},
}
ALL_KEYS = [pytest.param(sec, k, id=f"{sec}.{k.toml}") for sec, keys in DESIGN_KEYS.items() for k in keys]
FEM_KEYS = [p for p in ALL_KEYS if p.values[1].fem_input]
NOT_ALWAYS_FEM = [p for p in ALL_KEYS if p.values[1].fem_input is not True]


def _candidates(value, check) -> list:
    """Other display values for a key, to be filtered by its check and by the design's checks."""
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, str):
        return [*getattr(check, "options", ()), *MEMBRANE_LAWS, "other.csv"]
    if isinstance(value, int) and not isinstance(value, bool):
        return [value + 1, value - 1, value * 1.1, 1.0, 0.5]
    if isinstance(value, float):
        return [value * 1.1, value * 0.9, value + 1, 1.0, 0.5]
    if isinstance(value, list):
        return [[x * 1.1 for x in value], value[:-1]]
    return []


def _changed(base: dict, sec: str, k, *, fem: bool):
    """(design, design with one other valid value of ``sec.k``) with the key read by the FEM
    in both (``fem``) or in neither; None if no base has such a value."""
    for mapping in BASES.values():
        d = design_from_mapping(mapping)
        value = d.to_dict()[sec].get(k.toml)
        if value is None or k.in_fem(d) != fem:
            continue
        for other in _candidates(value, k.check):
            if other == value or not k.check(other) or (isinstance(other, float) and not math.isfinite(other)):
                continue
            changed = copy.deepcopy(mapping)
            changed.setdefault(sec, {})[k.toml] = other
            try:
                e = design_from_mapping(changed)
            except DesignError:
                continue
            if k.in_fem(e) == fem and getattr(e, sec) != getattr(d, sec):
                return d, e
    return None


@pytest.mark.parametrize("sec, k", FEM_KEYS)
def test_any_fem_input_changes_the_fem_key(sec, k):
    pair = _changed(BASES, sec, k, fem=True)
    if pair is None and (sec, k.toml) == ("material", "law"):  # a law comes with its own coefficients
        pair = (design_from_mapping(BASES["yeoh"]), design_from_mapping(BASES["mooney_rivlin"]))
    if pair is None and (sec, k.toml) == ("fem", "element"):  # read only when not the default "tet"
        pair = (design_from_mapping(BASES["physical"]), design_from_mapping({"fem": {"element": "hex"}}))
        assert fem_cache_key(pair[1]) != fem_cache_key(pair[0])
    assert pair is not None, f"no design changes {sec}.{k.toml} alone: add a base design to BASES"
    d, e = pair
    assert e.fem_key() != d.fem_key(), (sec, k.toml)
    assert fem_state_key(e) != fem_state_key(d), (sec, k.toml)


@pytest.mark.parametrize("sec, k", NOT_ALWAYS_FEM)
def test_a_key_the_fem_does_not_read_shares_every_fem_key(sec, k):
    pair = _changed(BASES, sec, k, fem=False)
    if pair is None:  # liquid.kind: any other kind makes a liquid side, which the FEM reads
        assert callable(k.fem_input), f"{sec}.{k.toml} is no FEM input, but no design changes it alone"
        pytest.skip(f"every other value of {sec}.{k.toml} makes it an FEM input")
    d, e = pair
    assert e.fem_key() == d.fem_key()
    assert fem_cache_key(e) == fem_cache_key(d)
    assert fem_state_key(e) == fem_state_key(d)
    assert gci_key(e) == gci_key(d)


def test_the_payload_holds_only_what_the_fem_reads():
    d = design_from_mapping(BASES["physical"])
    payload = fem_payload(d)
    assert set(payload) == {"membrane", "material", "fem"}  # no liquid side: no [liquid] key counts
    assert "margin_m" not in payload["membrane"] and "support" in payload["membrane"]
    assert "density_kg_m3" not in payload["material"] and "max_dofs" not in payload["fem"]
    assert all(v is not None for part in payload.values() for v in part.values())
    plane = fem_payload(design_from_mapping({"liquid": {"kind": "plane"}}))["liquid"]
    assert "closed_ratio" not in plane and "seal_area_fraction" not in plane and "viscosity_pa_s" not in plane
    chan = fem_payload(design_from_mapping(BASES["bonded_channel"]))
    assert {"closed_ratio", "seal_area_fraction"} <= set(chan["liquid"]) and "margin_m" in chan["membrane"]
