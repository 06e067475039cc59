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

A composite part whose membrane valves its params determine (a PUMP or PUMP3D:
:mod:`coupling.files.parchmint.composites`) adds one actuator per control port, ``<part>.<port>``,
at the end of the channel to that port, its pad as the footprint over the part's own flow channel
(``flowChannelWidth``). Other composites (a MUX, …), components of unknown entities, valve
components that are not in the valve map and valves no control connection reaches are listed in
:attr:`ChipNetwork.unmodelled` with the reason.

The parts: :mod:`.topology` (names, a net's channels as a tree, distances from the ports),
:mod:`.designs` (footprints and valve designs), :mod:`.network_toml` (the values as written).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Callable

from coupling.design import Design, DesignError, design_toml
from coupling.files.parchmint import (
    CONTROL,
    KNOWN_ENTITIES,
    VALVE_ENTITIES,
    Chip,
    Terminal,
    normalised_entity,
)
from pneumact_common.atomic import atomic_write_text

from .config import ChipConfig
from .designs import ChipNetworkError, composite_footprint, footprint, valve_design
from .network_toml import rounded, toml_value
from .topology import Channel, Names, connection_channels, distances, node_name
from .words import counted

__all__ = ["ChipNetworkError", "ValveRecord", "Unmodelled", "ChipNetwork", "network_of", "DESIGN_FOLDER"]

#: Folder of the valve designs, beside the network file.
DESIGN_FOLDER = "designs"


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
                lines += ["", f"[{sec}]", *(f"{k} = {toml_value(v)}" for k, v in self.data[sec].items())]
        for sec in ("supply", "vent", "solenoid", "tube", "channel", "actuator"):
            for item in self.data.get(sec, []):
                lines += ["", f"[[{sec}]]"]
                if sec == "actuator" and item["name"] in notes:
                    lines.append(f"# {notes[item['name']]}")
                lines += [f"{k} = {toml_value(v)}" for k, v in item.items()]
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
            f"{Path(self.source).name}: {counted(len(self.valves), 'valve')} ({closed} normally closed), "
            f"{counted(self.distinct_designs, 'distinct valve design')} (by membrane footprint and liquid channel), "
            f"{counted(count['solenoid'], 'control port')}, {counted(count['channel'], 'control channel')}",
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
                f"  design {d.name}: membrane {d.membrane.length_m * 1e6:g} × {d.membrane.width_m * 1e6:g} × "
                f"{d.membrane.thickness_m * 1e6:.4g} µm, "
                f"{side}; {counted(len(users), 'valve')}"
            )
        if self.unmodelled:
            lines.append(f"not modelled ({len(self.unmodelled)}):")
            lines += [f"  {u.component} ({u.entity or 'no entity'}): {u.reason}" for u in self.unmodelled]
        if self.warnings:
            lines.append(f"warnings ({len(self.warnings)}):")
            lines += [f"  {w}" for w in self.warnings]
        return "\n".join(lines) + "\n"


