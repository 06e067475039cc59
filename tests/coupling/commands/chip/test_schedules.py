"""Chip schedules without a solve: the peristaltic macro gives its phase order on the pump's ports, a
step table (``t`` or ``dt``) switches the solenoids of the ports it names and leaves the others on
the default schedule, and a bad table or pump is one error naming the file, line and column (or the
config item)."""

from __future__ import annotations

from pathlib import Path

import pytest

from coupling.commands import main
from coupling.commands.chip.config import config_from_mapping
from coupling.commands.chip.job import _scheduled
from coupling.commands.chip.network_of import network_of
from coupling.commands.chip.schedules import PERISTALTIC, ChipScheduleError, _solenoid_of, read_step_table
from coupling.files.parchmint import read_chip
from coupling.files.tables import TableError

CHIPS = Path(__file__).resolve().parents[3] / "data" / "chips"


def state_at(solenoid: dict, t_ms: float) -> bool:
    """The solenoid's commanded state at ``t_ms`` from its on/off lists (off before the first)."""
    changes = sorted([(t, True) for t in solenoid["on_ms"]] + [(t, False) for t in solenoid["off_ms"]])
    state = False
    for t, s in changes:
        if t <= t_ms:
            state = s
    return state


def scheduled(chip_name: str, config: dict, table: Path | None = None):
    chip = read_chip(CHIPS / f"{chip_name}.json")
    cfg = config_from_mapping(config, source="chip.toml")
    return chip, _scheduled(network_of(chip, cfg), chip, cfg, table)


def table(tmp_path, text: str) -> Path:
    path = tmp_path / "steps.csv"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_peristaltic_macro_switches_the_pump_ports_in_phase_order():
    ports = ["cp1", "cp2", "cp3"]
    _, net = scheduled("pump", {"schedule": {"pumps": [{"ports": ports, "period_ms": 60}]}})
    solenoids = [_solenoid_of(net, p) for p in ports]
    for cycle in range(2):
        seen = ["".join("1" if state_at(s, cycle * 60 + (j + 0.5) * 10) else "0" for s in solenoids) for j in range(6)]
        assert seen == list(PERISTALTIC)


def test_the_macro_takes_its_own_phases_and_leaves_the_other_ports_on_the_default():
    pumps = [{"ports": ["cp2", "cp1"], "period_ms": 20, "phases": ["10", "01"]}]
    _, net = scheduled("pump", {"schedule": {"pumps": pumps}})
    cp2, cp1, cp3 = (_solenoid_of(net, p) for p in ("cp2", "cp1", "cp3"))
    assert [state_at(cp2, t) for t in (5, 15, 25)] == [True, False, True]
    assert [state_at(cp1, t) for t in (5, 15, 25)] == [False, True, False]
    assert cp3["on_ms"] == [0.0] and cp3["off_ms"] == [150.0]  # the default: on at 0, off at off_ms


@pytest.mark.parametrize(
    "text",
    [
        "t [ms],cp1,cp4\n0,0,1\n40,1,1\n190,0,0\n",
        "dt [ms],cp1,cp4\n40,0,1\n150,1,1\n10,0,0\n",
    ],
)
def test_a_step_table_switches_the_ports_it_names(tmp_path, text):
    _, net = scheduled("net_valve_test", {}, table(tmp_path, text))
    cp1, cp4, cp2 = (_solenoid_of(net, p) for p in ("cp1", "cp4", "cp2"))
    assert (cp1["on_ms"], cp1["off_ms"]) == ([40.0], [190.0])
    assert (cp4["on_ms"], cp4["off_ms"]) == ([0.0], [190.0])
    assert (cp2["on_ms"], cp2["off_ms"]) == ([0.0], [150.0])  # not in the table: the default


