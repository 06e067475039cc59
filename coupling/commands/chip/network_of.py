"""The control network of a ParchMint chip, as a ``pneumact network`` file a user can edit and rerun.

:func:`network_of` turns a :class:`coupling.files.parchmint.Chip` and a chip configuration
(:mod:`coupling.commands.chip.config`) into a :class:`ChipNetwork`:

- each CONTROL-layer port is a supply line: the one ``[[supply]]``, a ``[[solenoid]]`` and a
  ``[[tube]]`` to the port (the solenoid, tubing and schedule from the configuration; an inverted
  port swaps its on and off commands);
- each CONTROL connection is a ``[[channel]]`` as long as its routed path and as wide as its
  ``channelWidth`` (height from the configuration). A net with several sinks branches where its
  per-sink paths part: the paths are merged into a tree (a shared stretch is one channel, a
  junction node where they diverge, one branch per sink), so the channels add up to the routed
  length and every sink's distance from the port is its own path's length. A net without per-sink
  paths is one channel of its routed length with every sink at its end (a warning);
- each valve of the valve map is an ``[[actuator]]`` at the end of the channel that reaches it,
  with a valve design (written beside the network): membrane footprint from the component's
  params, gas chamber of that footprint and the control height, and a liquid channel of the
  width of the flow connection it closes (depth and profile from the configuration).

Footprints: a rectangular valve (VALVE) is ``width`` × ``length``; its longer side spans the flow
channel, which runs along the shorter one (the design's ``liquid.direction = "y"`` with the
longer side as the membrane's length). A circular valve (VALVE3D, ``valveRadius``) becomes a
square (:data:`coupling.commands.chip.config.CIRCLE_SIDE_PER_RADIUS`): by default the square of
the same small-deflection centre stiffness, since the closing is decided by how far the centre
travels against the liquid channel. A valve without these params takes its component's x-span ×
y-span, and without those it is a :class:`ChipNetworkError`; so is a valve whose flow connection
gives no ``channelWidth`` (the liquid channel's width), or a liquid channel wider than the membrane.

Normally closed valves (valve map type, or ``[valve.ID] normally_closed``) are actuators like the
others (their chamber loads the control line as much); the network has no vacuum supply to open
them, so their rows time the pressurisation of their membrane (said in their note).

Composites (PUMP, MUX, …), components of unknown entities, valve components that are not in the
valve map and valves no control connection reaches are listed in :attr:`ChipNetwork.unmodelled`
with the reason.
"""

from __future__ import annotations

import heapq
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from coupling.design import Design, DesignError, design_toml, preset
from coupling.files.parchmint import (
    CONTROL,
    KNOWN_ENTITIES,
    VALVE_ENTITIES,
    Chip,
    Component,
    Connection,
    Terminal,
    normalised_entity,
)
from pneumact_common.atomic import atomic_write_text

from .config import CIRCLE_SIDE_PER_RADIUS, ChipConfig

__all__ = ["ChipNetworkError", "ValveRecord", "Unmodelled", "ChipNetwork", "network_of", "DESIGN_FOLDER"]

#: Folder of the valve designs, beside the network file.
DESIGN_FOLDER = "designs"

#: Two points closer than this [m] are the same point when per-sink paths are merged.
_SAME_POINT_M = 1e-9

_CIRCULAR = frozenset({"VALVE3D", "CIRCLEVALVE"})


class ChipNetworkError(ValueError):
    """A chip cannot be turned into a control network; the one-line message names the file and the item."""


@dataclass(frozen=True)
class ValveRecord:
    """A modelled valve: its component id and ``entity``, the ``actuator`` name in the network, the
    ``control_port`` reaching it, the ``flow_connection`` it closes, ``normally_open``, its
    ``design`` name, membrane ``length_m`` × ``width_m`` (the longer side first), the
    ``liquid_width_m`` of the flow channel, the on-chip ``control_path_m`` from its port and a ``note``."""

    valve: str
    entity: str
    actuator: str
    control_port: str | None
    flow_connection: str
    normally_open: bool
    design: str
    length_m: float
    width_m: float
    liquid_width_m: float
    control_path_m: float
    note: str = ""


@dataclass(frozen=True)
class Unmodelled:
    """A component the network does not model and why."""

    component: str
    entity: str
    reason: str


