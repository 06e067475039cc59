"""Network specifications for the tests of `pneumact network` (coupling.commands.network)."""


def one_actuator(on_ms=(0.0,), off_ms=(), t_end_ms=0.0):
    """The mapping of a network with one solenoid feeding one actuator through one lumped channel,
    switched on at `on_ms` and off at `off_ms` (ms)."""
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
