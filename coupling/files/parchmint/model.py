"""The chip as read from a ParchMint file: frozen dataclasses in SI, the entity tables, the limits,
:class:`ChipError` and the JSON path of an item in messages."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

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


class ChipError(ValueError):
    """A chip file cannot be read; the one-line message names the file and the JSON path."""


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
class CompositeValve:
    """A membrane valve of a composite part: ``id`` (``<component id>.<control port label>``), the
    ``component`` and its ``entity``, the ``control_port`` label of the part that drives it, its pad
    (``width_m`` across the flow channel × ``length_m`` along it, or ``radius_m`` for a circle,
    the other ``None``), the ``flow_width_m`` of the part's flow channel, ``flow_path`` the part's
    own channel it closes (``<component id>:<flow port>-<flow port>``) and ``position_m`` its centre
    in the chip [m] (``None`` if the chip does not place it)."""

    id: str
    component: str
    entity: str
    control_port: str
    width_m: float | None
    length_m: float | None
    radius_m: float | None
    flow_width_m: float
    flow_path: str
    position_m: tuple[float, float] | None


@dataclass(frozen=True)
class Composite:
    """A composite part with control ports (a PUMP, MUX, …): its ``component`` id, ``entity`` and
    the labels of its ``control_ports``. ``expanded``: its membrane valves are known from its params
    (:mod:`.composites`), listed in ``valves``; otherwise ``reason`` says why not. They are never
    among :attr:`Chip.valves` (the valve map), which names whole components."""

    component: str
    entity: str
    control_ports: tuple[str, ...]
    expanded: bool = False
    valves: tuple[CompositeValve, ...] = ()
    reason: str = ""


@dataclass(frozen=True)
class Chip:
    """A ParchMint chip read by :func:`read_chip` (SI lengths).

    ``source`` is the file, ``name`` and ``version`` as written; ``control_ports`` the ids of the
    PORT components on a CONTROL layer (the chip's control inlets); ``warnings`` one line each,
    in the order found; ``notes`` what the reader made of the chip that is no deviation (a
    composite expanded into its membrane valves), one line each.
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
    notes: tuple[str, ...] = field(default=())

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


def normalised_entity(entity: str) -> str:
    """An entity name compared with :data:`KNOWN_ENTITIES`: upper case, without spaces, ``_`` or ``-``."""
    return re.sub(r"[\s_\-]", "", entity).upper()


def json_path(parts) -> str:
    """JSON path ``components[12].ports[0].label`` of a sequence of keys and indices."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(the document)"
