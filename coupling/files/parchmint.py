"""Reading a microfluidic chip in ParchMint v1.2 (JSON, lengths in µm) as its files in the wild are.

:func:`read_chip` returns a :class:`Chip`: its layers, components, connections and membrane valves,
in SI, plus the warnings of what it had to work around. Pure data, no physics.

The reader copes with the known deviations of real files, each reported in :attr:`Chip.warnings`
and never fatal:

- the valve map may be the top-level ``valves`` list (v1.2), the top-level ``valveMap`` /
  ``valveTypeMap`` objects (v1.1) or ``params.valveMap`` / ``params.valveTypeMap`` (3DuF);
- a layer's ``type`` decides FLOW or CONTROL (its ``name`` is unreliable);
- a connection end that names a port label its component does not declare is resolved to the
  component itself (:attr:`Terminal.port` is ``None``);
- composite parts with control ports (PUMP, PUMP3D, MUX, …) are listed in :attr:`Chip.composites`,
  not expanded into their membrane valves (:attr:`Composite.expanded` is ``False``);
- an entity the reader does not know, and whatever else the published v1.2 JSON schema
  (``schemas/parchmint_v1_2.schema.json``, BSD 3-Clause, licence beside it) finds.

What a chip cannot be timed without is a :class:`ChipError`, one line naming the file and the JSON
path of the offending item (``components[12].ports[0].label``): malformed JSON (with its line and
column), a missing ``layers`` / ``components`` / ``connections``, a valve that names a missing
component or connection, a port whose label is not a string, no CONTROL layer, a negative or absurd
size, a file over :data:`MAX_CHIP_BYTES`.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from types import MappingProxyType
from typing import Any, Mapping

import jsonschema

from pneumact_common.bounded import read_text
from pneumact_common.checks import is_number

logger = logging.getLogger(__name__)

__all__ = [
    "ChipError",
    "Chip",
    "Layer",
    "Port",
    "Component",
    "Terminal",
    "Connection",
    "Route",
    "Valve",
    "Composite",
    "read_chip",
    "normalised_entity",
    "VALVE_ENTITIES",
    "KNOWN_ENTITIES",
    "MAX_CHIP_BYTES",
    "MAX_SIZE_M",
]

#: Largest chip file read (the benchmark chips are up to a few hundred kB).
MAX_CHIP_BYTES = 50_000_000

#: Largest length, span or coordinate accepted [m]: a chip is centimetres across.
MAX_SIZE_M = 1.0

#: ParchMint lengths are in µm.
UM_PER_M = 1e6

FLOW, CONTROL = "FLOW", "CONTROL"

#: Entities of single membrane valves (normalised: upper case, no spaces, ``_`` or ``-``).
VALVE_ENTITIES = frozenset({"VALVE", "VALVE3D", "CIRCLEVALVE", "RECTVALVE", "RECTANGULARVALVE"})

#: Entities of the ParchMint / MINT component library (normalised like :data:`VALVE_ENTITIES`).
KNOWN_ENTITIES = VALVE_ENTITIES | frozenset(
    {
        "PORT",
        "NODE",
        "VIA",
        "CHANNEL",
        "ROUNDEDCHANNEL",
        "CONNECTION",
        "NET",
        "PUMP",
        "PUMP3D",
        "MUX",
        "MUX3D",
        "TRANSPOSER",
        "ROTARYMIXER",
        "ROTARYMIXER3D",
        "TREE",
        "YTREE",
        "CHAMBER",
        "REACTIONCHAMBER",
        "DIAMONDREACTIONCHAMBER",
        "SQUARECELLTRAP",
        "LONGCELLTRAP",
        "CELLTRAP",
        "MIXER",
        "MIXER3D",
        "3DMIXER",
        "CURVEDMIXER",
        "BETTERMIXER",
        "GRADIENTGENERATOR",
        "DROPLETGEN",
        "DROPLETGENERATOR",
        "NOZZLEDROPLETGENERATOR",
        "DROPLETGENERATORT",
        "DROPLETGENERATORFLOWFOCUS",
        "DROPLETMERGER",
        "DROPLETSORTER",
        "DROPLETSPLITTER",
        "DROPLETCAPACITANCESENSOR",
        "PICOINJECTOR",
        "FILTER",
        "INCUBATION",
        "LLCHAMBER",
        "GELCHANNEL",
        "ALIGNMENTMARKS",
        "TEXT",
        "ANODE",
        "CATHODE",
        "THERMOCYCLER",
        "LOGICARRAY",
        "CHEMOSTATRING",
        "DOGBONEINSERT",
        "MERGER",
        "SPLITTER",
        "SORTER",
        "CAPACITANCESENSOR",
    }
)

#: A component parameter whose name ends so is a length [µm] and must be 0 ≤ value ≤ MAX_SIZE_M.
_SIZE_PARAM = re.compile(r"(width|length|height|radius|spacing|gap|depth|diameter)$", re.IGNORECASE)

#: At most this many schema findings are listed as warnings (the rest are counted).
MAX_SCHEMA_WARNINGS = 20


class ChipError(ValueError):
    """A chip file cannot be read; the one-line message names the file and the JSON path."""


# ---------------------------------------------------------------------------------------------
# the chip


@dataclass(frozen=True)
class Layer:
    """A layer: ``id``, ``name`` as written, ``kind`` (``"FLOW"``, ``"CONTROL"`` or the ``type``
    as written, upper case; from ``type``, from ``name`` only when ``type`` is missing) and
    ``group`` (as written, ``None`` if absent)."""

    id: str
    name: str
    kind: str
    group: str | None = None


@dataclass(frozen=True)
class Port:
    """A port of a component: its ``label``, the ``layer`` as written (a layer id or a type such
    as ``"CONTROL"``), its ``kind`` (``"FLOW"``, ``"CONTROL"`` or ``""`` if the layer is not
    known) and its position relative to the component [m] (``None`` if not given)."""

    label: str
    layer: str | None
    kind: str
    x_m: float | None
    y_m: float | None


@dataclass(frozen=True)
class Component:
    """A component: ``id``, ``name``, ``entity`` as written, the ids of its ``layers``, its
    ``params`` as written (read-only; lengths in µm), its ``ports``, spans and position [m]."""

    id: str
    name: str
    entity: str
    layers: tuple[str, ...]
    params: Mapping[str, Any]
    ports: tuple[Port, ...]
    x_span_m: float | None = None
    y_span_m: float | None = None
    position_m: tuple[float, float] | None = None

    @property
    def control_ports(self) -> tuple[str, ...]:
        """Labels of the ports on a CONTROL layer."""
        return tuple(p.label for p in self.ports if p.kind == CONTROL)


@dataclass(frozen=True)
class Terminal:
    """One end of a connection: the ``component`` id and the ``port`` label, ``None`` when the
    label written is not a port the component declares (the end is then the component itself)."""

    component: str
    port: str | None


@dataclass(frozen=True)
class Connection:
    """A channel or net on one ``layer`` (id) from ``source`` to ``sinks``; its channel width
    ``width_m`` (``params.channelWidth``) and routed length ``path_m`` (the union of the segments
    of ``params.segments`` and of every ``paths[].wayPoints``, else the polyline
    ``params.start`` → ``params.wayPoints`` → ``params.end``), both [m], ``None`` if not given;
    ``polylines_m``, the routed path as drawn: the polylines that length is measured on (each
    segment of ``params.segments``, each ``paths[].wayPoints``, or the one from ``params.start``),
    each a tuple of points ``(x, y)`` [m]; empty if no route is given."""

    id: str
    name: str
    layer: str
    kind: str
    source: Terminal
    sinks: tuple[Terminal, ...]
    width_m: float | None
    path_m: float | None
    routes: tuple["Route", ...] = ()
    polylines_m: tuple[tuple[tuple[float, float], ...], ...] = ()


@dataclass(frozen=True)
class Route:
    """One routed path of a connection (``paths[]`` of the file): the ``sink`` it leads to (``None``
    when the path names no component of the connection's sinks) and its way points [m] from the
    source, repeated points removed."""

    sink: Terminal | None
    points_m: tuple[tuple[float, float], ...]

    @property
    def length_m(self) -> float:
        """Length of the polyline [m]."""
        return sum(math.dist(a, b) for a, b in zip(self.points_m, self.points_m[1:]))


@dataclass(frozen=True)
class Valve:
    """A membrane valve: its ``component`` id, the flow ``connection`` it closes,
    ``normally_open``, the ``control_port`` that drives it (``controlportid`` if given, else the
    far end of the control connection that reaches it; ``None`` if none does) and ``where`` the
    valve map entry stands in the file (a JSON path)."""

    component: str
    connection: str
    normally_open: bool
    control_port: str | None
    where: str


@dataclass(frozen=True)
class Composite:
    """A composite part with control ports (a PUMP, MUX, …): its ``component`` id, ``entity`` and
    the labels of its ``control_ports``. ``expanded`` is ``False``: its membrane valves are not
    among :attr:`Chip.valves`."""

    component: str
    entity: str
    control_ports: tuple[str, ...]
    expanded: bool = False


@dataclass(frozen=True)
class Chip:
    """A ParchMint chip read by :func:`read_chip` (SI lengths).

    ``source`` is the file, ``name`` and ``version`` as written; ``control_ports`` the ids of the
    PORT components on a CONTROL layer (the chip's control inlets); ``warnings`` one line each,
    in the order found.
    """

    source: str
    name: str
    version: str | None
    layers: tuple[Layer, ...]
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    valves: tuple[Valve, ...]
    composites: tuple[Composite, ...]
    control_ports: tuple[str, ...]
    warnings: tuple[str, ...] = field(default=())

    def component(self, component_id: str) -> Component:
        """The component with id ``component_id`` (``KeyError`` if none)."""
        for c in self.components:
            if c.id == component_id:
                return c
        raise KeyError(component_id)

    def connection(self, connection_id: str) -> Connection:
        """The connection with id ``connection_id`` (``KeyError`` if none)."""
        for c in self.connections:
            if c.id == connection_id:
                return c
        raise KeyError(connection_id)


# ---------------------------------------------------------------------------------------------
# reading


def read_chip(path: str | os.PathLike, *, max_bytes: int = MAX_CHIP_BYTES) -> Chip:
    """Read a ParchMint v1.2 chip file (see the module docstring for what is tolerated).

    Parameters
    ----------
    path
        The ``.json`` file.
    max_bytes
        Largest file size read.

    Raises
    ------
    ChipError
        One line naming the file and the JSON path of the problem.
    """
    src = str(path)
    text = read_text(path, max_bytes=max_bytes, what="chip file", error=ChipError)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ChipError(f"{src}: line {exc.lineno}, column {exc.colno}: not valid JSON: {exc.msg}") from None
    except RecursionError:
        raise ChipError(f"{src}: not valid JSON: nested too deeply") from None
    return _Reader(src, doc).chip()


def _jpath(parts) -> str:
    """JSON path ``components[12].ports[0].label`` of a sequence of keys and indices."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(the document)"


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number"
    )


def normalised_entity(entity: str) -> str:
    """An entity name compared with :data:`KNOWN_ENTITIES`: upper case, without spaces, ``_`` or ``-``."""
    return re.sub(r"[\s_\-]", "", entity).upper()


class _Reader:
    """One pass over a parsed document; collects warnings, raises :class:`ChipError`."""

    def __init__(self, src: str, doc: Any):
        self.src = src
        self.doc = doc
        self.warnings: list[str] = []
        #: (component, label) named but not declared: its warning (logged once, as a summary)
        self.undeclared: dict[tuple[str, str], str] = {}

    # -- messages

    def fail(self, where, problem: str) -> ChipError:
        return ChipError(f"{self.src}: {_jpath(where)}: {problem}")

    def warn(self, message: str, *, log: bool = True) -> None:
        """Record ``message`` once (and log it, unless ``log`` is false: a caller that logs a
        summary of many alike)."""
        if message not in self.warnings:
            self.warnings.append(message)
            if log:
                logger.warning("%s: %s", self.src, message)

    # -- typed access

    def obj(self, value, where) -> dict:
        if not isinstance(value, dict):
            raise self.fail(where, f"must be an object, got {_kind(value)}")
        return value

    def lst(self, value, where) -> list:
        if not isinstance(value, list):
            raise self.fail(where, f"must be a list, got {_kind(value)}")
        return value

    def ident(self, value, where) -> str:
        """An id: a string (an integer is taken as its decimal text, with a warning)."""
        if isinstance(value, str) and value:
            return value
        if isinstance(value, int) and not isinstance(value, bool):
            self.warn(f"{_jpath(where)}: id {value} is a number, taken as the string {str(value)!r}")
            return str(value)
        raise self.fail(where, f"must be a non-empty string, got {json.dumps(value)[:60]}")

    def um(self, value, where, *, positive: bool = False, signed: bool = False) -> float:
        """A length in µm: a finite number, ≥ 0 (> 0 with ``positive``; any sign with ``signed``,
        for coordinates), at most :data:`MAX_SIZE_M` in magnitude."""
        if not is_number(value):
            raise self.fail(where, f"{json.dumps(value)[:60]} is not a finite number (a length in µm)")
        v = float(value)
        if not signed and (v < 0 or (positive and v == 0)):
            bound = "> 0" if positive else "≥ 0"
            raise self.fail(where, f"{value} µm is {'negative' if v < 0 else 'zero'}; must be {bound}")
        if abs(v) / UM_PER_M > MAX_SIZE_M:
            raise self.fail(where, f"{value} µm is absurd: more than {MAX_SIZE_M:g} m")
        return v

    def length(self, value, where, *, positive: bool = False, signed: bool = False) -> float:
        """:meth:`um` in metres."""
        return self.um(value, where, positive=positive, signed=signed) / UM_PER_M

    def point(self, value, where) -> tuple[float, float] | None:
        """A point ``[x, y]`` (or ``["Point", x, y]``) in µm; ``None`` if it is not one."""
        if not isinstance(value, list) or len(value) < 2 or not all(is_number(v) for v in value[-2:]):
            return None
        n = len(value)
        return (self.um(value[-2], [*where, n - 2], signed=True), self.um(value[-1], [*where, n - 1], signed=True))

    # -- the document

    def chip(self) -> Chip:
        doc = self.obj(self.doc, [])
        for key in ("layers", "components", "connections"):
            if key not in doc:
                raise self.fail([key], "missing (a ParchMint chip lists its `layers`, `components` and `connections`)")
        params = doc.get("params", {})
        params = self.obj(params, ["params"]) if params is not None else {}
        for key in ("x-span", "y-span", "length", "width"):
            if key in params:
                self.length(params[key], ["params", key])
        layers = self.layers(self.lst(doc["layers"], ["layers"]))
        kinds = {layer.id: layer.kind for layer in layers}
        components = self.components(self.lst(doc["components"], ["components"]), kinds)
        by_id = {c.id: c for c in components}
        connections = self.connections(self.lst(doc["connections"], ["connections"]), kinds, by_id)
        if self.undeclared:
            logger.warning(
                "%s: %d port labels named by connections are not declared by their component; those ends are "
                "resolved to the component (listed in the chip's warnings); the first: %s",
                self.src,
                len(self.undeclared),
                next(iter(self.undeclared.values())),
            )
        valves = self.valves(doc, params, by_id, {c.id: c for c in connections})
        composites = tuple(
            Composite(c.id, c.entity, c.control_ports)
            for c in components
            if c.control_ports and normalised_entity(c.entity) not in VALVE_ENTITIES | {"PORT"}
        )
        for comp in composites:
            self.warn(
                f"component `{comp.component}` ({comp.entity}) is a composite with control ports "
                f"{', '.join(comp.control_ports)}; its membrane valves are not expanded"
            )
        in_map = {v.component for v in valves}
        for i, c in enumerate(components):
            if normalised_entity(c.entity) in VALVE_ENTITIES and c.id not in in_map:
                self.warn(f"components[{i}] (`{c.id}`, {c.entity}) is not in the valve map: it closes no known channel")
        control_ports = tuple(
            c.id
            for c in components
            if normalised_entity(c.entity) == "PORT" and any(kinds.get(k) == CONTROL for k in c.layers)
        )
        self.schema(doc)
        version = doc.get("version")
        return Chip(
            source=self.src,
            name=str(doc.get("name", "")),
            version=None if version is None else str(version),
            layers=layers,
            components=components,
            connections=connections,
            valves=valves,
            composites=composites,
            control_ports=control_ports,
            warnings=tuple(self.warnings),
        )

    def layers(self, items: list) -> tuple[Layer, ...]:
        out, seen = [], {}
        for i, item in enumerate(items):
            where = ["layers", i]
            item = self.obj(item, where)
            lid = self.ident(item.get("id"), [*where, "id"])
            if lid in seen:
                raise self.fail([*where, "id"], f"`{lid}` is also the id of layers[{seen[lid]}]")
            seen[lid] = i
            name = item.get("name")
            name = name if isinstance(name, str) else ""
            kind = item.get("type")
            if isinstance(kind, str) and kind.strip():
                kind = kind.strip().upper()
            else:
                guess = CONTROL if CONTROL in name.upper() else FLOW if FLOW in name.upper() else ""
                self.warn(
                    f"{_jpath(where)}: no `type`; taken as {guess or 'neither FLOW nor CONTROL'} from its name {name!r}"
                )
                kind = guess or "UNKNOWN"
            group = item.get("group")
            out.append(Layer(lid, name, kind, None if group is None else str(group)))
        if not any(layer.kind == CONTROL for layer in out):
            kinds = ", ".join(sorted({layer.kind for layer in out})) or "no layers"
            raise self.fail(
                ["layers"], f"no layer of type CONTROL (types: {kinds}); membrane valves need a control layer"
            )
        return tuple(out)

    def components(self, items: list, kinds: Mapping[str, str]) -> tuple[Component, ...]:
        out, seen, unknown = [], {}, set()
        for i, item in enumerate(items):
            where = ["components", i]
            item = self.obj(item, where)
            cid = self.ident(item.get("id"), [*where, "id"])
            if cid in seen:
                raise self.fail([*where, "id"], f"`{cid}` is also the id of components[{seen[cid]}]")
            seen[cid] = i
            entity = item.get("entity", "")
            entity = entity if isinstance(entity, str) else str(entity)
            norm = normalised_entity(entity)
            if norm not in KNOWN_ENTITIES and norm not in unknown:
                unknown.add(norm)
                self.warn(
                    f"{_jpath([*where, 'entity'])}: unknown entity {entity!r} (first of its kind); read as a plain part"
                )
            layer_ids = []
            for k, lid in enumerate(self.lst(item.get("layers", []), [*where, "layers"])):
                lid = self.ident(lid, [*where, "layers", k])
                if lid not in kinds:
                    self.warn(f"{_jpath([*where, 'layers', k])}: layer `{lid}` is not in `layers`")
                layer_ids.append(lid)
            params = item.get("params", {})
            params = self.obj(params, [*where, "params"]) if params is not None else {}
            position = None
            for key, value in params.items():
                if key == "position":
                    xy = self.point(value, [*where, "params", key])
                    if xy is None:
                        raise self.fail([*where, "params", key], "must be a point [x, y] in µm")
                    position = (xy[0] / UM_PER_M, xy[1] / UM_PER_M)
                elif _SIZE_PARAM.search(key) and isinstance(value, (int, float)) and not isinstance(value, bool):
                    self.length(value, [*where, "params", key])
            spans = [self.length(item[key], [*where, key]) if key in item else None for key in ("x-span", "y-span")]
            ports = self.ports(self.lst(item.get("ports", []), [*where, "ports"]), where, kinds)
            name = item.get("name")
            out.append(
                Component(
                    id=cid,
                    name=name if isinstance(name, str) else cid,
                    entity=entity,
                    layers=tuple(layer_ids),
                    params=MappingProxyType(dict(params)),
                    ports=ports,
                    x_span_m=spans[0],
                    y_span_m=spans[1],
                    position_m=position,
                )
            )
        return tuple(out)

    def ports(self, items: list, owner, kinds: Mapping[str, str]) -> tuple[Port, ...]:
        out, labels = [], set()
        for j, item in enumerate(items):
            where = [*owner, "ports", j]
            item = self.obj(item, where)
            if "label" not in item:
                raise self.fail([*where, "label"], "missing (every port has a string label)")
            label = item["label"]
            if not isinstance(label, str):
                raise self.fail([*where, "label"], f"{json.dumps(label)[:60]} is not a string")
            if label in labels:
                self.warn(f"{_jpath([*where, 'label'])}: label {label!r} is declared twice")
            labels.add(label)
            layer = item.get("layer")
            layer = layer if isinstance(layer, str) else None
            kind = kinds.get(layer, "") if layer is not None else ""
            if not kind and layer is not None and layer.upper() in (FLOW, CONTROL):
                kind = layer.upper()
            xy = [self.length(item[k], [*where, k], signed=True) if k in item else None for k in ("x", "y")]
            out.append(Port(label, layer, kind, xy[0], xy[1]))
        return tuple(out)

    def terminal(self, value, where, components: Mapping[str, Component]) -> Terminal:
        value = self.obj(value, where)
        cid = self.ident(value.get("component"), [*where, "component"])
        if cid not in components:
            raise self.fail([*where, "component"], f"`{cid}` is not a component of the chip")
        port = value.get("port")
        declared = {p.label for p in components[cid].ports}
        if isinstance(port, str) and port in declared:
            return Terminal(cid, port)
        key = (cid, json.dumps(port))
        if key not in self.undeclared:
            shown = json.dumps(port) if port is not None else "no port"
            message = (
                f"component `{cid}` declares no port {shown} (first named at {_jpath(where)}; declared: "
                f"{', '.join(sorted(declared)) or 'none'}); the connection ends at the component"
            )
            self.undeclared[key] = message
            self.warn(message, log=False)
        return Terminal(cid, None)

    def connections(
        self, items: list, kinds: Mapping[str, str], components: Mapping[str, Component]
    ) -> tuple[Connection, ...]:
        out, seen = [], {}
        for i, item in enumerate(items):
            where = ["connections", i]
            item = self.obj(item, where)
            nid = self.ident(item.get("id"), [*where, "id"])
            if nid in seen:
                raise self.fail([*where, "id"], f"`{nid}` is also the id of connections[{seen[nid]}]")
            seen[nid] = i
            if "layer" not in item:
                raise self.fail([*where, "layer"], "missing (the id of the layer the connection is on)")
            layer = self.ident(item["layer"], [*where, "layer"])
            if layer not in kinds:
                raise self.fail([*where, "layer"], f"`{layer}` is not a layer of the chip ({', '.join(kinds)})")
            if "source" not in item:
                raise self.fail([*where, "source"], "missing")
            source = self.terminal(item["source"], [*where, "source"], components)
            sinks = tuple(
                self.terminal(s, [*where, "sinks", k], components)
                for k, s in enumerate(self.lst(item.get("sinks", []), [*where, "sinks"]))
            )
            if not sinks:
                self.warn(f"{_jpath([*where, 'sinks'])}: connection `{nid}` has no sinks")
            params = item.get("params", {})
            params = self.obj(params, [*where, "params"]) if params is not None else {}
            width = None
            if "channelWidth" in params:
                width = self.length(params["channelWidth"], [*where, "params", "channelWidth"], positive=True)
            else:
                self.warn(f"{_jpath([*where, 'params', 'channelWidth'])}: missing; the channel width is not known")
            name = item.get("name")
            path_m, polylines = self.route(item, params, where)
            out.append(
                Connection(
                    id=nid,
                    name=name if isinstance(name, str) else nid,
                    layer=layer,
                    kind=kinds[layer],
                    source=source,
                    sinks=sinks,
                    width_m=width,
                    path_m=path_m,
                    polylines_m=polylines,
                    routes=self.routes(item, sinks, where),
                )
            )
        return tuple(out)

    def routes(self, item: dict, sinks: tuple[Terminal, ...], where) -> tuple[Route, ...]:
        """The per-sink polylines of ``paths[]`` (malformed ones are skipped; :meth:`route` warns)."""
        out = []
        paths = item.get("paths") or []
        for k, path in enumerate(paths if isinstance(paths, list) else []):
            wps = path.get("wayPoints") if isinstance(path, dict) else None
            at = [*where, "paths", k, "wayPoints"]
            pts = [self.point(q, [*at, e]) for e, q in enumerate(wps)] if isinstance(wps, list) else [None]
            if not pts or None in pts:
                continue
            points = [(x / UM_PER_M, y / UM_PER_M) for x, y in pts]
            points = [q for j, q in enumerate(points) if j == 0 or q != points[j - 1]]
            sink = path.get("sink")
            named = sink.get("component") if isinstance(sink, dict) else None
            match = [t for t in sinks if t.component == named]
            port = sink.get("port") if isinstance(sink, dict) else None
            exact = [t for t in match if t.port == port]
            out.append(Route((exact or match or [None])[0], tuple(points)))
        return tuple(out)

    def route(self, item: dict, params: dict, where) -> tuple[float | None, tuple]:
        """Routed length [m] of a connection and the polylines it is measured on, points in [m]
        (see :class:`Connection`); ``(None, ())`` if no route is given."""
        segments: list[tuple[tuple[float, float], tuple[float, float]]] = []
        polylines: list[tuple[tuple[float, float], ...]] = []
        given = params.get("segments") or []
        if not isinstance(given, list):
            self.warn(f"{_jpath([*where, 'params', 'segments'])}: not a list of segments; ignored")
            given = []
        for k, seg in enumerate(given):
            at = [*where, "params", "segments", k]
            ends = [self.point(p, [*at, e]) for e, p in enumerate(seg)] if isinstance(seg, list) else []
            if len(ends) == 2 and None not in ends:
                segments.append((ends[0], ends[1]))
                polylines.append((ends[0], ends[1]))
            else:
                self.warn(f"{_jpath(at)}: not a segment [[x, y], [x, y]]; ignored")
        paths = item.get("paths") or []
        for k, path in enumerate(paths if isinstance(paths, list) else []):
            at = [*where, "paths", k, "wayPoints"]
            wps = path.get("wayPoints") if isinstance(path, dict) else None
            pts = [self.point(q, [*at, e]) for e, q in enumerate(wps)] if isinstance(wps, list) else [None]
            if None in pts:
                self.warn(f"{_jpath(at)}: not a list of points [x, y]; ignored")
                continue
            segments += list(zip(pts, pts[1:]))
            if len(pts) > 1:
                polylines.append(tuple(pts))
        if not segments:
            wps = params.get("wayPoints") or []
            named = [
                (params.get("start"), ["params", "start"]),
                *((q, ["params", "wayPoints", e]) for e, q in enumerate(wps if isinstance(wps, list) else [])),
                (params.get("end"), ["params", "end"]),
            ]
            pts = [self.point(q, [*where, *at]) for q, at in named]
            if None in pts:
                return None, ()
            segments = list(zip(pts, pts[1:]))
            polylines = [tuple(pts)]
        in_m = tuple(tuple((x / UM_PER_M, y / UM_PER_M) for x, y in line) for line in polylines)
        return _union_length(segments) / UM_PER_M, in_m

    def valves(
        self, doc: dict, params: dict, components: Mapping[str, Component], connections: Mapping[str, Connection]
    ) -> tuple[Valve, ...]:
        entries: dict[str, _Entry] = {}
        places = []
        if doc.get("valves"):
            places.append("valves")
            for i, item in enumerate(self.lst(doc["valves"], ["valves"])):
                where = ["valves", i]
                item = self.obj(item, where)
                for key in ("componentid", "connectionid"):
                    if key not in item:
                        raise self.fail([*where, key], "missing")
                cid = self.ident(item["componentid"], [*where, "componentid"])
                nid = self.ident(item["connectionid"], [*where, "connectionid"])
                port = item.get("controlportid")
                entry = _Entry(
                    nid,
                    item.get("type"),
                    port if isinstance(port, str) else None,
                    [*where, "componentid"],
                    [*where, "connectionid"],
                    [*where, "type"],
                    [*where, "controlportid"],
                    _jpath(where),
                )
                self.add_valve(entries, cid, entry)
        for owner, prefix in ((doc, []), (params, ["params"])):
            if not owner.get("valveMap"):
                continue
            vmap = self.obj(owner["valveMap"], [*prefix, "valveMap"])
            tmap = self.obj(owner.get("valveTypeMap") or {}, [*prefix, "valveTypeMap"])
            places.append(_jpath([*prefix, "valveMap"]))
            for cid, nid in vmap.items():
                where = [*prefix, "valveMap", cid]
                entry = _Entry(
                    self.ident(nid, where),
                    tmap.get(cid),
                    None,
                    where,
                    where,
                    [*prefix, "valveTypeMap", cid],
                    where,
                    _jpath(where),
                )
                self.add_valve(entries, cid, entry)
            for cid in tmap:
                if cid not in vmap:
                    self.warn(
                        f"{_jpath([*prefix, 'valveTypeMap', cid])}: valve `{cid}` is not in the valveMap beside it"
                    )
        if len(places) > 1:
            self.warn(f"the valve map is given in {len(places)} places ({', '.join(places)}); merged, the first wins")
        out = []
        for cid, e in entries.items():
            if cid not in components:
                raise self.fail(e.at_component, f"valve `{cid}` is not a component of the chip")
            if e.connection not in connections:
                raise self.fail(
                    e.at_connection,
                    f"connection `{e.connection}` (closed by valve `{cid}`) is not a connection of the chip",
                )
            kind = e.kind
            if kind is None:
                self.warn(f"{_jpath(e.at_type)}: missing; valve `{cid}` taken as NORMALLY_OPEN")
                kind = "NORMALLY_OPEN"
            if kind not in ("NORMALLY_OPEN", "NORMALLY_CLOSED"):
                raise self.fail(e.at_type, f"{json.dumps(kind)[:60]} is neither NORMALLY_OPEN nor NORMALLY_CLOSED")
            if connections[e.connection].kind != FLOW:
                self.warn(
                    f"valve `{cid}` closes `{e.connection}`, a connection on a {connections[e.connection].kind} layer"
                )
            entity = components[cid].entity
            if normalised_entity(entity) not in VALVE_ENTITIES:
                self.warn(f"valve `{cid}` is a {entity or 'component without entity'}, not a valve entity")
            port = e.port
            if port is not None and port not in components:
                self.warn(f"{_jpath(e.at_port)}: `{port}` is not a component of the chip; ignored")
                port = None
            if port is None:
                port = _control_inlet(cid, connections.values())
            out.append(Valve(cid, e.connection, kind == "NORMALLY_OPEN", port, e.where))
        return tuple(out)

    def add_valve(self, entries: dict, cid: str, entry: "_Entry") -> None:
        """Add a valve map entry; a second entry for the same valve is a warning, the first wins."""
        first = entries.get(cid)
        if first is None:
            entries[cid] = entry
        elif first.connection != entry.connection:
            self.warn(
                f"{entry.where}: valve `{cid}` closes `{entry.connection}` here but `{first.connection}` at "
                f"{first.where}; the first is used"
            )

    def schema(self, doc: dict) -> None:
        """The published v1.2 schema's findings, as warnings (what the reader needs is checked
        before, with its own messages)."""
        errors = sorted(_validator().iter_errors(doc), key=lambda e: [str(p) for p in e.absolute_path])
        for e in errors[:MAX_SCHEMA_WARNINGS]:
            message = " ".join(e.message.split())
            if len(message) > 160:
                message = message[:157] + "..."
            self.warn(f"ParchMint v1.2 schema: {_jpath(list(e.absolute_path))}: {message}")
        if len(errors) > MAX_SCHEMA_WARNINGS:
            self.warn(f"ParchMint v1.2 schema: {len(errors) - MAX_SCHEMA_WARNINGS} more findings not listed")


@dataclass
class _Entry:
    """A valve map entry and the JSON paths of its parts (for messages)."""

    connection: str
    kind: Any
    port: str | None
    at_component: list
    at_connection: list
    at_type: list
    at_port: list
    where: str


def _control_inlet(valve: str, connections) -> str | None:
    """The far end of the first CONTROL connection that has ``valve`` at one end."""
    for c in connections:
        if c.kind != CONTROL:
            continue
        ends = [c.source, *c.sinks]
        if any(t.component == valve for t in ends):
            other = c.source.component if c.source.component != valve else None
            if other is None:
                other = next((t.component for t in c.sinks if t.component != valve), None)
            if other is not None:
                return other
    return None


def _union_length(segments) -> float:
    """Total length of the union of straight segments (in their unit): collinear axis-aligned pieces that
    overlap (the shared trunk of a net's paths) count once."""
    horizontal: dict[float, list[tuple[float, float]]] = {}
    vertical: dict[float, list[tuple[float, float]]] = {}
    oblique = set()
    for (x0, y0), (x1, y1) in segments:
        if (x0, y0) == (x1, y1):
            continue
        if y0 == y1:
            horizontal.setdefault(y0, []).append((min(x0, x1), max(x0, x1)))
        elif x0 == x1:
            vertical.setdefault(x0, []).append((min(y0, y1), max(y0, y1)))
        else:
            oblique.add(tuple(sorted(((x0, y0), (x1, y1)))))
    total = sum(math.dist(a, b) for a, b in oblique)
    for lines in (horizontal, vertical):
        for intervals in lines.values():
            end = -math.inf
            for lo, hi in sorted(intervals):
                if hi > end:
                    total += hi - max(lo, end)
                    end = hi
    return total


@lru_cache(maxsize=1)
def _validator() -> jsonschema.protocols.Validator:
    text = resources.files("coupling.files").joinpath("schemas", "parchmint_v1_2.schema.json").read_text("utf-8")
    schema = json.loads(text)
    cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft7Validator)
    return cls(schema)
