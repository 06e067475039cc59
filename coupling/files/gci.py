"""The GCI store: the error bands of a mesh-convergence study, kept beside the FEM cache.

``pneumact converge`` computes the GCI of each mesh level (Roache 1998; Celik et al. 2008; the
maths is :mod:`fem.convergence`) and stores them, in SI with the GCI as a fraction, as
``gci-<membrane key>.json`` in the cache folder, so that a later ``pneumact run`` of one of these levels reports its discretisation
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
#: Version of the store's layout (SI keys, GCI as a fraction); a store of another layout is
#: ignored (``pneumact converge`` writes it again).
GCI_FORMAT = 2


def gci_path(cache_dir: str | Path, key: str) -> Path:
    """Where the convergence study of the membrane ``key`` (any level) keeps its GCI table."""
    return Path(cache_dir) / f"gci-{key}.json"


def gci_summary(result, dp_list=GCI_PRESSURES_PA) -> dict:
    """The store's content (SI; GCI as a fraction): per level with an error band
    (:func:`fem.convergence.level_gci`: the medium grid of a triple, or the finest level), the
    band over the common pressures and δmax, V and their GCI at the listed pressures that every
    level reached (``missing_pa``: those it did not; ``common_end_pa``: where they end)."""
    bands = {"delta": level_gci(result, "delta_max"), "volume": level_gci(result, "volume")}
    reached = lambda p: bool(np.any(np.abs(result.dp_pa - p) < 1e-6))  # noqa: E731
    missing = [float(p) for p in dp_list if not reached(p)]
    out = {"format": GCI_FORMAT, "levels": list(result.levels), "missing_pa": missing,
           "common_end_pa": float(result.dp_pa[-1]), "by_level": {}}
    for i, level in enumerate(result.levels):
        if level not in bands["delta"]:
            continue
        gd, kd, pd, src = bands["delta"][level]
        gv, kv, pv, _ = bands["volume"][level]
        rows = []
        for p in dp_list:
            hit = np.flatnonzero(np.abs(result.dp_pa - p) < 1e-6)
            if not hit.size:
                continue
            j = int(hit[0])
            rows.append({
                "dp_pa": float(p),
                "delta_max_m": float(result.delta_max_m[i, j]), "gci_delta": float(gd[j]),
                "p_delta": float(pd[j]), "kind_delta": str(kd[j]),
                "volume_m3": float(result.volume_m3[i, j]), "gci_volume": float(gv[j]),
                "p_volume": float(pv[j]), "kind_volume": str(kv[j]),
            })
        out["by_level"][str(level)] = {"source": src, "pressures": rows, "missing_pa": missing,
                                       "common_end_pa": out["common_end_pa"],
                                       "dp_pa": [float(x) for x in result.dp_pa],
                                       "gci_delta": [float(x) for x in np.asarray(gd, float)],
                                       "gci_volume": [float(x) for x in np.asarray(gv, float)]}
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
    if not isinstance(table, dict) or table.get("format") != GCI_FORMAT:
        return None
    return table.get("by_level", {}).get(str(level))


def gci_at(band: dict | None, dp_pa: float, quantity: str = "delta") -> float | None:
    """The GCI (a fraction) of ``quantity`` (``"delta"`` or ``"volume"``) of a stored level
    band (:func:`load_gci`) at ``dp_pa``, interpolated linearly between the study's pressures;
    ``None`` outside them or without a band."""
    if not band or "dp_pa" not in band:
        return None
    x = np.asarray(band["dp_pa"], dtype=float)
    y = np.asarray(band[f"gci_{quantity}"], dtype=float)
    ok = np.isfinite(y) & (x > 0)
    if ok.sum() < 1 or not (x[ok].min() <= dp_pa <= x[ok].max()):
        return None
    return float(np.interp(dp_pa, x[ok], y[ok]))