@dataclass(frozen=True)
class ChipNetwork:
    """The control network of a chip: ``data`` the ``pneumact network`` mapping (display units, as
    in the file), ``designs`` the valve designs by file name (relative to the network file),
    ``valves`` and ``unmodelled`` as listed, ``warnings`` of the build."""

    name: str
    source: str
    data: dict
    designs: dict[str, Design]
    valves: tuple[ValveRecord, ...]
    unmodelled: tuple[Unmodelled, ...]
    warnings: tuple[str, ...] = ()

    def toml_text(self) -> str:
        """The network as a ``pneumact network`` TOML file."""
        lines = [
            f"# The control network of the ParchMint chip {Path(self.source).name} (pneumact chip).",
            "# Edit and rerun with `pneumact network FILE`; the valve designs are in designs/.",
        ]
        notes = {v.actuator: v.note for v in self.valves if v.note}
        for sec in ("network", "schedule"):
            if self.data.get(sec):
                lines += ["", f"[{sec}]", *(f"{k} = {_toml(v)}" for k, v in self.data[sec].items())]
        for sec in ("supply", "vent", "solenoid", "tube", "channel", "actuator"):
            for item in self.data.get(sec, []):
                lines += ["", f"[[{sec}]]"]
                if sec == "actuator" and item["name"] in notes:
                    lines.append(f"# {notes[item['name']]}")
                lines += [f"{k} = {_toml(v)}" for k, v in item.items()]
        return "\n".join(lines) + "\n"

    def design_texts(self) -> dict[str, str]:
        """Each valve design as a design TOML file, by path relative to the network file."""
        return {path: design_toml(d) for path, d in self.designs.items()}

    def write(self, folder: str | Path, *, filename: str = "network.toml") -> Path:
        """Write the network file and its designs into ``folder``; returns the network file's path."""
        folder = Path(folder)
        (folder / DESIGN_FOLDER).mkdir(parents=True, exist_ok=True)
        for path, text in self.design_texts().items():
            atomic_write_text(folder / path, text)
        return atomic_write_text(folder / filename, self.toml_text())

    @property
    def distinct_designs(self) -> int:
        return len(self.designs)

    def summary_text(self) -> str:
        """What was built: valves, distinct valve designs, lines, and what was not modelled and why."""
        count = {sec: len(self.data.get(sec, [])) for sec in ("solenoid", "channel", "actuator")}
        closed = sum(not v.normally_open for v in self.valves)
        lines = [
            f"{Path(self.source).name}: {len(self.valves)} valves ({closed} normally closed), "
            f"{self.distinct_designs} distinct valve designs (by membrane footprint and liquid channel), "
            f"{count['solenoid']} control ports, {count['channel']} control channels",
        ]
        for d in self.designs.values():
            users = [v.valve for v in self.valves if v.design == d.name]
            side = (
                f"liquid channel {d.liquid.width_m * 1e6:g} µm wide, {d.liquid.depth_m * 1e6:g} µm deep "
                f"({d.liquid.profile})"
                if d.liquid.kind != "none"
                else "no liquid side"
            )
            lines.append(
                f"  design {d.name}: membrane {d.membrane.length_m * 1e6:g} × {d.membrane.width_m * 1e6:g} µm, "
                f"{side}; {len(users)} valves"
            )
        if self.unmodelled:
            lines.append(f"not modelled ({len(self.unmodelled)}):")
            lines += [f"  {u.component} ({u.entity or 'no entity'}): {u.reason}" for u in self.unmodelled]
        if self.warnings:
            lines.append(f"warnings ({len(self.warnings)}):")
            lines += [f"  {w}" for w in self.warnings]
        return "\n".join(lines) + "\n"


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(_round(v))
    return repr(v)


