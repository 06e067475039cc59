"""benchmarks/tile_chip.py: a chip of n × m copies of a ParchMint chip, each with its own ids, its
geometry offset and its valve map, wherever the file puts it."""

import copy
import json
import sys

import pytest
from _paths import DATA, ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))

from tile_chip import chip_pitch_um, tile_chip, tile_prefix  # noqa: E402

from coupling.files.parchmint import read_chip  # noqa: E402

CHIPS = DATA / "chips"


def _doc(name: str) -> dict:
    return json.loads((CHIPS / name).read_text(encoding="utf-8"))


def _write(tmp_path, doc: dict):
    path = tmp_path / "tiled.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def test_a_tiled_grid_has_n_times_m_copies_with_unique_ids_and_each_valve_on_its_own_copy(tmp_path):
    doc = _doc("grid_04.json")
    before = copy.deepcopy(doc)
    tiled = tile_chip(doc, 2, 3)
    assert doc == before  # the source is not changed
    base = read_chip(CHIPS / "grid_04.json")
    chip = read_chip(_write(tmp_path, tiled))
    assert len(chip.components) == 6 * len(base.components) and len(chip.connections) == 6 * len(base.connections)
    assert len(chip.valves) == 6 * len(base.valves) == 144
    assert len(chip.control_ports) == 6 * len(base.control_ports)
    ids = [c.id for c in chip.components] + [c.id for c in chip.connections]
    assert len(set(ids)) == len(ids)
    assert not chip.warnings
    # each valve closes the copy of its connection in its own tile
    original = {v.component: v.connection for v in base.valves}
    for v in chip.valves:
        pre = v.component[: v.component.index("_", 3) + 1]
        assert v.connection == pre + original[v.component[len(pre) :]]
    assert {v.component for v in chip.valves} == {
        tile_prefix(ix, iy) + c for ix in range(2) for iy in range(3) for c in original
    }


def test_each_copy_is_offset_by_the_chip_pitch_and_the_die_grows():
    doc = _doc("grid_04.json")
    px, py = chip_pitch_um(doc)
    assert (px, py) == (391600, 72200)
    tiled = tile_chip(doc, 2, 3)
    comps = {c["id"]: c for c in tiled["components"]}
    for c in doc["components"]:
        x, y = c["params"]["position"]
        assert comps[tile_prefix(1, 2) + c["id"]]["params"]["position"] == [x + px, y + 2 * py]
        assert comps[tile_prefix(1, 2) + c["id"]]["ports"] == c["ports"]  # relative to the component
    cons = {c["id"]: c for c in tiled["connections"]}
    c0 = doc["connections"][0]
    moved = cons[tile_prefix(0, 1) + c0["id"]]
    assert moved["params"]["start"][-2:] == [c0["params"]["start"][-2], c0["params"]["start"][-1] + py]
    assert moved["params"]["segments"][0][0] == [
        c0["params"]["segments"][0][0][0],
        c0["params"]["segments"][0][0][1] + py,
    ]
    assert moved["paths"][0]["wayPoints"][0][1] == c0["paths"][0]["wayPoints"][0][1] + py
    assert moved["source"]["component"] == tile_prefix(0, 1) + c0["source"]["component"]
    assert tiled["params"]["x-span"] == 2 * px and tiled["params"]["y-span"] == 3 * py


@pytest.mark.parametrize("where", ["top", "params"])
def test_a_valve_map_in_valvemap_and_valvetypemap_is_mapped(tmp_path, where):
    doc = _doc("valve.json")
    entries = doc.pop("valves")
    vmap = {e["componentid"]: e["connectionid"] for e in entries}
    tmap = {e["componentid"]: "NORMALLY_CLOSED" for e in entries}
    owner = doc if where == "top" else doc["params"]
    owner["valveMap"], owner["valveTypeMap"] = vmap, tmap
    tiled = tile_chip(doc, 3, 1)
    got = (tiled if where == "top" else tiled["params"])["valveMap"]
    assert got == {tile_prefix(i, 0) + k: tile_prefix(i, 0) + v for i in range(3) for k, v in vmap.items()}
    chip = read_chip(_write(tmp_path, tiled))
    assert len(chip.valves) == 3 and not any(v.normally_open for v in chip.valves)


def test_tile_counts_below_one_are_refused():
    with pytest.raises(ValueError, match="≥ 1"):
        tile_chip(_doc("valve.json"), 0, 2)
