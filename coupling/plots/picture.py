"""A picture of the deformed membrane: pyvista off-screen, matplotlib when no renderer works.

The VTK renderer needs an OpenGL context; on a headless machine without OSMesa/EGL it may fail
to create one. :func:`render_deformed_membrane` then falls back to a matplotlib 3-D surface of
the same deformed chamber face, and says which renderer it used.
"""

from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np

from coupling.files.cache import load_entry, parse_png, read_entry
from pneumact_common.atomic import atomic_copy, atomic_open

log = logging.getLogger(__name__)


def _boundary_triangles(tets: np.ndarray) -> np.ndarray:
    """Faces of a tetrahedral mesh that belong to one tetrahedron only (the surface)."""
    faces = np.concatenate([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]], tets[:, [1, 2, 3]]])
    key = np.sort(faces, axis=1)
    _, idx, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    return faces[idx[counts == 1]]


def _rendered_once(render, cached_png: Path, png: Path, what: str, refresh: bool) -> Path:
    """``render(path)`` to ``cached_png`` unless a good entry is there (``refresh``, or a bad
    entry, renders it again), checked, and copied to ``png``; returns ``png``."""
    cached_png, png = Path(cached_png), Path(png)
    if load_entry(cached_png, parse_png, what=what, refresh=refresh) is None:
        render(cached_png)
        read_entry(cached_png, parse_png, what=what)
    if cached_png.resolve() != png.resolve():
        atomic_copy(cached_png, png)
    return png


def membrane_picture(
    points_m, tets, displacement_m, cached_png: Path, png: Path, *, title: str, refresh: bool = False
) -> dict[str, Path]:
    """``membrane.png`` at ``png``: the picture of a state depends on the state only, so it is
    rendered once (:func:`render_deformed_membrane`) to ``cached_png`` beside the cached VTU,
    checked, and copied; ``refresh`` (or a bad entry) renders it again. Returns
    ``{"picture_png": png}``."""

    def render(path):
        render_deformed_membrane(points_m, tets, displacement_m, path, title=title)

    return {"picture_png": _rendered_once(render, cached_png, png, "membrane picture", refresh)}


def contact_picture(
    points_m, tets, displacement_m, pressure_pa, cached_png: Path, png: Path, *, title: str, refresh: bool = False
) -> dict[str, Path]:
    """``membrane_contact.png`` at ``png``, as :func:`membrane_picture` (rendered once by
    :func:`render_contact_pressure`). Returns ``{"contact_png": png}``."""

    def render(path):
        render_contact_pressure(points_m, tets, displacement_m, pressure_pa, path, title=title)

    return {"contact_png": _rendered_once(render, cached_png, png, "contact picture", refresh)}


def render_deformed_membrane(
    points_m: np.ndarray,
    tets: np.ndarray,
    displacement_m: np.ndarray,
    path: str | Path,
    *,
    title: str = "",
    renderer: str = "auto",
) -> str:
    """Write a PNG of the deformed membrane coloured by |u| in µm; returns the renderer used.

    Parameters
    ----------
    points_m, tets, displacement_m
        Reference coordinates (N, 3) in m, linear tetrahedra (M, 4), displacement (N, 3) in m
        (e.g. the full membrane mirrored from the quarter model).
    renderer
        ``"auto"`` (pyvista, falling back to matplotlib), ``"pyvista"`` or ``"matplotlib"``.
    """
    points_um = np.asarray(points_m) * 1e6
    disp_um = np.asarray(displacement_m) * 1e6
    tets = np.asarray(tets)[:, :4]
    magnitude = np.linalg.norm(disp_um, axis=1)

    def pyvista_mesh(pv):
        cells = np.hstack([np.full((len(tets), 1), 4), tets]).ravel()
        return pv.UnstructuredGrid(cells, np.full(len(tets), pv.CellType.TETRA, dtype=np.uint8), points_um + disp_um)

    def pyvista_png():
        return _pyvista_png(
            pyvista_mesh,
            "displacement [µm]",
            magnitude,
            cmap="viridis",
            edge_color="#333333",
            bar_title="displacement magnitude [µm]",
            title=title,
            elevation=-25,
        )

    def draw_matplotlib(path):
        # the chamber face: boundary triangles whose reference nodes all lie at z = z_min
        xyz = points_um + disp_um
        _matplotlib_png(
            path,
            xyz,
            _face_at(points_um, tets, points_um[:, 2].min()),
            magnitude,
            cmap="viridis",
            edge_color="#333333",
            label="|u| [µm]",
            title=title or "deformed chamber face",
            box_aspect=(np.ptp(xyz[:, 0]), np.ptp(xyz[:, 1]), max(np.ptp(xyz[:, 2]), 1e-9)),
        )

    return _render(Path(path), renderer, pyvista_png, draw_matplotlib)


