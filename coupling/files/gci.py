"""The GCI store: the error bands of a mesh-convergence study, kept beside the FEM cache.

``pneumact converge`` computes the GCI of each mesh level (Roache 1998; Celik et al. 2008; the
maths is :mod:`fem.convergence`) and stores them, in SI with the GCI as a fraction, as
``gci-<membrane key>.json`` in the cache folder, so that a later ``pneumact run`` of one of these levels
reports its discretisation
error (:func:`load_gci`). The membrane key is the design's FEM key at level 0
(:func:`coupling.build.gci_key`): one file per membrane, all levels in it.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from coupling.files.cache import CacheError, read_entry, remove_entry
from fem.convergence import level_gci
from pneumact_common.atomic import atomic_write_json

#: The pressures at which the store tabulates δmax and V with their GCI.
GCI_PRESSURES_PA = (20e3, 50e3, 80e3, 100e3, 150e3)
#: Version of the store's layout (SI keys, GCI as a fraction); a store of another layout is
#: ignored (``pneumact converge`` writes it again).
GCI_FORMAT = 2

log = logging.getLogger(__name__)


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
    out = {
        "format": GCI_FORMAT,
        "levels": list(result.levels),
        "missing_pa": missing,
        "common_end_pa": float(result.dp_pa[-1]),
        "by_level": {},
    }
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
            rows.append(
                {
                    "dp_pa": float(p),
                    "delta_max_m": float(result.delta_max_m[i, j]),
                    "gci_delta": float(gd[j]),
                    "p_delta": float(pd[j]),
                    "kind_delta": str(kd[j]),
                    "volume_m3": float(result.volume_m3[i, j]),
                    "gci_volume": float(gv[j]),
                    "p_volume": float(pv[j]),
                    "kind_volume": str(kv[j]),
                }
            )
        out["by_level"][str(level)] = {
            "source": src,
            "pressures": rows,
            "missing_pa": missing,
            "common_end_pa": out["common_end_pa"],
            "dp_pa": [float(x) for x in result.dp_pa],
            "gci_delta": [float(x) for x in np.asarray(gd, float)],
            "gci_volume": [float(x) for x in np.asarray(gv, float)],
        }
    return out


def save_gci(
    cache_dir: str | Path, key: str, result, *, cheapest_level, reason: str, closing: dict | None = None
) -> Path:
    """Store the GCI bands of a convergence study of the membrane ``key`` (atomically); with
    ``closing`` (:func:`coupling.commands.converge.closing_estimates`) each level's band gains
    ``closing``: ``{definition: {dp_pa (area_m2 for leak_area), gci, order, kind, source}}``."""
    if not gci_path(cache_dir, key).is_file():
        remove_entry(gci_path(cache_dir, key))  # a folder in its place
    table = {"reason": reason, "cheapest_level": cheapest_level, **gci_summary(result)}
    for level, rows in (closing or {}).items():
        band = table["by_level"].get(str(level))
        if band is not None:
            band["closing"] = {
                name: {k: (v if isinstance(v, str) else float(v)) for k, v in row.items()} for name, row in rows.items()
            }
    return atomic_write_json(gci_path(cache_dir, key), table)


def closing_gci(band: dict | None, definition: str) -> float | None:
    """The GCI (a fraction) of a closing pressure (``touch``, ``seal``, ``hydraulic``; or
    ``leak_area``, the leak area of a channel that does not seal) in a
    stored level band (:func:`load_gci`), or ``None`` (no study, or not reached at every level
    of its triple); NaN where the triple does not converge monotonically."""
    row = ((band or {}).get("closing") or {}).get(definition)
    if not isinstance(row, dict) or not _is_num(row.get("gci")):
        return None
    return float(row["gci"])


def closing_kind(band: dict | None, definition: str) -> str | None:
    """How the closing pressure ``definition`` converges over the study's triple: ``"monotone"``,
    ``"oscillatory"`` (its GCI is only indicative, Celik et al. 2008), ``"divergent"``, or ``None``."""
    row = ((band or {}).get("closing") or {}).get(definition)
    kind = row.get("kind") if isinstance(row, dict) else None
    return kind if isinstance(kind, str) else None


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers(v) -> bool:
    return isinstance(v, list) and all(_is_num(x) for x in v)


_ROW_NUMBERS = ("dp_pa", "delta_max_m", "gci_delta", "volume_m3", "gci_volume")


def _check_band(level: str, band) -> None:
    """One level's band as :func:`gci_summary` writes it (what the summary and sweeps read)."""

    def bad(what):
        raise CacheError(f"level {level}: {what}")

    if not isinstance(band, dict):
        bad("not a table")
    if not isinstance(band.get("source"), str):
        bad("`source` is not text")
    if not _numbers(band.get("missing_pa")) or not _is_num(band.get("common_end_pa")):
        bad("`missing_pa` / `common_end_pa` are not numbers")
    rows = band.get("pressures")
    if not isinstance(rows, list):
        bad("`pressures` is not a list")
    for row in rows:
        if not isinstance(row, dict) or not all(_is_num(row.get(k)) for k in _ROW_NUMBERS):
            bad(f"a row of `pressures` lacks one of {', '.join(_ROW_NUMBERS)}")
    series = [band.get(k) for k in ("dp_pa", "gci_delta", "gci_volume")]
    if not all(_numbers(x) for x in series) or len({len(x) for x in series}) != 1:
        bad("`dp_pa`, `gci_delta`, `gci_volume` are not lists of numbers of one length")


class _OtherFormat(CacheError):
    """A store of another layout version: not corrupt, just not readable by this version."""


def parse_gci(path: Path) -> dict:
    """Read a GCI store completely and check its structure; returns the table."""
    table = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(table, dict) or not isinstance(table.get("by_level"), dict):
        raise CacheError(f"cache entry {path} (GCI store) has no `by_level` table")
    if table.get("format") != GCI_FORMAT:
        raise _OtherFormat(f"cache entry {path} (GCI store) has layout {table.get('format')!r}, not {GCI_FORMAT}")
    for level, band in table["by_level"].items():
        try:
            _check_band(level, band)
        except CacheError as exc:
            raise CacheError(f"cache entry {path} (GCI store): {exc}") from None
    return table


def load_gci(cache_dir: str | Path | None, key: str, level: int) -> dict | None:
    """The stored GCI band of mesh ``level`` of the membrane ``key`` (or ``None``).

    The store is read and checked through :func:`coupling.files.cache.read_entry`; one that is
    not valid is removed with a warning (its numbers cannot be trusted), one of an older layout
    is ignored with a warning; ``pneumact converge`` writes it again."""
    if cache_dir is None:
        return None
    path = gci_path(cache_dir, key)
    try:
        table = read_entry(path, parse_gci, what="GCI store")
    except _OtherFormat as exc:
        log.warning("%s; ignored (run `pneumact converge` to write it again)", exc)
        return None
    except CacheError as exc:
        log.warning("%s; removed it (run `pneumact converge` to rebuild the GCI)", exc)
        remove_entry(path)
        return None
    return None if table is None else table["by_level"].get(str(level))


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
