"""Quarter-symmetric tetrahedral mesh of the rectangular membrane (gmsh), with a cache.

The membrane is the box ``lm × wm × tm``, clamped (or bonded, :mod:`fem.support`) on its lateral
faces and loaded by the chamber pressure on its bottom face; symmetry about ``x = 0`` and
``y = 0`` reduces it to the quarter ``x ∈ [0, lm/2]``, ``y ∈ [0, wm/2]``, ``z ∈ [0, tm]``, with the
boundaries ``symmetry_x``, ``symmetry_y``, ``clamped``, ``pressure_face`` (z = 0), ``top_face``
(z = tm) and the subdomain ``membrane`` of a :class:`skfem.MeshTet`. :func:`build_mesh` builds it
from a :class:`MembraneGeometry` and :class:`MeshSettings` (a mapped, graded mesh; the levels are a
systematic refinement family) in a child process (:mod:`fem.mesh_worker`), and with
``cache_dir`` stores it as ``<cache_dir>/<key>.msh``, ``key`` a hash of the geometry, the settings
and :data:`MESHER_VERSION`, written atomically and regenerated when unreadable.

``docs/fem.md`` ("fem.mesh") has the grading maps and why they were chosen (with the
measurements), the refinement family, the cache rules and the references.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from fem import mesh_hex, mesh_worker, support
from fem.mesh_file import _read_cached, mesh_statistics
from pneumact_common.atomic import remove_stale_temporaries, temporary_prefix
from pneumact_common.checks import check_positive as _check_positive

logger = logging.getLogger(__name__)

#: Bump when the mesher's output for the same inputs changes (invalidates the cache).
MESHER_VERSION = "3"
#: The same for the bonded/channel layouts of :mod:`fem.support` (part of their keys only).
SUPPORT_MESHER_VERSION = "4"

#: Names of the facet groups (quarter model) and of the volume group (named by the mesher).
BOUNDARY_NAMES, VOLUME_NAME = mesh_worker.BOUNDARY_NAMES, mesh_worker.VOLUME_NAME

#: ``progress(fraction, message)``: fraction in [0, 1].
ProgressCallback = Callable[[float, str], None]


#: Cell types of the mesh (:class:`MeshSettings`): gmsh's tetrahedra or the structured hexahedra
#: of :mod:`fem.mesh_hex`.
ELEMENTS = ("tet", "hex")

#: Allowed supports of the membrane layer (see :mod:`fem.support`).
SUPPORTS = ("clamped", "bonded")
#: Allowed liquid footprints on the top face (see :mod:`fem.support`).
LIQUID_FOOTPRINTS = ("none", "chamber", "channel")


@dataclass(frozen=True)
class MembraneGeometry:
    """Dimensions of the *full* membrane (SI), Liu, Li & Bao 2015, Table 1, its support and the
    liquid footprint on its top face (:mod:`fem.support`).

    Parameters
    ----------
    length_m
        Membrane (gas chamber) length lm along x, in m (paper: 500 µm).
    width_m
        Membrane (gas chamber) width wm along y, in m (paper: 200 µm).
    thickness_m
        Membrane thickness tm along z, in m (paper: 40 µm).
    support
        ``"clamped"`` (four outer faces fixed; default) or ``"bonded"`` (a layer continuing
        ``margin_m`` past the chamber, bonded outside the chamber below and outside the liquid
        footprint above).
    margin_m
        Modelled layer beyond the chamber edge with ``support = "bonded"`` (> 0; ignored, and
        must be 0, when clamped).
    liquid
        The liquid footprint on the top face (bonded outside it, :mod:`fem.support`):
        ``"none"`` (no layer bonded above: the top face is free; default), ``"chamber"`` (a
        liquid chamber over the gas chamber's footprint) or ``"channel"`` (a channel of
        ``liquid_width_m`` crossing the membrane along ``liquid_direction``).
    liquid_width_m
        Width of the liquid channel (``liquid = "channel"`` only), at most the membrane's extent
        across the channel.
    liquid_direction
        Axis of that channel, ``"x"`` or ``"y"``.

    Raises
    ------
    ValueError
        If a value is outside its range (the message names it).
    """

    length_m: float = 500e-6
    width_m: float = 200e-6
    thickness_m: float = 40e-6
    support: str = "clamped"
    margin_m: float = 0.0
    liquid: str = "none"
    liquid_width_m: float | None = None
    liquid_direction: str = "x"

    def __post_init__(self) -> None:
        for name in ("length_m", "width_m", "thickness_m"):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name), "m"))
        if self.support not in SUPPORTS:
            raise ValueError(f"`support` = {self.support!r} is not one of {SUPPORTS}")
        if self.support == "bonded":
            object.__setattr__(self, "margin_m", _check_positive("margin_m", self.margin_m, "m"))
        elif float(self.margin_m) != 0.0:
            raise ValueError(f"`margin_m` = {self.margin_m!r} m must be 0 with support = 'clamped'")
        else:
            object.__setattr__(self, "margin_m", 0.0)
        if self.liquid_direction not in ("x", "y"):
            raise ValueError(f"`liquid_direction` = {self.liquid_direction!r} is not one of ('x', 'y')")
        if self.liquid not in LIQUID_FOOTPRINTS:
            raise ValueError(f"`liquid` = {self.liquid!r} is not one of {LIQUID_FOOTPRINTS}")
        if (self.liquid == "channel") != (self.liquid_width_m is not None):
            raise ValueError(
                f"`liquid_width_m` = {self.liquid_width_m!r}: required with liquid = 'channel' and only then"
            )
        if self.liquid_width_m is not None:
            w = _check_positive("liquid_width_m", self.liquid_width_m, "m")
            across = self.width_m if self.liquid_direction == "x" else self.length_m
            if w > across * (1.0 + 1e-12):
                raise ValueError(
                    f"`liquid_width_m` = {w:.6g} m is outside the allowed range 0 < width ≤ "
                    f"{across:.6g} m (the membrane's extent across a channel along "
                    f"{self.liquid_direction})"
                )
            object.__setattr__(self, "liquid_width_m", w)

    @property
    def quarter_extent_m(self) -> tuple[float, float, float]:
        """``(lm/2, wm/2, tm)``: the extent of the quarter membrane (chamber), in m."""
        return self.length_m / 2.0, self.width_m / 2.0, self.thickness_m

    @property
    def model_extent_m(self) -> tuple[float, float, float]:
        """``(lm/2 + margin, wm/2 + margin, tm)``: the extent of the meshed quarter layer, in m."""
        return self.length_m / 2.0 + self.margin_m, self.width_m / 2.0 + self.margin_m, self.thickness_m

    @property
    def quarter_volume_m3(self) -> float:
        """lm·wm·tm/4, in m³."""
        return self.length_m * self.width_m * self.thickness_m / 4.0

    @property
    def model_volume_m3(self) -> float:
        """Volume of the meshed quarter layer, in m³."""
        lx, ly, lz = self.model_extent_m
        return lx * ly * lz

    @property
    def is_plain(self) -> bool:
        """Clamped without a liquid channel: today's box (its mesh and cache key unchanged)."""
        return self.support == "clamped" and self.liquid != "channel"


