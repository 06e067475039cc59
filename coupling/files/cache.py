"""The FEM result cache (one ``.npz`` per dimensionless FEM problem, coupling.build.fem_cache_key)
and its one read path.

Entries of the cache folder (besides the meshes of :mod:`fem.mesh`, which checks its own):

==============================  ===============================================================
``curve-<key>.npz``             the whole :class:`fem.curve.MembraneCurve` (arrays, diagnostics,
                                provenance, limit pressure, stop reason)
``state-<key>.vtu``             the deformed state at the last converged load, written by
                                :func:`fem.export.write_state_vtu` beside the curve
``state-<key>.png``             the picture of that state (rendered once)
``state-<key>_contact.png``     with a liquid side, the picture of its top face coloured by
                                contact pressure (rendered once)
``gci-<key>.json``              the GCI store of ``pneumact converge`` (:mod:`coupling.files.gci`)
==============================  ===============================================================

Entries are written atomically. Every entry is read through :func:`read_entry`, which checks
it by parsing it completely (the zip and PNG members carry CRC-32 checksums, the VTU is parsed
and its fields checked) and turns any failure into the one error type :class:`CacheError`
naming the file; :func:`load_entry` then discards a bad entry with a warning so that the caller
regenerates it (``--refresh-cache`` discards every regenerable entry it reads). A bad entry is
never passed on, and nothing is copied into an output folder without having been read this way.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np

from fem.curve import MembraneCurve
from pneumact_common.atomic import atomic_open

log = logging.getLogger(__name__)

FORMAT_VERSION = 1
T = TypeVar("T")
#: Optional arrays of a curve (stored when present): the top-face deflection and the path
#: derivatives used to resample a mapped curve (fem.curve.MembraneCurve.resampled).
_OPTIONAL = ("delta_max_top_m", "ddelta_max_ddp", "dswept_volume_ddp", "ddelta_max_top_ddp")


class CacheError(RuntimeError):
    """A cache entry exists but is unreadable or inconsistent (the message names the file)."""


def curve_cache_path(cache_dir: str | Path, key: str) -> Path:
    return Path(cache_dir) / f"curve-{key}.npz"


# ---------------------------------------------------------------------------------------------
# the one read path


def remove_entry(path: str | Path) -> None:
    """Remove whatever is at ``path`` (file, link or folder), so an entry can be written there."""
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif os.path.lexists(path):
        path.unlink(missing_ok=True)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 200 else text[:195] + " …"


def read_entry(path: str | Path, parse: Callable[[Path], T], *, what: str) -> T | None:
    """``parse(path)`` of the cache entry at ``path``; ``None`` if there is none.

    Raises :class:`CacheError` naming the file if something other than a file is there or the
    parser fails in any way (a corrupt entry can make a library raise anything, and meshio even
    exit: every failure to read it means the same, the entry is bad).
    """
    path = Path(path)
    if not os.path.lexists(path):
        return None
    if not path.is_file():
        raise CacheError(f"cache entry {path} ({what}) is not a file")
    try:
        return parse(path)
    except CacheError:
        raise
    except (Exception, SystemExit) as exc:
        raise CacheError(f"cache entry {path} ({what}) is corrupt ({type(exc).__name__}: {_one_line(exc)})") from None


def load_entry(path: str | Path, parse: Callable[[Path], T], *, what: str, refresh: bool = False) -> T | None:
    """:func:`read_entry`, with a bad entry discarded (a warning names it and says it is being
    regenerated); with ``refresh`` any entry is discarded. ``None``: compute it (again)."""
    if refresh:
        remove_entry(path)
        return None
    try:
        return read_entry(path, parse, what=what)
    except CacheError as exc:
        log.warning("%s; regenerating it", exc)
        remove_entry(path)
        return None


# ---------------------------------------------------------------------------------------------
# FEM curve


def save_curve(path: str | Path, curve: MembraneCurve) -> Path:
    """Store ``curve`` atomically (replacing whatever was at ``path``)."""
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
    if os.path.lexists(path) and not Path(path).is_file():
        remove_entry(path)
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return Path(path)


def parse_curve(path: Path) -> MembraneCurve:
    """Read a curve entry completely (every member's CRC-32 is checked) and rebuild the curve,
    whose constructor checks the arrays (finite, monotone, equal lengths)."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        if not isinstance(meta, dict) or meta.get("format") != FORMAT_VERSION:
            raise CacheError(
                f"cache entry {path} has format {meta.get('format') if isinstance(meta, dict) else '?'}, "
                f"expected {FORMAT_VERSION}"
            )
        curve = MembraneCurve(
            dp_pa=z["dp_pa"],
            delta_max_m=z["delta_max_m"],
            swept_volume_m3=z["swept_volume_m3"],
            **{name: z[name] for name in _OPTIONAL if name in z},
            provenance=dict(meta["provenance"]),
            diagnostics={k: z[f"diag__{k}"] for k in meta["diagnostics"]},
            limit_pressure_pa=meta["limit_pressure_pa"],
            stop_reason=str(meta["stop_reason"]),
        )
    if _stopped_stiff(curve):
        raise CacheError(
            f"cache entry {path} ends at a 'limit point' where the membrane is still stiff (a local "
            "instability, which no longer ends a sweep)"
        )
    return curve


#: Secant stiffness dΔp/dV of a curve's last interval, relative to its largest, above which a
#: "limit point" end is no global limit (:func:`_stopped_stiff`); the load path stops at one only
#: below 0.3 of the step secants (fem.load_path_state._PathStepper.limit_point).
STIFF_END_RATIO = 0.6


def _stopped_stiff(curve: MembraneCurve) -> bool:
    """Whether ``curve`` ends at a "limit point" while its last secant stiffness is at least
    :data:`STIFF_END_RATIO` of its largest: a curve stopped at a local instability by the rule
    before :attr:`fem.load_path_state.LoadPath.local_instability_pa` (such a curve is recomputed)."""
    if curve.stop_reason != "limit point" or curve.dp_pa.size < 3:
        return False
    dv = np.diff(curve.swept_volume_m3)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(dv > 0, np.diff(curve.dp_pa) / dv, np.inf)
    finite = k[np.isfinite(k)]
    if not finite.size or not np.isfinite(k[-1]):
        return True  # the volume no longer grows at all: pressed on a ceiling, no limit
    return bool(k[-1] >= STIFF_END_RATIO * finite.max())


def load_curve(path: str | Path) -> MembraneCurve:
    """Read a curve entry; raises :class:`CacheError` naming the file and the remedy if it is
    missing or corrupt (the pipeline uses :func:`load_entry`, which regenerates instead)."""
    path = Path(path)
    hint = f"delete {path} (or run with --refresh-cache) to recompute it"
    try:
        curve = read_entry(path, parse_curve, what="FEM curve")
    except CacheError as exc:
        raise CacheError(f"{exc}; {hint}") from None
    if curve is None:
        raise CacheError(f"cache entry {path} not found")
    return curve


# ---------------------------------------------------------------------------------------------
# FEM state (VTU) and its picture (PNG)

#: Point field of the state VTU that the picture and ParaView use (fem.export.state_fields).
DISPLACEMENT = "displacement [m]"


#: Cell blocks of a state VTU (:mod:`fem.export`): quadratic tetrahedra, or the triquadratic
#: hexahedra of a hexahedral mesh.
STATE_CELLS = ("tetra10", "hexahedron27")
#: The six tetrahedra (Kuhn's split along the diagonal 0–6) of a hexahedron in VTK vertex order.
_HEX_TETS = np.array([[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6], [0, 5, 1, 6]])


def linear_tets(mesh) -> np.ndarray:
    """Linear tetrahedra ``(n, 4)`` of a state VTU read by :func:`parse_state_vtu` (for its
    pictures): the vertices of its tetra10 cells, or six per hexahedron27 cell."""
    if "tetra10" in mesh.cells_dict:
        return mesh.cells_dict["tetra10"][:, :4]
    hexes = mesh.cells_dict["hexahedron27"][:, :8]
    return hexes[:, _HEX_TETS].reshape(-1, 4)


def parse_state_vtu(path: Path):
    """Read a state VTU completely and check it: second-order tetrahedra (or hexahedra) indexing existing
    points, finite coordinates and a finite displacement per point. Returns the meshio mesh.

    ``meshio.vtu.read`` is called directly: ``meshio.read`` ends the process on some bad files.
    """
    import meshio  # heavy

    m = meshio.vtu.read(str(path))
    cells = next((m.cells_dict[k] for k in STATE_CELLS if k in m.cells_dict), None)
    if cells is None or not len(cells):
        raise CacheError(f"cache entry {path} (FEM state) has no {' or '.join(STATE_CELLS)} cells")
    n = len(m.points)
    u = m.point_data.get(DISPLACEMENT)
    if u is None or np.shape(u) != (n, 3):
        raise CacheError(f"cache entry {path} (FEM state) lacks the point field `{DISPLACEMENT}`")
    if not (np.all(np.isfinite(m.points)) and np.all(np.isfinite(u))):
        raise CacheError(f"cache entry {path} (FEM state) has non-finite values")
    if cells.min() < 0 or cells.max() >= n:
        raise CacheError(f"cache entry {path} (FEM state) has cells that index missing points")
    return m


def parse_png(path: Path) -> tuple[int, int]:
    """Check a PNG completely (signature, every chunk's CRC-32, the image data); returns its size."""
    from PIL import Image  # heavy (matplotlib's dependency)

    with Image.open(path) as im:
        if im.format != "PNG":
            raise CacheError(f"{path} is a {im.format}, not a PNG")
        im.load()  # decodes the image data (zlib) and checks the chunks
        size = im.size
    with Image.open(path) as im:
        im.verify()
    if min(size) < 1:
        raise CacheError(f"{path} is an empty image")
    return size
