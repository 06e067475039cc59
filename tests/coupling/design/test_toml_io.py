"""Design files: presets, TOML round trip, unit conversion on load, validation messages."""

import dataclasses
import tomllib

import pytest

from coupling.design import (
    DESIGN_KEYS,
    PAPER_ASSUMPTIONS,
    DesignError,
    design_from_mapping,
    design_toml,
    load_design,
    preset,
)


@pytest.mark.parametrize("name", ["physical", "paper"])
def test_commented_template_round_trips_to_the_same_design(name):
    d = preset(name)
    assert design_from_mapping(tomllib.loads(design_toml(d))) == d


def test_keys_with_units_convert_to_si(tmp_path):
    p = tmp_path / "thin.toml"
    p.write_text("[membrane]\nthickness_um = 25\n[material]\nyoung_mpa = 1.5\n[operation]\nsupplies_kpa = [10, 20]\n")
    d = load_design(p)
    assert d.name == "thin"
    assert d.membrane.thickness_m == 25e-6
    assert d.material.young_pa == 1.5e6
    assert d.operation.supplies_pa == (10e3, 20e3)
    # untouched keys keep the preset's (Table 1) values
    assert d.membrane.width_m == preset().membrane.width_m


def test_paper_preset_names_each_assumption():
    paper, phys = preset("paper"), preset("physical")
    for dotted in PAPER_ASSUMPTIONS:
        sec, key = dotted.split(".")
        assert getattr(getattr(paper, sec), key) != getattr(getattr(phys, sec), key), dotted