@dataclass(frozen=True)
class MeshSettings:
    """Element counts, grading and refinement level of the membrane mesh.

    The level-0 element counts follow from the centre sizes (relative to the thickness tm);
    level ``ℓ`` multiplies every count by ``ratio**ℓ`` (rounded to whole elements), so every
    element of the parameter space is refined by the same ratio (see :func:`mesh_layout`).

    Parameters
    ----------
    level
        Refinement level, 0 ≤ level ≤ 8 (default 1: the coarsest level whose GCI on
        δmax(80 kPa) is ≤ 0.5 %, 0.41 % from the levels 0–1–2 study; see fem.convergence).
    ratio
        Refinement ratio r between consecutive levels, 1.2 ≤ r ≤ 2 (default 1.5: the level-0
        counts 8 × 4 × 4 scale exactly to 12 × 6 × 6 and 18 × 9 × 9; the tetrahedron count
        grows by r³ = 3.375 per level).
    centre_size_x_rel
        Element size along x at the symmetry plane x = 0 at level 0, relative to tm
        (default 1.2: 8 elements over lm/2 = 250 µm with ``clamp_grading`` 1.5).
    centre_size_y_rel
        Element size along y at the symmetry plane y = 0 at level 0, relative to tm
        (default 0.95: 4 elements over wm/2 = 100 µm).
    layers
        Element layers through the thickness at level 0 (default 4).
    clamp_grading
        Exponent β ≥ 1 of the power map that grades x and y toward the clamped edges
        (1 = uniform; default 1.5).
    face_grading
        Exponent β ≥ 1 of the symmetric power map that grades z toward both faces
        (default 1 = uniform layers; > 1 is more accurate but less robust, see the module notes).
    order
        Geometric order of the gmsh elements kept in the cache file (1 or 2). The returned
        :class:`skfem.MeshTet` is always the linear vertex mesh.
    element
        ``"tet"`` (default): gmsh's tetrahedra on the node lines (P2/P1 elements).
        ``"hex"``: one hexahedron per box of the same lattice (Q2/Q1 elements;
        :mod:`fem.mesh_hex`), the same unknowns, made without gmsh and not cached.

    Raises
    ------
    ValueError
        On a value outside its range (the message names the field and the range).
    """

    level: int = 1
    ratio: float = 1.5
    centre_size_x_rel: float = 1.2
    centre_size_y_rel: float = 0.95
    layers: int = 4
    clamp_grading: float = 1.5
    face_grading: float = 1.0
    order: int = 2
    element: str = "tet"

    def __post_init__(self) -> None:
        if self.element not in ELEMENTS:
            raise ValueError(f"`element` = {self.element!r} is outside the allowed values {', '.join(ELEMENTS)}")
        if isinstance(self.level, bool) or not isinstance(self.level, (int, np.integer)):
            raise ValueError(f"`level` = {self.level!r} must be an integer, 0 ≤ level ≤ 8")
        if not 0 <= int(self.level) <= 8:
            raise ValueError(f"`level` = {self.level} is outside the allowed range 0 ≤ level ≤ 8")
        object.__setattr__(self, "level", int(self.level))
        r = float(self.ratio)
        if not (math.isfinite(r) and 1.2 <= r <= 2.0):
            raise ValueError(f"`ratio` = {self.ratio!r} is outside the allowed range 1.2 ≤ r ≤ 2")
        object.__setattr__(self, "ratio", r)
        for name in ("centre_size_x_rel", "centre_size_y_rel"):
            v = _check_positive(name, getattr(self, name), "(× tm)")
            if v > 20.0:
                raise ValueError(f"`{name}` = {v} is outside the allowed range 0 < {name} ≤ 20")
            object.__setattr__(self, name, v)
        for name in ("clamp_grading", "face_grading"):
            try:
                v = float(getattr(self, name))
            except (TypeError, ValueError):
                raise ValueError(f"`{name}` = {getattr(self, name)!r} is not a number") from None
            if not (math.isfinite(v) and 1.0 <= v <= 3.0):
                raise ValueError(f"`{name}` = {getattr(self, name)!r} is outside the allowed range 1 ≤ β ≤ 3")
            object.__setattr__(self, name, v)
        if isinstance(self.layers, bool) or not isinstance(self.layers, (int, np.integer)):
            raise ValueError(f"`layers` = {self.layers!r} must be an integer, 1 ≤ layers ≤ 16")
        if not 1 <= int(self.layers) <= 16:
            raise ValueError(f"`layers` = {self.layers} is outside the allowed range 1 ≤ layers ≤ 16")
        object.__setattr__(self, "layers", int(self.layers))
        if self.order not in (1, 2):
            raise ValueError(f"`order` = {self.order!r} is outside the allowed values 1, 2")

    def with_level(self, level: int) -> "MeshSettings":
        """The same settings at another refinement level."""
        return MeshSettings(**{**asdict(self), "level": level})


