"""The ParchMint v1.2 reader on every real chip of tests/data/chips (counts checked against counts
made here from the raw JSON), the valve map in each place files in the wild put it, the port-label
fallback, composites, the schema's findings as warnings, and every bad input as a one-line
ChipError naming the file and the JSON path."""

from __future__ import annotations

import copy
import json
import logging
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from coupling.files.parchmint import Chip, ChipError, Terminal, read_chip

CHIPS = Path(__file__).resolve().parents[2] / "data" / "chips"
REAL = sorted(CHIPS.glob("*.json"))


def raw(name: str) -> dict:
    return json.loads((CHIPS / name).read_text(encoding="utf-8"))


def dump(tmp_path: Path, doc, name: str = "chip.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return path


def control_layers(doc: dict) -> set[str]:
    return {layer["id"] for layer in doc["layers"] if layer["type"] == "CONTROL"}


def test_the_real_chips_are_all_here():
    assert {p.name for p in REAL} == {
        "valve.json",
        "pump.json",
        "net_valve_test.json",
        "grid_04.json",
        "mux_08_in.json",
    }
    assert (CHIPS / "LICENSE").is_file() and (CHIPS / "LICENSE.pyparchmint").is_file()


# ---------------------------------------------------------------------------------------------
# real chips


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_a_real_chip_loads_with_the_counts_of_its_raw_json(path):
    doc = json.loads(path.read_text(encoding="utf-8"))
    chip = read_chip(path)
    assert isinstance(chip, Chip) and chip.source == str(path)
    assert [c.id for c in chip.components] == [c["id"] for c in doc["components"]]
    assert [c.id for c in chip.connections] == [c["id"] for c in doc["connections"]]
    assert [(v.component, v.connection, v.normally_open) for v in chip.valves] == [
        (v["componentid"], v["connectionid"], v["type"] == "NORMALLY_OPEN") for v in doc["valves"]
    ]
    ctl = control_layers(doc)
    inlets = [c["id"] for c in doc["components"] if c["entity"] == "PORT" and set(c["layers"]) & ctl]
    assert list(chip.control_ports) == inlets and inlets
    n_control = sum(1 for c in doc["components"] for p in c["ports"] if p["layer"] == "CONTROL")
    assert sum(len(c.control_ports) for c in chip.components) == n_control
    assert {layer.id: layer.kind for layer in chip.layers} == {layer["id"]: layer["type"] for layer in doc["layers"]}
    for conn, item in zip(chip.connections, doc["connections"]):
        assert conn.width_m == pytest.approx(item["params"]["channelWidth"] * 1e-6, rel=1e-12)
        assert conn.kind == ("CONTROL" if item["layer"] in ctl else "FLOW")
        per_path = [sum(math.dist(a, b) for a, b in zip(p["wayPoints"], p["wayPoints"][1:])) for p in item["paths"]]
        segments = sum(math.dist(a, b) for a, b in item["params"]["segments"])
        if len(item["sinks"]) == 1:
            assert conn.path_m == pytest.approx(segments * 1e-6, rel=1e-12)
        else:  # a net: its paths share the trunk, counted once
            assert max(per_path) * 1e-6 <= conn.path_m * (1 + 1e-12) and conn.path_m < sum(per_path) * 1e-6
    comp = {c["id"]: c for c in doc["components"]}
    for c in chip.components:
        assert c.x_span_m == pytest.approx(comp[c.id]["x-span"] * 1e-6, rel=1e-12)
        assert [p.label for p in c.ports] == [p["label"] for p in comp[c.id]["ports"]]
    # the real files follow the schema: no schema finding
    assert not [w for w in chip.warnings if "schema" in w]


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_a_connection_keeps_the_polylines_of_its_route_in_metres(path):
    doc = json.loads(path.read_text(encoding="utf-8"))
    for conn, item in zip(read_chip(path).connections, doc["connections"]):
        wanted = [seg for seg in item["params"]["segments"]] + [p["wayPoints"] for p in item["paths"]]
        assert [[list(q) for q in line] for line in conn.polylines_m] == [
            [[x / 1e6, y / 1e6] for x, y in line] for line in wanted
        ]
        longest = max(sum(math.dist(a, b) for a, b in zip(line, line[1:])) for line in conn.polylines_m)
        assert longest <= conn.path_m * (1 + 1e-12)


def test_a_route_given_by_start_waypoints_and_end_is_one_polyline(tmp_path):
    doc = raw("valve.json")
    item = doc["connections"][0]
    item.pop("paths", None)
    item["params"].pop("segments", None)
    item["params"].update(start=[0, 0], wayPoints=[[300, 0]], end=[300, 400])
    doc["connections"][1]["params"] = {"channelWidth": 100}
    doc["connections"][1].pop("paths", None)
    routed, bare = read_chip(dump(tmp_path, doc)).connections[:2]
    assert routed.polylines_m == (((0.0, 0.0), (300e-6, 0.0), (300e-6, 400e-6)),)
    assert routed.path_m == pytest.approx(700e-6, rel=1e-12)
    assert bare.polylines_m == () and bare.path_m is None


def test_a_valve_is_driven_by_the_control_port_at_the_far_end_of_its_control_channel():
    chip = read_chip(CHIPS / "net_valve_test.json")
    net = next(c for c in raw("net_valve_test.json")["connections"] if c["id"] == "nt1")
    driven = {s["component"] for s in net["sinks"]}
    assert {v.component: v.control_port for v in chip.valves} == {v: net["source"]["component"] for v in driven}
    mux = read_chip(CHIPS / "mux_08_in.json")  # `controlportid` given
    assert [v.control_port for v in mux.valves] == [v["controlportid"] for v in raw("mux_08_in.json")["valves"]]


# ---------------------------------------------------------------------------------------------
# the valve map in each place


def _without_valves(doc: dict) -> tuple[dict, dict, dict]:
    """The chip without its `valves` list, its valve map and type map (one valve made
    normally closed, so that the type is seen to be read)."""
    doc = copy.deepcopy(doc)
    valves = doc.pop("valves")
    valves[-1]["type"] = "NORMALLY_CLOSED"
    vmap = {v["componentid"]: v["connectionid"] for v in valves}
    tmap = {v["componentid"]: v["type"] for v in valves}
    return doc, vmap, tmap


def _triples(chip: Chip) -> set:
    return {(v.component, v.connection, v.normally_open) for v in chip.valves}


@pytest.mark.parametrize("place", ["valves", "valves-empty-and-params", "top-level-maps", "params-maps"])
def test_the_valve_map_is_read_from_every_place(tmp_path, place):
    doc, vmap, tmap = _without_valves(raw("grid_04.json"))
    expected = {(c, n, tmap[c] == "NORMALLY_OPEN") for c, n in vmap.items()}
    if place == "valves":
        doc["valves"] = [{"componentid": c, "connectionid": n, "type": tmap[c]} for c, n in vmap.items()]
    elif place == "valves-empty-and-params":
        doc["valves"] = []
        doc["params"].update(valveMap=vmap, valveTypeMap=tmap)
    elif place == "top-level-maps":
        doc.update(valveMap=vmap, valveTypeMap=tmap)
    else:
        doc["params"].update(valveMap=vmap, valveTypeMap=tmap)
    chip = read_chip(dump(tmp_path, doc))
    assert _triples(chip) == expected and len(chip.valves) == len(vmap)
    where = {"valves": "valves[0]", "top-level-maps": "valveMap.v1"}.get(place, "params.valveMap.v1")
    assert chip.valves[0].where == where
    required = [w for w in chip.warnings if "'valves' is a required property" in w]
    assert len(required) == (1 if place in ("top-level-maps", "params-maps") else 0)


def test_a_valve_map_without_type_map_is_normally_open_with_a_warning(tmp_path):
    doc, vmap, _ = _without_valves(raw("valve.json"))
    doc["params"]["valveMap"] = vmap  # the only valve, v1, was made normally closed in the type map left out
    chip = read_chip(dump(tmp_path, doc))
    assert [v.normally_open for v in chip.valves] == [True]
    assert "params.valveTypeMap.v1: missing; valve `v1` taken as NORMALLY_OPEN" in chip.warnings


def test_two_valve_maps_that_disagree_keep_the_first_with_a_warning(tmp_path):
    doc = raw("valve.json")
    doc["valveMap"] = {"v1": "cc1"}
    doc["valveTypeMap"] = {"v1": "NORMALLY_OPEN"}
    chip = read_chip(dump(tmp_path, doc))
    assert [(v.component, v.connection) for v in chip.valves] == [("v1", "c1")]
    assert any("closes `cc1` here but `c1` at valves[0]" in w for w in chip.warnings)


# ---------------------------------------------------------------------------------------------
# ports, layers, composites, entities


def test_an_undeclared_port_label_is_the_component_warned_once(tmp_path, caplog):
    doc = raw("net_valve_test.json")
    comp = {c["id"]: {p["label"] for p in c["ports"]} for c in doc["components"]}
    undeclared = {
        (t["component"], t["port"])
        for c in doc["connections"]
        for t in [c["source"], *c["sinks"]]
        if t["port"] not in comp[t["component"]]
    }
    assert undeclared  # the real file has them
    with caplog.at_level(logging.WARNING, logger="coupling.files.parchmint"):
        chip = read_chip(CHIPS / "net_valve_test.json")
    for conn, item in zip(chip.connections, doc["connections"]):
        for t, r in zip([conn.source, *conn.sinks], [item["source"], *item["sinks"]]):
            declared = r["port"] in comp[r["component"]]
            assert t == Terminal(r["component"], r["port"] if declared else None)
    listed = [w for w in chip.warnings if "declares no port" in w]
    assert len(listed) == len(undeclared)
    assert 'component `n1` declares no port "4" (first named at connections[0].sinks[0]; declared: 1)' in listed[0]
    logged = [r for r in caplog.records if "not declared" in r.getMessage()]
    assert len(logged) == 1 and f" {len(undeclared)} port labels named" in logged[0].getMessage()
    # named twice, listed once
    doc["connections"].append(copy.deepcopy(doc["connections"][0]) | {"id": "again"})
    again = read_chip(dump(tmp_path, doc))
    assert len([w for w in again.warnings if "declares no port" in w]) == len(undeclared)


def test_a_layers_type_decides_flow_or_control_not_its_name():
    chip = read_chip(CHIPS / "valve.json")
    doc = raw("valve.json")
    assert [layer.name for layer in chip.layers] == [layer["name"] for layer in doc["layers"]]  # both FLOW_0
    assert [layer.kind for layer in chip.layers] == ["FLOW", "CONTROL"]


def test_a_layer_without_type_is_taken_from_its_name_with_a_warning(tmp_path):
    doc = raw("mux_08_in.json")
    del doc["layers"][1]["type"]  # its name is FLOW_control
    chip = read_chip(dump(tmp_path, doc))
    assert chip.layers[1].kind == "CONTROL"
    assert "layers[1]: no `type`; taken as CONTROL from its name 'FLOW_control'" in chip.warnings


@pytest.mark.parametrize("name, part", [("pump.json", "pump"), ("net_valve_test.json", "m2")])
def test_a_composite_is_listed_with_its_control_ports(name, part):
    doc = raw(name)
    item = next(c for c in doc["components"] if c["id"] == part)
    chip = read_chip(CHIPS / name)
    labels = tuple(p["label"] for p in item["ports"] if p["layer"] == "CONTROL")
    ((comp,),) = [chip.composites]
    assert (comp.component, comp.entity, comp.control_ports) == (part, item["entity"], labels)
    assert part not in {v.component for v in chip.valves}
    head = f"component `{part}` ({item['entity']}) is a composite"
    # an expanded composite is information (a note), one left unexpanded a warning
    listed, other = (chip.notes, chip.warnings) if comp.expanded else (chip.warnings, chip.notes)
    assert any(head in w for w in listed) and not any(head in w for w in other)


def test_a_pump_is_expanded_into_one_valve_per_control_port_centred_on_it():
    doc = raw("pump.json")
    item = next(c for c in doc["components"] if c["entity"] == "PUMP")
    (comp,) = read_chip(CHIPS / "pump.json").composites
    control = [p for p in item["ports"] if p["layer"] == "CONTROL"]
    flow = [p["label"] for p in item["ports"] if p["layer"] == "FLOW"]
    assert comp.expanded and comp.reason == "" and len(comp.valves) == len(control) == 3
    x0, y0 = item["params"]["position"]
    for v, port in zip(comp.valves, control):
        assert (v.id, v.component, v.control_port) == (f"{item['id']}.{port['label']}", item["id"], port["label"])
        assert v.width_m == pytest.approx(item["params"]["width"] * 1e-6)
        assert v.length_m == pytest.approx(item["params"]["length"] * 1e-6) and v.radius_m is None
        assert v.flow_width_m == pytest.approx(item["params"]["flowChannelWidth"] * 1e-6)
        assert v.flow_path == f"{item['id']}:{flow[0]}-{flow[1]}"
        assert v.position_m == pytest.approx(((x0 + port["x"]) * 1e-6, (y0 + port["y"]) * 1e-6))
    # each valve sits where the chip's control connection to that port ends
    ends = {
        c["sinks"][0]["port"]: c["params"]["end"] for c in doc["connections"] if c["sinks"][0]["component"] == "pump"
    }
    for v in comp.valves:
        assert v.position_m == pytest.approx(tuple(x * 1e-6 for x in ends[v.control_port]))


def test_a_pump3d_takes_its_valve_radius(tmp_path):
    doc = raw("pump.json")
    item = next(c for c in doc["components"] if c["entity"] == "PUMP")
    item["entity"] = "PUMP3D"
    item["params"]["valveRadius"] = 700
    (comp,) = read_chip(dump(tmp_path, doc)).composites
    assert comp.expanded and [v.radius_m for v in comp.valves] == pytest.approx([700e-6] * 3)
    assert all(v.width_m is None and v.length_m is None for v in comp.valves)


def test_a_rotated_pump_places_its_valves_at_its_span_centre(tmp_path):
    doc = raw("pump.json")
    item = next(c for c in doc["components"] if c["entity"] == "PUMP")
    item["params"]["rotation"] = 90
    (comp,) = read_chip(dump(tmp_path, doc)).composites
    x0, y0 = item["params"]["position"]
    centre = ((x0 + item["x-span"] / 2) * 1e-6, (y0 + item["y-span"] / 2) * 1e-6)
    assert comp.expanded and all(v.position_m == pytest.approx(centre) for v in comp.valves)


@pytest.mark.parametrize(
    "change, reason",
    [
        (lambda p: p["params"].pop("width"), "its params give no width (µm), which size its valves"),
        (lambda p: p["params"].update(flowChannelWidth=0), "its params give no flowChannelWidth (µm)"),
        (lambda p: p["ports"].pop(0), "it has 1 FLOW ports, not the 2 its flow channel joins"),
        (lambda p: p.update(entity="ROTARYMIXER"), "pneumact has no rule for the membrane valves of a ROTARYMIXER"),
    ],
)
def test_a_composite_its_params_do_not_determine_is_not_expanded_with_the_reason(tmp_path, change, reason):
    doc = raw("pump.json")
    change(next(c for c in doc["components"] if c["id"] == "pump"))
    (comp,) = read_chip(dump(tmp_path, doc)).composites
    assert not comp.expanded and comp.valves == () and comp.reason.startswith(reason)
    assert any(
        "its membrane valves are not expanded: " + comp.reason in w for w in read_chip(dump(tmp_path, doc)).warnings
    )


def test_a_mux_is_not_expanded_with_the_reason():
    (comp,) = read_chip(CHIPS / "net_valve_test.json").composites
    assert comp.entity == "MUX" and not comp.expanded and "3DuF" in comp.reason


def test_an_unknown_entity_is_a_warning(tmp_path):
    doc = raw("valve.json")
    doc["components"][0]["entity"] = "FLUX CAPACITOR"
    doc["components"][1]["entity"] = "FLUX CAPACITOR"
    chip = read_chip(dump(tmp_path, doc))
    assert chip.component("p1").entity == "FLUX CAPACITOR"
    assert [w for w in chip.warnings if "unknown entity" in w] == [
        "components[0].entity: unknown entity 'FLUX CAPACITOR' (first of its kind); read as a plain part"
    ]


def test_schema_deviations_of_the_known_kinds_are_warnings(tmp_path):
    doc = raw("valve.json")
    doc["components"][0]["x-span"] = 1400.5
    doc["version"] = "1.1"
    chip = read_chip(dump(tmp_path, doc))
    assert chip.component("p1").x_span_m == pytest.approx(1400.5e-6)
    assert "ParchMint v1.2 schema: components[0].x-span: 1400.5 is not of type 'integer'" in chip.warnings
    assert "ParchMint v1.2 schema: version: '1.1' does not match '1.2'" in chip.warnings


def test_the_chip_is_frozen():
    chip = read_chip(CHIPS / "valve.json")
    with pytest.raises(AttributeError):
        chip.name = "x"  # type: ignore[misc]
    with pytest.raises(TypeError):
        chip.component("v1").params["height"] = 1.0  # type: ignore[index]


# ---------------------------------------------------------------------------------------------
# bad input: one line naming the file and the JSON path


def _edit(doc: dict, path: str, value) -> None:
    """Set ``doc`` at a dotted path with [i] indices (``components[3].x-span``); ``value`` None deletes."""
    parts: list = []
    for piece in path.split("."):
        name, *idx = piece.replace("]", "").split("[")
        parts += ([name] if name else []) + [int(i) for i in idx]
    target = doc
    for p in parts[:-1]:
        target = target[p]
    if value is None:
        del target[parts[-1]]
    else:
        target[parts[-1]] = value


BAD = {
    # (chip, edit path, value, message after "<file>: ")
    "missing-layers": (
        "valve.json",
        "layers",
        None,
        "layers: missing (a ParchMint chip lists its `layers`, `components` and `connections`)",
    ),
    "missing-components": (
        "valve.json",
        "components",
        None,
        "components: missing (a ParchMint chip lists its `layers`, `components` and `connections`)",
    ),
    "missing-connections": (
        "valve.json",
        "connections",
        None,
        "connections: missing (a ParchMint chip lists its `layers`, `components` and `connections`)",
    ),
    "layers-not-a-list": ("valve.json", "layers", {"0": "FLOW"}, "layers: must be a list, got an object"),
    "valve-component-missing": (
        "net_valve_test.json",
        "valves[3].componentid",
        "v99",
        "valves[3].componentid: valve `v99` is not a component of the chip",
    ),
    "valve-connection-missing": (
        "net_valve_test.json",
        "valves[3].connectionid",
        "c99",
        "valves[3].connectionid: connection `c99` (closed by valve `v12`) is not a connection of the chip",
    ),
    "valve-type-unknown": (
        "valve.json",
        "valves[0].type",
        "SOMETIMES",
        'valves[0].type: "SOMETIMES" is neither NORMALLY_OPEN nor NORMALLY_CLOSED',
    ),
    "port-label-not-a-string": (
        "grid_04.json",
        "components[12].ports[0].label",
        5,
        "components[12].ports[0].label: 5 is not a string",
    ),
    "port-label-missing": (
        "grid_04.json",
        "components[12].ports[0].label",
        None,
        "components[12].ports[0].label: missing (every port has a string label)",
    ),
    "no-control-layer": (
        "valve.json",
        "layers[1].type",
        "FLOW",
        "layers: no layer of type CONTROL (types: FLOW); membrane valves need a control layer",
    ),
    "negative-span": (
        "valve.json",
        "components[3].x-span",
        -10,
        "components[3].x-span: -10 µm is negative; must be ≥ 0",
    ),
    "negative-height": (
        "valve.json",
        "components[3].params.height",
        -250.0,
        "components[3].params.height: -250.0 µm is negative; must be ≥ 0",
    ),
    "zero-channel-width": (
        "valve.json",
        "connections[0].params.channelWidth",
        0,
        "connections[0].params.channelWidth: 0 µm is zero; must be > 0",
    ),
    "absurd-width": (
        "valve.json",
        "connections[1].params.channelWidth",
        5e9,
        "connections[1].params.channelWidth: 5000000000.0 µm is absurd: more than 1 m",
    ),
    "absurd-coordinate": (
        "valve.json",
        "connections[0].params.segments[1][1][0]",
        1e12,
        "connections[0].params.segments[1][1][0]: 1000000000000.0 µm is absurd: more than 1 m",
    ),
    "nan-span": (
        "valve.json",
        "components[0].y-span",
        "wide",
        'components[0].y-span: "wide" is not a finite number (a length in µm)',
    ),
    "sink-component-missing": (
        "valve.json",
        "connections[0].sinks[0].component",
        "ghost",
        "connections[0].sinks[0].component: `ghost` is not a component of the chip",
    ),
    "connection-layer-missing": (
        "valve.json",
        "connections[1].layer",
        "7",
        "connections[1].layer: `7` is not a layer of the chip (0, 1)",
    ),
    "duplicate-component-id": (
        "valve.json",
        "components[2].id",
        "p1",
        "components[2].id: `p1` is also the id of components[0]",
    ),
    "component-not-an-object": ("valve.json", "components[1]", "p2", "components[1]: must be an object, got a string"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_chip_error_naming_the_json_path(tmp_path, case):
    name, where, value, message = BAD[case]
    doc = raw(name)
    _edit(doc, where, value)
    path = dump(tmp_path, doc)
    with pytest.raises(ChipError) as err:
        read_chip(path)
    assert str(err.value) == f"{path}: {message}"


def test_a_valve_map_entry_naming_a_missing_connection_is_named_by_its_place(tmp_path):
    doc, vmap, tmap = _without_valves(raw("valve.json"))
    doc["params"].update(valveMap={"v1": "c404"}, valveTypeMap=tmap)
    path = dump(tmp_path, doc)
    with pytest.raises(ChipError) as err:
        read_chip(path)
    assert str(err.value) == (
        f"{path}: params.valveMap.v1: connection `c404` (closed by valve `v1`) is not a connection of the chip"
    )


def test_malformed_json_names_the_line_and_column(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{\n  "layers": [1,,2]\n}\n', encoding="utf-8")
    with pytest.raises(ChipError) as err:
        read_chip(path)
    assert str(err.value) == f"{path}: line 2, column 16: not valid JSON: Expecting value"


def test_a_document_that_is_not_an_object(tmp_path):
    path = tmp_path / "list.json"
    path.write_text("[]", encoding="utf-8")
    with pytest.raises(ChipError) as err:
        read_chip(path)
    assert str(err.value) == f"{path}: (the document): must be an object, got a list"


def test_a_file_over_the_size_cap_is_refused_before_it_is_parsed(tmp_path):
    path = CHIPS / "valve.json"
    with pytest.raises(ChipError) as err:
        read_chip(path, max_bytes=1000)
    assert str(err.value) == f"{path}: {path.stat().st_size} bytes, more than the 1000 a chip file may have"


def test_a_missing_file(tmp_path):
    with pytest.raises(ChipError, match="chip file .*nope.json: file not found"):
        read_chip(tmp_path / "nope.json")


# ---------------------------------------------------------------------------------------------
# fuzz: a real chip with one value replaced anywhere is a Chip or a ChipError, never a traceback


def _leaves(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, (*prefix, i))


VALVE_DOC = raw("valve.json")
VALVE_PATHS = [p for p in _leaves(VALVE_DOC) if p]
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=6,
)


@given(where=st.sampled_from(VALVE_PATHS), value=json_values, delete=st.booleans())
def test_a_mutated_chip_loads_or_is_a_chip_error(tmp_path_factory, where, value, delete):
    doc = copy.deepcopy(VALVE_DOC)
    target = doc
    for p in where[:-1]:
        target = target[p]
    if delete and isinstance(target, dict):
        del target[where[-1]]
    else:
        target[where[-1]] = value
    path = tmp_path_factory.mktemp("fuzz") / "chip.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    try:
        chip = read_chip(path)
    except ChipError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{path}: ")
    else:
        assert isinstance(chip, Chip)


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_each_path_of_a_connection_is_a_route_to_its_sink(path):
    doc = json.loads(path.read_text(encoding="utf-8"))
    chip = read_chip(path)
    for item, conn in zip(doc["connections"], chip.connections):
        paths = item.get("paths") or []
        assert len(conn.routes) == len(paths)
        for p, route in zip(paths, conn.routes):
            pts = [tuple(q[-2:]) for q in p["wayPoints"]]
            assert route.length_m * 1e6 == pytest.approx(sum(math.dist(a, b) for a, b in zip(pts, pts[1:])))
            assert route.sink is not None and route.sink.component == p["sink"]["component"]
            assert all(a != b for a, b in zip(route.points_m, route.points_m[1:]))  # repeated points dropped
