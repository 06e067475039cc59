"""``closing.csv`` (the valve's closing pressures by definition) and ``valve_times.csv`` (the
times to close and to reopen), issue 11. Writers only: these tables are results, not inputs.

closing.csv: one row per definition (``touch``, ``crown``, ``seal``, ``hydraulic``; see
:mod:`coupling.system.closing`), columns ``definition``, ``dP [kPa]`` (ΔP = P2 − P_l, empty when
not reached), ``P2 [kPa]``, ``GCI [%]`` (of that closing pressure at this mesh level, from a
``pneumact converge`` study; empty without one; in the seal row of a channel that does not seal,
the GCI of its leak area), ``leak_area [µm²]`` (the seal row of a channel that does not seal:
the open area at the largest load), ``note``.

valve_times.csv: ``opening [-]``, ``P1 [kPa]``, ``t_close [ms]``, ``t_open [ms]``, ``note``
(empty times where the valve does not close at that supply).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from coupling.system.closing import DEFINITIONS
from pneumact_common.atomic import atomic_write_text

__all__ = ["write_closing_csv", "write_valve_times_csv"]


def _num(x, scale: float) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x / scale:.6g}"


def _write(path: Path, header: list[str], rows: list[list[str]], comment: str) -> Path:
    buf = io.StringIO()
    buf.write(f"# {comment}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())
    return Path(path)


def write_closing_csv(
    path, closing, liquid_pressure_pa: float, gci: dict | None = None, kinds: dict | None = None
) -> Path:
    """Write the :class:`coupling.system.closing.ClosingPressures` as ``closing.csv``; ``gci``:
    ``{definition: GCI as a fraction}`` from a convergence study (``GCI [%]`` empty without one,
    or where that definition has no band); ``kinds``: ``{definition: "monotone" | "oscillatory" |
    ...}`` of the study's triple (an oscillatory one's GCI is flagged as indicative in its note)."""
    rows = []
    gci = gci or {}
    kinds = kinds or {}
    for name in DEFINITIONS:
        value = closing.value(name)
        leak = closing.leak_area_m2 if name == "seal" else None
        p2 = None if value is None else value + liquid_pressure_pa
        g = gci.get(name)
        note = closing.notes.get(name, "")
        if leak is not None:  # a channel that does not seal: the row's quantity is its leak area
            value, g = leak, gci.get("leak_area")
            if g is not None:
                note = "; ".join(x for x in (note, "GCI [%] of the leak area") if x)
        if value is not None and g is not None and not math.isfinite(g):
            note = "; ".join(x for x in (note, "no GCI: the levels of the study do not converge monotonically") if x)
        elif value is not None and g is not None and kinds.get(name) == "oscillatory":
            note = "; ".join(
                x
                for x in (note, "the levels of the study oscillate: this GCI is only indicative (Celik et al. 2008)")
                if x
            )
        rows.append(
            [
                name,
                _num(None if leak is not None else value, 1e3),
                _num(p2, 1e3),
                _num(None if value is None else g, 1e-2),
                _num(leak, 1e-12),
                note,
            ]
        )
    note = (
        "GCI from `pneumact converge`"
        if gci
        else "no GCI: run `pneumact converge` on this design (it stores the GCI of the closing pressures of each level)"
    )
    return _write(
        Path(path),
        ["definition", "dP [kPa]", "P2 [kPa]", "GCI [%]", "leak_area [µm²]", "note"],
        rows,
        f"pneumact valve closing pressures, dP = P2 - Pl with Pl = {liquid_pressure_pa / 1e3:g} kPa; {note}",
    )


def write_valve_times_csv(path, rows: list[dict]) -> Path:
    """Write the t_close / t_open rows of :func:`coupling.stages.closing.valve_times`."""
    out = [
        [
            f"{r['opening']:g}",
            _num(r["supply_pa"], 1e3),
            _num(r["t_close_s"], 1e-3),
            _num(r["t_open_s"], 1e-3),
            r["note"],
        ]
        for r in rows
    ]
    return _write(
        Path(path),
        ["opening [-]", "P1 [kPa]", "t_close [ms]", "t_open [ms]", "note"],
        out,
        "pneumact valve times: t_close = inflation until R_liquid/R_open >= closed_ratio, "
        "t_open = deflation until it falls back below",
    )
