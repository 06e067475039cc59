"""`pneumact chip`: net_valve_test.json end to end (its valve design's FEM at level 0), the files and
their columns, the farthest valve closing last, the FEM cache on a second run, and bad input as one
line with exit status 1."""

from __future__ import annotations

import csv
import json
import tomllib

import pytest
from _paths import ROOT

from coupling.commands import main
from coupling.commands.chip.outputs import PORT_COLUMNS, VALVE_COLUMNS

CHIPS = ROOT / "tests" / "data" / "chips"

#: A cheap valve FEM: the coarsest mesh, a 20 µm membrane over a 10 µm deep channel.
QUICK = "[membrane]\nthickness_um = 20\n[liquid]\ndepth_um = 10\n[actuator]\nlevel = 0\n"


def rows(path) -> list[dict]:
    with open(path, encoding="utf-8") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def header(path) -> list[str]:
    with open(path, encoding="utf-8") as fh:
        return next(csv.reader(line for line in fh if not line.startswith("#")))


@pytest.mark.slow
def test_net_valve_test_end_to_end(tmp_path, capsys):
    config = tmp_path / "chip.toml"
    config.write_text(QUICK, encoding="utf-8")
    out, cache = tmp_path / "out", tmp_path / "cache"
    args = ["chip", str(CHIPS / "net_valve_test.json"), "--config", str(config), "--cache", str(cache), "-q"]
    assert main([*args, "--out", str(out)]) == 0

    written = {p.name for p in out.iterdir()}
    assert written == {"valves.csv", "ports.csv", "chip_timing.png", "summary.md", "network.toml", "designs"}
    assert {p.name for p in tmp_path.iterdir()} == {"chip.toml", "out", "cache"}  # nothing elsewhere
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]  # no temporaries left

    doc = json.loads((CHIPS / "net_valve_test.json").read_text(encoding="utf-8"))
    valve_ids = {v["componentid"] for v in doc["valves"]}
    assert header(out / "valves.csv") == list(VALVE_COLUMNS)
    valves = rows(out / "valves.csv")
    assert {r["valve"] for r in valves} == valve_ids
    assert all(r["closes"] == "true" and r["type"] == "NORMALLY_OPEN" for r in valves)
    # NET branching: the farthest valve on the net closes (and reopens) last
    by_path = sorted(valves, key=lambda r: float(r["control_path [mm]"]))
    t_close = [float(r["t_close [ms]"]) for r in by_path]
    t_open = [float(r["t_open [ms]"]) for r in by_path]
    assert t_close == sorted(t_close) and t_close[-1] > t_close[0]
    assert t_open == sorted(t_open) and t_open[-1] > t_open[0]
    assert all(float(r["P_close [kPa]"]) > 0 for r in valves)

    assert header(out / "ports.csv") == list(PORT_COLUMNS)
    ports = {r["control_port"]: r for r in rows(out / "ports.csv")}
    control_layers = {layer["id"] for layer in doc["layers"] if layer["type"] == "CONTROL"}
    assert set(ports) == {
        c["id"] for c in doc["components"] if c["entity"] == "PORT" and set(c["layers"]) & control_layers
    }
    fed = [p for p in ports.values() if p["valves"]]
    assert len(fed) == 1 and set(fed[0]["valves"].split()) == valve_ids
    last = by_path[-1]
    cycle_s = (float(last["t_close [ms]"]) + float(last["t_open [ms]"])) / 1e3
    assert float(fed[0]["f_max [Hz]"]) == pytest.approx(1 / cycle_s, rel=1e-5)
    assert float(fed[0]["path [mm]"]) == pytest.approx(float(last["control_path [mm]"]))

    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "8 valves timed, 1 distinct valve design (by" in summary and "cache" not in summary
    assert f"Slowest valve: `{last['valve']}`" in summary and "m2" in summary
    network = tomllib.loads((out / "network.toml").read_text(encoding="utf-8"))
    assert {a["name"] for a in network["actuator"]} == valve_ids

    # a second run reads the valve curve from the cache (its report says so) and gives the same
    # table and a byte-identical summary.md
    again = tmp_path / "out" / "again"
    capsys.readouterr()
    assert main([*args[:-1], "--out", str(again), "--no-figures"]) == 0
    assert "1 FEM curve: 1 read from the cache, 0 solved" in capsys.readouterr().out
    assert (again / "summary.md").read_bytes() == (out / "summary.md").read_bytes()
    assert rows(again / "valves.csv") == valves
    assert not (again / "chip_timing.png").exists()

    # at a supply below the valve's closing pressure no valve closes: each row says so, no port has an f_max
    low = tmp_path / "low.toml"
    low.write_text(QUICK + "[supply]\npressure_kpa = 5\n", encoding="utf-8")
    weak = tmp_path / "out" / "weak"
    assert main([*args[:2], "--config", str(low), *args[4:], "--out", str(weak), "--no-figures"]) == 0
    valves = rows(weak / "valves.csv")
    assert all(r["closes"] == "false" and r["t_close [ms]"] == "" and "never closes" in r["note"] for r in valves)
    assert all(r["f_max [Hz]"] == "" for r in rows(weak / "ports.csv"))
    assert "Never closing at the supply (8)" in (weak / "summary.md").read_text(encoding="utf-8")


