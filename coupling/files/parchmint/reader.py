"""Walking a parsed ParchMint document: typed access, the checks and one-line messages of
:class:`ChipError`, layers, components, ports, connections, composites and the published v1.2
schema's findings as warnings (:func:`read_chip`)."""

from __future__ import annotations

import json
import logging
import os
import re
from functools import lru_cache
from importlib import resources
from types import MappingProxyType
from typing import Any, Mapping

import jsonschema

from pneumact_common.bounded import read_text
from pneumact_common.checks import is_number

from .composites import expand
from .model import (
    CONTROL,
    FLOW,
    KNOWN_ENTITIES,
    MAX_CHIP_BYTES,
    MAX_SIZE_M,
    UM_PER_M,
    VALVE_ENTITIES,
    Chip,
    ChipError,
    Component,
    Composite,
    Connection,
    Layer,
    Port,
    Terminal,
    normalised_entity,
)
from .model import json_path as _jpath
from .routes import Routes
from .valve_map import ValveMapReader

logger = logging.getLogger("coupling.files.parchmint")

#: A component parameter whose name ends so is a length [µm] and must be 0 ≤ value ≤ MAX_SIZE_M.
_SIZE_PARAM = re.compile(r"(width|length|height|radius|spacing|gap|depth|diameter)$", re.IGNORECASE)

#: At most this many schema findings are listed as warnings (the rest are counted).
MAX_SCHEMA_WARNINGS = 20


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


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number"
    )


class _Reader(Routes, ValveMapReader):
    """One pass over a parsed document; collects warnings, raises :class:`ChipError`."""

    def __init__(self, src: str, doc: Any):
        self.src = src
        self.doc = doc
        self.warnings: list[str] = []
        self.notes: list[str] = []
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

    def note(self, message: str) -> None:
        """Record ``message`` once as information (what the reader made of the chip; not a warning)."""
        if message not in self.notes:
            self.notes.append(message)
            logger.info("%s: %s", self.src, message)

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
            Composite(c.id, c.entity, c.control_ports, bool(parts), parts, reason)
            for c in components
            if c.control_ports and normalised_entity(c.entity) not in VALVE_ENTITIES | {"PORT"}
            for parts, reason in [expand(c)]
        )
        for comp in composites:
            head = f"component `{comp.component}` ({comp.entity}) is a composite with control ports " + ", ".join(
                comp.control_ports
            )
            if comp.expanded:
                self.note(f"{head}; expanded into its {len(comp.valves)} membrane valves from its params")
            else:
                self.warn(f"{head}; its membrane valves are not expanded: {comp.reason}")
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
            notes=tuple(self.notes),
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


@lru_cache(maxsize=1)
def _validator() -> jsonschema.protocols.Validator:
    text = resources.files("coupling.files").joinpath("schemas", "parchmint_v1_2.schema.json").read_text("utf-8")
    schema = json.loads(text)
    cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft7Validator)
    return cls(schema)
