"""The control network of a ParchMint chip: every real chip of tests/data/chips builds a network file
that `load_network` accepts, with supplies, channels and actuators counted here from the raw JSON;
NET branching (channels add up to the routed path, the farthest valve has the longest control
path), footprints, normally closed valves, inverted ports and what is not modelled."""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path

import pytest

from coupling.commands.chip.config import CIRCLE_SIDE_PER_RADIUS, config_from_mapping
from coupling.commands.chip.network_of import DESIGN_FOLDER, ChipNetworkError, network_of
from coupling.commands.network import load_network
from coupling.commands.network.spec import parse_network
from coupling.files.parchmint import read_chip

CHIPS = Path(__file__).resolve().parents[3] / "data" / "chips"
REAL = sorted(CHIPS.glob("*.json"))

#: No FEM in these tests: free membranes (any membrane law) and fixed closing levels.
DRY = config_from_mapping({"liquid": {"kind": "none"}})
FIXED = config_from_mapping({"actuator": {"closing_pressure_kpa": 30, "opening_pressure_kpa": 20}})


def raw(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def dump(tmp_path: Path, doc: dict, name: str = "chip.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def control_layers(doc: dict) -> set[str]:
    return {layer["id"] for layer in doc["layers"] if layer["type"] == "CONTROL"}


def control_connections(doc: dict) -> list[dict]:
    return [c for c in doc["connections"] if c["layer"] in control_layers(doc)]


def polyline_length(points) -> float:
    pts = [tuple(p[-2:]) for p in points]
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


def union_length(segments) -> float:
    """Length of the union of axis-aligned segments [µm] (shared stretches once)."""
    lines: dict[tuple, list] = {}
    for (x0, y0), (x1, y1) in segments:
        if (x0, y0) == (x1, y1):
            continue
        assert x0 == x1 or y0 == y1, "the test chips route axis-aligned"
        key = ("h", y0) if y0 == y1 else ("v", x0)
        lo, hi = sorted((x0, x1) if y0 == y1 else (y0, y1))
        lines.setdefault(key, []).append((lo, hi))
    total = 0.0
    for intervals in lines.values():
        end = -math.inf
        for lo, hi in sorted(intervals):
            if hi > end:
                total += hi - max(lo, end)
                end = hi
    return total


def build(path: Path, config=DRY):
    return network_of(read_chip(path), config)


# ---------------------------------------------------------------------------------------------
# every real chip


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_a_real_chip_builds_a_network_file_that_loads(path, tmp_path):
    net = build(path)
    file = net.write(tmp_path)
    network = load_network(file, law_override="linear_fit")
    assert len(network.actuators) == len(net.valves)
    assert {a.name for a in network.actuators} == {v.actuator for v in net.valves}
    # the same text parses as TOML to the mapping the builder made
    written = {k: v for k, v in net.data.items() if v != []}  # an empty array of tables is not written
    assert tomllib.loads(file.read_text(encoding="utf-8")) == json.loads(json.dumps(written))
    for rel in net.designs:
        assert (tmp_path / rel).is_file() and rel.startswith(f"{DESIGN_FOLDER}/")


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_with_liquid_channels_every_key_and_design_is_valid(path, tmp_path):
    net = build(path, FIXED)
    file = net.write(tmp_path)
    spec = parse_network(tomllib.loads(file.read_text(encoding="utf-8")), source=str(file), base_dir=tmp_path)
    for act in spec["actuator"]:
        d = act["design_obj"]
        assert d.liquid.kind == "channel" and d.liquid.direction == "y"
        assert d.liquid.width_m <= d.membrane.length_m
    assert len(spec["actuator"]) == len(net.valves)


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_supplies_channels_and_actuators_match_counts_of_the_raw_json(path):
    doc = raw(path)
    net = build(path)
    ctrl = control_layers(doc)
    ports = [c["id"] for c in doc["components"] if c["entity"] == "PORT" and set(c["layers"]) & ctrl]
    assert [s["name"] for s in net.data["solenoid"]] == [f"sv_{p}" for p in ports]
    assert len(net.data["tube"]) == len(ports) and len(net.data["supply"]) == 1
    reached, reached_ports = set(), set()
    names = {c["name"] for c in net.data["channel"]}
    for c in control_connections(doc):
        ends = {c["source"]["component"], *(s["component"] for s in c["sinks"])}
        reached |= ends
        reached_ports |= {(t["component"], t.get("port")) for t in (c["source"], *c["sinks"])}
        if len(c["sinks"]) == 1:
            assert c["id"] in names  # one channel, named by the connection
        else:
            assert sum(n.split(".")[0] == c["id"] for n in names) >= len(c["sinks"])
    valves = [v["componentid"] for v in doc.get("valves", []) if v["componentid"] in reached]
    entities = {c["id"]: c["entity"] for c in doc["components"]}
    # a pump's membrane valves: one per CONTROL port a control connection reaches
    for c in doc["components"]:
        if c["entity"] in ("PUMP", "PUMP3D"):
            for p in c["ports"]:
                if p["layer"] == "CONTROL" and (c["id"], p["label"]) in reached_ports:
                    valves.append(f"{c['id']}.{p['label']}")
                    entities[f"{c['id']}.{p['label']}"] = c["entity"]
    assert sorted(v.valve for v in net.valves) == sorted(valves)
    assert len(net.data["actuator"]) == len(valves)
    for v in net.valves:
        assert v.entity == entities[v.valve]


def test_a_single_channel_is_its_routed_path_and_its_width(tmp_path):
    path = CHIPS / "valve.json"
    doc = raw(path)
    net = build(path)
    (c,) = control_connections(doc)
    (ch,) = net.data["channel"]
    segments = [tuple(tuple(p[-2:]) for p in s) for s in c["params"]["segments"]]
    assert ch["length_um"] == pytest.approx(union_length(segments))
    assert ch["width_um"] == c["params"]["channelWidth"]
    assert ch["height_um"] == 50.0  # [control] height_um default
    (act,) = net.data["actuator"]
    assert act["channel"] == ch["name"] and act["position_um"] == pytest.approx(ch["length_um"])


# ---------------------------------------------------------------------------------------------
# NET branching


@pytest.mark.parametrize("name", ["net_valve_test.json", "grid_04.json"])
def test_a_net_branches_and_its_channels_add_up_to_the_routed_path(name):
    path = CHIPS / name
    doc = raw(path)
    net = build(path)
    chip_nets = [c for c in control_connections(doc) if len(c["sinks"]) > 1]
    assert chip_nets
    by_valve = {v.valve: v for v in net.valves}
    for c in chip_nets:
        pieces = [ch for ch in net.data["channel"] if ch["name"].split(".")[0] == c["id"]]
        assert len(pieces) >= len(c["sinks"])
        segments = [
            (tuple(a[-2:]), tuple(b[-2:])) for p in c["paths"] for a, b in zip(p["wayPoints"], p["wayPoints"][1:])
        ]
        assert sum(ch["length_um"] for ch in pieces) == pytest.approx(union_length(segments), rel=1e-9)
        # every sink's control path is its own routed path
        for p in c["paths"]:
            assert by_valve[p["sink"]["component"]].control_path_m * 1e6 == pytest.approx(
                polyline_length(p["wayPoints"]), rel=1e-9
            )
            assert by_valve[p["sink"]["component"]].control_port == c["source"]["component"]


def test_the_farthest_valve_on_a_net_gets_the_longest_control_path():
    path = CHIPS / "net_valve_test.json"
    doc = raw(path)
    (nt,) = [c for c in control_connections(doc) if len(c["sinks"]) == 8]
    far = max(nt["paths"], key=lambda p: polyline_length(p["wayPoints"]))["sink"]["component"]
    net = build(path)
    on_net = [v for v in net.valves if v.control_port == nt["source"]["component"]]
    assert len(on_net) == 8
    assert max(on_net, key=lambda v: v.control_path_m).valve == far == "v16"


def test_branches_part_where_the_paths_part(tmp_path):
    """Two sinks on a T: a trunk to the junction and one branch each (not two parallel channels)."""
    doc = raw(CHIPS / "valve.json")
    v2 = copy.deepcopy(next(c for c in doc["components"] if c["id"] == "v1"))
    v2["id"] = v2["name"] = "v2"
    doc["components"].append(v2)
    ctrl = next(c for c in doc["connections"] if c["layer"] in control_layers(doc))
    src = ctrl["source"]
    ctrl["sinks"] = [{"component": "v1", "port": "1"}, {"component": "v2", "port": "1"}]
    ctrl["paths"] = [
        {"source": src, "sink": ctrl["sinks"][0], "wayPoints": [[0, 0], [0, 1000], [3000, 1000]]},
        {"source": src, "sink": ctrl["sinks"][1], "wayPoints": [[0, 0], [0, 1000], [-2000, 1000], [-2000, 1500]]},
    ]
    flow = next(c for c in doc["connections"] if c["layer"] not in control_layers(doc))
    doc["valves"].append({"componentid": "v2", "connectionid": flow["id"], "type": "NORMALLY_OPEN"})
    net = network_of(read_chip(dump(tmp_path, doc)), DRY)
    lengths = sorted(ch["length_um"] for ch in net.data["channel"])
    assert lengths == pytest.approx([1000, 2500, 3000])
    trunk = next(ch for ch in net.data["channel"] if ch["length_um"] == pytest.approx(1000))
    assert sum(ch["from"] == trunk["to"] for ch in net.data["channel"]) == 2  # the junction
    paths = {v.valve: v.control_path_m * 1e6 for v in net.valves}
    assert paths == pytest.approx({"v1": 4000, "v2": 3500})
    load_network(net.write(tmp_path / "net"), law_override="linear_fit")


def test_a_net_without_paths_per_sink_is_one_channel_with_its_sinks_at_the_end(tmp_path):
    path = CHIPS / "net_valve_test.json"
    doc = raw(path)
    (nt,) = [c for c in control_connections(doc) if len(c["sinks"]) == 8]
    del nt["paths"]
    net = network_of(read_chip(dump(tmp_path, doc)), DRY)
    assert any(f"`{nt['id']}`: no path per sink" in w for w in net.warnings)
    pieces = [ch for ch in net.data["channel"] if ch["name"].split(".")[0] == nt["id"]]
    segments = [tuple(tuple(p[-2:]) for p in s) for s in nt["params"]["segments"]]
    assert sum(ch["length_um"] for ch in pieces) == pytest.approx(union_length(segments))
    on_net = [v for v in net.valves if v.control_port == nt["source"]["component"]]
    assert {round(v.control_path_m * 1e6, 6) for v in on_net} == {round(union_length(segments), 6)}
    load_network(net.write(tmp_path / "net"), law_override="linear_fit")


# ---------------------------------------------------------------------------------------------
# valves


def test_valve_designs_are_distinct_by_membrane_and_liquid_channel():
    net = build(CHIPS / "grid_04.json", FIXED)
    assert net.distinct_designs == 1 and len(net.valves) == 24
    (d,) = net.designs.values()
    assert (d.membrane.length_m, d.membrane.width_m) == pytest.approx((300e-6, 100e-6))
    assert d.chamber.length_m * d.chamber.width_m == pytest.approx(300e-6 * 100e-6)
    text = net.summary_text()
    assert "24 valves (" in text and "1 distinct valve design (by" in text and "; 24 valves" in text


@pytest.mark.parametrize("circle_as", sorted(CIRCLE_SIDE_PER_RADIUS))
def test_a_circular_valve_is_a_square_of_the_chosen_equivalence(circle_as):
    path = CHIPS / "mux_08_in.json"
    doc = raw(path)
    radius = next(c["params"]["valveRadius"] for c in doc["components"] if c["entity"] == "VALVE3D")
    net = build(path, config_from_mapping({"membrane": {"circle_as": circle_as}}))
    side = {"equal_deflection": (64 * 0.00126) ** -0.25, "equal_area": math.sqrt(math.pi)}[circle_as] * radius
    for v in net.valves:
        assert v.length_m * 1e6 == pytest.approx(side) and v.width_m == v.length_m
        words = {
            "equal_deflection": "the square of the same centre deflection",
            "equal_area": "the square of the same area",
        }
        assert v.note == f"circle r = {radius:g} µm as {words[circle_as]}"


def test_a_valve_without_footprint_params_takes_its_spans_or_is_an_error(tmp_path):
    doc = raw(CHIPS / "valve.json")
    comp = next(c for c in doc["components"] if c["id"] == "v1")
    del comp["params"]["width"], comp["params"]["length"]
    net = network_of(read_chip(dump(tmp_path, doc)), DRY)
    (v,) = net.valves
    assert (v.length_m, v.width_m) == pytest.approx((comp["y-span"] * 1e-6, comp["x-span"] * 1e-6))
    assert "x-span × y-span" in v.note
    del comp["x-span"], comp["y-span"]
    with pytest.raises(ChipNetworkError) as err:
        network_of(read_chip(dump(tmp_path, doc)), DRY)
    msg = str(err.value)
    assert "chip.json" in msg and "`v1`" in msg and "width and length" in msg and "\n" not in msg


def test_a_liquid_channel_wider_than_the_membrane_is_an_error_naming_the_valve(tmp_path):
    doc = raw(CHIPS / "valve.json")
    flow = next(c for c in doc["connections"] if c["id"] == doc["valves"][0]["connectionid"])
    flow["params"]["channelWidth"] = 6000  # the membrane is 4920 µm across it
    with pytest.raises(ChipNetworkError, match=r"valve `v1` .*closing `c1`: .*liquid"):
        network_of(read_chip(dump(tmp_path, doc)), FIXED)


def test_normally_closed_valves_from_the_map_and_from_the_config(tmp_path):
    doc = raw(CHIPS / "valve.json")
    doc["valves"][0]["type"] = "NORMALLY_CLOSED"
    chip = read_chip(dump(tmp_path, doc))
    (v,) = network_of(chip, DRY).valves
    assert not v.normally_open and "normally closed" in v.note
    net = network_of(
        chip, config_from_mapping({"liquid": {"kind": "none"}, "valve": {"v1": {"normally_closed": False}}})
    )
    assert net.valves[0].normally_open and net.valves[0].note == ""
    open_chip = read_chip(CHIPS / "valve.json")
    net = network_of(open_chip, config_from_mapping({"valve": {"v1": {"normally_closed": True}}}))
    assert not net.valves[0].normally_open
    assert "normally closed" in net.toml_text()  # said beside its actuator in the file
    assert "1 normally closed" in net.summary_text()


def test_an_inverted_port_swaps_its_commands_and_a_port_its_tubing(tmp_path):
    cfg = config_from_mapping(
        {"port": {"cp4": {"inverted": True, "tubing_length_mm": 250}}, "liquid": {"kind": "none"}}
    )
    net = build(CHIPS / "net_valve_test.json", cfg)
    sv = {s["name"]: s for s in net.data["solenoid"]}
    assert (sv["sv_cp4"]["on_ms"], sv["sv_cp4"]["off_ms"]) == ([150.0], [])
    assert (sv["sv_cp1"]["on_ms"], sv["sv_cp1"]["off_ms"]) == ([0.0], [150.0])
    tubes = {t["name"]: t["length_mm"] for t in net.data["tube"]}
    assert tubes["tube_cp4"] == pytest.approx(250) and tubes["tube_cp1"] == pytest.approx(1000)
    load_network(net.write(tmp_path), law_override="linear_fit")


# ---------------------------------------------------------------------------------------------
# what is not modelled


def test_composites_not_expanded_and_unknown_entities_are_listed_as_not_modelled(tmp_path):
    doc = raw(CHIPS / "pump.json")
    next(c for c in doc["components"] if c["id"] == "pump")["params"].pop("width")
    net = network_of(read_chip(dump(tmp_path, doc, "pump.json")), DRY)
    assert [(u.component, u.entity) for u in net.unmodelled] == [("pump", "PUMP")]
    assert "composite" in net.unmodelled[0].reason and "pump (PUMP)" in net.summary_text()
    assert "its params give no width" in net.unmodelled[0].reason and net.valves == ()
    doc = raw(CHIPS / "valve.json")
    extra = copy.deepcopy(doc["components"][0])
    extra.update(id="w1", name="w1", entity="WARP DRIVE")
    doc["components"].append(extra)
    net = network_of(read_chip(dump(tmp_path, doc)), DRY)
    assert [(u.component, u.reason) for u in net.unmodelled] == [("w1", "an entity pneumact does not know")]


def test_the_mux_composite_of_net_valve_test_keeps_its_control_lines_apart():
    net = build(CHIPS / "net_valve_test.json")
    assert [u.component for u in net.unmodelled] == ["m2"]
    ends = [ch["to"] for ch in net.data["channel"] if ch["name"] in ("cm1", "cm2")]
    assert ends == ["", ""]  # blocked at the composite, not joined through it


def test_a_valve_no_control_connection_reaches_is_not_modelled(tmp_path):
    doc = raw(CHIPS / "valve.json")
    doc["connections"] = [c for c in doc["connections"] if c["layer"] not in control_layers(doc)]
    net = network_of(read_chip(dump(tmp_path, doc)), DRY)
    assert net.valves == () and [(u.component, u.reason) for u in net.unmodelled] == [
        ("v1", "a valve no control connection reaches")
    ]


# ---------------------------------------------------------------------------------------------
# solved


@pytest.mark.slow
def test_on_the_solved_net_the_farthest_valve_closes_last(tmp_path):
    """net_valve_test's eight valves on one control net, their closing from the valve design's FEM
    with contact (level 0, a 20 µm membrane over a 10 µm deep channel: about 10 s)."""
    from coupling.options import RunOptions

    cfg = config_from_mapping({"actuator": {"level": 0}, "membrane": {"thickness_um": 20}, "liquid": {"depth_um": 10}})
    net = build(CHIPS / "net_valve_test.json", cfg)
    network = load_network(net.write(tmp_path / "net"), options=RunOptions(cache_dir=tmp_path / "cache"))
    events = network.simulate().events
    path = {v.actuator: v.control_path_m for v in net.valves}
    close = {e["actuator"]: e for e in events if e["direction"] == "close"}
    reopen = {e["actuator"]: e for e in events if e["direction"] == "open"}
    assert set(close) == set(path) and len(path) == 8
    assert all(e["t_close_s"] is not None and "hydraulic closing" in e["note"] for e in close.values())
    by_path = sorted(path, key=path.get)
    assert by_path[-1] == "v16"
    t_close = [close[a]["t_close_s"] for a in by_path]
    t_open = [reopen[a]["t_open_s"] for a in by_path]
    assert t_close == sorted(t_close) and t_close[-1] > t_close[0]
    assert t_open == sorted(t_open) and t_open[-1] > t_open[0]


def test_a_flow_connection_without_width_is_an_error_and_unknown_config_items_are_warned(tmp_path):
    doc = raw(CHIPS / "valve.json")
    cfg = config_from_mapping(
        {"liquid": {"kind": "none"}, "valve": {"v7": {"normally_closed": True}}, "port": {"nope": {"inverted": True}}},
        source="chip.toml",
    )
    net = network_of(read_chip(CHIPS / "valve.json"), cfg)
    assert "chip.toml: [valve.v7] names no valve of the chip; ignored" in net.warnings
    assert "chip.toml: [port.nope] names no port of the chip; ignored" in net.warnings
    flow = next(c for c in doc["connections"] if c["id"] == doc["valves"][0]["connectionid"])
    del flow["params"]["channelWidth"]
    with pytest.raises(
        ChipNetworkError, match=r"chip.json: valve `v1` closes connection `c1`, which gives no channelWidth"
    ):
        network_of(read_chip(dump(tmp_path, doc)), DRY)


def test_ids_with_spaces_and_slashes_become_valid_network_names(tmp_path):
    doc = raw(CHIPS / "grid_04.json")
    for c in doc["connections"]:
        c["id"] = f"net /{c['id']}"
    for v in doc["valves"]:
        v["connectionid"] = f"net /{v['connectionid']}"
    net = network_of(read_chip(dump(tmp_path, doc)), DRY)
    network = load_network(net.write(tmp_path / "net"), law_override="linear_fit")
    assert len(network.actuators) == 24
    assert all(" " not in ch["name"] and "/" not in ch["to"] for ch in net.data["channel"])


# ---------------------------------------------------------------------------------------------
# a composite's membrane valves


def pump_part() -> dict:
    doc = raw(CHIPS / "pump.json")
    return doc, next(c for c in doc["components"] if c["entity"] == "PUMP")


def test_the_pump_becomes_one_actuator_per_control_port_on_its_channel():
    doc, part = pump_part()
    net = network_of(read_chip(CHIPS / "pump.json"), config_from_mapping({}))
    # the chip's control connections to the pump, counted from the raw JSON: port label -> (connection, chip port)
    feeds = {
        c["sinks"][0]["port"]: (c["id"], c["source"]["component"])
        for c in doc["connections"]
        if c["sinks"][0]["component"] == part["id"]
    }
    labels = [p["label"] for p in part["ports"] if p["layer"] == "CONTROL"]
    assert net.unmodelled == () and [v.valve for v in net.valves] == [f"{part['id']}.{k}" for k in labels]
    acts = {a["name"]: a for a in net.data["actuator"]}
    channels = {c["name"]: c for c in net.data["channel"]}
    for v, label in zip(net.valves, labels):
        connection, port = feeds[label]
        assert v.entity == "PUMP" and v.control_port == port and v.normally_open
        assert acts[v.actuator]["channel"] == connection
        assert acts[v.actuator]["position_um"] == pytest.approx(channels[connection]["length_um"])
        assert v.control_path_m == pytest.approx(channels[connection]["length_um"] * 1e-6)
        assert (v.length_m, v.width_m) == pytest.approx(
            (
                max(part["params"]["width"], part["params"]["length"]) * 1e-6,
                min(part["params"]["width"], part["params"]["length"]) * 1e-6,
            )
        )
        assert v.liquid_width_m == pytest.approx(part["params"]["flowChannelWidth"] * 1e-6)
        assert v.flow_connection == f"{part['id']}:1-2" and "PUMP `pump`" in v.note
    # one pad size: one valve design
    assert net.distinct_designs == 1


def test_a_pump_valve_takes_its_per_valve_settings():
    cfg = config_from_mapping({"liquid": {"kind": "none"}, "valve": {"pump.4": {"normally_closed": True}}})
    net = network_of(read_chip(CHIPS / "pump.json"), cfg)
    assert [v.normally_open for v in net.valves] == [True, False, True]
    assert not any("names no valve" in w for w in net.warnings)
