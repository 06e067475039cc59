"""The chip figure (coupling.plots.chip) on every real chip of tests/data/chips: one marker per
valve, never-closing valves with their own marker, the colour of a valve following its t_close,
late valves ringed, channels from the chip's own routes, and a tiled chip of 500 valves drawn
without per-valve text."""

from __future__ import annotations

import copy
import json
import logging
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.markers import MarkerStyle

from coupling.files.parchmint import read_chip
from coupling.plots import chip as chip_plot
from coupling.plots._figure import pyplot, save
from coupling.plots.chip import draw_chip, plot_chip_timing

CHIPS = Path(__file__).resolve().parents[2] / "data" / "chips"
REAL = sorted(CHIPS.glob("*.json"))
WITH_VALVES = [p for p in REAL if p.stem != "pump"]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    pyplot().close("all")


def quiet_read(path):
    """The chip, without the reader's warnings about the real files' known quirks in the log."""
    logging.disable(logging.WARNING)
    try:
        return read_chip(path)
    finally:
        logging.disable(logging.NOTSET)


def times(chip, never_every: int | None = 5) -> dict[str, float | None]:
    """t_close [s] of every valve: 2 ms + 0.5 ms per index; every ``never_every``-th valve never closes."""
    return {
        v.component: None if never_every and i % never_every == never_every - 1 else 2e-3 + 0.5e-3 * i
        for i, v in enumerate(chip.valves)
    }


def centre(chip, vid) -> tuple[float, float]:
    c = chip.component(vid)
    return (c.position_m[0] + c.x_span_m / 2) * 1e3, (c.position_m[1] + c.y_span_m / 2) * 1e3


def n_offsets(collection) -> int:
    return 0 if collection is None else len(collection.get_offsets())


def marker_path(marker: str):
    style = MarkerStyle(marker)
    return style.get_path().transformed(style.get_transform())


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_every_real_chip_draws_and_saves_a_png(tmp_path, path):
    chip = quiet_read(path)
    out = plot_chip_timing(
        chip, times(chip), tmp_path / chip_plot.CHIP_TIMING_PNG, late=[v.component for v in chip.valves[:1]]
    )
    assert out == tmp_path / "chip_timing.png"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert [p.name for p in tmp_path.iterdir()] == ["chip_timing.png"]  # no temporary left beside it


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_one_marker_per_valve_at_the_centre_of_its_component(path):
    chip = quiet_read(path)
    values = times(chip)
    del_one = dict(list(values.items())[1:])  # the first valve without a value: drawn as not timed
    d = draw_chip(chip, del_one)
    assert n_offsets(d.timed) + n_offsets(d.never) + n_offsets(d.untimed) == len(chip.valves)
    assert sorted(d.timed_ids + d.never_ids + d.untimed_ids) == sorted(v.component for v in chip.valves)
    assert d.untimed_ids == tuple(v.component for v in chip.valves[:1])
    for ids, coll in ((d.timed_ids, d.timed), (d.never_ids, d.never), (d.untimed_ids, d.untimed)):
        if ids:
            np.testing.assert_allclose(coll.get_offsets(), [centre(chip, v) for v in ids], rtol=1e-12)


@pytest.mark.parametrize("path", WITH_VALVES, ids=lambda p: p.stem)
def test_never_closing_valves_get_the_never_marker_and_a_legend_entry(path):
    chip = quiet_read(path)
    values = times(chip, never_every=3)
    values[chip.valves[0].component] = math.inf  # inf is "never" too
    d = draw_chip(chip, values)
    never = {v for v, t in values.items() if t is None or math.isinf(t)}
    assert set(d.never_ids) == never and not never & set(d.timed_ids)
    np.testing.assert_allclose(d.never.get_paths()[0].vertices, marker_path(chip_plot.NEVER_MARKER).vertices)
    if d.timed is not None:
        np.testing.assert_allclose(d.timed.get_paths()[0].vertices, marker_path(chip_plot.VALVE_MARKER).vertices)
    labels = [t.get_text() for t in d.ax.get_legend().get_texts()]
    assert "never closes" in labels and ("valve" in labels) == (d.timed is not None)


@pytest.mark.parametrize("path", WITH_VALVES, ids=lambda p: p.stem)
def test_the_colour_of_a_valve_follows_its_t_close(path):
    chip = quiet_read(path)
    values = times(chip, never_every=None)
    rng = np.random.default_rng(4)
    values = {v: float(t) for v, t in zip(values, rng.permutation(list(values.values())))}
    d = draw_chip(chip, values)
    d.fig.canvas.draw()
    cmap = pyplot().get_cmap(chip_plot.CMAP)
    faces = d.timed.get_facecolors()
    ms = np.array([values[v] * 1e3 for v in d.timed_ids])
    slowest, fastest = int(np.argmax(ms)), int(np.argmin(ms))
    if len(ms) > 1:
        np.testing.assert_allclose(faces[slowest], cmap(1.0), atol=1e-12)
        np.testing.assert_allclose(faces[fastest], cmap(0.0), atol=1e-12)
    else:  # one valve: the scale runs from 0 to its t_close
        np.testing.assert_allclose(faces[0], cmap(1.0), atol=1e-12)
        assert d.norm.vmin == 0.0
    np.testing.assert_allclose(faces, cmap(d.norm(ms)), atol=1e-12)
    assert d.colorbar.ax.get_ylabel() == "t_close [ms]"
    assert d.norm.vmax == pytest.approx(ms.max())