def render_contact_pressure(
    points_m: np.ndarray,
    tets: np.ndarray,
    displacement_m: np.ndarray,
    contact_pressure_pa: np.ndarray,
    path: str | Path,
    *,
    title: str = "",
    renderer: str = "auto",
) -> str:
    """Write a PNG of the deformed top face of the membrane (the face that closes the liquid
    channel) coloured by the contact pressure [kPa]; returns the renderer used (pyvista
    off-screen, matplotlib if no OpenGL context can be made)."""
    points_um = np.asarray(points_m) * 1e6
    disp_um = np.asarray(displacement_m) * 1e6
    pc_kpa = np.asarray(contact_pressure_pa, dtype=float) / 1e3
    # the top face: boundary triangles whose reference nodes all lie at z = z_max
    face = _face_at(points_um, np.asarray(tets)[:, :4], points_um[:, 2].max())
    xyz = points_um + disp_um

    def pyvista_png():
        return _pyvista_png(
            lambda pv: pv.PolyData(xyz, np.hstack([np.full((len(face), 1), 3), face]).ravel()),
            "contact pressure [kPa]",
            pc_kpa,
            cmap="inferno",
            edge_color="#555555",
            bar_title="contact pressure [kPa]",
            title=title,
            elevation=15,
        )

    def draw_matplotlib(path):
        _matplotlib_png(
            path,
            xyz,
            face,
            pc_kpa,
            cmap="inferno",
            edge_color="#555555",
            label="contact pressure [kPa]",
            title=title or "top face coloured by contact pressure",
        )

    return _render(Path(path), renderer, pyvista_png, draw_matplotlib)


def _render(path: Path, renderer: str, pyvista_png, draw_matplotlib) -> str:
    """Write ``pyvista_png()`` to ``path`` (renderer ``"auto"`` or ``"pyvista"``); with ``"matplotlib"``, or
    when pyvista fails under ``"auto"``, ``draw_matplotlib(path)``. Returns the renderer used."""
    if renderer in ("auto", "pyvista"):
        try:
            png = pyvista_png()
            with atomic_open(path, "wb") as fh:
                fh.write(png)
            return "pyvista"
        except Exception as exc:  # no OpenGL context, no VTK build, ...
            if renderer == "pyvista":
                raise
            log.info("pyvista rendering failed (%s); using matplotlib", exc)
    draw_matplotlib(path)
    return "matplotlib"


def _pyvista_png(make_mesh, scalars: str, values, *, cmap, edge_color, bar_title, title, elevation) -> bytes:
    """The PNG of an off-screen pyvista picture of ``make_mesh(pv)`` coloured by its point values
    ``values`` (named ``scalars``), seen from the iso direction raised by ``elevation`` degrees."""
    import pyvista as pv
    from PIL import Image
    from vtkmodules.vtkCommonCore import vtkLogger

    # VTK logs "bad X server connection" to stderr on headless machines, then renders
    # off-screen anyway: keep the terminal clean, and restore the verbosity afterwards
    verbosity = vtkLogger.GetCurrentVerbosityCutoff()
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        mesh = make_mesh(pv)
        mesh.point_data[scalars] = values
        plotter = pv.Plotter(off_screen=True, window_size=(1400, 900))
        plotter.add_mesh(
            mesh,
            scalars=scalars,
            cmap=cmap,
            show_edges=True,
            edge_color=edge_color,
            line_width=0.3,
            scalar_bar_args={"title": bar_title},
        )
        plotter.add_axes()
        if title:
            plotter.add_text(title, font_size=11)
        plotter.camera_position = "iso"
        plotter.camera.elevation = elevation
        img = plotter.screenshot(return_img=True)
        plotter.close()
    finally:
        vtkLogger.SetStderrVerbosity(verbosity)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def _matplotlib_png(path, xyz, face, values, *, cmap, edge_color, label, title, box_aspect=None) -> None:
    """Write to ``path`` a matplotlib 3-D surface of the triangles ``face`` of the points ``xyz`` (µm),
    each coloured by the mean of its nodes' ``values``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 5.5))
    ax = fig.add_subplot(projection="3d")
    surf = ax.plot_trisurf(
        xyz[:, 0], xyz[:, 1], xyz[:, 2], triangles=face, cmap=cmap, linewidth=0.1, edgecolor=edge_color
    )
    surf.set_array(values[face].mean(axis=1))
    fig.colorbar(surf, ax=ax, shrink=0.6, label=label)
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("y [µm]")
    ax.set_zlabel("z [µm]")
    if box_aspect is not None:
        ax.set_box_aspect(box_aspect)
    ax.set_title(title)
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=150, bbox_inches="tight")
    plt.close(fig)


def _face_at(points_um: np.ndarray, tets: np.ndarray, z_level: float) -> np.ndarray:
    """Boundary triangles whose reference nodes all lie on the plane z = ``z_level``."""
    tri = _boundary_triangles(tets)
    z = points_um[:, 2]
    on = np.all(np.isclose(z[tri], z_level, atol=1e-9 * max(1.0, np.ptp(z))), axis=1)
    return tri[on]
