"""The chip configuration: defaults, units to SI, the template, and one-line errors naming the file and the key."""

from __future__ import annotations

import tomllib

import pytest

from coupling.commands.chip.config import (
    ITEM_SECTIONS,
    MIN_AUTO_THICKNESS_UM,
    SECTIONS,
    THICKNESS_PER_SIDE,
    ChipConfig,
    ChipConfigError,
    config_from_mapping,
    load_chip_config,
    membrane_thickness_m,
    template_text,
)


def test_defaults_in_si():
    cfg = ChipConfig()
    assert cfg["supply"]["pressure_kpa"] == pytest.approx(80e3)
    assert cfg["tubing"]["length_mm"] == pytest.approx(1.0) and cfg["tubing"]["bore_mm"] == pytest.approx(0.5e-3)
    assert cfg["control"]["height_um"] == pytest.approx(50e-6)
    assert cfg["liquid"]["depth_um"] == pytest.approx(20e-6) and cfg["liquid"]["profile"] == "rounded"
    assert cfg["membrane"]["thickness_um"] == "auto"
    assert cfg["schedule"]["off_ms"] == pytest.approx(0.15)
    assert config_from_mapping({}).values == cfg.values


def test_the_template_is_every_key_and_reads_back_as_the_defaults(tmp_path):
    text = template_text()
    for keys in {**SECTIONS, **ITEM_SECTIONS}.values():
        for k in keys:
            assert f"{k.toml} = " in text and k.rule in text
    path = tmp_path / "chip.toml"
    path.write_text(text, encoding="utf-8")
    assert load_chip_config(path).values == ChipConfig().values
    assert tomllib.loads(text).keys() == SECTIONS.keys()


def test_a_value_in_display_units_is_si_and_items_are_kept():
    cfg = config_from_mapping(
        {
            "control": {"height_um": 25},
            "port": {"cp 4": {"inverted": True, "tubing_length_mm": 300}},
            "valve": {"v1": {"normally_closed": True}},
        }
    )
    assert cfg["control"]["height_um"] == pytest.approx(25e-6)
    assert cfg.port_inverted("cp 4") and not cfg.port_inverted("cp1")
    assert cfg.port_tubing_m("cp 4") == pytest.approx(0.3) and cfg.port_tubing_m("cp1") == pytest.approx(1.0)
    assert cfg.valve_normally_closed("v1") is True and cfg.valve_normally_closed("v2") is None


@pytest.mark.parametrize(
    "data, message",
    [
        ({"supply": {"pressure_kpa": -5}}, "`supply.pressure_kpa` = -5 is outside the allowed range: 0 < p ≤ 1000"),
        ({"supply": {"pressure_kpa": True}}, "`supply.pressure_kpa` = True is outside the allowed range"),
        ({"control": {"height": 50}}, "`control.height` is not a known key; allowed: height_um, width_um"),
        ({"pumps": {}}, "`pumps` is not a known section"),
        ({"liquid": {"profile": "square"}}, "`liquid.profile` = 'square' is outside the allowed range"),
        ({"liquid": 3}, "`liquid` must be a table"),
        ({"port": {"cp1": {"inverted": 1}}}, "`port.cp1.inverted` = 1 is outside the allowed range: true or false"),
        ({"valve": {"v1": {"closed": True}}}, "`valve.v1.closed` is not a known key"),
        ({"port": 5}, "`port` must be tables [port.<component id>]"),
        (
            {"schedule": {"off_ms": 300, "t_end_ms": 200}},
            "`schedule.t_end_ms` = 200 must exceed `schedule.off_ms` = 300",
        ),
        ({"actuator": {"level": 1.5}}, "`actuator.level` = 1.5 is outside the allowed range: integer 0 … 6"),
    ],
)
def test_a_bad_value_is_one_line_naming_the_source_and_the_key(data, message):
    with pytest.raises(ChipConfigError) as err:
        config_from_mapping(data, source="my_chip.toml")
    text = str(err.value)
    assert text.startswith("my_chip.toml: ") and message in text and "\n" not in text


def test_a_file_that_is_not_toml_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[supply\npressure_kpa = 80\n", encoding="utf-8")
    with pytest.raises(ChipConfigError, match="bad.toml"):
        load_chip_config(path)


def test_the_auto_membrane_scales_with_the_valve_and_a_number_is_taken_as_given():
    auto = ChipConfig()
    assert membrane_thickness_m(auto, 100e-6) == pytest.approx(THICKNESS_PER_SIDE * 100e-6)
    assert membrane_thickness_m(auto, 1230e-6) == pytest.approx(THICKNESS_PER_SIDE * 1230e-6)
    assert membrane_thickness_m(auto, 20e-6) == pytest.approx(MIN_AUTO_THICKNESS_UM * 1e-6)
    fixed = config_from_mapping({"membrane": {"thickness_um": 25}})
    assert membrane_thickness_m(fixed, 1230e-6) == pytest.approx(25e-6)
    with pytest.raises(ChipConfigError, match=r'`membrane.thickness_um` = \'thick\' .*"auto" or 1 … 2000'):
        config_from_mapping({"membrane": {"thickness_um": "thick"}})
