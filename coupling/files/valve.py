"""Files of the valve stage: ``valve_map.csv`` and the valve figures, and reading a user's table.

The CSV reader and writer of :class:`cfd_surrogate.valve_map.ValveMap` live here, not in
:mod:`cfd_surrogate`, because that package never imports :mod:`coupling` (docs/architecture.md)
and the display-unit table :data:`coupling.files.tables.UNITS` must stay the only one.

File names are fixed (docs/outputs.md):

===========================  =============================================================
``valve_map.csv``            long format, one row per grid node: ``opening [-]``,
                             ``dP [kPa]``, ``Rv [Pa·s/m³]``, ``Rw [Pa·s/m³]`` (= Ri + Rv)
``valve_rv_vs_opening.png``  Rv against opening at several ΔP (log scale)
``valve_rv_vs_dp.png``       Rv against ΔP at several openings (log–log)
``valve_rw_vs_opening.png``  Rw = Ri + Rv against opening at 80 kPa, with the paper's
                             Rw(1.0) = 2.87e13 and Rw(0.8) = 3.158e13 marked
``valve.json``               (when the valve model is passed) its parameters, C_dA, the
                             calibration and Rw at the paper's points, in SI
===========================  =============================================================

Table layouts accepted by :func:`read_valve_map_csv` (UTF-8; blank lines and lines starting
with ``#`` are ignored; every header cell carries its unit in brackets):

**long** — one row per node, rows in any order, every (opening, ΔP) combination present once;
other columns (such as our ``Rw``) are ignored::

    opening [-],dP [kPa],Rv [Pa·s/m³]
    0.2,20,5.26e14
    0.2,80,4.22e14
    1.0,20,1.58e13
    1.0,80,2.87e13

**wide** — the first column is the opening (ascending), every other header cell is
``dP=<value> <pressure unit> [<resistance unit>]`` (optionally prefixed ``Rv``, e.g.
``Rv(dP=80 kPa) [Pa·s/m³]``), with ΔP ascending left to right::

    opening [-],dP=20 kPa [Pa·s/m³],dP=80 kPa [Pa·s/m³]
    0.2,5.26e14,4.22e14
    1.0,1.58e13,2.87e13

Units: opening ``-`` or ``%``; pressure ``Pa``, ``kPa``, ``MPa``; resistance ``Pa·s/m³``
(ASCII ``Pa*s/m^3`` or ``Pa s/m3``). Every error is one line naming the file, the line, the
column as written in its header and the problem (unknown unit, missing cell, NaN, negative value,
non-monotone axis, duplicate or missing node, fewer than two openings or pressures).
"""

from __future__ import annotations

import json
import logging
import math
import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from cfd_surrogate.calibration import total_resistance_pa_s_per_m3
from cfd_surrogate.gas import P_ATM_PA
from cfd_surrogate.valve_map import ValveMap
from coupling.files.tables import TableError, parse_header, read_rows, unit_factor, write_csv
from coupling.reference import PAPER
from pneumact_common.atomic import atomic_write_json

logger = logging.getLogger(__name__)

VALVE_MAP_CSV = "valve_map.csv"
VALVE_JSON = "valve.json"

OPENING_UNITS = ("-", "1", "%")
PRESSURE_UNITS = ("Pa", "kPa", "MPa")
RESISTANCE_UNITS = ("Pa·s/m³", "Pa*s/m^3", "Pa s/m3")

#: The paper's total resistances Rw (Liu, Li & Bao 2015, Fig 6c; Rw(0.8) from RwC0 = 0.6,
#: physics.md §2.2), at the assumed ΔP = 80 kPa: {opening: Rw [Pa·s/m³]}.
PAPER_RW_DP_PA = PAPER["dp_operating"].value
PAPER_RW_PA_S_PER_M3: Mapping[float, float] = {
    1.0: PAPER["rw_full"].value,
    0.8: 3.158e13,  # = Ri + Rv implied by RwC0 = 0.6 with the printed C0 (physics.md §2.2), not printed
}

_WIDE_HEADER = re.compile(
    r"^(?:Rv\s*[\(@]?\s*)?dP\s*=\s*(?P<value>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*"
    r"(?P<unit>[^\s\)\]]+)\s*\)?$"
)


# ---------------------------------------------------------------------------------------------
# writing


