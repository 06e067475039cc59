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


def membrane_picture(
    points_m, tets, displacement_m, cached_png: Path, png: Path, *, title: str, refresh: bool = False
) -> dict[str, Path]:
    """``membrane.png`` at ``png``: the picture of a state depends on the state only, so it is
    rendered once (:func:`render_deformed_membrane`) to ``cached_png`` beside the cached VTU,
    checked, and copied; ``refresh`` (or a bad entry) renders it again. Returns
    ``{"picture_png": png}``."""
    cached_png, png = Path(cached_png), Path(png)
    if load_entry(cached_png, parse_png, what="membrane picture", refresh=refresh) is None:
        render_deformed_membrane(points_m, tets, displacement_m, cached_png, title=title)
        read_entry(cached_png, parse_png, what="membrane picture")
    if cached_png.resolve() != png.resolve():
        atomic_copy(cached_png, png)
    return {"picture_png": png}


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
    path = Path(path)
    points_um = np.asarray(points_m) * 1e6
    disp_um = np.asarray(displacement_m) * 1e6
    tets = np.asarray(tets)[:, :4]
    if renderer in ("auto", "pyvista"):
        try:
            png = _render_pyvista(points_um, tets, disp_um, title)
            with atomic_open(path, "wb") as fh:
                fh.write(png)
            return "pyvista"
        except Exception as exc:  # no OpenGL context, no VTK build, ...
            if renderer == "pyvista":
                raise
            log.info("pyvista rendering failed (%s); using matplotlib", exc)
    _render_matplotlib(points_um, tets, disp_um, title, path)
    return "matplotlib"


def _render_pyvista(points_um, tets, disp_um, title) -> bytes:
    import pyvista as pv
    from PIL import Image
    from vtkmodules.vtkCommonCore import vtkLogger

    # VTK logs "bad X server connection" to stderr on headless machines, then renders
    # off-screen anyway: keep the terminal clean, and restore the verbosity afterwards
    verbosity = vtkLogger.GetCurrentVerbosityCutoff()
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        return _pyvista_png(pv, Image, points_um, tets, disp_um, title)
    finally:
        vtkLogger.SetStderrVerbosity(verbosity)


def _pyvista_png(pv, Image, points_um, tets, disp_um, title) -> bytes:
    cells = np.hstack([np.full((len(tets), 1), 4), tets]).ravel()
    grid = pv.UnstructuredGrid(cells, np.full(len(tets), pv.CellType.TETRA, dtype=np.uint8), points_um + disp_um)
    grid.point_data["displacement [µm]"] = np.linalg.norm(disp_um, axis=1)
    plotter = pv.Plotter(off_screen=True, window_size=(1400, 900))
    plotter.add_mesh(
        grid,
        scalars="displacement [µm]",
        cmap="viridis",
        show_edges=True,
        edge_color="#333333",
        line_width=0.3,
        scalar_bar_args={"title": "displacement magnitude [µm]"},
    )
    plotter.add_axes()
    if title:
        plotter.add_text(title, font_size=11)
    plotter.camera_position = "iso"
    plotter.camera.elevation = -25
    img = plotter.screenshot(return_img=True)
    plotter.close()
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def _render_matplotlib(points_um, tets, disp_um, title, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tri = _boundary_triangles(tets)
    # the chamber face: boundary triangles whose reference nodes all lie at z = z_min
    z = points_um[:, 2]
    on_face = np.all(np.isclose(z[tri], z.min(), atol=1e-9 * max(1.0, np.ptp(z))), axis=1)
    face = tri[on_face]
    xyz = points_um + disp_um
    fig = plt.figure(figsize=(9, 5.5))
    ax = fig.add_subplot(projection="3d")
    surf = ax.plot_trisurf(
        xyz[:, 0], xyz[:, 1], xyz[:, 2], triangles=face, cmap="viridis", linewidth=0.1, edgecolor="#333333"
    )
    surf.set_array(np.linalg.norm(disp_um, axis=1)[face].mean(axis=1))
    fig.colorbar(surf, ax=ax, shrink=0.6, label="|u| [µm]")
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("y [µm]")
    ax.set_zlabel("z [µm]")
    ax.set_box_aspect((np.ptp(xyz[:, 0]), np.ptp(xyz[:, 1]), max(np.ptp(xyz[:, 2]), 1e-9)))
    ax.set_title(title or "deformed chamber face")
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=150, bbox_inches="tight")
    plt.close(fig)


def _top_face(points_um: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Boundary triangles whose reference nodes all lie on the top face z = z_max."""
    tri = _boundary_triangles(tets)
    z = points_um[:, 2]
    on = np.all(np.isclose(z[tri], z.max(), atol=1e-9 * max(1.0, np.ptp(z))), axis=1)
    return tri[on]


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
    path = Path(path)
    points_um = np.asarray(points_m) * 1e6
    disp_um = np.asarray(displacement_m) * 1e6
    pc_kpa = np.asarray(contact_pressure_pa, dtype=float) / 1e3
    face = _top_face(points_um, np.asarray(tets)[:, :4])
    xyz = points_um + disp_um
    if renderer in ("auto", "pyvista"):
        try:
            import pyvista as pv
            from PIL import Image
            from vtkmodules.vtkCommonCore import vtkLogger

            verbosity = vtkLogger.GetCurrentVerbosityCutoff()
            vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
            try:
                faces = np.hstack([np.full((len(face), 1), 3), face]).ravel()
                surf = pv.PolyData(xyz, faces)
                surf.point_data["contact pressure [kPa]"] = pc_kpa
                plotter = pv.Plotter(off_screen=True, window_size=(1400, 900))
                plotter.add_mesh(
                    surf,
                    scalars="contact pressure [kPa]",
                    cmap="inferno",
                    show_edges=True,
                    edge_color="#555555",
                    line_width=0.3,
                    scalar_bar_args={"title": "contact pressure [kPa]"},
                )
                plotter.add_axes()
                if title:
                    plotter.add_text(title, font_size=11)
                plotter.camera_position = "iso"
                plotter.camera.elevation = 15
                img = plotter.screenshot(return_img=True)
                plotter.close()
            finally:
                vtkLogger.SetStderrVerbosity(verbosity)
            buf = io.BytesIO()
            Image.fromarray(img).save(buf, format="PNG")
            with atomic_open(path, "wb") as fh:
                fh.write(buf.getvalue())
            return "pyvista"
        except Exception as exc:
            if renderer == "pyvista":
                raise
            log.info("pyvista rendering failed (%s); using matplotlib", exc)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 5.5))
    ax = fig.add_subplot(projection="3d")
    surf = ax.plot_trisurf(
        xyz[:, 0], xyz[:, 1], xyz[:, 2], triangles=face, cmap="inferno", linewidth=0.1, edgecolor="#555555"
    )
    surf.set_array(pc_kpa[face].mean(axis=1))
    fig.colorbar(surf, ax=ax, shrink=0.6, label="contact pressure [kPa]")
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("y [µm]")
    ax.set_zlabel("z [µm]")
    ax.set_title(title or "top face coloured by contact pressure")
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=150, bbox_inches="tight")
    plt.close(fig)
    return "matplotlib"
