"""CSV tables with units in the header.

Every table a person reads is a CSV whose header cells are ``name [unit]`` in display units
(``dP [kPa]``, ``delta_max [µm]``, ``Rv [Pa·s/m³]``). This module is the only place where
display units are converted to and from SI: one table of factors, :data:`coupling.units.UNITS`.
An optional first line starting with ``#`` carries provenance. Files are written atomically
(:mod:`pneumact_common.atomic`).
"""

from __future__ import annotations

import csv
import math
import os
import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from coupling.units import UNITS
from pneumact_common.atomic import atomic_open
from pneumact_common.bounded import read_text

_HEADER = re.compile(r"^\s*(?P<name>[^\[\]]+?)\s*\[(?P<unit>[^\[\]]*)\]\s*$")


class TableError(ValueError):
    """A CSV table is malformed; the message names the file, line or column and the problem."""


def unit_factor(unit: str, *, column: str = "?") -> float:
    """Factor that converts a value in ``unit`` to SI; raises :class:`TableError` if unknown."""
    try:
        return UNITS[unit.strip()]
    except KeyError:
        raise TableError(f"column `{column}`: unknown unit `{unit}`; known units: {', '.join(sorted(UNITS))}") from None


def parse_header(cell: str) -> tuple[str, str]:
    """Split a header cell ``"name [unit]"`` into ``(name, unit)``; a cell without brackets
    is a unitless column (unit ``""``)."""
    m = _HEADER.match(cell)
    if m is None:
        return cell.strip(), ""
    return m.group("name").strip(), m.group("unit").strip()


# ---------------------------------------------------------------------------------------------
# CSV