@dataclass(frozen=True, eq=False)
class MembraneMesh:
    """A generated (or cached) quarter-membrane mesh.

    Attributes
    ----------
    mesh
        :class:`skfem.MeshTet` (linear vertices, positively oriented tetrahedra) with
        ``boundaries`` :data:`BOUNDARY_NAMES` and ``subdomains["membrane"]``; coordinates in m.
    path
        The cached ``.msh`` file, or ``None`` without a cache.
    stats
        ``n_nodes`` (vertices), ``n_tets``, ``n_edges``, ``n_dofs_p2`` (3 × (vertices +
        edges)), ``divisions`` (elements along x, y, z), ``min_edge_m``, ``max_edge_m``,
        ``h_rep_m`` (representative size (V/N)^(1/3), Celik et al. 2008 eq 1),
        ``quality_min`` and ``quality_mean`` (mean-ratio quality, 1 = regular tetrahedron),
        ``volume_m3``, ``cache_hit``.
    key
        Hash of geometry + settings + mesher version (the cache file name).
    geometry, settings
        The inputs.
    """

    mesh: object
    path: Path | None
    stats: dict
    key: str
    geometry: MembraneGeometry
    settings: MeshSettings = field(default_factory=MeshSettings)


# ---------------------------------------------------------------------------------------------
# layout of the mapped mesh


