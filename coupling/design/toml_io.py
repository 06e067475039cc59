"""Design files: reading TOML (:func:`read_toml`, bounded), building a :class:`Design` from its
tables (:func:`design_from_mapping`, :func:`load_design`) and writing the commented template
(:func:`design_toml`), all driven by the key declarations (:data:`~coupling.design.model.DESIGN_KEYS`)."""

from __future__ import annotations

import json
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping

from coupling.design.keys import NAME_RULE, DesignError, cut, from_display, name_ok, safe_name, short
from coupling.design.material import material_changes
from coupling.design.model import DESIGN_KEYS, SECTIONS, Design, preset
from coupling.design.presets import PRESETS
from coupling.design.system_sections import MEMBRANE_LAWS
from pneumact_common.bounded import read_text

__all__ = ["MAX_TOML_BYTES", "read_toml", "design_from_mapping", "load_design", "design_toml"]

#: Largest design or study file read (a design is ~5 kB; anything this big is not one).
MAX_TOML_BYTES = 1_000_000


def read_toml(path: str | Path, *, what: str = "design file", error: type[Exception] = DesignError) -> dict:
    """Parse a TOML file (UTF-8, a byte-order mark allowed as in the CSV readers); a missing,
    unreadable, oversized, non-UTF-8 or bad TOML file raises ``error`` naming the file."""
    path = Path(path)
    text = read_text(path, max_bytes=MAX_TOML_BYTES, what=what, error=error)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise error(f"{path}: not valid TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:  # tomllib's int(): an integer of more than 4300 digits
        raise error(f"{path}: not valid TOML: {' '.join(str(exc).split()[:12])}") from None
    return data


def design_from_mapping(data: Mapping[str, Any], *, source: str = "design") -> Design:
    """Build a Design from parsed TOML data (display units in the key names)."""
    data = dict(data)
    unknown_top = set(data) - {"name", "preset", *SECTIONS}
    if unknown_top:
        raise DesignError(
            f"{source}: unknown key(s) {sorted(unknown_top)}; allowed: name, preset, "
            + ", ".join(f"[{s}]" for s in SECTIONS)
        )
    preset_name = data.get("preset", "physical")
    if not isinstance(preset_name, str) or preset_name not in PRESETS:
        raise DesignError(
            f"{source}: `preset` = {short(preset_name)}; allowed values are " + ", ".join(f'"{p}"' for p in PRESETS)
        )
    base = preset(preset_name)
    changes: dict[str, Any] = {"preset": preset_name}
    if "name" in data:
        if not name_ok(data["name"]):
            raise DesignError(f"{source}: `name` = {short(data['name'])} must be a safe file name, {NAME_RULE}")
        changes["name"] = data["name"]
    for sec, keys in DESIGN_KEYS.items():
        if sec in data:
            changes[sec] = _section_from_table(sec, keys, data[sec], getattr(base, sec), source)
    try:
        return replace(base, **changes)
    except DesignError as exc:
        raise DesignError(f"{source}: {exc}") from None


def _section_from_table(sec: str, keys, table, base, source: str):
    """The section ``base`` with the display values of ``table`` (checked, converted to SI)."""
    if not isinstance(table, Mapping):
        raise DesignError(f"{source}: `{sec}` must be a table ([{sec}])")
    by_toml = {k.toml: k for k in keys}
    unknown = set(table) - set(by_toml)
    if unknown:
        raise DesignError(f"{source}: unknown key(s) in [{sec}]: {sorted(unknown)}; allowed: {', '.join(by_toml)}")
    table = dict(table)
    sec_changes = material_changes(table, base, source) if sec == "material" else {}
    for toml_key, value in table.items():
        k = by_toml[toml_key]
        probe = list(value) if isinstance(value, (list, tuple)) else value
        if not (k.none_as is not None and value == k.none_as and not isinstance(value, bool)) and not k.check(probe):
            raise DesignError(f"{source}: `{sec}.{toml_key}` = {short(value)} is outside the allowed range: {k.rule}")
        sec_changes[k.attr] = from_display(value, k)
    return replace(base, **sec_changes)


def load_design(path: str | Path) -> Design:
    """Read a TOML design file; errors name the file, the key, the value and the range.

    File paths in the design (keys declared ``file``: ``system.membrane_law`` as a CSV,
    ``valve.map_csv``) are taken relative to the design file's folder, stored absolute, and must exist.
    """
    path = Path(path)
    data = read_toml(path)
    data.setdefault("name", safe_name(path.stem))
    design = design_from_mapping(data, source=str(path))
    for sec, keys in DESIGN_KEYS.items():
        for k in keys:
            value = getattr(getattr(design, sec), k.attr)
            if not k.file or not value or value in MEMBRANE_LAWS:
                continue
            file = Path(value) if Path(value).is_absolute() else (path.parent / value)
            if not file.is_file():
                raise DesignError(f"{path}: `{sec}.{k.toml}` = {short(value)}: file {cut(str(file), 200)} not found")
            section = getattr(design, sec)
            design = replace(design, **{sec: replace(section, **{k.attr: str(file.resolve())})})
    return design


def design_toml(design: Design, *, commented: bool = True) -> str:
    """The design as TOML text, every key with a comment giving its meaning and allowed range."""
    d = design.to_dict()
    lines = [
        "# pneumact design file. Keys carry their unit in the name; SI is used inside.",
        "# Start from a preset and override what you need: unknown keys are errors.",
        f"name = {_toml_value(d['name'])}  # output folder results/<name>/: {NAME_RULE}",
        f'preset = {_toml_value(d["preset"])}  # "physical" (default) or "paper"',
    ]
    for sec, keys in DESIGN_KEYS.items():
        lines.append("")
        if commented:
            lines.append(f"# {SECTIONS[sec].section_doc}")
        lines.append(f"[{sec}]")
        for k in keys:
            if k.toml not in d[sec]:  # a coefficient the design's law does not use: documented only
                if commented:
                    lines.append(f"# {k.toml} = ...  # {k.doc}; allowed: {k.rule}")
                continue
            line = f"{k.toml} = {_toml_value(d[sec][k.toml])}"
            if commented:
                line += f"  # {k.doc}; allowed: {k.rule}"
            lines.append(line)
        note = getattr(SECTIONS[sec], "section_note", None)
        if note and commented:
            lines.append(f"# {note}")
    return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):  # TOML also forbids a raw DEL (U+007F), which json leaves as it is
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return repr(v)
