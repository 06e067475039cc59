"""Network files: TOML with unit-carrying keys, validated once on load (one-line errors).

One table per section drives loading, validation and the commented template
(``pneumact network --template``). Sections: ``[network]`` (name, gas, solver, thresholds,
run length), ``[schedule]`` (a shared phase sequence), and arrays of tables ``[[supply]]``,
``[[vent]]``, ``[[solenoid]]``, ``[[tube]]``, ``[[channel]]``, ``[[actuator]]``. Nodes are
named implicitly by the ``from``/``to``/``outlet`` keys; a line with ``to = ""`` is blocked at
its end. Design files of actuators are relative to the network file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from coupling.design import MEMBRANE_LAWS, DesignError, load_design, preset, read_toml
from coupling.design.tables import REQUIRED, TableKey, read_table, show_value, template_line

__all__ = ["NetworkError", "SECTIONS", "parse_network", "template_text"]


class NetworkError(ValueError):
    """A network file or value is invalid; the message names the key, the value and the range."""


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _pos(v) -> bool:
    return _num(v) and v > 0


def _nonneg(v) -> bool:
    return _num(v) and v >= 0


def _name(v) -> bool:
    return isinstance(v, str) and v != "" and not any(c in v for c in "/\\,#@ ")


def _str(v) -> bool:
    return isinstance(v, str)


def _int_nonneg(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _times(v) -> bool:
    return isinstance(v, list) and all(_nonneg(x) for x in v)


SECTIONS: dict[str, list[TableKey]] = {
    "network": [
        TableKey(
            "name",
            None,
            "",
            "a name without spaces or slashes (default: the file name)",
            lambda v: v == "" or _name(v),
            "results go to results/<name>/",
        ),
        TableKey(
            "gas_model",
            None,
            "isothermal",
            '"isothermal" or "adiabatic"',
            lambda v: v in ("isothermal", "adiabatic"),
            "gas in every node: isothermal (p ∝ ρ) or adiabatic (p ∝ ρ^γ from the rest state)",
        ),
        TableKey(
            "accuracy",
            1.0,
            0.01,
            "0 < accuracy < 0.5",
            lambda v: _pos(v) and v < 0.5,
            "each distributed line gets the N whose slowest-mode rate error is ≤ this",
        ),
        TableKey(
            "close_fraction",
            1.0,
            0.9,
            "0 < f < 1",
            lambda v: _pos(v) and v < 1,
            "an actuator without a closing pressure counts as closed at this fraction of its supply",
        ),
        TableKey(
            "open_fraction",
            1.0,
            0.1,
            "0 < f < 1",
            lambda v: _pos(v) and v < 1,
            "an actuator without an opening pressure counts as open below this fraction of its supply",
        ),
        TableKey("p_atm_kpa", 1e3, 101.325, "> 0", _pos, "ambient pressure (absolute) = the vents' pressure"),
        TableKey("temperature_k", 1.0, 298.15, "> 0", _pos, "gas temperature"),
        TableKey("viscosity_upa_s", 1e-6, 17.544, "> 0", _pos, "gas dynamic viscosity (N2)"),
        TableKey("r_specific_j_kg_k", 1.0, 296.8, "> 0", _pos, "specific gas constant (N2)"),
        TableKey("gamma", 1.0, 1.4, "1 < γ ≤ 5/3", lambda v: _num(v) and 1 < v <= 5 / 3, "heat capacity ratio"),
        TableKey("t_end_ms", 1e-3, 0.0, "≥ 0 (0: `cycles` periods of the schedule)", _nonneg, "run length"),
        TableKey(
            "cycles",
            None,
            0,
            "integer ≥ 0",
            _int_nonneg,
            "run length in periods of the longest periodic schedule (when t_end_ms = 0)",
        ),
        TableKey("rtol", 1.0, 1e-5, "0 < rtol < 0.01", lambda v: _pos(v) and v < 0.01, "solver relative tolerance"),
        TableKey(
            "atol",
            1.0,
            1e-8,
            "0 < atol < 0.01",
            lambda v: _pos(v) and v < 0.01,
            "solver absolute tolerance on the node masses scaled by their mass at rest",
        ),
        TableKey("samples_per_ms", 1.0, 0.5, "> 0", _pos, "rows of network.csv per ms (switch times added)"),
    ],
    "schedule": [
        TableKey(
            "phases",
            None,
            [],
            "a list of equal-length strings of 0 and 1",
            lambda v: isinstance(v, list) and all(isinstance(p, str) for p in v),
            'phase sequence; solenoid k follows character `phase_column` (e.g. ["101", "100", ...])',
        ),
        TableKey("frequency_hz", 1.0, 1.0, "> 0", _pos, "cycles of the whole sequence per second"),
        TableKey("start_ms", 1e-3, 0.0, "≥ 0", _nonneg, "time of the first phase"),
    ],
    "supply": [
        TableKey("name", None, REQUIRED, "a name", _name, "the supply's name"),
        TableKey("pressure_kpa", 1e3, REQUIRED, "> 0", _pos, "regulated gauge pressure"),
    ],
    "vent": [
        TableKey("name", None, REQUIRED, "a name", _name, "a vent to atmosphere (0 gauge)"),
    ],
    "solenoid": [
        TableKey("name", None, REQUIRED, "a name", _name, "the valve's name"),
        TableKey("supply", None, REQUIRED, "the name of a [[supply]]", _name, "port P"),
        TableKey("vent", None, REQUIRED, "the name of a [[vent]]", _name, "port R (exhaust)"),
        TableKey("outlet", None, REQUIRED, "a node name", _name, "port A: the node the valve drives"),
        TableKey(
            "flow",
            None,
            "iso6358",
            '"iso6358" or "poppet"',
            lambda v: v in ("iso6358", "poppet"),
            "flow law: ISO 6358 rating (datasheet C, b) or the project's calibrated poppet surrogate",
        ),
        TableKey("sonic_conductance_dm3_s_bar", 1e-8, 0.05, "> 0", _pos, "ISO 6358 sonic conductance C"),
        TableKey(
            "critical_ratio",
            1.0,
            0.3,
            "0 ≤ b < 0.999",
            lambda v: _nonneg(v) and v < 0.999,
            "ISO 6358 critical pressure ratio b",
        ),
        TableKey("subsonic_index", 1.0, 0.5, "> 0", _pos, "ISO 6358 subsonic index m (0.5: the ellipse)"),
        TableKey("calibration", None, "A", '"A" or "B"', lambda v: v in ("A", "B"), "poppet surrogate calibration"),
        TableKey("opening", 1.0, 1.0, "0 < s ≤ 1", lambda v: _pos(v) and v <= 1, "poppet opening degree"),
        TableKey("delay_ms", 1e-3, 0.0, "≥ 0", _nonneg, "switching delay between command and valve"),
        TableKey("dead_volume_nl", 1e-12, 0.0, "≥ 0", _nonneg, "gas volume of the valve's outlet port"),
        TableKey(
            "phase_column",
            None,
            0,
            "integer ≥ 1 (0: not on the phase sequence)",
            _int_nonneg,
            "which character of [schedule].phases this valve follows",
        ),
        TableKey("on_ms", 1e-3, [], "a list of times ≥ 0", _times, "explicit switch-on commands"),
        TableKey("off_ms", 1e-3, [], "a list of times ≥ 0", _times, "explicit switch-off commands"),
        TableKey("frequency_hz", 1.0, 0.0, "≥ 0 (0: no periodic schedule)", _nonneg, "own periodic schedule"),
        TableKey("duty", 1.0, 0.5, "0 < duty < 1", lambda v: _pos(v) and v < 1, "on-fraction of the own period"),
        TableKey("start_ms", 1e-3, 0.0, "≥ 0", _nonneg, "first switch-on of the own periodic schedule"),
    ],
    "tube": [
        TableKey("name", None, REQUIRED, "a name", _name, "the tube's name"),
        TableKey("from", None, REQUIRED, "a node name", _name, "upstream node"),
        TableKey("to", None, "", 'a node name ("": blocked end)', lambda v: v == "" or _name(v), "downstream node"),
        TableKey("length_mm", 1e-3, REQUIRED, "≥ 0 (0: no tube, its ends joined)", _nonneg, "tube length"),
        TableKey("bore_mm", 1e-3, REQUIRED, "> 0", _pos, "inner diameter"),
        TableKey("segments", None, 0, "integer ≥ 0 (0: from `accuracy`)", _int_nonneg, "number of segments N"),
        TableKey(
            "model",
            None,
            "distributed",
            '"distributed" or "lumped"',
            lambda v: v in ("distributed", "lumped"),
            "lumped = the TBC's lumping: R in series with the valve upstream, volume at the downstream node",
        ),
        TableKey(
            "inertance",
            None,
            "auto",
            '"auto", "on" or "off"',
            lambda v: v in ("auto", "on", "off"),
            "gas inertia (4/3)ρℓ/A of each segment; auto: on when its time L/R exceeds `accuracy` × the RC time",
        ),
    ],
    "channel": [
        TableKey("name", None, REQUIRED, "a name", _name, "the channel's name"),
        TableKey("from", None, REQUIRED, "a node name", _name, "upstream node"),
        TableKey("to", None, "", 'a node name ("": blocked end)', lambda v: v == "" or _name(v), "downstream node"),
        TableKey("length_um", 1e-6, REQUIRED, "≥ 0", _nonneg, "channel length"),
        TableKey("width_um", 1e-6, REQUIRED, "> 0", _pos, "channel width"),
        TableKey("height_um", 1e-6, REQUIRED, "> 0", _pos, "channel height"),
        TableKey(
            "segments",
            None,
            0,
            "integer ≥ 0 (0: from `accuracy`)",
            _int_nonneg,
            "segments N of each piece between actuators",
        ),
        TableKey(
            "model",
            None,
            "distributed",
            '"distributed" or "lumped"',
            lambda v: v in ("distributed", "lumped"),
            "as for tubes",
        ),
    ],
    "actuator": [
        TableKey("name", None, REQUIRED, "a name", _name, "the actuator's name"),
        TableKey("channel", None, REQUIRED, "the name of a [[channel]]", _name, "the channel it sits on"),
        TableKey("position_um", 1e-6, REQUIRED, "0 … channel length", _nonneg, "position along the channel"),
        TableKey(
            "design",
            None,
            "",
            "a design TOML file (relative to this file) or empty",
            _str,
            "the membrane valve's design (pneumact init)",
        ),
        TableKey(
            "preset",
            None,
            "physical",
            '"physical" or "paper"',
            lambda v: v in ("physical", "paper"),
            "built-in design when `design` is empty",
        ),
        TableKey(
            "membrane_law",
            None,
            "",
            '"", "fem", "analytic", "bulge_fit" or "linear_fit"',
            lambda v: v == "" or v in MEMBRANE_LAWS,
            "override of the design's system.membrane_law",
        ),
        TableKey(
            "level",
            None,
            -1,
            "integer 0 … 6 (-1: the design's)",
            lambda v: isinstance(v, int) and not isinstance(v, bool) and -1 <= v <= 6,
            "FEM mesh level",
        ),
        TableKey(
            "closing_pressure_kpa",
            1e3,
            0.0,
            "≥ 0 (0: close_fraction × supply)",
            _nonneg,
            "chamber gauge pressure at which the valve counts as closed",
        ),
        TableKey(
            "opening_pressure_kpa",
            1e3,
            0.0,
            "≥ 0 (0: open_fraction × supply)",
            _nonneg,
            "chamber gauge pressure below which the valve counts as open",
        ),
    ],
}

_ARRAYS = ("supply", "vent", "solenoid", "tube", "channel", "actuator")
_DOC = {
    "network": "the network: gas, solver, thresholds, run length",
    "schedule": "a phase sequence shared by solenoids with `phase_column`",
    "supply": "regulated supplies",
    "vent": "vents to atmosphere",
    "solenoid": "3/2 solenoid valves: outlet to supply when on, to vent when off; one schedule each "
    "(phase_column, on_ms/off_ms, or frequency_hz/duty)",
    "tube": "off-chip tubing (Hagen–Poiseuille), distributed into N segments",
    "channel": "on-chip control channels (eq 2), split at their actuators",
    "actuator": "membrane valves on a channel",
}


def _section(table: dict, sec: str, where: str) -> dict:
    """Validated SI values of one table; errors name ``where.key``."""
    return read_table(table, SECTIONS[sec], where, error=NetworkError)


def parse_network(data: dict, *, source: str = "network", base_dir: Path | None = None) -> dict:
    """Validate a parsed TOML mapping; returns ``{section: SI values or list of them}`` with
    the actuators' designs loaded. Cross-references are checked by the assembly."""
    for k in data:
        if k not in SECTIONS:
            raise NetworkError(f"{source}: `{k}` is not a known section; allowed: {', '.join(SECTIONS)}")
    try:
        out: dict[str, Any] = {
            "network": _section(data.get("network", {}), "network", "network"),
            "schedule": _section(data.get("schedule", {}), "schedule", "schedule"),
        }
        for sec in _ARRAYS:
            items = data.get(sec, [])
            if not isinstance(items, list):
                raise NetworkError(f"`{sec}` must be an array of tables ([[{sec}]])")
            out[sec] = [_section(t, sec, f"{sec}[{i}]") for i, t in enumerate(items)]
    except NetworkError as exc:
        raise NetworkError(f"{source}: {exc}") from None
    names: dict[str, str] = {}
    for sec in _ARRAYS:
        for i, t in enumerate(out[sec]):
            if t["name"] in names:
                raise NetworkError(
                    f"{source}: `{sec}[{i}].name` = {t['name']!r} is used twice (also a {names[t['name']]})"
                )
            names[t["name"]] = sec
    for i, a in enumerate(out["actuator"]):
        try:
            if a["design"]:
                p = Path(a["design"])
                p = p if p.is_absolute() or base_dir is None else base_dir / p
                a["design_obj"] = load_design(p)
            else:
                a["design_obj"] = preset(a["preset"])
        except DesignError as exc:
            raise NetworkError(f"{source}: `actuator[{i}].design`: {exc}") from None
    return out


