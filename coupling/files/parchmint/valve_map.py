"""The valve map of a ParchMint chip, wherever the file puts it: the top-level ``valves`` list
(v1.2), the top-level ``valveMap`` / ``valveTypeMap`` (v1.1) or ``params.valveMap`` /
``params.valveTypeMap`` (3DuF) (:class:`ValveMapReader`, a part of the reader)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping

from .model import CONTROL, FLOW, VALVE_ENTITIES, Component, Connection, Valve, normalised_entity
from .model import json_path as _jpath


class ValveMapReader:
    """The valve map readers of :class:`coupling.files.parchmint.reader._Reader` (they use its
    ``fail``, ``warn``, ``obj``, ``lst`` and ``ident``)."""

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
