"""Network files (coupling.commands.network.spec): validation errors name the key; the template lists every key
and parses."""

import tomllib

import pytest

from coupling.commands.network import NetworkError, network_from_mapping, template_text
from coupling.options import RunOptions

NOCACHE = RunOptions(cache_dir=None)


def _one_actuator(on_ms=(0.0,), off_ms=(), t_end_ms=0.0):
    return {
        "network": {"name": "one", "t_end_ms": t_end_ms},
        "supply": [{"name": "sup", "pressure_kpa": 80}],
        "vent": [{"name": "atm"}],
        "solenoid": [
            {
                "name": "sv",
                "supply": "sup",
                "vent": "atm",
                "outlet": "out",
                "flow": "poppet",
                "calibration": "A",
                "opening": 0.8,
                "on_ms": list(on_ms),
                "off_ms": list(off_ms),
            }
        ],
        "channel": [
            {"name": "ch", "from": "out", "length_um": 3000, "width_um": 100, "height_um": 100, "model": "lumped"}
        ],
        "actuator": [
            {"name": "v", "channel": "ch", "position_um": 3000, "preset": "physical", "membrane_law": "linear_fit"}
        ],
    }


@pytest.mark.parametrize(
    "change, message",
    [
        (("network", "accuracy", 0.7), "`network.accuracy` = 0.7 is outside the allowed range: 0 < accuracy < 0.5"),
        (("supply", "pressure_kpa", -1), "`supply[0].pressure_kpa` = -1 is outside the allowed range: > 0"),
        (("channel", "width_um", 0), "`channel[0].width_um` = 0 is outside the allowed range: > 0"),
        (("solenoid", "colour", "red"), "`solenoid[0].colour` is not a known key"),
        (("actuator", "channel", "nowhere"), "`channel` = 'nowhere' is not a [[channel]]"),
        (("actuator", "position_um", 9000), "`position_um` = 9000 is outside the allowed range 0 … 3000"),
        (("solenoid", "frequency_hz", 5), "give exactly one schedule"),
    ],
)
def test_validation_errors_name_the_key(change, message):
    data = _one_actuator(t_end_ms=10)
    sec, key, value = change
    (data[sec] if sec == "network" else data[sec][0])[key] = value
    with pytest.raises(NetworkError) as exc:
        network_from_mapping(data, options=NOCACHE).simulate()
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_template_lists_every_key_and_parses():
    from coupling.commands.network.spec import SECTIONS

    text = template_text()
    tomllib.loads(text)
    for sec, keys in SECTIONS.items():
        for k in keys:
            assert f"\n{k.toml} = " in text, (sec, k.toml)