def test_late_valves_are_ringed():
    chip = quiet_read(CHIPS / "grid_04.json")
    late = [v.component for v in chip.valves[::4]]
    d = draw_chip(chip, times(chip), late=set(late))
    assert d.late_ids == tuple(late)
    np.testing.assert_allclose(d.late.get_offsets(), [centre(chip, v) for v in late], rtol=1e-12)
    assert np.all(d.late.get_facecolors()[:, 3] == 0)  # a ring: hollow
    np.testing.assert_allclose(d.late.get_edgecolors()[0], to_rgba(chip_plot.LATE_COLOUR))
    assert "late" in [t.get_text() for t in d.ax.get_legend().get_texts()]
    assert draw_chip(chip, times(chip)).late is None


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem)
def test_channels_are_drawn_from_the_routes_of_each_layer(path):
    chip = quiet_read(path)
    d = draw_chip(chip, times(chip))
    for kind, coll, colour in (
        ("FLOW", d.flow, chip_plot.FLOW_COLOUR),
        ("CONTROL", d.control, chip_plot.CONTROL_COLOUR),
    ):
        lines = [np.asarray(line) * 1e3 for c in chip.connections if c.kind == kind for line in c.polylines_m]
        assert len(coll.get_segments()) == len(lines)
        for got, want in zip(coll.get_segments(), lines):
            np.testing.assert_allclose(got, want, rtol=1e-12)
        np.testing.assert_allclose(coll.get_colors()[0], to_rgba(colour))
        assert min(coll.get_linewidths()) >= chip_plot.MIN_LINE_PT
    assert len(d.outlines.get_paths()) == len(chip.components)
    assert n_offsets(d.ports) == len(chip.control_ports)
    assert d.ax.get_xlabel() == "x [mm]" and d.ax.get_ylabel() == "y [mm]"
    assert d.ax.get_aspect() == 1.0
    assert d.ax.yaxis_inverted()  # y grows downward, as in the layout


def test_a_wide_channel_is_drawn_at_its_width_a_narrow_one_at_the_minimum():
    pump = quiet_read(CHIPS / "pump.json")  # 33 mm across: its 400 µm channels are legible at scale
    d = draw_chip(pump, {})
    assert max(d.flow.get_linewidths()) > 2 * chip_plot.MIN_LINE_PT
    grid = quiet_read(CHIPS / "grid_04.json")  # 370 mm across: its 100 µm channels are not
    assert set(draw_chip(grid, {}).flow.get_linewidths()) == {chip_plot.MIN_LINE_PT}


def test_a_few_valves_and_ports_are_named_on_the_figure():
    chip = quiet_read(CHIPS / "mux_08_in.json")
    d = draw_chip(chip, times(chip))
    texts = {t.get_text() for t in d.ax.texts}
    assert {v.component for v in chip.valves} <= texts
    assert {chip.component(p).name for p in chip.control_ports} <= texts


def test_values_that_name_no_valve_or_are_not_times_are_refused():
    chip = quiet_read(CHIPS / "valve.json")
    with pytest.raises(ValueError, match="not valves of the chip: nope"):
        draw_chip(chip, {"nope": 1e-3})
    with pytest.raises(ValueError, match="not valves of the chip: ghost"):
        draw_chip(chip, {}, late={"ghost"})
    for bad in (-1e-3, float("nan"), "1 ms", True):
        with pytest.raises(ValueError, match="t_close of valve 'v1'"):
            draw_chip(chip, {"v1": bad})


def test_a_valve_outside_the_valve_list_is_drawn_where_it_is_given():
    chip = quiet_read(CHIPS / "pump.json")  # a PUMP composite; its valves are not in chip.valves
    extra = {"pump.v1": (0.035, 0.021), "pump.v2": (0.040, 0.021)}
    d = draw_chip(chip, {"pump.v1": 3e-3, "pump.v2": None}, extra_valves_m=extra)
    assert d.timed_ids == ("pump.v1",) and d.never_ids == ("pump.v2",)
    np.testing.assert_allclose(d.timed.get_offsets(), [[35.0, 21.0]])


