"""The GCI store: the error bands of a mesh-convergence study, kept beside the FEM cache.

``pneumact converge`` computes the GCI of each mesh level (Roache 1998; Celik et al. 2008; the
maths is :mod:`fem.convergence`) and stores them as ``gci-<membrane key>.json`` in the cache
folder, so that a later ``pneumact run`` of one of these levels reports its discretisation
error (:func:`load_gci`). The membrane key is the design's FEM key at level 0
(:func:`coupling.build.gci_key`): one file per membrane, all levels in it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coupling.files._atomic import atomic_write_json
from fem.convergence import level_gci

#: The pressures at which the store tabulates δmax and V with their GCI.
GCI_PRESSURES_PA = (20e3, 50e3, 80e3, 100e3, 150e3)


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
    return atomic_write_json(gci_path(cache_dir, key), {"reason": reason, "cheapest_level": cheapest_level,
                                                         **gci_summary(result)})


def load_gci(cache_dir: str | Path | None, key: str, level: int) -> dict | None:
    """The stored GCI band of mesh ``level`` of the membrane ``key`` (or ``None``)."""
    if cache_dir is None or not gci_path(cache_dir, key).is_file():
        return None
    try:
        table = json.loads(gci_path(cache_dir, key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return table.get("by_level", {}).get(str(level))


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
