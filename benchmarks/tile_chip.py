"""A larger ParchMint chip made of copies of a smaller one: :func:`tile_chip` places ``nx × ny``
copies of a chip side by side, each copy's ids prefixed, its geometry offset and its valve map
mapped, so that the copies are independent chips on one die (each with its own control ports).

Used by ``benchmarks/bench_chip.py`` to build chips of hundreds of valves from the 24-valve grid.

Run::

    python benchmarks/tile_chip.py CHIP.json NX NY OUT.json
"""

from __future__ import annotations

import copy
import json
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["tile_chip", "tile_prefix", "chip_pitch_um"]


def tile_prefix(ix: int, iy: int) -> str:
    """The prefix of every id and name of the copy in column ``ix``, row ``iy``."""
    return f"t{ix}_{iy}_"


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _shift_point(p: Any, dx: float, dy: float) -> Any:
    """A point ``[x, y]`` or ``["Point", x, y]`` moved by (dx, dy); anything else unchanged."""
    if isinstance(p, list) and len(p) >= 2 and _is_number(p[-2]) and _is_number(p[-1]):
        return [*p[:-2], p[-2] + dx, p[-1] + dy]
    return p


def _shift_points(points: Any, dx: float, dy: float) -> Any:
    return [_shift_point(p, dx, dy) for p in points] if isinstance(points, list) else points


def _bounding_box(doc: dict) -> tuple[float, float, float, float]:
    xs, ys = [0.0], [0.0]
    for comp in doc.get("components", []):
        pos = comp.get("params", {}).get("position")
        if isinstance(pos, list) and len(pos) >= 2 and _is_number(pos[-2]) and _is_number(pos[-1]):
            xs += [pos[-2], pos[-2] + float(comp.get("x-span") or 0)]
            ys += [pos[-1], pos[-1] + float(comp.get("y-span") or 0)]
    return min(xs), min(ys), max(xs), max(ys)


def chip_pitch_um(doc: dict) -> tuple[float, float]:
    """The (x, y) distance [µm] between neighbouring copies: the chip's ``params`` ``x-span`` /
    ``y-span`` where given (they include the chip's margins), else its components' bounding box
    from the origin."""
    params = doc.get("params") or {}
    x0, y0, x1, y1 = _bounding_box(doc)
    x = params.get("x-span") if _is_number(params.get("x-span")) else x1 - min(x0, 0.0)
    y = params.get("y-span") if _is_number(params.get("y-span")) else y1 - min(y0, 0.0)
    return float(x), float(y)


def _terminal(t: Any, pre: str) -> Any:
    if isinstance(t, dict) and isinstance(t.get("component"), str):
        return {**t, "component": pre + t["component"]}
    return t


def _component(c: dict, pre: str, dx: float, dy: float) -> dict:
    c = copy.deepcopy(c)
    for key in ("id", "name"):
        if isinstance(c.get(key), str):
            c[key] = pre + c[key]
    params = c.get("params")
    if isinstance(params, dict) and "position" in params:
        params["position"] = _shift_point(params["position"], dx, dy)
    return c


def _connection(c: dict, pre: str, dx: float, dy: float) -> dict:
    c = copy.deepcopy(c)
    for key in ("id", "name"):
        if isinstance(c.get(key), str):
            c[key] = pre + c[key]
    c["source"] = _terminal(c.get("source"), pre)
    if isinstance(c.get("sinks"), list):
        c["sinks"] = [_terminal(s, pre) for s in c["sinks"]]
    params = c.get("params")
    if isinstance(params, dict):
        for key in ("start", "end"):
            if key in params:
                params[key] = _shift_point(params[key], dx, dy)
        if "wayPoints" in params:
            params["wayPoints"] = _shift_points(params["wayPoints"], dx, dy)
        if isinstance(params.get("segments"), list):
            params["segments"] = [_shift_points(s, dx, dy) for s in params["segments"]]
    for path in c.get("paths") or []:
        if isinstance(path, dict):
            path["source"] = _terminal(path.get("source"), pre)
            path["sink"] = _terminal(path.get("sink"), pre)
            if "wayPoints" in path:
                path["wayPoints"] = _shift_points(path["wayPoints"], dx, dy)
    return c