def network_of(chip: Chip, config: ChipConfig | None = None) -> ChipNetwork:
    """The control network of ``chip`` (see the module docstring); ``config`` defaults to the
    documented defaults of :mod:`coupling.commands.chip.config`."""
    config = config or ChipConfig()
    src = chip.source
    names = Names()
    warnings: list[str] = []
    unmodelled: list[Unmodelled] = []
    composites = {c.component: c for c in chip.composites}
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
            if not composites[c.id].expanded:
                unmodelled.append(
                    Unmodelled(
                        c.id,
                        c.entity,
                        f"a composite with control ports {', '.join(c.control_ports)}: its membrane valves are not "
                        f"expanded ({composites[c.id].reason}; its control lines end blocked at it)",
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
            return node_name(f"{t.component}.{t.port}")
        return node_name(t.component)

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
                "to": node_name(pid),
                "length_mm": config.port_tubing_m(pid) * 1e3,
                "bore_mm": tub["bore_mm"] * 1e3,
            }
        )
        port_of_node[node_name(pid)] = pid

    # control channels
    channels: list[Channel] = []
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
        channels += connection_channels(c, source, sinks, width, node, names, warnings, fail)

    # valves
    designs: dict[str, Design] = {}
    by_shape: dict[tuple, str] = {}
    dist = distances(channels, port_of_node)
    ending = {}
    for ch in channels:
        ending.setdefault(ch.end, ch)
    starting = {}
    for ch in channels:
        starting.setdefault(ch.start, ch)
    records = []
    act_cfg = config["actuator"]
    for site in _sites(chip, config):
        at = site.node
        ch, pos = (ending[at], ending[at].length_m) if at in ending else (starting.get(at), 0.0)
        if ch is None:
            unmodelled.append(Unmodelled(site.valve, site.entity, "a valve no control connection reaches"))
            continue
        try:
            long_m, short_m, how = site.footprint()
        except ChipNetworkError as exc:
            raise fail(str(exc)) from None
        liquid_w = site.liquid_width_m
        if not liquid_w:
            raise fail(f"valve `{site.valve}` closes connection `{site.flow}`, which gives no channelWidth")
        wet = config["liquid"]["kind"] != "none"
        shape = (round(long_m, 12), round(short_m, 12), round(liquid_w, 12) if wet else None)
        if shape not in by_shape:
            liquid = f"_liquid{liquid_w * 1e6:.6g}um" if wet else ""
            dname = names.new(f"valve_{long_m * 1e6:.6g}x{short_m * 1e6:.6g}um{liquid}")
            try:
                designs[f"{DESIGN_FOLDER}/{dname}.toml"] = valve_design(dname, long_m, short_m, liquid_w, config)
            except DesignError as exc:
                raise fail(f"valve `{site.valve}` ({how}) closing `{site.flow}`: {exc}") from None
            by_shape[shape] = dname
        dname = by_shape[shape]
        nc = config.valve_normally_closed(site.valve)
        normally_open = site.normally_open if nc is None else not nc
        note = "; ".join(x for x in (site.note, how if how != "params width × length" else "") if x)
        if not normally_open:
            note = "; ".join(
                x
                for x in (
                    note,
                    "normally closed: no vacuum supply opens it, its times are of its membrane's pressurisation",
                )
                if x
            )
        name = names.new(site.valve)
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
                valve=site.valve,
                entity=site.entity,
                actuator=name,
                control_port=reach[1] or site.control_port,
                flow_connection=site.flow,
                normally_open=normally_open,
                design=dname,
                length_m=long_m,
                width_m=short_m,
                liquid_width_m=liquid_w,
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
        data=rounded(data),
        designs=designs,
        valves=tuple(records),
        unmodelled=tuple(unmodelled),
        warnings=tuple(warnings),
    )


def _valve_ids(chip: Chip) -> set[str]:
    """The ids of the chip's valves: its valve map's components and its composites' membrane valves."""
    return {v.component for v in chip.valves} | {cv.id for c in chip.composites for cv in c.valves}


@dataclass(frozen=True)
class _Site:
    """A membrane valve to place: its id, entity, the ``node`` its control line reaches, the ``flow``
    channel it closes (a connection id, or a composite's own channel), its valve map type and
    control port (``None``: the one that reaches it), its footprint (``footprint()``: longer,
    shorter side [m], how found), the liquid channel's width [m] and a note for its row."""

    valve: str
    entity: str
    node: str
    flow: str
    normally_open: bool
    control_port: str | None
    footprint: Callable[[], tuple[float, float, str]]
    liquid_width_m: float | None
    note: str = ""


def _sites(chip: Chip, config: ChipConfig) -> list[_Site]:
    """Every membrane valve of ``chip``: those of its valve map, then those of its expanded composites."""
    comps = {c.id: c for c in chip.components}
    widths = {c.id: c.width_m for c in chip.connections}
    out = []
    for v in chip.valves:
        comp = comps[v.component]
        out.append(
            _Site(
                v.component,
                comp.entity,
                node_name(v.component),
                v.connection,
                v.normally_open,
                v.control_port,
                partial(footprint, comp, config),
                widths[v.connection],
            )
        )
    for c in chip.composites:
        for cv in c.valves:
            out.append(
                _Site(
                    cv.id,
                    cv.entity,
                    node_name(f"{cv.component}.{cv.control_port}"),
                    cv.flow_path,
                    True,
                    None,
                    partial(composite_footprint, cv, config),
                    cv.flow_width_m,
                    f"membrane valve of the {cv.entity} `{cv.component}` on its control port {cv.control_port}",
                )
            )
    return out