@pytest.mark.parametrize(
    "text, message",
    [
        ("[material]\npoisson = 0.5\n", r"`material.poisson` = 0.5 is outside the allowed range: 0 < ν < 0.5"),
        ("[membrane]\nthickness_um = -4\n", r"`membrane.thickness_um` = -4 is outside the allowed range: 1 … 2000"),
        ("[membrane]\nthickness_um = 0\n", r"thickness_um` = 0 is outside"),
        ("[membrane]\nthicknes_um = 40\n", r"unknown key\(s\) in \[membrane\]: \['thicknes_um'\]"),
        ("[membrme]\nx = 1\n", r"unknown key\(s\) \['membrme'\]"),
        ('[valve]\ncalibration = "C"\n', r'allowed range: "A" or "B"'),
        ("[operation]\nopenings = [0.5, 1.2]\n", r"openings` = \[0.5, 1.2\]"),
        ("[fem]\ndp_step_kpa = 10\n", r"0 < step ≤ 5 kPa"),
        (
            "[fem]\ndp_step_kpa = 5\ndp_step_closed_kpa = 2\n",
            r"`fem.dp_step_closed_kpa` = 2 is smaller than `fem.dp_step_kpa` = 5; allowed: ≥ dp_step_kpa",
        ),
        ("[fem]\ndp_step_closed_kpa = 0\n", r"`fem.dp_step_closed_kpa` = 0 is outside the allowed range: 0 < step"),
        ("[fem]\ndp_step_closed_kpa = 150\n", r"`fem.dp_step_closed_kpa` = 150 is outside the allowed range"),
        ("[fem]\nrefinement_ratio = 1.1\n", r"`fem.refinement_ratio` = 1.1 is outside the allowed range: 1.2 … 2"),
        ("[fem]\nrefinement_ratio = 2.5\n", r"`fem.refinement_ratio` = 2.5 is outside the allowed range: 1.2 … 2"),
        ('preset = "fast"\n', r"`preset` = 'fast'; allowed values are \"physical\", \"paper\""),
        ("[membrane\nthickness_um = 4\n", r"not valid TOML"),
    ],
)
def test_bad_design_files_name_the_key_value_and_range(tmp_path, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(DesignError, match=message):
        load_design(p)


def test_missing_design_file(tmp_path):
    with pytest.raises(DesignError, match="not found"):
        load_design(tmp_path / "none.toml")


def test_fem_key_changes_with_membrane_only():
    d = preset()
    assert d.fem_key() == dataclasses.replace(d, name="other").fem_key()
    assert d.fem_key() == preset("paper").fem_key()  # the paper preset changes no FEM input
    thin = dataclasses.replace(d, membrane=dataclasses.replace(d.membrane, thickness_m=30e-6))
    assert thin.fem_key() != d.fem_key()
    finer = dataclasses.replace(d, fem=dataclasses.replace(d.fem, level=2))
    assert finer.fem_key() != d.fem_key()


def test_file_paths_resolve_against_the_design_file(tmp_path):
    sub = tmp_path / "designs"
    sub.mkdir()
    (sub / "my_valve.csv").write_text("opening [-],dP [kPa],Rv [Pa·s/m³]\n", encoding="utf-8")
    (sub / "d.toml").write_text('[valve]\nmap_csv = "my_valve.csv"\n', encoding="utf-8")
    d = load_design(sub / "d.toml")
    assert d.valve.map_csv == str((sub / "my_valve.csv").resolve())
    (sub / "e.toml").write_text('[valve]\nmap_csv = "missing.csv"\n', encoding="utf-8")
    with pytest.raises(DesignError, match=r"`valve.map_csv` = 'missing.csv': file .*missing.csv not found"):
        load_design(sub / "e.toml")


def test_membrane_law_typo_is_caught_at_load(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('[system]\nmembrane_law = "anlytic"\n', encoding="utf-8")
    with pytest.raises(DesignError, match=r'`system.membrane_law` = .anlytic. is outside the allowed range: "fem", '):
        load_design(p)


# ---------------------------------------------------------------------------------------------
# the template and the round trip, derived from the key declarations

#: A design with every section changed from the physical preset (and a non-default law).
EVERY_SECTION = {
    "name": "every_section",
    "membrane": {"thickness_um": 30, "support": "bonded", "margin_um": 50},
    "material": {"law": "yeoh", "c10_mpa": 0.125, "c20_mpa": 0.01, "c30_mpa": 0.001, "density_kg_m3": 1000},
    "chamber": {"height_um": 80, "dead_volume_nl": 2.5},
    "channel": {"length_um": 2500, "resistance": "paper"},
    "gas": {"temperature_k": 310, "gamma": 1.3, "p_atm_kpa": 95},
    "valve": {"calibration": "B", "slip": True, "flow": "incompressible"},
    "fem": {"level": 0, "refinement_ratio": 1.2, "dp_max_kpa": 100, "dp_step_kpa": 2.5, "load": "dead"},
    "system": {"frozen_compliance": True, "dp_eval_kpa": 44.6, "gas_capacitance": "adiabatic"},
    "liquid": {"kind": "channel", "width_um": 120, "profile": "rectangular", "pressure_kpa": 3},
    "operation": {"openings": [0.5, 1], "supplies_kpa": [30, 60], "deflate": False},
}
BAND = {"material": {"young_mpa": {"mean": 1.8, "sd": 0.3}}, "liquid": {"kind": "plane", "depth_um": 15}}


def _designs():
    return {
        "physical": preset("physical"),
        "paper": preset("paper"),
        "every_section": design_from_mapping(EVERY_SECTION),
        "band": design_from_mapping(BAND),
    }


@pytest.mark.parametrize("which", ["physical", "paper", "every_section", "band"])
def test_a_written_template_loads_back_to_the_same_design(tmp_path, which):
    d = _designs()[which]
    assert design_from_mapping(tomllib.loads(design_toml(d))) == d
    assert design_from_mapping(tomllib.loads(design_toml(d, commented=False))) == d
    path = tmp_path / f"{d.name}.toml"
    path.write_text(design_toml(d), encoding="utf-8")
    assert load_design(path) == d


def test_the_every_section_design_differs_from_the_preset_in_every_section():
    d, base = design_from_mapping(EVERY_SECTION), preset()
    for sec in DESIGN_KEYS:
        assert getattr(d, sec) != getattr(base, sec), sec


@pytest.mark.parametrize("which", ["physical", "every_section"])
def test_every_declared_key_is_in_the_template_with_its_unit_and_rule(which):
    text = design_toml(_designs()[which])
    sections = {}
    current = None
    for line in text.splitlines():
        if line.startswith("["):
            current = sections.setdefault(line.strip("[]"), [])
        elif current is not None:
            current.append(line)
    assert list(sections) == list(DESIGN_KEYS)
    for sec, keys in DESIGN_KEYS.items():
        for k in keys:
            lines = [x for x in sections[sec] if x.startswith((f"{k.toml} = ", f"# {k.toml} = "))]
            assert len(lines) == 1, (sec, k.toml)
            assert lines[0].endswith(f"# {k.doc}; allowed: {k.rule}"), (sec, k.toml)


def test_the_template_has_no_history():
    for d in _designs().values():
        assert "issue" not in design_toml(d).lower()


@pytest.mark.parametrize("sec", ["top", *DESIGN_KEYS])
def test_an_unknown_key_is_refused(sec):
    data = {"no_such_key": 1} if sec == "top" else {sec: {"no_such_key": 1}}
    where = (
        r"unknown key\(s\) \['no_such_key'\]" if sec == "top" else rf"unknown key\(s\) in \[{sec}\]: \['no_such_key'\]"
    )
    with pytest.raises(DesignError, match=where):
        design_from_mapping(data)
