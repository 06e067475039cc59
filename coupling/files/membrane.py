"""Files of the membrane stage: ``membrane.csv`` (reader and writer), ``convergence.csv`` and the
deformed ``.vtu``, written into one output folder (the CLI's ``--out``); the figures are drawn by
:func:`coupling.plots.membrane.membrane_figures`.

File names are fixed (docs/outputs.md) so that scripts can rely on them:

================================  ==========================================================
``membrane.csv``                  δmax, δmax on the top face, V and the per-step diagnostics
                                  (:func:`write_membrane_csv`)
``convergence.csv``               every level × pressure: δmax, V, and for each level that
                                  is the fine grid of a three-grid triple the Richardson
                                  limit, observed order p and GCI of δmax and V
``membrane.vtu``                  the deformed state at the last converged load (ParaView)
``membrane_deflection.png``       δmax vs ΔP beside 1.284·ΔP, eq 12, eq 4 (both E')
``membrane_volume.png``           V vs ΔP beside eq 5 and eq 7
``membrane_convergence.png``      δmax and V at 80 kPa against the DOFs of each level
================================  ==========================================================
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from coupling.files.tables import TableError, column_si, read_csv, write_csv
from fem.convergence import level_gci
from fem.curve import MembraneCurve

logger = logging.getLogger(__name__)

MEMBRANE_CSV = "membrane.csv"
CONVERGENCE_CSV = "convergence.csv"
MEMBRANE_VTU = "membrane.vtu"


def write_convergence_csv(path, result, *, comment: str | None = None, cells: str = "n_tets") -> Path:
    """Write a :class:`fem.convergence.ConvergenceResult` as a long table, one row per
    (level, pressure).

    Columns: ``level [-]``, ``n_tets [-]`` (``cells``: ``n_hex`` for a hexahedral mesh, the
    result's cell counts either way), ``n_dofs [-]``, ``h_rep [µm]``, ``dP [kPa]``,
    ``delta_max [µm]``, ``V [nL]``; then the error band of the level
    (:func:`fem.convergence.level_gci`: the medium-grid GCI of the triple centred on the
    level, or for the finest level the fine-grid GCI of the triple ending at it), with that triple's Richardson limit,
    observed order and convergence kind: ``delta_max_extrapolated [µm]``, ``p_delta [-]``,
    ``GCI_delta [%]``, ``kind_delta``, and the same for V (``V_extrapolated [nL]``, ``p_V [-]``,
    ``GCI_V [%]``, ``kind_V``), and ``band`` (which triple). ``nan`` where a level has no band.
    """
    n_p = result.dp_pa.size
    nan = [float("nan")] * n_p
    cols: dict[str, list] = {
        k: []
        for k in (
            "level",
            "n_tets",
            "n_dofs",
            "h_rep",
            "dP",
            "delta_max",
            "V",
            "delta_max_extrapolated",
            "p_delta",
            "GCI_delta",
            "kind_delta",
            "V_extrapolated",
            "p_V",
            "GCI_V",
            "kind_V",
            "band",
        )
    }
    bands = {"delta": level_gci(result, "delta_max"), "V": level_gci(result, "volume")}
    lv = result.levels
    for i, level in enumerate(lv):
        cols["level"] += [level] * n_p
        cols["n_tets"] += [int(result.n_tets[i])] * n_p
        cols["n_dofs"] += [int(result.n_dofs[i])] * n_p
        cols["h_rep"] += [float(result.h_rep_m[i])] * n_p
        cols["dP"] += list(result.dp_pa)
        cols["delta_max"] += list(result.delta_max_m[i])
        cols["V"] += list(result.volume_m3[i])
        source = ""
        for tag, table in (("delta", result.delta), ("V", result.volume)):
            ext_key = "delta_max_extrapolated" if tag == "delta" else "V_extrapolated"
            band = bands[tag].get(level)
            if band is None:
                cols[ext_key] += nan
                cols[f"p_{tag}"] += nan
                cols[f"GCI_{tag}"] += nan
                cols[f"kind_{tag}"] += [""] * n_p
                continue
            gci, kind, order, source = band
            est = table[lv[i + 1]] if source.startswith("medium") else table[level]
            cols[ext_key] += list(est.extrapolated)
            cols[f"p_{tag}"] += list(order)
            cols[f"GCI_{tag}"] += list(gci)
            cols[f"kind_{tag}"] += [str(k) for k in kind]
        cols["band"] += [source] * n_p
    units = {
        "level": "-",
        cells: "-",
        "n_dofs": "-",
        "h_rep": "µm",
        "dP": "kPa",
        "delta_max": "µm",
        "V": "nL",
        "delta_max_extrapolated": "µm",
        "p_delta": "-",
        "GCI_delta": "%",
        "kind_delta": "",
        "V_extrapolated": "nL",
        "p_V": "-",
        "GCI_V": "%",
        "kind_V": "",
        "band": "",
    }
    if comment is None:
        comment = (
            "pneumact mesh-convergence study; Richardson extrapolation, observed order and GCI "
            "(Fs = 1.25; Roache 1998, Celik et al. 2008) of the triple named in `band`"
        )
    cols[cells] = cols.pop("n_tets")
    order = ["level", cells] + [k for k in cols if k not in ("level", cells)]
    return write_csv(path, {k: (units[k], cols[k]) for k in order}, comment=comment)


def _write_vtu(path: Path, final_state) -> Path:
    from fem import export  # heavy (scikit-fem): the solver's VTU writer (meshio, tetra10, mirrored)

    return Path(export.write_vtu(path, final_state))


def write_membrane_outputs(curve, out_dir, *, convergence=None, final_state=None) -> dict[str, Path]:
    """Write the membrane stage's tables into ``out_dir``; returns ``{kind: path}``.

    Parameters
    ----------
    curve
        :class:`fem.curve.MembraneCurve` of the sweep (SI).
    out_dir
        Output folder (created if missing).
    convergence
        Optional :class:`fem.convergence.ConvergenceResult`: writes ``convergence.csv``.
    final_state
        Optional :class:`fem.sweep.SweepResult` whose last converged state is written as
        ``membrane.vtu`` by the solver's ``fem.export.write_vtu``.

    Returns
    -------
    dict
        Keys ``membrane_csv``, and when written ``convergence_csv``, ``vtu``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {"membrane_csv": write_membrane_csv(out / MEMBRANE_CSV, curve)}
    if convergence is not None:
        paths["convergence_csv"] = write_convergence_csv(out / CONVERGENCE_CSV, convergence)
    if final_state is not None:
        paths["vtu"] = _write_vtu(out / MEMBRANE_VTU, final_state)
    logger.info("membrane outputs: %s", json.dumps({k: str(v) for k, v in paths.items()}))
    return paths


# ---------------------------------------------------------------------------------------------
# MembraneCurve <-> membrane.csv


LENGTH_UNITS = ("m", "mm", "µm", "um", "nm")
PRESSURE_UNITS = ("Pa", "kPa", "MPa")
VOLUME_UNITS = ("m³", "m^3", "µm³", "um^3", "nL", "pL")


def write_membrane_csv(path: str | os.PathLike, curve) -> Path:
    """Write a :class:`fem.curve.MembraneCurve` as ``membrane.csv`` (kPa, µm, nL, µm³).

    Every diagnostic of the curve is a column except the wall time per step (``seconds``, kept
    in the curve cache; run.json has the stage's time): a re-solve on the same machine writes
    the same file byte for byte. (Between thread counts and machines the solver's
    ``residual_norm`` differs, by 2.3e-7 relative between two runs of the default design, and
    δmax and V not at the ten digits written.)"""
    cols: dict[str, tuple[str, Sequence]] = {
        "dP": ("kPa", curve.dp_pa),
        "delta_max": ("µm", curve.delta_max_m),
    }
    if curve.delta_max_top_m is not None:
        cols["delta_max_top"] = ("µm", curve.delta_max_top_m)
    cols["V"] = ("nL", curve.swept_volume_m3)
    cols["V_um3"] = ("µm³", curve.swept_volume_m3)
    units = {"min_det_F": "-", "newton_iterations": "-", "residual_norm": "-"}
    for key, vals in curve.diagnostics.items():
        if key == "seconds":
            continue
        if key.endswith("_pa_s_per_m3"):  # R_liquid, the liquid-side resistance
            cols[key.removesuffix("_pa_s_per_m3")] = ("Pa·s/m³", vals)
        elif key.endswith("_m2"):
            cols[key[:-3]] = ("µm²", vals)
        elif key.endswith("_pa"):
            cols[key[:-3]] = ("kPa", vals)
        elif key.endswith("_m3"):
            cols[key[:-3]] = ("nL", vals)
        elif key.endswith("_m"):
            cols[key[:-2]] = ("µm", vals)
        elif key.endswith("_s"):
            cols[key.removesuffix("_s")] = ("s", vals)
        else:
            cols[key] = (units.get(key, "-"), vals)
    prov = json.dumps(dict(curve.provenance), default=str, ensure_ascii=False)
    comment = f"pneumact membrane curve; stop: {curve.stop_reason or 'n/a'}; provenance: {prov}"
    return write_csv(path, cols, comment=comment)


def read_membrane_csv(path: str | os.PathLike, *, increasing: bool = False):
    """Read a membrane curve (ours, or a user's ANSYS/COMSOL export) into a MembraneCurve.

    Needs columns ``dP``, ``delta_max`` and ``V`` with units in the header (any pressure,
    length and volume unit of :data:`PRESSURE_UNITS`, :data:`LENGTH_UNITS`,
    :data:`VOLUME_UNITS`), ``dP`` strictly increasing from ≥ 0 with at least one point above
    0, and ``V`` ≥ 0; with ``increasing`` (a compliance law,
    :class:`coupling.system.compliance.FemCurveLaw`) also ``delta_max`` and ``V`` strictly
    increasing. A curve that does not start at 0 Pa gets the point (0, 0, 0) prepended. Every
    problem is a one-line :class:`TableError` naming the file, the line and the column as
    written in its header.
    """
    table = read_csv(path)
    src = table.source
    dp = column_si(table, "dP", allowed_units=PRESSURE_UNITS, what="a pressure")
    delta = column_si(table, "delta_max", allowed_units=LENGTH_UNITS, what="a length")
    vol = column_si(table, "V", allowed_units=VOLUME_UNITS, what="a volume")
    top = None
    if "delta_max_top" in table:
        top = column_si(table, "delta_max_top", allowed_units=LENGTH_UNITS, what="a length")
    if not dp.size:
        raise TableError(
            f"{src}: no data rows after the header (line {table.header_line}); a curve needs at least one point "
            f"above 0 in `{table.heading('dP')}`"
        )
    cell = lambda name, i: table[name][1][i]  # noqa: E731
    if dp[0] < 0:
        raise TableError(f"{table.at('dP', 0)}: {cell('dP', 0)} is negative; the curve starts at 0")
    if dp.size == 1 and dp[0] == 0:
        raise TableError(
            f"{table.at('dP', 0)}: the only data row is at {cell('dP', 0)}; a curve needs at least one point above 0"
        )
    for i in np.flatnonzero(np.diff(dp) <= 0):
        raise TableError(
            f"{table.at('dP', i + 1)}: {cell('dP', i + 1)} after {cell('dP', i)} on line {table.line(i)}; "
            f"the column must be strictly ascending"
        )
    for i in np.flatnonzero(vol < 0):
        raise TableError(f"{table.at('V', i)}: {cell('V', i)} is negative; must be ≥ 0")
    if increasing:
        for name, y in (("delta_max", delta), ("V", vol)):
            for i in np.flatnonzero(np.diff(y) <= 0):
                raise TableError(
                    f"{table.at(name, i + 1)}: {cell(name, i + 1)} after {cell(name, i)} on line "
                    f"{table.line(i)}; must increase strictly with `{table.heading('dP')}` for a compliance law"
                )
    if dp[0] > 0:
        if increasing:
            for name, y in (("delta_max", delta), ("V", vol)):
                if not y[0] > 0:
                    raise TableError(
                        f"{table.at(name, 0)}: {cell(name, 0)} at the first row (above 0 in "
                        f"`{table.heading('dP')}`); must be > 0, the curve starts at 0"
                    )
        dp, delta, vol = (np.r_[0.0, a] for a in (dp, delta, vol))
        top = None if top is None else np.r_[0.0, top]
    return MembraneCurve(
        dp_pa=dp,
        delta_max_m=delta,
        swept_volume_m3=vol,
        delta_max_top_m=top,
        provenance={"source": src},
    )