@pytest.mark.parametrize(
    "text, message",
    [
        ("time [ms],cp1\n0,1\n", r"steps.csv: line 1: column `time \[ms\]`: the first column must be `t \[ms\]`"),
        ("t [kPa],cp1\n0,1\n", r"steps.csv: line 1: column `t \[kPa\]`: unit `kPa` is not one for a time"),
        ("t [ms],cp9\n0,1\n", r"steps.csv: line 1: column `cp9`: not a control port of the chip; its ports: cp1"),
        ("t [ms],cp1\n0,1\n# a comment\n10,2\n", r"steps.csv: line 4: column `cp1`: `2` is not 0 or 1"),
        ("t [ms],cp1\n0,1\n10,0\n10,1\n", r"steps.csv: line 4: column `t \[ms\]`: `10` is not after the row above"),
        ("dt [ms],cp1\n0,1\n", r"steps.csv: line 2: column `dt \[ms\]`: `0` is not > 0"),
        ("t [ms],cp1\n0,1\n300,0\n", r"steps.csv: line 3: column `t \[ms\]`: the row starts at 300 ms, at or after"),
        ("t [ms],cp1\n0,1,1\n", r"steps.csv: line 2: 3 cells, the header \(line 1\) has 2"),
        ("t [ms],cp1\n", r"steps.csv: no rows below the header"),
    ],
)
def test_a_bad_step_table_is_refused_where_it_is_wrong(tmp_path, text, message):
    with pytest.raises(TableError, match=message):
        read_step_table(table(tmp_path, text), ("cp1", "cp2", "cp4"), 0.3)


def test_a_bad_step_table_is_one_line_on_the_command_line(tmp_path, capsys):
    path = table(tmp_path, "t [ms],cp1\n0,yes\n")
    args = ["chip", str(CHIPS / "net_valve_test.json"), "--schedule", str(path), "--out", str(tmp_path / "out")]
    assert main([*args, "--cache", str(tmp_path / "cache"), "-q"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err == f"pneumact: error: {path}: line 2: column `cp1`: `yes` is not 0 or 1 (1 = pressurised)"


@pytest.mark.parametrize(
    "pumps, message",
    [
        (
            [{"ports": ["cp1", "cp9", "cp3"], "period_ms": 60}],
            r"`schedule.pumps\[0\].ports\[1\]` = 'cp9' is not a control",
        ),
        ([{"ports": ["cp1", "cp2", "cp3"], "period_ms": 0}], r"`schedule.pumps\[0\].period_ms` = 0 is outside"),
        ([{"ports": ["cp1", "cp2"], "period_ms": 60}], r"`schedule.pumps\[0\].phases` = None must be a list"),
        ([{"ports": ["cp1", "cp2"], "period_ms": 60, "phases": ["101"]}], r"one character per port \(2\)"),
        ([{"ports": ["cp1"], "period_ms": 60, "phases": ["1", "0"], "speed": 1}], r"pumps\[0\].speed` is not a known"),
        (
            [
                {"ports": ["cp1"], "period_ms": 60, "phases": ["1", "0"]},
                {"ports": ["cp1"], "period_ms": 9, "phases": ["1"]},
            ],
            r"`schedule.pumps\[1\].ports\[0\]` = 'cp1': a port follows one pump only",
        ),
    ],
)
def test_a_bad_pump_is_refused_naming_the_item(pumps, message):
    with pytest.raises(ChipScheduleError, match=r"^chip.toml: .*" + message):
        scheduled("pump", {"schedule": {"pumps": pumps}})


def test_a_port_in_a_pump_and_in_the_table_is_refused(tmp_path):
    pumps = [{"ports": ["cp1"], "period_ms": 60, "phases": ["1", "0"]}]
    with pytest.raises(ChipScheduleError, match=r"port `cp1` is both in the table and in a pump"):
        scheduled("pump", {"schedule": {"pumps": pumps}}, table(tmp_path, "t [ms],cp1\n0,1\n"))


def test_the_pumps_key_is_a_list():
    from coupling.commands.chip.config import ChipConfigError

    assert config_from_mapping({})["schedule"]["pumps"] == []
    with pytest.raises(ChipConfigError, match=r"^chip.toml: `schedule.pumps` = 3 is outside the allowed range: a list"):
        config_from_mapping({"schedule": {"pumps": 3}}, source="chip.toml")
