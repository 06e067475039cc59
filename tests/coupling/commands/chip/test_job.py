"""The chip job's rows, from valve timings made here (no FEM, no solve): each port's path and f_max
from its slowest valve, no f_max when a valve of the port does not close or reopen, late valves
against the chip's median; and the real pump chip's expanded PUMP valves solved (no FEM), each
timed, in valves.csv, ports.csv and the figure."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from coupling.commands.chip.config import config_from_mapping
from coupling.commands.chip.job import LATE_FACTOR, ChipRun, ValveTiming, _late, _port_rows, _valve_rows
from coupling.commands.chip.network_of import ValveRecord, network_of
from coupling.commands.chip.outputs import fem_report, summary_text, write_chip_outputs
from coupling.commands.network import load_network
from coupling.commands.network.job import run_network
from coupling.files.parchmint import read_chip
from coupling.files.tables import read_csv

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


def test_the_pump_valves_are_timed_and_drawn(tmp_path):
    chip = read_chip(CHIPS / "pump.json")
    dry = config_from_mapping({"liquid": {"kind": "none"}})  # free membranes, a linear law: no FEM
    built = network_of(chip, dry)
    net = load_network(built.write(tmp_path), law_override="linear_fit")
    result, _, _ = run_network(net, None, figures=False, studies=False)
    valves = _valve_rows(built, net, result)
    assert [r.record.valve for r in valves] == ["pump.3", "pump.4", "pump.5"]
    assert all(r.closes and r.t_close_s > 0 and r.t_open_s > 0 for r in valves)
    # the longer the control channel, the later the valve closes
    by_path = sorted(valves, key=lambda r: r.record.control_path_m)
    assert [r.t_close_s for r in by_path] == sorted(r.t_close_s for r in by_path)
    run = ChipRun(chip, built, dry, valves, _port_rows(chip, valves), 1, 0, 0.0, 0.0, dict(result.stats))
    paths = write_chip_outputs(run, tmp_path / "out")
    table = read_csv(paths["valves.csv"])
    assert table["valve"][1] == ["pump.3", "pump.4", "pump.5"]
    assert table["flow_connection"][1] == ["pump:1-2"] * 3
    assert (tmp_path / "out" / "chip_timing.png").is_file()
    ports = read_csv(paths["ports.csv"])
    assert ports["valves"][1] == ["pump.3", "pump.4", "pump.5"]

    # summary.md: counts in the singular where one, the PUMP's expansion read as information (no
    # warning), no cache figures (a cached run writes the same file); those are in fem_report
    summary = paths["summary.md"].read_text(encoding="utf-8")
    assert (
        "3 valves timed, 1 distinct valve design (by membrane footprint and liquid channel), one FEM curve each"
        in summary
    )
    assert "FEM solve" not in summary and "cache" not in summary and "## Reading the chip" not in summary
    (note,) = chip.notes
    assert f"## Read from the chip\n\n- {note}\n" in summary and "expanded into its 3 membrane valves" in note
    assert summary_text(replace(run, fem_cached=1)) == summary
    assert fem_report(run) == "1 FEM curve: 0 read from the cache, 1 solved"
    assert fem_report(replace(run, fem_keys=2, fem_cached=2)) == "2 FEM curves: 2 read from the cache, 0 solved"
