"""The FEM result cache: one ``.npz`` per dimensionless FEM problem (coupling.build.fem_cache_key).

A cached entry holds the whole :class:`fem.curve.MembraneCurve` (arrays, diagnostics,
provenance, limit pressure, stop reason); the deformed state beside it is a VTU written by
:func:`fem.export.write_state_vtu` (see :func:`coupling.pipeline.membrane_stage`). Entries are
written atomically; an entry that cannot be read is reported as :class:`CacheError` with its path and
what to do, never silently reused.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from coupling.files._atomic import atomic_open
from fem.curve import MembraneCurve

FORMAT_VERSION = 1
#: Optional arrays of a curve (stored when present): the top-face deflection and the path
#: derivatives used to resample a mapped curve (fem.curve.MembraneCurve.resampled).
_OPTIONAL = ("delta_max_top_m", "ddelta_max_ddp", "dswept_volume_ddp", "ddelta_max_top_ddp")


class CacheError(RuntimeError):
    """A cache entry exists but is unreadable or inconsistent."""


def curve_cache_path(cache_dir: str | Path, key: str) -> Path:
    return Path(cache_dir) / f"curve-{key}.npz"


def save_curve(path: str | Path, curve: MembraneCurve) -> Path:
    """Store ``curve`` atomically."""
    meta = {
        "format": FORMAT_VERSION,
        "provenance": dict(curve.provenance),
        "limit_pressure_pa": curve.limit_pressure_pa,
        "stop_reason": curve.stop_reason,
        "diagnostics": list(curve.diagnostics),
    }
    arrays = {"dp_pa": curve.dp_pa, "delta_max_m": curve.delta_max_m, "swept_volume_m3": curve.swept_volume_m3}
    for name in _OPTIONAL:
        if getattr(curve, name) is not None:
            arrays[name] = getattr(curve, name)
    arrays.update({f"diag__{k}": v for k, v in curve.diagnostics.items()})
    arrays["meta"] = np.frombuffer(json.dumps(meta, default=str).encode(), dtype=np.uint8)
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return Path(path)


def load_curve(path: str | Path) -> MembraneCurve:
    """Read a cache entry; raises :class:`CacheError` if it is corrupt."""
    path = Path(path)
    hint = f"delete {path} (or run with --refresh-cache) to recompute it"
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            if meta.get("format") != FORMAT_VERSION:
                raise CacheError(f"cache entry {path} has format {meta.get('format')}, expected {FORMAT_VERSION}; {hint}")
            curve = MembraneCurve(
                dp_pa=z["dp_pa"], delta_max_m=z["delta_max_m"], swept_volume_m3=z["swept_volume_m3"],
                **{name: z[name] for name in _OPTIONAL if name in z},
                provenance=meta["provenance"],
                diagnostics={k: z[f"diag__{k}"] for k in meta["diagnostics"]},
                limit_pressure_pa=meta["limit_pressure_pa"], stop_reason=meta["stop_reason"],
            )
    except CacheError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError, EOFError) as exc:
        raise CacheError(f"cache entry {path} is corrupt ({type(exc).__name__}: {exc}); {hint}") from None
    return curve