def _rounded(v):
    """``v`` with every float rounded by :func:`_round` (so the mapping is what its file says)."""
    if isinstance(v, dict):
        return {k: _rounded(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_rounded(x) for x in v]
    return _round(v) if isinstance(v, float) else v


def _round(x: float) -> float:
    """Display value without the binary noise of the SI round trip (12 significant digits)."""
    return float(f"{x:.12g}")


# ---------------------------------------------------------------------------------------------
# names


class _Names:
    """Network element and node names from component ids: no spaces, slashes, commas, # or @, unique."""

    def __init__(self) -> None:
        self.used: set[str] = set()

    def new(self, text: str) -> str:
        base = re.sub(r"[/\\,#@\s\"']", "_", text) or "_"
        name, k = base, 1
        while name in self.used:
            k += 1
            name = f"{base}~{k}"
        self.used.add(name)
        return name


def _node_name(text: str) -> str:
    """The node of a component (or a composite's port): ``node.<id>``, unsafe characters replaced."""
    return "node." + re.sub(r"[/\\,#@\s\"']", "_", text)


# ---------------------------------------------------------------------------------------------
# valve designs


def _param(comp: Component, *names: str) -> float | None:
    """The first of ``names`` in the component's params that is a positive number [µm] → [m]."""
    for n in names:
        v = comp.params.get(n)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
            return float(v) * 1e-6
    return None


def footprint(comp: Component, config: ChipConfig) -> tuple[float, float, str]:
    """(longer side, shorter side [m], how it was found) of a valve component's membrane."""
    entity = normalised_entity(comp.entity)
    if entity in _CIRCULAR:
        radius = _param(comp, "valveRadius", "radius")
        if radius is not None:
            side = CIRCLE_SIDE_PER_RADIUS[config["membrane"]["circle_as"]] * radius
            return side, side, f"circle r = {radius * 1e6:g} µm as a {config['membrane']['circle_as']} square"
    else:
        w, l_ = _param(comp, "width"), _param(comp, "length")
        if w is not None and l_ is not None:
            return max(w, l_), min(w, l_), "params width × length"
    if comp.x_span_m and comp.y_span_m and comp.x_span_m > 0 and comp.y_span_m > 0:
        a, b = comp.x_span_m, comp.y_span_m
        return max(a, b), min(a, b), "no footprint params: the component's x-span × y-span"
    need = "valveRadius" if entity in _CIRCULAR else "width and length"
    raise ChipNetworkError(f"valve `{comp.id}` ({comp.entity}) has no footprint: its params give no {need} (µm)")


def _design(name: str, long_m: float, short_m: float, liquid_w_m: float, config: ChipConfig) -> Design:
    base = preset("physical")
    mem, liq, act = config["membrane"], config["liquid"], config["actuator"]
    return replace(
        base,
        name=name,
        membrane=replace(base.membrane, length_m=long_m, width_m=short_m, thickness_m=mem["thickness_um"]),
        material=replace(base.material, young_pa=mem["young_mpa"]),
        chamber=replace(base.chamber, length_m=long_m, width_m=short_m, height_m=config["control"]["height_um"]),
        liquid=replace(
            base.liquid,
            kind=liq["kind"],
            width_m=liquid_w_m,
            depth_m=liq["depth_um"],
            direction="y",
            profile=liq["profile"],
            pressure_pa=liq["pressure_kpa"],
        ),
        fem=replace(base.fem, level=act["level"]),
    )


# ---------------------------------------------------------------------------------------------
# the control graph


@dataclass
class _Channel:
    name: str
    start: str
    end: str
    length_m: float
    width_m: float


def _same(p, q) -> bool:
    return math.dist(p, q) <= _SAME_POINT_M


def _shared_length(a: tuple, b: tuple) -> float:
    """Length [m] of the common start of two polylines from the same point."""

    def marks(poly):
        s, out = 0.0, [0.0]
        for p, q in zip(poly, poly[1:]):
            s += math.dist(p, q)
            out.append(s)
        return out

    def at(poly, cum, s):
        for k in range(len(poly) - 1):
            if s <= cum[k + 1] + _SAME_POINT_M:
                seg = cum[k + 1] - cum[k]
                f = 0.0 if seg == 0 else min(1.0, max(0.0, (s - cum[k]) / seg))
                return (poly[k][0] + f * (poly[k + 1][0] - poly[k][0]), poly[k][1] + f * (poly[k + 1][1] - poly[k][1]))
        return poly[-1]

    if not a or not b or not _same(a[0], b[0]):
        return 0.0
    ca, cb = marks(a), marks(b)
    end = min(ca[-1], cb[-1])
    breaks = sorted({s for s in ca + cb if s <= end} | {end})
    shared = 0.0
    for s in breaks[1:]:
        if not _same(at(a, ca, s), at(b, cb, s)):
            return shared
        shared = s
    return shared


def _tree(routes: list[tuple[str, tuple, float]], root: str, name: str, names: _Names, width: float):
    """Channels of a net whose per-sink paths (``(sink node, polyline, length)``) start at ``root``:
    a shared stretch is one channel, a junction where paths part, a branch per sink."""
    n = len(routes)
    shared = [
        [routes[i][2] if i == j else _shared_length(routes[i][1], routes[j][1]) for j in range(n)] for i in range(n)
    ]
    channels: list[_Channel] = []
    junctions = [0]

    def grow(group: list[int], s0: float, start: str) -> None:
        if len(group) == 1:
            i = group[0]
            channels.append(
                _Channel(names.new(f"{name}.{len(channels) + 1}"), start, routes[i][0], routes[i][2] - s0, width)
            )
            return
        s1 = min(shared[i][j] for i in group for j in group if i != j)
        ending = [i for i in group if routes[i][2] <= s1 + _SAME_POINT_M]
        if s1 - s0 > _SAME_POINT_M or ending:
            if ending:
                node = routes[ending[0]][0]
            else:
                junctions[0] += 1
                node = _node_name(f"{name}.j{junctions[0]}")
            channels.append(_Channel(names.new(f"{name}.{len(channels) + 1}"), start, node, s1 - s0, width))
            for i in ending[1:]:  # sinks at the same point: joined by channels of no length
                channels.append(_Channel(names.new(f"{name}.{len(channels) + 1}"), node, routes[i][0], 0.0, width))
            start = node
        rest = [i for i in group if i not in ending]
        clusters: list[list[int]] = []
        for i in rest:  # paths that share more than s1 go on together
            for c in clusters:
                if shared[i][c[0]] > s1 + _SAME_POINT_M:
                    c.append(i)
                    break
            else:
                clusters.append([i])
        for c in clusters:
            grow(c, s1, start)

    grow(list(range(n)), 0.0, root)
    return channels


def network_of(chip: Chip, config: ChipConfig | None = None) -> ChipNetwork:
    """The control network of ``chip`` (see the module docstring); ``config`` defaults to the
    documented defaults of :mod:`coupling.commands.chip.config`."""
    config = config or ChipConfig()
    src = chip.source
    names = _Names()
    warnings: list[str] = []
    unmodelled: list[Unmodelled] = []
    comps = {c.id: c for c in chip.components}
    conns = {c.id: c for c in chip.connections}
    composites = {c.component for c in chip.composites}
    ports = set(chip.control_ports)

    def fail(message: str) -> ChipNetworkError:
        return ChipNetworkError(f"{src}: {message}")

    for kind, given, known in (("valve", config.valves, _valve_ids(chip)), ("port", config.ports, ports)):
        for cid in given:
            if cid not in known:
                warnings.append(f"{config.source}: [{kind}.{cid}] names no {kind} of the chip; ignored")

    # what is not modelled
    in_map = {v.component for v in chip.valves}
    for c in chip.components:
        entity = normalised_entity(c.entity)
        if c.id in composites:
            unmodelled.append(
                Unmodelled(
                    c.id,
                    c.entity,
                    f"a composite with control ports {', '.join(c.control_ports)}: its membrane valves are not "
                    "expanded (its control lines end blocked at it)",
                )
            )
        elif entity not in KNOWN_ENTITIES:
            unmodelled.append(Unmodelled(c.id, c.entity, "an entity pneumact does not know"))
        elif entity in VALVE_ENTITIES and c.id not in in_map:
            unmodelled.append(
                Unmodelled(c.id, c.entity, "a valve that is not in the valve map: it closes no known channel")
            )

    def node(t: Terminal) -> str:
        """Ports, valves and junction parts are one node each; a composite's control ports are apart."""
        if t.component in composites and t.port is not None:
            return _node_name(f"{t.component}.{t.port}")
        return _node_name(t.component)

    # supply lines
    data: dict[str, Any] = {
        "network": {"name": names.new(chip.name or Path(src).stem), "t_end_ms": config["schedule"]["t_end_ms"] * 1e3},
        "supply": [{"name": names.new("supply"), "pressure_kpa": config["supply"]["pressure_kpa"] / 1e3}],
        "vent": [{"name": names.new("atm")}],
        "solenoid": [],
        "tube": [],
        "channel": [],
        "actuator": [],
    }
    sol, tub = config["solenoid"], config["tubing"]
    off_ms = config["schedule"]["off_ms"] * 1e3
    port_of_node: dict[str, str] = {}
    for pid in chip.control_ports:
        sv = names.new(f"sv_{pid}")
        on, off = ([off_ms], []) if config.port_inverted(pid) else ([0.0], [off_ms])
        data["solenoid"].append(
            {
                "name": sv,
                "supply": data["supply"][0]["name"],
                "vent": data["vent"][0]["name"],
                "outlet": f"{sv}.out",
                "flow": "iso6358",
                "sonic_conductance_dm3_s_bar": sol["sonic_conductance_dm3_s_bar"],
                "critical_ratio": sol["critical_ratio"],
                "delay_ms": sol["delay_ms"] * 1e3,
                "on_ms": on,
                "off_ms": off,
            }
        )
        data["tube"].append(
            {
                "name": names.new(f"tube_{pid}"),
                "from": f"{sv}.out",
                "to": _node_name(pid),
                "length_mm": config.port_tubing_m(pid) * 1e3,
                "bore_mm": tub["bore_mm"] * 1e3,
            }
        )
        port_of_node[_node_name(pid)] = pid

    # control channels
    channels: list[_Channel] = []
    height = config["control"]["height_um"]
    for c in chip.connections:
        if c.kind != CONTROL:
            continue
        width = c.width_m if c.width_m else config["control"]["width_um"]
        if not c.width_m:
            warnings.append(f"connection `{c.id}`: no channelWidth; {width * 1e6:g} µm ([control] width_um)")
        source, sinks = c.source, list(c.sinks)
        if source.component not in ports and len(sinks) == 1 and sinks[0].component in ports:
            source, sinks = sinks[0], [source]
        if not sinks:
            continue
        channels += _connection_channels(c, source, sinks, width, node, names, warnings, fail)

    # valves
    designs: dict[str, Design] = {}
    by_shape: dict[tuple, str] = {}
    dist = _distances(channels, port_of_node)
    ending = {}
    for ch in channels:
        ending.setdefault(ch.end, ch)
    starting = {}
    for ch in channels:
        starting.setdefault(ch.start, ch)
    records = []
    act_cfg = config["actuator"]
    for v in chip.valves:
        comp = comps[v.component]
        at = _node_name(v.component)
        ch, pos = (ending[at], ending[at].length_m) if at in ending else (starting.get(at), 0.0)
        if ch is None:
            unmodelled.append(Unmodelled(v.component, comp.entity, "a valve no control connection reaches"))
            continue
        try:
            long_m, short_m, how = footprint(comp, config)
        except ChipNetworkError as exc:
            raise fail(str(exc)) from None
        flow = conns[v.connection]
        if not flow.width_m:
            raise fail(f"valve `{v.component}` closes connection `{v.connection}`, which gives no channelWidth")
        wet = config["liquid"]["kind"] != "none"
        shape = (round(long_m, 12), round(short_m, 12), round(flow.width_m, 12) if wet else None)
        if shape not in by_shape:
            liquid = f"_liquid{flow.width_m * 1e6:.6g}um" if wet else ""
            dname = names.new(f"valve_{long_m * 1e6:.6g}x{short_m * 1e6:.6g}um{liquid}")
            try:
                designs[f"{DESIGN_FOLDER}/{dname}.toml"] = _design(dname, long_m, short_m, flow.width_m, config)
            except DesignError as exc:
                raise fail(f"valve `{v.component}` ({how}) closing `{v.connection}`: {exc}") from None
            by_shape[shape] = dname
        dname = by_shape[shape]
        nc = config.valve_normally_closed(v.component)
        normally_open = v.normally_open if nc is None else not nc
        note = how if how != "params width × length" else ""
        if not normally_open:
            note = "; ".join(
                x
                for x in (
                    note,
                    "normally closed: no vacuum supply opens it, its times are of its membrane's pressurisation",
                )
                if x
            )
        name = names.new(v.component)
        actuator = {
            "name": name,
            "channel": ch.name,
            "position_um": pos * 1e6,
            "design": f"{DESIGN_FOLDER}/{dname}.toml",
        }
        if act_cfg["closing_pressure_kpa"]:
            actuator["closing_pressure_kpa"] = act_cfg["closing_pressure_kpa"] / 1e3
        if act_cfg["opening_pressure_kpa"]:
            actuator["opening_pressure_kpa"] = act_cfg["opening_pressure_kpa"] / 1e3
        data["actuator"].append(actuator)
        reach = dist.get(ch.end if pos > 0 or ch.length_m == 0 else ch.start, (math.inf, None))
        records.append(
            ValveRecord(
                valve=v.component,
                entity=comp.entity,
                actuator=name,
                control_port=reach[1] or v.control_port,
                flow_connection=v.connection,
                normally_open=normally_open,
                design=dname,
                length_m=long_m,
                width_m=short_m,
                liquid_width_m=flow.width_m,
                control_path_m=reach[0],
                note=note,
            )
        )

    # a channel end nothing else uses is a blocked end
    use: dict[str, int] = {}
    for ch in channels:
        use[ch.start] = use.get(ch.start, 0) + 1
        use[ch.end] = use.get(ch.end, 0) + 1
    for t in data["tube"]:
        use[t["to"]] = use.get(t["to"], 0) + 1
    for t in data["tube"]:
        if use[t["to"]] == 1:
            t["to"] = ""
    for ch in channels:
        data["channel"].append(
            {
                "name": ch.name,
                "from": ch.start,
                "to": ch.end if use[ch.end] > 1 else "",
                "length_um": ch.length_m * 1e6,
                "width_um": ch.width_m * 1e6,
                "height_um": height * 1e6,
            }
        )
    return ChipNetwork(
        name=data["network"]["name"],
        source=src,
        data=_rounded(data),
        designs=designs,
        valves=tuple(records),
        unmodelled=tuple(unmodelled),
        warnings=tuple(warnings),
    )


def _valve_ids(chip: Chip) -> set[str]:
    """The component ids of the chip's valve map."""
    return {v.component for v in chip.valves}


def _connection_channels(c: Connection, source, sinks, width, node, names, warnings, fail) -> list[_Channel]:
    """The channels of one control connection from ``source`` to ``sinks``."""
    root = node(source)
    if len(sinks) == 1:
        length = c.path_m
        if length is None and c.routes:
            length = c.routes[0].length_m
        if length is None:
            raise fail(f"connection `{c.id}` gives no routed path (params.segments, paths or wayPoints)")
        return [_Channel(names.new(c.id), root, node(sinks[0]), length, width)]
    routes = []
    for t in sinks:
        r = next((r for r in c.routes if r.sink is not None and r.sink.component == t.component), None)
        if r is None:
            break
        routes.append((node(t), r.points_m, r.length_m))
    if len(routes) == len(sinks):
        return _tree(routes, root, c.id, names, width)
    if c.path_m is None:
        raise fail(f"connection `{c.id}` gives no routed path (params.segments, paths or wayPoints)")
    warnings.append(
        f"connection `{c.id}`: no path per sink; one channel of its routed length {c.path_m * 1e3:g} mm "
        "with every sink at its end"
    )
    junction = _node_name(f"{c.id}.end")
    out = [_Channel(names.new(c.id), root, junction, c.path_m, width)]
    out += [_Channel(names.new(f"{c.id}.{k + 1}"), junction, node(t), 0.0, width) for k, t in enumerate(sinks)]
    return out


def _distances(channels: list[_Channel], roots: dict[str, str]) -> dict[str, tuple[float, str]]:
    """Shortest on-chip distance of every node from a port node and that port's id (Dijkstra)."""
    adj: dict[str, list[tuple[str, float]]] = {}
    for ch in channels:
        adj.setdefault(ch.start, []).append((ch.end, ch.length_m))
        adj.setdefault(ch.end, []).append((ch.start, ch.length_m))
    best: dict[str, tuple[float, str]] = {}
    heap = [(0.0, n, port) for n, port in sorted(roots.items())]
    while heap:
        d, n, port = heapq.heappop(heap)
        if n in best:
            continue
        best[n] = (d, port)
        for m, length in adj.get(n, []):
            if m not in best:
                heapq.heappush(heap, (d + length, m, port))
    return best