def _feature(f: dict, pre: str, dx: float, dy: float) -> dict:
    f = copy.deepcopy(f)
    for key in ("id", "name", "connection", "component"):
        if isinstance(f.get(key), str):
            f[key] = pre + f[key]
    if "location" in f:
        f["location"] = _shift_point(f["location"], dx, dy)
    params = f.get("params")
    if isinstance(params, dict) and "position" in params:
        params["position"] = _shift_point(params["position"], dx, dy)
    return f


def _valve_entry(v: dict, pre: str) -> dict:
    v = dict(v)
    for key in ("componentid", "connectionid", "controlportid"):
        if isinstance(v.get(key), str):
            v[key] = pre + v[key]
    return v


def _mapped(table: Any, pre: str, *, values: bool) -> Any:
    if not isinstance(table, dict):
        return table
    return {pre + k: (pre + v if values and isinstance(v, str) else v) for k, v in table.items()}


def tile_chip(doc: dict, nx: int, ny: int, *, gap_um: float = 0.0) -> dict:
    """A ParchMint document of ``nx × ny`` copies of ``doc`` (a parsed ParchMint chip, unchanged):
    the copy in column ``ix``, row ``iy`` has every component, connection and feature id and name
    prefixed by :func:`tile_prefix` (and so every reference to them: connection ends and paths,
    the ``valves`` list, ``valveMap`` / ``valveTypeMap`` at the top level or in ``params``), and
    its geometry (component positions, connection start / end / wayPoints / segments, path
    wayPoints, feature locations) moved by (ix, iy) × (pitch + ``gap_um``) µm, the pitch being
    :func:`chip_pitch_um`. Layers are shared; ports' coordinates are relative to their component
    and stay. The document's ``params`` spans grow to the tiled die."""
    if nx < 1 or ny < 1:
        raise ValueError(f"tile counts must be ≥ 1, got {nx} × {ny}")
    px, py = chip_pitch_um(doc)
    px, py = px + gap_um, py + gap_um
    out = {k: copy.deepcopy(v) for k, v in doc.items() if k not in ("components", "connections", "features")}
    out["name"] = f"{doc.get('name', 'chip')}_x{nx}x{ny}"
    out["components"], out["connections"], out["features"] = [], [], []
    has_valves = isinstance(doc.get("valves"), list)
    if has_valves:
        out["valves"] = []
    owners = [(doc, out)]
    if isinstance(doc.get("params"), dict):
        owners.append((doc["params"], out["params"]))
    for src, dst in owners:
        for key in ("valveMap", "valveTypeMap"):
            if isinstance(src.get(key), dict):
                dst[key] = {}
    for iy in range(ny):
        for ix in range(nx):
            pre, dx, dy = tile_prefix(ix, iy), ix * px, iy * py
            out["components"] += [_component(c, pre, dx, dy) for c in doc.get("components", [])]
            out["connections"] += [_connection(c, pre, dx, dy) for c in doc.get("connections", [])]
            out["features"] += [_feature(f, pre, dx, dy) for f in doc.get("features") or [] if isinstance(f, dict)]
            if has_valves:
                out["valves"] += [_valve_entry(v, pre) for v in doc["valves"] if isinstance(v, dict)]
            for src, dst in owners:
                if isinstance(src.get("valveMap"), dict):
                    dst["valveMap"].update(_mapped(src["valveMap"], pre, values=True))
                if isinstance(src.get("valveTypeMap"), dict):
                    dst["valveTypeMap"].update(_mapped(src["valveTypeMap"], pre, values=False))
    if "features" not in doc:
        del out["features"]
    params = out.get("params")
    if isinstance(params, dict):
        for key, n, pitch in (("x-span", nx, px), ("y-span", ny, py), ("length", nx, px)):
            if _is_number(params.get(key)):
                params[key] = params[key] + (n - 1) * pitch
    return out


def main(argv: list[str]) -> None:
    if len(argv) != 4:
        raise SystemExit("usage: python benchmarks/tile_chip.py CHIP.json NX NY OUT.json")
    doc = json.loads(Path(argv[0]).read_text(encoding="utf-8"))
    Path(argv[3]).write_text(json.dumps(tile_chip(doc, int(argv[1]), int(argv[2]))), encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1:])