def clamp_map(s: np.ndarray, beta: float) -> np.ndarray:
    """Node positions g(s) = 1 − (1 − s)^β on [0, 1], graded toward s = 1 (the clamp).

    Element sizes are ∝ g'(s) = β (1 − s)^(β−1): β/n at the symmetry plane, and the element
    at the clamp has the size n^(−β), which shrinks faster than the others under refinement
    (β = 1: uniform).
    """
    s = np.asarray(s, dtype=float)
    return 1.0 - (1.0 - s) ** beta


def face_map(s: np.ndarray, beta: float) -> np.ndarray:
    """Symmetric node positions on [0, 1] graded toward both ends (the two faces):
    g(s) = ½ (2s)^β for s ≤ ½ and 1 − ½ (2(1 − s))^β above (β = 1: uniform)."""
    s = np.asarray(s, dtype=float)
    lower = 0.5 * (2.0 * np.minimum(s, 0.5)) ** beta
    upper = 1.0 - 0.5 * (2.0 * (1.0 - np.maximum(s, 0.5))) ** beta
    return np.where(s <= 0.5, lower, upper)


def mesh_layout(geometry: MembraneGeometry, settings: MeshSettings) -> dict:
    """Element counts and node positions of the mapped mesh along x, y, z.

    Level-0 counts: n_x = round(β lx / h_x), n_y = round(β ly / h_y) (the map's size at the
    symmetry plane is β·extent/n), n_z = ``layers``. Level ℓ: n = round(n₀ r^ℓ).

    Returns ``{"divisions": (nx, ny, nz), "x": array, "y": array, "z": array}`` with node
    positions in m (``x[0] = 0``, ``x[-1] = lm/2`` and so on).
    """
    lx, ly, lz = geometry.quarter_extent_m
    tm = geometry.thickness_m
    beta = settings.clamp_grading
    f = settings.ratio**settings.level
    if not geometry.is_plain:
        # bonded support and/or a channel: node lines at every bond edge (fem.support)
        hx, hy = support.liquid_half_widths(geometry)
        bx = sorted({v for v in (hx, lx) if v < lx * (1 - 1e-12)} | {lx})
        by = sorted({v for v in (hy, ly) if v < ly * (1 - 1e-12)} | {ly})
        keep = support.BONDED_TOP_KEEP_THICKNESSES * tm  # segments past the liquid edge: top bonded
        x = support.axis_nodes(bx, settings.centre_size_x_rel * tm, beta, f, geometry.margin_m, keep)
        y = support.axis_nodes(by, settings.centre_size_y_rel * tm, beta, f, geometry.margin_m, keep)
        nz = max(1, int(round(settings.layers * f)))
        z = lz * face_map(np.arange(nz + 1) / nz, settings.face_grading)
        return {"divisions": (x.size - 1, y.size - 1, nz), "x": x, "y": y, "z": z}
    n0 = (
        max(1, int(round(beta * lx / (settings.centre_size_x_rel * tm)))),
        max(1, int(round(beta * ly / (settings.centre_size_y_rel * tm)))),
        settings.layers,
    )
    n = tuple(max(1, int(round(c * f))) for c in n0)
    return {
        "divisions": n,
        "x": lx * clamp_map(np.arange(n[0] + 1) / n[0], beta),
        "y": ly * clamp_map(np.arange(n[1] + 1) / n[1], beta),
        "z": lz * face_map(np.arange(n[2] + 1) / n[2], settings.face_grading),
    }