def write_csv(
    path: str | os.PathLike,
    columns: Mapping[str, tuple[str, Sequence]],
    *,
    comment: str | None = None,
) -> Path:
    """Write columns given in SI to a CSV in display units, atomically.

    Parameters
    ----------
    columns
        ``{"name": (display_unit, values_si)}``; values are divided by the unit's factor.
        Use unit ``""`` for text or unitless columns that are written as they are (a unit
        ``"-"`` column is dimensionless and gets the header ``name [-]``).
    comment
        One line of provenance, written first as ``# comment``.
    """
    names = list(columns)
    data = []
    lengths = set()
    header = []
    for name in names:
        unit, values = columns[name]
        values = list(values)
        lengths.add(len(values))
        if unit:
            f = unit_factor(unit, column=name)
            # a Python float (the bulk: columns from .tolist()) formats inline as _fmt does
            values = [
                (f"{x:.10g}" if (x := v / f) else "0") if type(v) is float else (_fmt(v / f) if _is_number(v) else v)
                for v in values
            ]
            header.append(f"{name} [{unit}]")
        else:
            values = [
                (f"{v:.10g}" if v else "0")
                if type(v) is float
                else (_fmt(v) if _is_number(v) else ("" if v is None else v))
                for v in values
            ]
            header.append(name)
        data.append(values)
    if len(lengths) > 1:
        raise ValueError(f"columns have different lengths: {sorted(lengths)}")
    with atomic_open(path, "w") as fh:
        if comment:
            fh.write("# " + " ".join(comment.splitlines()) + "\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(zip(*data))
    return Path(path)


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    if np.isnan(v):
        return "nan"
    return "0" if v == 0 else f"{v:.10g}"


#: Largest CSV file read (a valve table or a membrane curve is kilobytes; this is not one).
MAX_CSV_BYTES = 100_000_000


def read_rows(path: str | os.PathLike) -> list[tuple[int, list[str]]]:
    """``(line number, cells)`` of the non-blank lines of a CSV file that are not ``#``
    comments: the one place where pneumact reads CSV text (UTF-8, a byte-order mark allowed).

    Every problem is a :class:`TableError` naming the file (and the line): a missing file or a
    folder, a file that is not UTF-8, a cell longer than the csv module's field limit, an empty
    table.
    """
    path = Path(path)
    text = read_text(path, max_bytes=MAX_CSV_BYTES, what="table", error=TableError)
    out = []
    for n, line in enumerate(re.split(r"\r\n|\r|\n", text), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            cells = next(csv.reader([line]), [])
        except csv.Error as exc:
            limit = csv.field_size_limit()
            why = f"a cell longer than {limit} characters" if "field limit" in str(exc) else str(exc)
            raise TableError(f"{path}: line {n}: {why}") from None
        out.append((n, [c.strip() for c in cells]))
    if not out:
        raise TableError(f"{path}: no header line (the file is empty or all comments)")
    return out


class Table(dict):
    """A unit-headed CSV read by :func:`read_csv`: ``{name: (unit, raw_cells)}`` (cells as
    strings), and where each part stands in the file, for messages in the user's words.

    Attributes
    ----------
    source
        The file, as given.
    header_line
        Line number of the header.
    lines
        Line number of each data row (blank and ``#`` lines skipped), in order.
    written
        ``{name: header cell as written}``, e.g. ``{"dP": "dP [kPa]"}``.
    """

    source: str = "table"
    header_line: int | None = None
    lines: list[int] | None = None
    written: dict[str, str] | None = None

    def heading(self, name: str) -> str:
        """The header cell of column ``name`` as written in the file (``name`` if not known)."""
        return (self.written or {}).get(name, name)

    def line(self, row: int) -> int | None:
        """File line number of data row ``row`` (0-based); ``None`` if not known."""
        return self.lines[row] if self.lines is not None and 0 <= row < len(self.lines) else None

    def at(self, name: str, row: int | None = None) -> str:
        """Message prefix ``"<file>: line <n>: column `<header as written>`"`` for column
        ``name`` at data row ``row`` (0-based), or at the header line when ``row`` is ``None``."""
        n = self.header_line if row is None else self.line(row)
        where = f"line {n}: " if n is not None else (f"data row {row + 1}: " if row is not None else "")
        return f"{self.source}: {where}column `{self.heading(name)}`"


def read_csv(path: str | os.PathLike) -> Table:
    """Read a unit-headed CSV into a :class:`Table`, ``{name: (unit, raw_cells)}``.

    Lines starting with ``#`` are comments. Raises :class:`TableError` for a missing file, an
    empty table, a duplicate column or a ragged row (naming the line), and for everything
    :func:`read_rows` refuses.
    """
    path = Path(path)
    rows = read_rows(path)
    head_line, head = rows[0]
    header = [parse_header(c) for c in head]
    names = [n for n, _ in header]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise TableError(f"{path}: line {head_line}: duplicate column(s) {sorted(dup)}")
    out = Table((n, (u, [])) for n, u in header)
    out.source = str(path)
    out.header_line = head_line
    out.lines = [line for line, _ in rows[1:]]
    out.written = dict(zip(names, head))
    for line, row in rows[1:]:
        if len(row) != len(names):
            raise TableError(f"{path}: line {line}: {len(row)} cells, the header (line {head_line}) has {len(names)}")
        for (n, _), cell in zip(header, row):
            out[n][1].append(cell)
    return out


def column_si(
    table: Mapping[str, tuple[str, list[str]]],
    name: str,
    *,
    allowed_units: Sequence[str] | None = None,
    source: str | None = None,
    what: str = "",
) -> np.ndarray:
    """Column ``name`` of a table from :func:`read_csv`, converted to SI floats.

    Raises :class:`TableError` naming the file, the line and the column as written in its
    header if the column is missing, has a unit outside ``allowed_units`` (``what`` says what
    the column holds, e.g. ``"a pressure"``), or a cell that is not a finite number, or one
    too large for SI. ``source`` names the file when ``table`` is a plain mapping.
    """
    tab = table
    if not isinstance(table, Table) or (source is not None and source != table.source):
        tab = Table(table)
        tab.__dict__.update(getattr(table, "__dict__", {}))
        if source is not None:
            tab.source = source
    if name not in tab:
        present = ", ".join(f"`{tab.heading(n)}`" for n in tab) or "no columns"
        kind = f" ({what})" if what else ""
        where = f"line {tab.header_line}: " if tab.header_line is not None else ""
        raise TableError(f"{tab.source}: {where}missing column `{name}`{kind}; the header has {present}")
    unit, cells = tab[name]
    if allowed_units is not None and unit not in allowed_units:
        kind = f" for {what}" if what else ""
        has = f"unit `{unit}` is not one{kind}" if unit else f"no unit{kind} in brackets"
        raise TableError(f"{tab.at(name)}: {has}; allowed: {', '.join(allowed_units)}")
    f = unit_factor(unit, column=tab.heading(name)) if unit else 1.0
    vals = np.empty(len(cells))
    for i, c in enumerate(cells):
        try:
            v = float(c)
        except ValueError:
            raise TableError(f"{tab.at(name, i)}: `{c}` is not a number") from None
        if not math.isfinite(v):
            raise TableError(f"{tab.at(name, i)}: value `{c}` is not finite")
        if not math.isfinite(v * f):
            raise TableError(f"{tab.at(name, i)}: value `{c}` is too large")
        vals[i] = v
    return vals * f
