"""Switching events and the highest frequency (coupling.commands.network.metrics): for one actuator the highest
frequency is half the inverse closing time."""

from coupling.commands.network import network_from_mapping
from coupling.options import RunOptions

NOCACHE = RunOptions(cache_dir=None)


def test_max_frequency_is_half_the_inverse_closing_time():
    """One line, duty 0.5, judged from rest on its first cycle, opening threshold trivially met
    (open_fraction 0.99): the last frequency whose half period still holds the closing time of
    a single step, f = 1/(2 t_close), to the bisection's 1 %."""
    from coupling.commands.network.metrics import max_frequency

    def mapping(schedule):
        return {
            "network": {"name": "f", "t_end_ms": 200, "open_fraction": 0.99},
            "supply": [{"name": "sup", "pressure_kpa": 80}],
            "vent": [{"name": "atm"}],
            "solenoid": [{"name": "sv", "supply": "sup", "vent": "atm", "outlet": "out", **schedule}],
            "tube": [{"name": "t", "from": "out", "to": "port", "length_mm": 300, "bore_mm": 0.5}],
            "channel": [{"name": "ch", "from": "port", "length_um": 5000, "width_um": 100, "height_um": 50}],
            "actuator": [{"name": "v", "channel": "ch", "position_um": 5000, "membrane_law": "linear_fit"}],
        }

    step = network_from_mapping(mapping({"on_ms": [0]}), options=NOCACHE).simulate()
    t_close = step.events[0]["t_close_s"]
    net = network_from_mapping(mapping({"frequency_hz": 1.0, "duty": 0.5}), options=NOCACHE)
    mf = max_frequency(net, cycles=1, warmup_cycles=0, rel_tol=0.01)
    assert mf["frequency_hz"] <= 1 / (2 * t_close) <= mf["upper_hz"] * 1.0001