def estimate_dofs(geometry: MembraneGeometry, settings: MeshSettings) -> int:
    """Unknowns of the P2/P1 membrane problem on this mesh, from :func:`mesh_layout` alone
    (nothing is meshed): 3 displacement components on the P2 nodes of the mapped
    ``nx × ny × nz`` box, (2nx+1)(2ny+1)(2nz+1), plus the P1 pressure on its vertices. Exact for
    the mapped mesh (12 675 + 637 = 13 312 at the default level 1)."""
    lx, ly, lz = geometry.quarter_extent_m
    beta = settings.clamp_grading
    tm = geometry.thickness_m
    n0 = (
        max(1.0, beta * lx / (settings.centre_size_x_rel * tm)),
        max(1.0, beta * ly / (settings.centre_size_y_rel * tm)),
        float(settings.layers),
    )
    f = settings.ratio**settings.level
    if max(n0) * f > 1e7:  # beyond any machine; no need for the exact rounding
        return int(min(3 * 8 * n0[0] * n0[1] * n0[2] * f**3, 1e30))
    nx, ny, nz = mesh_layout(geometry, settings)["divisions"]
    return 3 * (2 * nx + 1) * (2 * ny + 1) * (2 * nz + 1) + (nx + 1) * (ny + 1) * (nz + 1)


