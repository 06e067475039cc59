"""Chip configuration (``--config CHIP.toml``): what a ParchMint file does not say about a chip.

A ParchMint chip gives the geometry in the plane (footprints, routed paths, channel widths); the
control network also needs the supply, the solenoids and tubing off the chip, the channel heights,
the membrane and the liquid channels' depth and profile. Each key below carries its unit in its
name, has a default, a range and a doc line; the file is validated once on load (one-line
:class:`ChipConfigError` naming the file and the key). :func:`template_text` prints every key.

Per-item settings are tables named by the chip's component ids::

    [valve.v3]
    normally_closed = true     # overrides the valve map's type
    [port.cp4]
    inverted = true            # the solenoid pressurises the port when its command is 0
    tubing_length_mm = 250     # this port's tubing

The default membrane (``[membrane] thickness_um = "auto"``) is :data:`THICKNESS_PER_SIDE` of the
valve's shorter side, at least :data:`MIN_AUTO_THICKNESS_UM`: 15 µm for a 100 µm wide valve, the
thin spin-coated PDMS layer between the flow and control layers of multilayer soft lithography
(MLSI), which is 10-20 µm for valves of 100-300 µm, so that a valve closes its flow channel well
below the supply. One fixed thickness does not fit every chip: the pressure a valve needs to
close grows about as the cube of the membrane's thickness over the fourth power of its width, so
the 40 µm of a thick membrane never closes a 100 µm valve at the 80 kPa default supply, while
15 µm on a millimetre valve (chips drawn for milled or laminated devices) is a mesh of millions of
FEM unknowns. Scaled with the valve, the membrane keeps the valve's proportions of an MLSI valve
and its FEM the same size. A chip whose membrane is known gives it in ``[membrane] thickness_um``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping

from coupling.design import read_toml
from coupling.design.tables import TableKey, read_table, show_value, si_value, template_line

__all__ = [
    "ChipConfigError",
    "ChipConfig",
    "SECTIONS",
    "ITEM_SECTIONS",
    "THICKNESS_PER_SIDE",
    "MIN_AUTO_THICKNESS_UM",
    "membrane_thickness_m",
    "load_chip_config",
    "config_from_mapping",
]


class ChipConfigError(ValueError):
    """A chip configuration is invalid; the one-line message names the file, the key and the range."""


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _within(lo: float, hi: float, *, lo_open: bool = False) -> Callable[[Any], bool]:
    return lambda v: _num(v) and (lo < v if lo_open else lo <= v) and v <= hi


def _choice(*options: str) -> Callable[[Any], bool]:
    return lambda v: v in options


def _bool(v) -> bool:
    return isinstance(v, bool)


#: Circular membranes (VALVE3D ``valveRadius``) on the rectangular membrane model: the square of
#: the same small-deflection centre stiffness (clamped plates: w0 = q r⁴/(64 D) for the circle,
#: 0.00126 q a⁴/D for the square, so a = (64 × 0.00126)^(-1/4) r = 1.877 r), or of the same area
#: (a = √π r = 1.772 r).
CIRCLE_SIDE_PER_RADIUS = {"equal_deflection": (64 * 0.00126) ** -0.25, "equal_area": math.sqrt(math.pi)}

#: ``thickness_um = "auto"``: the membrane is this fraction of the valve's shorter side ...
THICKNESS_PER_SIDE = 0.15
#: ... and at least this thick [µm].
MIN_AUTO_THICKNESS_UM = 10.0

SECTIONS: dict[str, list[TableKey]] = {
    "supply": [
        TableKey("pressure_kpa", 1e3, 80.0, "0 < p ≤ 1000", _within(0, 1000, lo_open=True), "regulated gauge pressure"),
    ],
    "solenoid": [
        TableKey(
            "sonic_conductance_dm3_s_bar",
            None,
            0.02,
            "0 < C ≤ 100",
            _within(0, 100, lo_open=True),
            "ISO 6358 sonic conductance C of each port's 3/2 solenoid valve",
        ),
        TableKey("critical_ratio", 1.0, 0.3, "0 ≤ b < 0.999", lambda v: _num(v) and 0 <= v < 0.999, "ISO 6358 b"),
        TableKey("delay_ms", 1e-3, 3.0, "0 … 1000", _within(0, 1000), "switching delay between command and valve"),
    ],
    "tubing": [
        TableKey(
            "length_mm", 1e-3, 1000.0, "0 … 100000 (0: no tubing)", _within(0, 1e5), "tubing from solenoid to port"
        ),
        TableKey("bore_mm", 1e-3, 0.5, "0 < d ≤ 20", _within(0, 20, lo_open=True), "tubing inner diameter"),
    ],
    "control": [
        TableKey("height_um", 1e-6, 50.0, "0 < h ≤ 5000", _within(0, 5000, lo_open=True), "control channel height"),
        TableKey(
            "width_um",
            1e-6,
            100.0,
            "0 < w ≤ 20000",
            _within(0, 20000, lo_open=True),
            "width of a control connection that gives no channelWidth",
        ),
    ],
    "membrane": [
        TableKey(
            "thickness_um",
            1e-6,
            "auto",
            '"auto" or 1 … 2000',
            lambda v: v == "auto" or _within(1, 2000)(v),
            f"PDMS membrane thickness; auto: {THICKNESS_PER_SIDE:g} × the valve's shorter side, at least "
            f"{MIN_AUTO_THICKNESS_UM:g} µm (15 µm for a 100 µm valve: the thin spin-coated membrane of multilayer soft "
            "lithography)",
        ),
        TableKey(
            "young_mpa", 1e6, 0.75, "0.001 … 10000", _within(1e-3, 1e4), "Young's modulus of the (neo-Hookean) PDMS"
        ),
        TableKey(
            "circle_as",
            None,
            "equal_deflection",
            '"equal_deflection" or "equal_area"',
            _choice(*CIRCLE_SIDE_PER_RADIUS),
            "the square a circular valve (VALVE3D) is modelled as: side 1.877 r (same centre deflection of a "
            "clamped plate) or 1.772 r (same area)",
        ),
    ],
    "liquid": [
        TableKey(
            "kind",
            None,
            "channel",
            '"channel" or "none"',
            _choice("channel", "none"),
            "channel: each valve closes its flow channel (closing from the FEM with contact); none: free "
            "membranes, closed at the network's close_fraction of the supply (any membrane law)",
        ),
        TableKey(
            "depth_um", 1e-6, 20.0, "0 < d ≤ 5000", _within(0, 5000, lo_open=True), "flow channel depth at its centre"
        ),
        TableKey(
            "profile",
            None,
            "rounded",
            '"rounded" or "rectangular"',
            _choice("rounded", "rectangular"),
            "flow channel cross-section under the valves (rounded: reflowed resist, parabolic)",
        ),
        TableKey(
            "pressure_kpa", 1e3, 0.0, "0 … 1000", _within(0, 1000), "static liquid gauge pressure in the flow channels"
        ),
    ],
    "actuator": [
        TableKey(
            "closing_pressure_kpa",
            1e3,
            0.0,
            "0 … 1000 (0: the valve design's own closing from its FEM curve)",
            _within(0, 1000),
            "chamber gauge pressure at which every valve counts as closed",
        ),
        TableKey(
            "opening_pressure_kpa",
            1e3,
            0.0,
            "0 … 1000 (0: the valve design's own closing level)",
            _within(0, 1000),
            "chamber gauge pressure below which every valve counts as open",
        ),
        TableKey(
            "level",
            None,
            1,
            "integer 0 … 6",
            lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 6,
            "FEM mesh level of the valve designs",
        ),
    ],
    "schedule": [
        TableKey(
            "off_ms", 1e-3, 150.0, "0 < t ≤ 100000", _within(0, 1e5, lo_open=True), "every port on at 0, off at this"
        ),
        TableKey(
            "t_end_ms", 1e-3, 300.0, "> off_ms, ≤ 1000000", _within(0, 1e6, lo_open=True), "length of the simulated run"
        ),
        TableKey(
            "pumps",
            None,
            [],
            "a list of {ports = [...], period_ms = ..., phases = [...]}",
            lambda v: isinstance(v, list),
            "peristaltic pumps (phases: 101 100 110 010 011 001 for 3 ports unless given)",
        ),
    ],
}

#: Per-item tables ``[valve.<component id>]`` and ``[port.<component id>]``.
ITEM_SECTIONS: dict[str, list[TableKey]] = {
    "valve": [
        TableKey(
            "normally_closed", None, None, "true or false", _bool, "overrides the valve map's NORMALLY_OPEN/CLOSED"
        ),
    ],
    "port": [
        TableKey("inverted", None, False, "true or false", _bool, "the port is pressurised when its command is 0"),
        TableKey("tubing_length_mm", 1e-3, None, "0 … 100000", _within(0, 1e5), "this port's tubing length"),
    ],
}

_DOC = {
    "supply": "the regulated supply of every control port",
    "solenoid": "one 3/2 solenoid valve per CONTROL-layer port (ISO 6358 rating)",
    "tubing": "off-chip tubing from each solenoid to its port",
    "control": "control-layer channels (their lengths and widths come from the chip)",
    "membrane": "the PDMS membrane of every valve (footprints come from the chip)",
    "liquid": "the flow channel under each valve (its width comes from the valve map's connection)",
    "actuator": "when a valve counts as closed / open, and the FEM of the valve designs",
    "schedule": "every port switched once, unless a pump or the --schedule table names it",
}


@dataclass(frozen=True)
class ChipConfig:
    """A validated chip configuration in SI: ``values[section][key]`` (the keys of
    :data:`SECTIONS`), ``valves[id]`` / ``ports[id]`` the per-item settings given (SI)."""

    values: Mapping[str, Mapping[str, Any]] = field(default_factory=lambda: _defaults())
    valves: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    ports: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    source: str = "defaults"

    def __getitem__(self, section: str) -> Mapping[str, Any]:
        return self.values[section]

    def valve_normally_closed(self, valve_id: str) -> bool | None:
        """The configured type of a valve (``None``: as the chip says)."""
        return self.valves.get(valve_id, {}).get("normally_closed")

    def port_inverted(self, port_id: str) -> bool:
        return bool(self.ports.get(port_id, {}).get("inverted", False))

    def port_tubing_m(self, port_id: str) -> float:
        length = self.ports.get(port_id, {}).get("tubing_length_mm")
        return self["tubing"]["length_mm"] if length is None else length


def membrane_thickness_m(config: "ChipConfig", short_side_m: float) -> float:
    """The membrane thickness [m] of a valve whose shorter side is ``short_side_m`` [m]."""
    t = config["membrane"]["thickness_um"]
    if t == "auto":
        return max(THICKNESS_PER_SIDE * short_side_m, MIN_AUTO_THICKNESS_UM * 1e-6)
    return t


def _defaults() -> Mapping[str, Mapping[str, Any]]:
    return MappingProxyType(
        {sec: MappingProxyType({k.toml: si_value(k, k.default) for k in keys}) for sec, keys in SECTIONS.items()}
    )


def config_from_mapping(data: Mapping[str, Any], *, source: str = "chip config") -> ChipConfig:
    """A :class:`ChipConfig` from parsed TOML (display units in the key names)."""
    try:
        for name in data:
            if name not in SECTIONS and name not in ITEM_SECTIONS:
                raise ChipConfigError(
                    f"`{name}` is not a known section; allowed: {', '.join([*SECTIONS, *ITEM_SECTIONS])}"
                )
        values = {
            sec: read_table(data.get(sec, {}), keys, sec, error=ChipConfigError) for sec, keys in SECTIONS.items()
        }
        items: dict[str, dict] = {}
        for sec, keys in ITEM_SECTIONS.items():
            tables = data.get(sec, {})
            if not isinstance(tables, dict):
                raise ChipConfigError(f"`{sec}` must be tables [{sec}.<component id>]")
            items[sec] = {
                str(cid): MappingProxyType(read_table(t, keys, f"{sec}.{cid}", error=ChipConfigError, fill=False))
                for cid, t in tables.items()
            }
        if values["schedule"]["t_end_ms"] <= values["schedule"]["off_ms"]:
            raise ChipConfigError(
                f"`schedule.t_end_ms` = {values['schedule']['t_end_ms'] * 1e3:g} must exceed "
                f"`schedule.off_ms` = {values['schedule']['off_ms'] * 1e3:g} (the run must see every valve reopen)"
            )
    except ChipConfigError as exc:
        raise ChipConfigError(f"{source}: {exc}") from None
    return ChipConfig(
        MappingProxyType({s: MappingProxyType(v) for s, v in values.items()}),
        MappingProxyType(items["valve"]),
        MappingProxyType(items["port"]),
        source,
    )


def load_chip_config(path: str | Path) -> ChipConfig:
    """Read and validate a chip configuration TOML file."""
    return config_from_mapping(read_toml(path, what="chip config", error=ChipConfigError), source=str(path))


def template_text() -> str:
    """A commented chip configuration: every key with its unit, default and range (as printed, the defaults)."""
    lines = [
        "# pneumact chip configuration (`--config CHIP.toml`): what the ParchMint file does not say.",
        "# Units are in the key names; every key is optional (the value shown is its default).",
        "",
    ]
    for sec, keys in SECTIONS.items():
        lines.append(f"[{sec}]  # {_DOC[sec]}")
        lines += [template_line(k, show_value(k.default)) for k in keys]
        lines.append("")
    lines.append("# per valve / per port, by component id (uncomment and name a component of the chip):")
    for sec, keys in ITEM_SECTIONS.items():
        lines.append(f"# [{sec}.ID]")
        lines += ["# " + template_line(k, "...") for k in keys]
    return "\n".join(lines) + "\n"
