"""Network files (coupling.commands.network.spec): validation errors name the key; the template lists every key
and parses."""

import tomllib

import pytest

from coupling.commands.network import NetworkError, network_from_mapping, template_text
from coupling.options import RunOptions
from tests.coupling.commands.network._helpers import one_actuator

NOCACHE = RunOptions(cache_dir=None)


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
    data = one_actuator(t_end_ms=10)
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