def cache_key(geometry: MembraneGeometry, settings: MeshSettings) -> str:
    """Hash (16 hex digits of SHA-256) of geometry, settings and :data:`MESHER_VERSION`."""
    geo = {k: repr(float(getattr(geometry, k))) for k in ("length_m", "width_m", "thickness_m")}
    if not geometry.is_plain:  # the plain box keeps its key (and its cached meshes)
        geo.update(
            support=geometry.support,
            margin_m=repr(geometry.margin_m),
            liquid=geometry.liquid,
            liquid_width_m=repr(geometry.liquid_width_m),
            liquid_direction=geometry.liquid_direction,
            support_mesher=SUPPORT_MESHER_VERSION,
        )
    fields = asdict(settings)
    if fields["element"] == "tet":  # the tetrahedral meshes keep their keys (and their caches)
        del fields["element"]
    else:
        del fields["order"]  # no gmsh elements are kept
    payload = {
        "geometry": geo,
        "settings": {k: repr(v) for k, v in fields.items()},
        "mesher": MESHER_VERSION,
    }
    text = json.dumps(payload, sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------
# gmsh (in a child process: fem.mesh_worker)


def _generate_msh(
    path: Path,
    geometry: MembraneGeometry,
    settings: MeshSettings,
    layout: dict,
    num_threads: int,
    report: ProgressCallback,
) -> None:
    """Write the mesh file ``path`` by :func:`fem.mesh_worker.write_msh` in a child process.

    The child's progress lines are passed to ``report``; its error is raised here as
    ``RuntimeError``. Whatever ends this call early (``KeyboardInterrupt`` from SIGTERM or
    Ctrl-C, an error in ``report``) kills the child and waits for it first, so no mesher outlives
    the build and the temporary folder can be removed. The child runs in a session of its own:
    a Ctrl-C at the terminal reaches only this process, which then ends the child.
    """
    import pickle
    import subprocess
    import sys

    root = str(Path(__file__).resolve().parents[1])  # the child imports this very package
    boot = f"import sys; sys.path.insert(0, {root!r}); from fem.mesh_worker import main; sys.exit(main())"
    request = pickle.dumps((mesh_worker.request_of(geometry, settings, layout, num_threads), str(path), os.getpid()))
    proc = subprocess.Popen(
        [sys.executable, "-c", boot],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    log: list[str] = []
    try:
        try:
            proc.stdin.write(request)
            proc.stdin.close()
        except BrokenPipeError:  # the child ended at once: its status and output say why
            pass
        for raw in proc.stdout:
            line = raw.decode("utf-8", "replace").rstrip()
            kind, _, rest = line.partition(" ")
            if kind == mesh_worker.PROGRESS:
                fraction, _, message = rest.partition(" ")
                report(float(fraction), message)
            elif line:
                log = (log + [line])[-20:]
        rc = proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    if rc != 0:
        errors = [ln[len(mesh_worker.ERROR) + 1 :] for ln in log if ln.startswith(mesh_worker.ERROR + " ")]
        detail = errors[-1] if errors else (log[-1] if log else "no message")
        raise RuntimeError(f"gmsh mesh generation failed (mesher exit status {rc}): {detail}")


# ---------------------------------------------------------------------------------------------
# meshio -> skfem


# ---------------------------------------------------------------------------------------------
# public entry point


def build_mesh(
    geometry: MembraneGeometry | None = None,
    settings: MeshSettings | None = None,
    *,
    cache_dir: str | os.PathLike | None = None,
    progress: ProgressCallback | None = None,
    num_threads: int = 1,
) -> MembraneMesh:
    """Generate (or read from the cache) the graded quarter-membrane mesh.

    Parameters
    ----------
    geometry
        Full-membrane dimensions (default: Liu, Li & Bao 2015, Table 1).
    settings
        Sizes, grading and level (default :class:`MeshSettings`).
    cache_dir
        Folder of the mesh cache (e.g. ``meshes/``); ``None`` builds without caching.
    progress
        Optional ``progress(fraction, message)`` callback.
    num_threads
        gmsh ``General.NumThreads`` (not part of the cache key).

    Returns
    -------
    MembraneMesh

    Raises
    ------
    ValueError
        On invalid geometry or settings (raised by their constructors).
    RuntimeError
        If gmsh fails or produces a mesh that fails the checks.
    """
    geometry = MembraneGeometry() if geometry is None else geometry
    settings = MeshSettings() if settings is None else settings
    if not isinstance(geometry, MembraneGeometry):
        raise ValueError(f"`geometry` must be a MembraneGeometry, got {type(geometry).__name__}")
    if not isinstance(settings, MeshSettings):
        raise ValueError(f"`settings` must be a MeshSettings, got {type(settings).__name__}")
    report: ProgressCallback = progress if progress is not None else (lambda f, msg: None)
    key = cache_key(geometry, settings)
    layout = mesh_layout(geometry, settings)
    if settings.element == "hex":
        if cache_dir is not None:  # the cache of the results built on this mesh
            Path(cache_dir).mkdir(parents=True, exist_ok=True)
        report(0.0, f"building hexahedral mesh level {settings.level} (divisions {layout['divisions']})")
        mesh = mesh_hex.hex_mesh(geometry, layout)
        stats = {**mesh_hex.hex_mesh_statistics(mesh), "divisions": layout["divisions"], "cache_hit": False}
        report(1.0, "mesh ready")
        return MembraneMesh(mesh, None, stats, key, geometry, settings)

    target: Path | None = None
    if cache_dir is not None:
        target = Path(cache_dir) / f"{key}.msh"
        if target.exists() and not target.is_file():
            logger.warning("mesh cache %s is not a file; regenerating it", target)
            if target.is_dir() and not target.is_symlink():
                import shutil

                shutil.rmtree(target)
            else:
                target.unlink()
        if target.is_file():
            report(0.0, f"reading cached mesh {target.name}")
            try:
                mesh = _read_cached(target, geometry)
            except Exception as exc:  # corrupt or foreign file: regenerate it
                logger.warning("mesh cache %s is unreadable (%s); regenerating it", target, exc)
            else:
                stats = {**mesh_statistics(mesh), "divisions": layout["divisions"], "cache_hit": True}
                report(1.0, "mesh ready (cache)")
                return MembraneMesh(mesh, target, stats, key, geometry, settings)

    report(0.0, f"building mesh level {settings.level} (divisions {layout['divisions']})")
    out_dir = target.parent if target is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(out_dir)
    try:
        with tempfile.TemporaryDirectory(dir=out_dir, prefix=temporary_prefix("mesh"), suffix=".tmp") as tmp:
            tmp_path = Path(tmp) / f"{key}.msh"
            _generate_msh(tmp_path, geometry, settings, layout, num_threads, report)
            report(0.8, "converting to scikit-fem")
            try:
                mesh = _read_cached(tmp_path, geometry)
            except ValueError as exc:
                raise RuntimeError(f"gmsh produced an invalid membrane mesh: {exc}") from exc
            if target is not None:
                os.replace(tmp_path, target)  # same folder: atomic
    except BaseException:
        # An interrupt (SIGTERM/SIGINT as KeyboardInterrupt) can land between mkdtemp and the
        # context manager taking charge of the folder, or inside its own cleanup: remove every
        # folder of this process by its name, so an interrupted build leaves nothing behind.
        if out_dir is not None:
            remove_stale_temporaries(out_dir, own=True)
        raise
    stats = {**mesh_statistics(mesh), "divisions": layout["divisions"], "cache_hit": False}
    logger.info(
        "mesh level %d: %d nodes, %d tets, %d P2 DOFs",
        settings.level,
        stats["n_nodes"],
        stats["n_tets"],
        stats["n_dofs_p2"],
    )
    report(1.0, "mesh ready")
    return MembraneMesh(mesh, target, stats, key, geometry, settings)