def test_template_is_a_valid_configuration(capsys, tmp_path):
    assert main(["chip", "--template"]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    assert data["membrane"]["thickness_um"] == "auto"


def _error(capsys, argv) -> str:
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("pneumact: error: ")
    return err


def test_bad_inputs_are_one_line_errors(tmp_path, capsys):
    out = tmp_path / "out"
    missing = tmp_path / "nope.json"
    assert str(missing) in _error(capsys, ["chip", str(missing), "--out", str(out)])

    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x",\n "layers": [}', encoding="utf-8")
    err = _error(capsys, ["chip", str(bad), "--out", str(out)])
    assert str(bad) in err and "line 2, column" in err

    doc = json.loads((CHIPS / "valve.json").read_text(encoding="utf-8"))
    for layer in doc["layers"]:
        layer["type"] = "FLOW"
    flat = tmp_path / "flat.json"
    flat.write_text(json.dumps(doc), encoding="utf-8")
    err = _error(capsys, ["chip", str(flat), "--out", str(out)])
    assert str(flat) in err and "CONTROL" in err

    doc = json.loads((CHIPS / "valve.json").read_text(encoding="utf-8"))
    doc["components"][0]["ports"][0]["label"] = 7
    odd = tmp_path / "odd.json"
    odd.write_text(json.dumps(doc), encoding="utf-8")
    assert "components[0].ports[0].label" in _error(capsys, ["chip", str(odd), "--out", str(out)])

    config = tmp_path / "chip.toml"
    config.write_text("[membrane]\nthickness_um = -3\n", encoding="utf-8")
    err = _error(capsys, ["chip", str(CHIPS / "valve.json"), "--config", str(config), "--out", str(out)])
    assert str(config) in err and "membrane.thickness_um" in err

    assert not out.exists()  # nothing is written for a chip that cannot be read


def test_no_chip_file_is_a_usage_error(capsys):
    assert main(["chip"]) == 2
    assert "give a ParchMint chip file" in capsys.readouterr().err


@pytest.mark.slow
def test_the_pump_chip_times_its_expanded_pump_valves(tmp_path):
    """pump.json's PUMP becomes its three membrane valves, each timed through its valve design's FEM
    (level 0; the default membrane, 0.15 × the 300 µm pad: a thin MLSI membrane, ~40 s)."""
    config = tmp_path / "chip.toml"
    config.write_text("[actuator]\nlevel = 0\n", encoding="utf-8")
    out = tmp_path / "out"
    args = ["chip", str(CHIPS / "pump.json"), "--config", str(config), "--out", str(out), "-q"]
    assert main([*args, "--cache", str(tmp_path / "cache")]) == 0
    doc = json.loads((CHIPS / "pump.json").read_text(encoding="utf-8"))
    part = next(c for c in doc["components"] if c["entity"] == "PUMP")
    feeds = {
        c["sinks"][0]["port"]: c["source"]["component"]
        for c in doc["connections"]
        if c["sinks"][0]["component"] == "pump"
    }
    valves = rows(out / "valves.csv")
    labels = [p["label"] for p in part["ports"] if p["layer"] == "CONTROL"]
    assert [r["valve"] for r in valves] == [f"pump.{k}" for k in labels]
    assert [r["control_port"] for r in valves] == [feeds[k] for k in labels]
    assert all(r["entity"] == "PUMP" and r["flow_connection"] == "pump:1-2" for r in valves)
    assert all(r["closes"] == "true" and float(r["P_close [kPa]"]) > 0 for r in valves)
    # the farther the port, the later its valve closes and reopens
    by_path = sorted(valves, key=lambda r: float(r["control_path [mm]"]))
    for col in ("t_close [ms]", "t_open [ms]"):
        times = [float(r[col]) for r in by_path]
        assert times == sorted(times) and times[0] > 0
    ports = {r["control_port"]: r for r in rows(out / "ports.csv")}
    assert {p: r["valves"] for p, r in ports.items()} == {feeds[k]: f"pump.{k}" for k in labels}
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "3 valves timed, 1 distinct valve design (by" in summary and "## Not modelled" not in summary
    assert "## Reading the chip" not in summary and "expanded into its 3 membrane valves" in summary