def write_valve_map_csv(path, valve_map: ValveMap, *, ri_pa_s_per_m3: float, comment: str | None = None) -> Path:
    """Write ``valve_map`` in the long format with ``Rw = Ri + Rv``; returns the path.

    Parameters
    ----------
    path
        Target file (written atomically).
    valve_map
        The :class:`~cfd_surrogate.valve_map.ValveMap` (SI).
    ri_pa_s_per_m3
        The channel resistance in use [Pa·s/m³], ≥ 0 (eq 2, or the paper's 1.57e12).
    comment
        Provenance line; default: the map's provenance and Ri as JSON.
    """
    ri = float(ri_pa_s_per_m3)
    if not (math.isfinite(ri) and ri >= 0.0):
        raise ValueError(f"`ri_pa_s_per_m3` = {ri} is outside the allowed range: a finite number ≥ 0")
    s, dp = np.meshgrid(valve_map.opening, valve_map.dp_pa, indexing="ij")
    rv = valve_map.rv_pa_s_per_m3
    if comment is None:
        prov = json.dumps(dict(valve_map.provenance), default=str, ensure_ascii=False)
        comment = f"pneumact valve map (Rv valve only, Rw = Ri + Rv, Ri = {ri:.6g} Pa·s/m³); provenance: {prov}"
    return write_csv(
        path,
        {
            "opening": ("-", s.ravel()),
            "dP": ("kPa", dp.ravel()),
            "Rv": ("Pa·s/m³", rv.ravel()),
            "Rw": ("Pa·s/m³", (ri + rv).ravel()),
        },
        comment=comment,
    )


def write_valve_outputs(
    valve_map: ValveMap,
    out_dir,
    *,
    ri_pa_s_per_m3: float,
    rw_dp_pa: float = PAPER_RW_DP_PA,
    paper_rw: Mapping[float, float] = PAPER_RW_PA_S_PER_M3,
    valve=None,
) -> dict[str, Path]:
    """Write the valve stage's files into ``out_dir``; returns ``{kind: path}`` (the figures
    are :func:`coupling.plots.valve.valve_figures`).

    Parameters
    ----------
    valve_map
        The Rv(opening, ΔP) table (built by :meth:`cfd_surrogate.valve.PoppetValve.table`
        or read by :func:`read_valve_map_csv`).
    out_dir
        Output folder (created if missing).
    ri_pa_s_per_m3
        Channel resistance in use [Pa·s/m³] for the Rw column.
    rw_dp_pa, paper_rw
        ΔP of the Rw values in ``valve.json`` [Pa] (80 kPa, the assumed ΔP of the paper's
        Fig 6c) and the paper's openings there, ``{opening: Rw}``.
    valve
        Optional :class:`cfd_surrogate.valve.PoppetValve` the map was built from: its
        parameters go to ``valve.json``.

    Returns
    -------
    dict
        Keys ``valve_map_csv``, and with a valve ``valve_json``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {
        "valve_map_csv": write_valve_map_csv(out / VALVE_MAP_CSV, valve_map, ri_pa_s_per_m3=ri_pa_s_per_m3)
    }
    if valve is not None:
        paths["valve_json"] = atomic_write_json(
            out / VALVE_JSON, valve_summary(valve, ri_pa_s_per_m3=ri_pa_s_per_m3, dp_pa=rw_dp_pa, paper_rw=paper_rw)
        )
    logger.info("valve outputs: %s", json.dumps({k: str(v) for k, v in paths.items()}))
    return paths


def valve_summary(
    valve,
    *,
    ri_pa_s_per_m3: float,
    dp_pa: float = PAPER_RW_DP_PA,
    paper_rw: Mapping[float, float] = PAPER_RW_PA_S_PER_M3,
) -> dict:
    """Parameters of a :class:`~cfd_surrogate.valve.PoppetValve` and its Rw = Ri + Rv at the
    paper's openings (in the variant it was calibrated in, else compressible), SI keys."""
    prov = dict(valve.provenance)
    variant = prov.get("variant", "compressible")
    p_atm = float(prov.get("p_atm_pa", P_ATM_PA))
    rw = {
        f"{s:g}": total_resistance_pa_s_per_m3(
            valve, s, dp_pa, ri_pa_s_per_m3=ri_pa_s_per_m3, variant=variant, p_atm_pa=p_atm
        )
        for s in sorted(paper_rw)
    }
    return {
        "port_diameter_m": valve.port_diameter_m,
        "stroke_max_m": valve.stroke_max_m,
        "discharge_coefficient": valve.discharge_coefficient,
        "land_ratio": valve.land_ratio,
        "slip": valve.slip,
        "effective_area_full_open_m2": valve.effective_area_m2(1.0),
        "gas": {
            k: getattr(valve.gas, k)
            for k in ("viscosity_pa_s", "density_ref_kg_m3", "r_specific_j_kg_k", "temperature_k", "gamma")
        },
        "calibration": dict(valve.provenance),
        "ri_pa_s_per_m3": float(ri_pa_s_per_m3),
        "variant": variant,
        "p_atm_pa": p_atm,
        "dp_pa": float(dp_pa),
        "rw_pa_s_per_m3": rw,
        "paper_rw_pa_s_per_m3": {f"{s:g}": v for s, v in sorted(paper_rw.items())},
    }


