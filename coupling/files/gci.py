"""The GCI store: the error bands of a mesh-convergence study, kept beside the FEM cache.

``pneumact converge`` computes the GCI of each mesh level (Roache 1998; Celik et al. 2008; the
maths is :mod:`fem.convergence`) and stores them as ``gci-<membrane key>.json`` in the cache
folder, so that a later ``pneumact run`` of one of these levels reports its discretisation
error (:func:`load_gci`). The membrane key is the design's FEM key at level 0
(:func:`coupling.build.gci_key`): one file per membrane, all levels in it.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from coupling.files._atomic import atomic_write_json
from coupling.files.cache import CacheError, read_entry, remove_entry
from fem.convergence import level_gci

#: The pressures at which the store tabulates δmax and V with their GCI.
GCI_PRESSURES_PA = (20e3, 50e3, 80e3, 100e3, 150e3)

log = logging.getLogger(__name__)


def gci_path(cache_dir: str | Path, key: str) -> Path:
    """Where the convergence study of the membrane ``key`` (any level) keeps its GCI table."""
    return Path(cache_dir) / f"gci-{key}.json"


def gci_summary(result, dp_list=GCI_PRESSURES_PA) -> dict:
    """Per level with an error band (:func:`fem.convergence.level_gci`: the medium grid of a
    triple, or the finest level), δmax and V with their GCI at the listed pressures."""
    bands = {"delta": level_gci(result, "delta_max"), "V": level_gci(result, "volume")}
    missing = [f"{p / 1e3:g} kPa" for p in dp_list if not np.any(np.abs(result.dp_pa - p) < 1e-6)]
    out = {"levels": list(result.levels), "by_level": {},
           "not_available": (f"{', '.join(missing)}: not reached by every level (the common pressures end at "
                             f"{result.dp_pa[-1] / 1e3:g} kPa)") if missing else ""}
    for i, level in enumerate(result.levels):
        if level not in bands["delta"]:
            continue
        gd, kd, pd, src = bands["delta"][level]
        gv, kv, pv, _ = bands["V"][level]
        rows = {}
        for p in dp_list:
            hit = np.flatnonzero(np.abs(result.dp_pa - p) < 1e-6)
            if not hit.size:
                continue
            j = int(hit[0])
            rows[f"{p / 1e3:g} kPa"] = {
                "delta_max_um": float(result.delta_max_m[i, j] * 1e6), "GCI_delta_pct": float(100 * gd[j]),
                "p_delta": float(pd[j]), "kind_delta": str(kd[j]),
                "V_nL": float(result.volume_m3[i, j] * 1e12), "GCI_V_pct": float(100 * gv[j]),
                "p_V": float(pv[j]), "kind_V": str(kv[j]),
            }
        out["by_level"][str(level)] = {"source": src, "pressures": rows, "not_available": out["not_available"],
                                       "dP_kPa": (result.dp_pa / 1e3).tolist(),
                                       "GCI_delta_pct": (100 * np.asarray(gd, float)).tolist(),
                                       "GCI_V_pct": (100 * np.asarray(gv, float)).tolist()}
    return out


def save_gci(cache_dir: str | Path, key: str, result, *, cheapest_level, reason: str) -> Path:
    """Store the GCI bands of a convergence study of the membrane ``key`` (atomically)."""
    if not gci_path(cache_dir, key).is_file():
        remove_entry(gci_path(cache_dir, key))  # a folder in its place
    return atomic_write_json(gci_path(cache_dir, key), {"reason": reason, "cheapest_level": cheapest_level,
                                                         **gci_summary(result)})


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_band(level: str, band) -> None:
    """One level's band as :func:`gci_summary` writes it (what the summary and sweeps read)."""
    def bad(what):
        raise CacheError(f"level {level}: {what}")

    if not isinstance(band, dict):
        bad("not a table")
    if not isinstance(band.get("source"), str) or not isinstance(band.get("not_available", ""), str):
        bad("`source` / `not_available` are not text")
    rows = band.get("pressures")
    if not isinstance(rows, dict) or not all(isinstance(k, str) for k in rows):
        bad("`pressures` is not a table")
    for p, row in rows.items():
        if not isinstance(row, dict) or not all(_is_num(row.get(k)) for k in _ROW_NUMBERS):
            bad(f"the row of {p} lacks one of {', '.join(_ROW_NUMBERS)}")
    series = [band.get(k) for k in ("dP_kPa", "GCI_delta_pct", "GCI_V_pct")]
    if not all(isinstance(s, list) and all(_is_num(v) for v in s) for s in series) or \
            len({len(s) for s in series}) != 1:
        bad("`dP_kPa`, `GCI_delta_pct`, `GCI_V_pct` are not lists of numbers of one length")


_ROW_NUMBERS = ("delta_max_um", "GCI_delta_pct", "V_nL", "GCI_V_pct")


def parse_gci(path: Path) -> dict:
    """Read a GCI store completely and check its structure; returns the table."""
    table = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(table, dict) or not isinstance(table.get("by_level"), dict):
        raise CacheError(f"cache entry {path} (GCI store) has no `by_level` table")
    for level, band in table["by_level"].items():
        try:
            _check_band(level, band)
        except CacheError as exc:
            raise CacheError(f"cache entry {path} (GCI store): {exc}") from None
    return table


def load_gci(cache_dir: str | Path | None, key: str, level: int) -> dict | None:
    """The stored GCI band of mesh ``level`` of the membrane ``key`` (or ``None``).

    A store that is not valid is discarded with a warning (its data cannot be trusted);
    ``pneumact converge`` rebuilds it."""
    if cache_dir is None:
        return None
    path = gci_path(cache_dir, key)
    try:
        table = read_entry(path, parse_gci, what="GCI store")
    except CacheError as exc:
        log.warning("%s; removed it (run `pneumact converge` to rebuild the GCI)", exc)
        remove_entry(path)
        return None
    return None if table is None else table["by_level"].get(str(level))


def gci_at(band: dict | None, dp_pa: float, quantity: str = "delta") -> float | None:
    """The GCI [%] of a stored level band (:func:`load_gci`) at ``dp_pa``, interpolated
    linearly between the study's pressures; ``None`` outside them or without a band."""
    if not band or "dP_kPa" not in band:
        return None
    x = np.asarray(band["dP_kPa"]) * 1e3
    y = np.asarray(band[f"GCI_{quantity}_pct"], dtype=float)
    ok = np.isfinite(y) & (x > 0)
    if ok.sum() < 1 or not (x[ok].min() <= dp_pa <= x[ok].max()):
        return None
    return float(np.interp(dp_pa, x[ok], y[ok]))