def test_a_valve_without_position_is_drawn_on_its_flow_channel_else_counted_as_not_drawn(tmp_path):
    doc = json.loads((CHIPS / "net_valve_test.json").read_text(encoding="utf-8"))
    by_id = {c["id"]: c for c in doc["components"]}
    first, second = doc["valves"][0], doc["valves"][1]
    del by_id[first["componentid"]]["params"]["position"]
    del by_id[second["componentid"]]["params"]["position"]
    conn = next(c for c in doc["connections"] if c["id"] == second["connectionid"])
    conn["params"] = {"channelWidth": conn["params"]["channelWidth"]}  # no route: nowhere to draw it
    conn["paths"] = []
    path = tmp_path / "chip.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    chip = quiet_read(path)
    d = draw_chip(chip, times(chip, never_every=None))
    line = chip.connection(first["connectionid"]).polylines_m[0]
    at = d.timed_ids.index(first["componentid"])
    np.testing.assert_allclose(d.timed.get_offsets()[at], np.asarray(line[len(line) // 2]) * 1e3)
    assert second["componentid"] not in d.timed_ids
    assert n_offsets(d.timed) == len(chip.valves) - 1
    assert "1 valve(s) without position, not drawn" in [t.get_text() for t in d.ax.get_legend().get_texts()]


def test_numpy_times_are_taken():
    chip = quiet_read(CHIPS / "valve.json")
    assert draw_chip(chip, {"v1": np.float32(2e-3)}).timed_ids == ("v1",)


def test_a_chip_without_valves_says_so_in_its_title():
    d = draw_chip(quiet_read(CHIPS / "pump.json"), {})
    assert d.ax.get_title() == "pump: no membrane valves"
    assert d.timed is None and d.never is None and d.colorbar is None


# ---------------------------------------------------------------------------------------------
# a large chip


def tiled_grid(tiles: int, columns: int = 2) -> dict:
    """``tiles`` copies of grid_04 side by side in ``columns`` columns: ids suffixed ``_t<k>``,
    every coordinate shifted."""
    grid = json.loads((CHIPS / "grid_04.json").read_text(encoding="utf-8"))
    dx, dy = 400_000, 40_000  # µm: the grid spans x 20 … 352 mm, y 20 … 32 mm

    def shift(point, ox, oy):
        return [*point[:-2], point[-2] + ox, point[-1] + oy]

    def rename(terminal, k):
        return {**terminal, "component": f"{terminal['component']}_t{k}"}

    doc = {k: v for k, v in grid.items() if k not in ("components", "connections", "valves")}
    doc.update(components=[], connections=[], valves=[])
    for k in range(tiles):
        ox, oy = (k % columns) * dx, (k // columns) * dy
        for c in copy.deepcopy(grid["components"]):
            c["id"] = c["name"] = f"{c['id']}_t{k}"
            c["params"]["position"] = shift(c["params"]["position"], ox, oy)
            doc["components"].append(c)
        for c in copy.deepcopy(grid["connections"]):
            c["id"] = c["name"] = f"{c['id']}_t{k}"
            c["source"] = rename(c["source"], k)
            c["sinks"] = [rename(s, k) for s in c["sinks"]]
            p = c["params"]
            p["start"], p["end"] = shift(p["start"], ox, oy), shift(p["end"], ox, oy)
            p["wayPoints"] = [shift(q, ox, oy) for q in p["wayPoints"]]
            p["segments"] = [[shift(a, ox, oy), shift(b, ox, oy)] for a, b in p["segments"]]
            for path in c["paths"]:
                path["source"], path["sink"] = rename(path["source"], k), rename(path["sink"], k)
                path["wayPoints"] = [shift(q, ox, oy) for q in path["wayPoints"]]
            doc["connections"].append(c)
        for v in grid["valves"]:
            doc["valves"].append(
                {**v, "componentid": f"{v['componentid']}_t{k}", "connectionid": f"{v['connectionid']}_t{k}"}
            )
    rows = math.ceil(tiles / columns)
    doc["params"] = {"x-span": columns * dx, "y-span": rows * dy, "length": columns * dx}
    return doc


def test_a_chip_of_500_valves_draws_without_per_valve_text(tmp_path):
    path = tmp_path / "grid_x21.json"
    path.write_text(json.dumps(tiled_grid(21)), encoding="utf-8")
    chip = quiet_read(path)
    assert len(chip.valves) == 21 * 24 >= 500
    values = times(chip, never_every=37)
    late = {v for v, t in values.items() if t is not None and t > 0.2}
    out = tmp_path / "chip_timing.png"
    d = draw_chip(chip, values, late=late)
    assert n_offsets(d.timed) + n_offsets(d.never) == len(chip.valves)
    assert not d.ax.texts  # too many to name: no text per valve or port
    assert len(d.ax.collections) <= 10  # one collection per kind, not one artist per segment or valve
    save(d.fig, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