# ---------------------------------------------------------------------------------------------
# reading


def _rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, cells) of the non-blank, non-comment lines (:func:`coupling.files.tables.read_rows`)."""
    return read_rows(path)


def _factor(src: str, line: int, column: str, unit: str, allowed: Sequence[str], what: str) -> float:
    """SI factor of ``unit``; ``column`` is the header cell as written."""
    if not unit:
        raise TableError(
            f"{src}: line {line}: column `{column}` has no unit; write it in brackets, one of "
            f"{', '.join(allowed)} ({what})"
        )
    if unit not in allowed:
        raise TableError(
            f"{src}: line {line}: column `{column}`: unknown unit `{unit}` for {what}; allowed: {', '.join(allowed)}"
        )
    return unit_factor(unit, column=column)


def _number(src: str, line: int, column: str, cell: str, *, positive: bool = True, factor: float = 1.0) -> float:
    """``cell`` × ``factor`` as a finite float (> 0 with ``positive``); ``column`` is the header
    cell as written."""
    if cell == "":
        raise TableError(f"{src}: line {line}: column `{column}`: missing cell")
    try:
        v = float(cell)
    except ValueError:
        raise TableError(f"{src}: line {line}: column `{column}`: `{cell}` is not a number") from None
    if not math.isfinite(v):
        raise TableError(f"{src}: line {line}: column `{column}`: value `{cell}` is not finite (NaN or inf)")
    if positive and v <= 0.0:
        raise TableError(f"{src}: line {line}: column `{column}`: value {cell} is negative or zero; must be > 0")
    if not math.isfinite(v * factor):
        raise TableError(f"{src}: line {line}: column `{column}`: value {cell} is too large")
    return v * factor


def _opening(src: str, line: int, column: str, cell: str, factor: float) -> float:
    s = _number(src, line, column, cell) * factor
    if not (0.0 < s <= 1.0 + 1e-12):
        raise TableError(
            f"{src}: line {line}: column `{column}`: opening {cell} is outside the allowed range "
            f"0 < opening ≤ 1 (100 %)"
        )
    return min(s, 1.0)


def read_valve_map_csv(path) -> ValveMap:
    """Read a valve resistance table (long or wide layout, see the module docstring).

    Parameters
    ----------
    path
        CSV file with units in the header, e.g. a Fluent export or bench measurements, or a
        ``valve_map.csv`` written by :func:`write_valve_map_csv`.

    Returns
    -------
    ValveMap
        With ``provenance = {"source": path, "layout": "long" | "wide"}``.

    Raises
    ------
    coupling.files.tables.TableError
        Naming the file, the line, the column as written and the problem: unknown or missing
        unit, missing cell, NaN, a negative value, a non-monotone axis, a duplicate or missing
        node, fewer than two openings or pressures, or a header that is neither layout.
    """
    path = Path(path)
    src = str(path)
    rows = _rows(path)
    head_line, head = rows[0]
    parsed = [parse_header(c) for c in head]
    names = [n for n, _ in parsed]
    for n, cells in rows[1:]:
        if len(cells) != len(head):
            raise TableError(f"{src}: line {n}: {len(cells)} cells, the header (line {head_line}) has {len(head)}")
    if "dP" in names or "Rv" in names:
        return _read_long(src, rows, parsed)
    if names and names[0] == "opening" and len(names) >= 2:
        return _read_wide(src, rows, parsed)
    written = ", ".join(f"`{c}`" for c in head)
    raise TableError(
        f"{src}: line {head_line}: header {written} is neither the long layout (columns `opening [-]`, "
        f"`dP [kPa]`, `Rv [Pa·s/m³]`) nor the wide layout (`opening [-]` then `dP=<value> kPa [Pa·s/m³]` "
        f"per column)"
    )


def _read_long(src: str, rows, parsed) -> ValveMap:
    head_line, head = rows[0]
    names = [n for n, _ in parsed]
    for need, example in (("opening", "opening [-]"), ("dP", "dP [kPa]"), ("Rv", "Rv [Pa·s/m³]")):
        if need not in names:
            written = ", ".join(f"`{c}`" for c in head)
            raise TableError(
                f"{src}: line {head_line}: missing column `{need}` (e.g. `{example}`; long layout); "
                f"the header has {written}"
            )
    col = {n: names.index(n) for n in ("opening", "dP", "Rv")}
    w = {n: head[k] for n, k in col.items()}  # the header cells as written
    f_s = _factor(src, head_line, w["opening"], parsed[col["opening"]][1], OPENING_UNITS, "an opening")
    f_p = _factor(src, head_line, w["dP"], parsed[col["dP"]][1], PRESSURE_UNITS, "a pressure")
    f_r = _factor(src, head_line, w["Rv"], parsed[col["Rv"]][1], RESISTANCE_UNITS, "a resistance")
    if len(rows) < 2:
        raise TableError(f"{src}: no data rows after the header (line {head_line})")
    nodes: dict[tuple[float, float], tuple[float, int]] = {}
    first: dict[str, dict[float, tuple[int, str]]] = {"opening": {}, "dP": {}}  # value: (line, cell)
    for n, cells in rows[1:]:
        s = _opening(src, n, w["opening"], cells[col["opening"]], f_s)
        dp = _number(src, n, w["dP"], cells[col["dP"]], factor=f_p)
        rv = _number(src, n, w["Rv"], cells[col["Rv"]], factor=f_r)
        key = (s, dp)
        if key in nodes:
            raise TableError(
                f"{src}: line {n}: duplicate node (opening {s:g}, dP {dp / 1e3:g} kPa), first given on "
                f"line {nodes[key][1]}"
            )
        nodes[key] = (rv, n)
        first["opening"].setdefault(s, (n, cells[col["opening"]]))
        first["dP"].setdefault(dp, (n, cells[col["dP"]]))
    opening = np.array(sorted({k[0] for k in nodes}))
    dp_axis = np.array(sorted({k[1] for k in nodes}))
    for name, axis in (("opening", opening), ("dP", dp_axis)):
        if axis.size < 2:
            line, cell = first[name][axis[0]]
            which = "the only data row has" if len(rows) == 2 else "every row has"
            raise TableError(
                f"{src}: line {line}: column `{w[name]}`: {which} {cell}; a valve map needs at least two "
                f"openings and two pressures to interpolate"
            )
    rv = np.empty((opening.size, dp_axis.size))
    for i, s in enumerate(opening):
        for j, dp in enumerate(dp_axis):
            if (s, dp) not in nodes:
                raise TableError(
                    f"{src}: missing cell: no row for opening {s:g}, dP {dp / 1e3:g} kPa (the long "
                    f"layout needs every combination of the {opening.size} openings and "
                    f"{dp_axis.size} pressures present)"
                )
            rv[i, j] = nodes[(s, dp)][0]
    return _build(src, opening, dp_axis, rv, "long")


def _read_wide(src: str, rows, parsed) -> ValveMap:
    head_line, head = rows[0]
    f_s = _factor(src, head_line, head[0], parsed[0][1], OPENING_UNITS, "an opening")
    dp_axis, f_r = [], []
    for k, (name, unit) in enumerate(parsed[1:], start=2):
        m = _WIDE_HEADER.match(name)
        if m is None:
            raise TableError(
                f"{src}: line {head_line}: column {k} `{head[k - 1]}` is not a `dP=<value> <unit> [Pa·s/m³]` "
                f"header (wide layout)"
            )
        written = head[k - 1]
        f_p = _factor(src, head_line, written, m.group("unit"), PRESSURE_UNITS, "the pressure of a wide-layout column")
        dp = _number(src, head_line, written, m.group("value"), factor=f_p)
        f_r.append(_factor(src, head_line, written, unit, RESISTANCE_UNITS, "a resistance"))
        if dp_axis and dp <= dp_axis[-1]:
            raise TableError(
                f"{src}: line {head_line}: column {k} `{written}`: dP axis is not strictly ascending: "
                f"{dp / 1e3:g} kPa after {dp_axis[-1] / 1e3:g} kPa"
            )
        dp_axis.append(dp)
    if len(dp_axis) < 2:
        raise TableError(
            f"{src}: line {head_line}: column `{head[1]}`: the only pressure column; a valve map needs at least "
            f"two pressures (columns `dP=<value> kPa [Pa·s/m³]`) to interpolate"
        )
    if len(rows) < 2:
        raise TableError(f"{src}: no data rows after the header (line {head_line})")
    opening, rv = [], []
    for n, cells in rows[1:]:
        s = _opening(src, n, head[0], cells[0], f_s)
        if opening and s <= opening[-1]:
            raise TableError(
                f"{src}: line {n}: column `{head[0]}`: opening axis is not strictly ascending: {cells[0]} after "
                f"{opening[-1]:g}"
            )
        opening.append(s)
        rv.append([_number(src, n, head[k], cells[k], factor=f_r[k - 1]) for k in range(1, len(cells))])
    if len(opening) < 2:
        raise TableError(
            f"{src}: line {rows[1][0]}: column `{head[0]}`: the only data row; a valve map needs at least two "
            f"openings (rows) to interpolate"
        )
    return _build(src, np.array(opening), np.array(dp_axis), np.array(rv), "wide")


def _build(src: str, opening, dp, rv, layout: str) -> ValveMap:
    try:
        return ValveMap(opening, dp, rv, provenance={"source": src, "layout": layout})
    except ValueError as exc:  # the readers check every condition of ValveMap first; a last guard
        raise TableError(f"{src}: {exc}") from None