def read_network_toml(path: Path) -> dict:
    return read_toml(path, what="network file", error=NetworkError)


def template_text() -> str:
    """A commented network file: every key, its unit, default and allowed range; as printed it
    is a runnable one-valve network (supply, solenoid, 1 m tube, 5 mm channel, one actuator)."""
    lines = [
        "# pneumact network file (`pneumact network FILE`): every key with its default and range.",
        '# Units are in the key names. Nodes are named by from/to/outlet; to = "" is a blocked end.',
        "",
    ]

    # values that make the template itself a small runnable network (one valve, tube, channel)
    example = {
        ("supply", "name"): '"supply"',
        ("supply", "pressure_kpa"): "80",
        ("vent", "name"): '"atm"',
        ("solenoid", "name"): '"sv1"',
        ("solenoid", "supply"): '"supply"',
        ("solenoid", "vent"): '"atm"',
        ("solenoid", "outlet"): '"sv1_out"',
        ("solenoid", "on_ms"): "[0]",
        ("solenoid", "off_ms"): "[100]",
        ("tube", "name"): '"tube1"',
        ("tube", "from"): '"sv1_out"',
        ("tube", "to"): '"port1"',
        ("tube", "length_mm"): "1000",
        ("tube", "bore_mm"): "0.5",
        ("channel", "name"): '"ch1"',
        ("channel", "from"): '"port1"',
        ("channel", "length_um"): "5000",
        ("channel", "width_um"): "100",
        ("channel", "height_um"): "50",
        ("actuator", "name"): '"valve1"',
        ("actuator", "channel"): '"ch1"',
        ("actuator", "position_um"): "5000",
        ("network", "t_end_ms"): "200",
        ("network", "name"): '"template"',
    }
    for sec, keys in SECTIONS.items():
        head = f"[{sec}]" if sec in ("network", "schedule") else f"[[{sec}]]"
        lines.append(f"{head}  # {_DOC[sec]}")
        for k in keys:
            v = example.get((sec, k.toml), '"..."' if k.default is REQUIRED else show_value(k.default))
            req = "required; " if k.default is REQUIRED else f"default {show_value(k.default)}; "
            lines.append(template_line(k, v, req))
        lines.append("")
    return "\n".join(lines)
