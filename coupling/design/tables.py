"""Section tables of a command's TOML file: one :class:`TableKey` per key, read into SI, shown as a template.

A command file (a ``pneumact network`` file, a ``pneumact chip`` configuration) declares each of
its sections as a list of :class:`TableKey`: the key's TOML name with its display unit in it, the
factor from that unit to SI, its default (:data:`REQUIRED`: none), its allowed range as text, the
check of that range and its meaning. :func:`read_table` validates one parsed table against such a
list (unknown keys, required keys, the range) with one-line errors of the command's own error
class naming ``where.key``, and converts to SI; :func:`template_line` is the key's line of the
commented template the command prints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

__all__ = ["REQUIRED", "TableKey", "read_table", "si_value", "show_value", "template_line"]

#: The default of a key that must be given.
REQUIRED = None


@dataclass(frozen=True)
class TableKey:
    """One key of a section table: its TOML name, the factor from its unit to SI (``None``: no
    unit), its default (:data:`REQUIRED`: none), the allowed range as text, its check and its meaning."""

    toml: str
    factor: float | None
    default: Any
    rule: str
    check: Callable[[Any], bool]
    doc: str


def si_value(key: TableKey, value: Any) -> Any:
    """``value`` of ``key`` in SI: numbers (and each number of a list) times the key's factor;
    text and keys without a unit as they are."""
    if key.factor is None or isinstance(value, str):
        return value
    if isinstance(value, list):
        return [float(x) * key.factor for x in value]
    return float(value) * key.factor


def read_table(
    table: Any, keys: Sequence[TableKey], where: str, *, error: type[Exception], fill: bool = True
) -> dict[str, Any]:
    """The SI values of one parsed TOML table ``where`` declared by ``keys``.

    ``fill``: keys not in the table take their default (a :data:`REQUIRED` one is an error);
    otherwise only the keys given are returned. Every problem raises ``error`` with a one-line
    message naming ``where.key``, the value and the allowed range.
    """
    if not isinstance(table, dict):
        raise error(f"`{where}` must be a table")
    known = {k.toml: k for k in keys}
    for name in table:
        if name not in known:
            raise error(f"`{where}.{name}` is not a known key; allowed: {', '.join(known)}")
    out: dict[str, Any] = {}
    for k in keys:
        if k.toml in table:
            v = table[k.toml]
            if not k.check(v):
                raise error(f"`{where}.{k.toml}` = {v!r} is outside the allowed range: {k.rule}")
        elif not fill:
            continue
        elif k.default is REQUIRED:
            raise error(f"`{where}.{k.toml}` is required ({k.rule})")
        else:
            v = k.default
        out[k.toml] = si_value(k, v)
    return out


def show_value(value: Any) -> str:
    """``value`` written as TOML (strings quoted, booleans lower case, lists bracketed)."""
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(show_value(x) for x in value) + "]"
    return repr(value)


def template_line(key: TableKey, value: str, note: str = "") -> str:
    """The template's line of ``key`` set to ``value`` (TOML text), commented with its meaning,
    ``note`` and its allowed range."""
    return f"{key.toml} = {value}  # {key.doc} ({note}{key.rule})"
