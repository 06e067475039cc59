"""The chip job's rows, from valve timings made here (no FEM, no solve): each port's path and f_max
from its slowest valve, no f_max when a valve of the port does not close or reopen, late valves
against the chip's median."""

from __future__ import annotations

from pathlib import Path

import pytest

from coupling.commands.chip.job import LATE_FACTOR, ValveTiming, _late, _port_rows
from coupling.commands.chip.network_of import ValveRecord
from coupling.files.parchmint import read_chip

CHIPS = Path(__file__).resolve().parents[3] / "data" / "chips"


def timing(valve: str, port: str | None, path_m: float, t_close: float | None, t_open: float | None) -> ValveTiming:
    rec = ValveRecord(valve, "VALVE", valve, port, "c", True, "d", 200e-6, 100e-6, 100e-6, path_m)
    return ValveTiming(rec, 30e3, "fixed", t_close, t_open, t_close is not None, "")


def test_a_port_takes_its_slowest_valve_for_f_max_and_its_longest_path():
    chip = read_chip(CHIPS / "net_valve_test.json")
    port = chip.control_ports[0]
    rows = [timing("a", port, 5e-3, 0.010, 0.020), timing("b", port, 9e-3, 0.012, 0.025), timing("c", None, 1, 1, 1)]
    out = {p.port: p for p in _port_rows(chip, rows)}
    assert set(out) == set(chip.control_ports)
    assert out[port].valves == ("a", "b") and out[port].slowest == "b"
    assert out[port].path_m == pytest.approx(9e-3)
    assert out[port].f_max_hz == pytest.approx(1 / 0.037)
    others = [p for name, p in out.items() if name != port]
    assert all(p.valves == () and p.f_max_hz is None and p.path_m is None for p in others)


@pytest.mark.parametrize("t_close, t_open", [(None, None), (0.012, None)])
def test_a_port_with_a_valve_that_does_not_close_or_reopen_has_no_f_max(t_close, t_open):
    chip = read_chip(CHIPS / "net_valve_test.json")
    port = chip.control_ports[0]
    rows = [timing("a", port, 5e-3, 0.010, 0.020), timing("b", port, 9e-3, t_close, t_open)]
    (mine,) = [p for p in _port_rows(chip, rows) if p.port == port]
    assert mine.f_max_hz is None and mine.slowest == "a"


def test_late_valves_close_later_than_the_factor_times_the_median():
    rows = [timing(k, "p", 0, t, 0.01) for k, t in (("a", 0.010), ("b", 0.011), ("c", 0.012), ("d", 0.02))]
    rows.append(timing("never", "p", 0, None, None))
    median = 0.5 * (0.011 + 0.012)
    assert _late(rows) == tuple(r.record.valve for r in rows if (r.t_close_s or 0) > LATE_FACTOR * median)
    assert _late(rows) == ("d",)
    assert _late(rows[:1]) == ()
