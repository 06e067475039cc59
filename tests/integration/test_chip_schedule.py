"""A step table drives the chip's ports: net_valve_test.json at level 0 (a 20 µm membrane that closes),
its valves' port switched on 40 ms later than by default closes them 40 ms later, with the same
closing and opening times from the command."""

from __future__ import annotations

import pytest
from _paths import ROOT

from coupling.commands.chip.config import config_from_mapping
from coupling.commands.chip.job import run_chip
from coupling.options import RunOptions

CHIPS = ROOT / "tests" / "data" / "chips"

QUICK = {"membrane": {"thickness_um": 20}, "liquid": {"depth_um": 10}, "actuator": {"level": 0}}


@pytest.mark.slow
def test_a_port_switched_later_closes_its_valves_later_by_that_delay(tmp_path):
    config = config_from_mapping(QUICK)
    options = RunOptions(cache_dir=tmp_path / "cache", figures=False)
    chip = CHIPS / "net_valve_test.json"
    default = run_chip(chip, config, tmp_path / "default", options=options, figures=False, serial=True)
    ports = {v.record.control_port for v in default.valves}
    assert len(ports) == 1 and all(v.closes for v in default.valves)
    port = ports.pop()
    steps = tmp_path / "steps.csv"
    steps.write_text(f"t [ms],{port}\n0,0\n40,1\n190,0\n", encoding="utf-8")
    later = run_chip(chip, config, tmp_path / "later", options=options, figures=False, serial=True, schedule=steps)
    assert later.fem_cached == later.fem_keys  # the valve design from the first run's cache
    before = {v.record.valve: v for v in default.valves}
    for v in later.valves:
        b = before[v.record.valve]
        assert v.closes and b.t_command_s == pytest.approx(0.0, abs=1e-12)
        assert v.t_command_s == pytest.approx(0.040, abs=1e-12)
        assert v.t_command_s + v.t_close_s == pytest.approx(b.t_command_s + b.t_close_s + 0.040, rel=1e-3)
        assert v.t_close_s == pytest.approx(b.t_close_s, rel=1e-3)
        assert v.t_open_s == pytest.approx(b.t_open_s, rel=1e-3)
