"""Structured hexahedral variant of the quarter-membrane mesh (Q2/Q1 Taylor–Hood elements).

The same node lines as the tetrahedral mesh of :mod:`fem.mesh` (:func:`fem.mesh.mesh_layout`:
the clamp and face grading, the refinement family, the footprint lines of :mod:`fem.support`),
but each box of the lattice is one hexahedron instead of gmsh's tetrahedra. On the same lattice
the triquadratic displacement (27 nodes per hexahedron) has exactly the unknowns of the P2
tetrahedra (the (2n+1)³ nodes of the boxes) and the trilinear pressure those of the P1 one (the
vertices), so the two are compared at equal unknowns. The mesh is a tensor product made by
:meth:`skfem.MeshHex.init_tensor` in this process (no gmsh, nothing to cache); the boundaries
carry the names of :data:`fem.mesh.BOUNDARY_NAMES`, split by :func:`fem.support.split_faces` for a
bonded layer or a liquid footprint.

``docs/fem.md`` ("fem.mesh_hex") has the measurements (accuracy per unknown and per second
against the tetrahedra) and why the grading maps differ from the tetrahedral defaults.
"""

from __future__ import annotations

import numpy as np

from fem import support

__all__ = ["hex_mesh", "hex_mesh_statistics", "nodes_by_place", "vtk_hexahedra"]


def hex_mesh(geometry, layout: dict):
    """The :class:`skfem.MeshHex` of the node lines ``layout`` (:func:`fem.mesh.mesh_layout`) of
    ``geometry`` (:class:`fem.mesh.MembraneGeometry`), with the named boundaries of
    :mod:`fem.mesh` and the subdomain ``membrane``."""
    import skfem

    x, y, z = (np.asarray(layout[a], dtype=float) for a in ("x", "y", "z"))
    m = skfem.MeshHex.init_tensor(x, y, z)
    lx, ly, lz = float(x[-1]), float(y[-1]), float(z[-1])
    tol = 1e-9 * max(lx, ly, lz)
    c = m.p[:, m.facets].mean(axis=1)  # facet centroids (3, nf)
    boundary = m.boundary_facets()
    cb = c[:, boundary]
    faces = {
        "symmetry_x": boundary[np.abs(cb[0]) < tol],
        "symmetry_y": boundary[np.abs(cb[1]) < tol],
        "clamped": boundary[(np.abs(cb[0] - lx) < tol) | (np.abs(cb[1] - ly) < tol)],
        "pressure_face": boundary[np.abs(cb[2]) < tol],
        "top_face": boundary[np.abs(cb[2] - lz) < tol],
    }
    if not geometry.is_plain:
        faces = support.split_faces(m.p, m.facets, faces, geometry)
    return skfem.MeshHex(
        m.p,
        m.t,
        _boundaries={k: np.asarray(v, dtype=np.int64) for k, v in faces.items()},
        _subdomains={"membrane": np.arange(m.t.shape[1], dtype=np.int64)},
    )


def hex_mesh_statistics(mesh) -> dict:
    """Size figures of a hexahedral :class:`skfem.MeshHex` of boxes: ``n_nodes`` (vertices),
    ``n_hex``, ``n_dofs_q2`` (3 × the triquadratic nodes), ``min_edge_m``, ``max_edge_m``,
    ``h_rep_m`` ((V/N)^(1/3), Celik et al. 2008 eq 1, N the hexahedra), ``volume_m3``,
    ``min_hex_volume_m3`` and ``aspect_max`` (largest edge over smallest edge of a box)."""
    p, t = mesh.p, mesh.t
    lo, hi = p[:, t].min(axis=1), p[:, t].max(axis=1)  # (3, ne): the boxes' extents
    size = hi - lo
    vol = size.prod(axis=0)
    n_nodes, n_hex = p.shape[1], t.shape[1]
    n_q2 = n_nodes + mesh.edges.shape[1] + mesh.facets.shape[1] + n_hex
    total = float(vol.sum())
    return {
        "n_nodes": int(n_nodes),
        "n_hex": int(n_hex),
        "n_dofs_q2": int(3 * n_q2),
        "min_edge_m": float(size.min()),
        "max_edge_m": float(size.max()),
        "h_rep_m": float((total / n_hex) ** (1.0 / 3.0)),
        "volume_m3": total,
        "min_hex_volume_m3": float(vol.min()),
        "aspect_max": float((size.max(axis=0) / size.min(axis=0)).max()),
    }


#: Places of VTK's hexahedron vertices in their box (0 or 1 along x, y, z).
_VTK_HEX8 = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=float
)


def nodes_by_place(points: np.ndarray, cells: np.ndarray, places: np.ndarray) -> np.ndarray:
    """The nodes of each axis-aligned box ``cells (n, k)`` (rows of ``points (N, 3)``) put in the
    order of ``places (m, 3)``, their parametric places in the box (0 … 1 along x, y, z): the
    node nearest each place. Positive for a mirrored copy too (the places follow the box)."""
    X = points[cells]  # (n, k, 3)
    lo, hi = X.min(axis=1), X.max(axis=1)
    target = lo[:, None, :] + places[None, :, :] * (hi - lo)[:, None, :]  # (n, m, 3)
    dist = np.linalg.norm(target[:, :, None, :] - X[:, None, :, :], axis=-1)  # (n, m, k)
    return np.take_along_axis(cells, np.argmin(dist, axis=2), axis=1)


def vtk_hexahedra(mesh) -> np.ndarray:
    """The vertices ``(n, 8)`` of each box of ``mesh`` in VTK hexahedron order (positive), put by
    their place in the box (scikit-fem numbers a hexahedron's vertices in an order of its own)."""
    return nodes_by_place(mesh.p.T, mesh.t.T, _VTK_HEX8)
