"""A gmsh mesh file read into the linear :class:`skfem.MeshTet` of :mod:`fem.mesh` with its named
boundaries, the checks a cached mesh must pass, and the size and quality figures of a mesh.
``geometry`` arguments are :class:`fem.mesh.MembraneGeometry`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fem import support
from fem.mesh_worker import BOUNDARY_NAMES, VOLUME_NAME

__all__ = ["mesh_statistics"]


def _from_meshio(m, geometry):
    """Linear :class:`skfem.MeshTet` with named boundaries from a (second-order) gmsh mesh."""
    from skfem import MeshTet

    field_data = {name: (int(v[0]), int(v[1])) for name, v in m.field_data.items()}
    phys = m.cell_data.get("gmsh:physical")
    if phys is None:
        raise ValueError("mesh file has no gmsh:physical cell data")
    vol_tag = field_data.get(VOLUME_NAME)
    if vol_tag is None or vol_tag[1] != 3:
        raise ValueError(f"mesh file has no volume group `{VOLUME_NAME}`")

    tets, tris = [], {name: [] for name in BOUNDARY_NAMES}
    tag_to_name = {tag: name for name, (tag, dim) in field_data.items() if dim == 2}
    for block, tags in zip(m.cells, phys):
        if block.type in ("tetra", "tetra10"):
            tets.append(block.data[tags == vol_tag[0], :4])  # gmsh: vertices first
        elif block.type in ("triangle", "triangle6"):
            for tag in np.unique(tags):
                name = tag_to_name.get(int(tag))
                if name in tris:
                    tris[name].append(block.data[tags == tag, :3])
    if not tets:
        raise ValueError("mesh file has no tetrahedra")
    t_all = np.vstack(tets)
    used, t_new = np.unique(t_all, return_inverse=True)
    t = np.ascontiguousarray(t_new.reshape(t_all.shape).T, dtype=np.int64)
    p = np.ascontiguousarray(np.asarray(m.points, dtype=float)[used].T)
    # positive orientation: det[x1 − x0, x2 − x0, x3 − x0] > 0
    d = p[:, t[1:]] - p[:, t[0]][:, None, :]
    neg = np.einsum("ij,ij->j", d[:, 0], np.cross(d[:, 1], d[:, 2], axis=0)) < 0
    t[1, neg], t[2, neg] = t[2, neg].copy(), t[1, neg].copy()

    mesh = MeshTet(p, t)
    # facet lookup: sorted vertex triple -> facet index
    n = np.int64(p.shape[1])
    fac = np.sort(mesh.facets, axis=0).astype(np.int64)
    codes = (fac[0] * n + fac[1]) * n + fac[2]
    order = np.argsort(codes)
    remap = np.full(int(used.max()) + 1, -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    boundaries = {}
    for name in BOUNDARY_NAMES:
        if not tris[name]:
            raise ValueError(f"mesh file has no facets in group `{name}`")
        tri = remap[np.vstack(tris[name])].T
        if np.any(tri < 0):
            raise ValueError(f"group `{name}` has a node that belongs to no tetrahedron")
        tri = np.sort(tri, axis=0)
        c = (tri[0] * n + tri[1]) * n + tri[2]
        pos = np.searchsorted(codes[order], c)
        pos = np.clip(pos, 0, codes.size - 1)
        found = codes[order][pos] == c
        if not np.all(found):
            raise ValueError(f"group `{name}`: {int((~found).sum())} triangles are not mesh facets")
        boundaries[name] = np.sort(order[pos]).astype(np.int64)
    if not geometry.is_plain:
        boundaries = support.split_faces(p, mesh.facets, boundaries, geometry)
    subdomains = {VOLUME_NAME: np.arange(t.shape[1], dtype=np.int64)}
    return MeshTet(p, t, _boundaries=boundaries, _subdomains=subdomains)


def _tet_volumes(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    d = p[:, t[1:]] - p[:, t[0]][:, None, :]
    return np.einsum("ij,ij->j", d[:, 0], np.cross(d[:, 1], d[:, 2], axis=0)) / 6.0


def mesh_statistics(mesh) -> dict:
    """Size and quality figures of a :class:`skfem.MeshTet` (see :class:`MembraneMesh`)."""
    p, t = mesh.p, mesh.t
    vol = _tet_volumes(p, t)
    e = p[:, mesh.edges[1]] - p[:, mesh.edges[0]]
    edge_len = np.sqrt((e**2).sum(axis=0))
    # mean-ratio quality 12 (3V)^(2/3) / Σ l² (1 for the regular tetrahedron)
    pairs = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
    sum_l2 = sum(((p[:, t[a]] - p[:, t[b]]) ** 2).sum(axis=0) for a, b in pairs)
    quality = 12.0 * np.cbrt(3.0 * np.abs(vol)) ** 2 / sum_l2
    n_nodes, n_tets, n_edges = p.shape[1], t.shape[1], mesh.edges.shape[1]
    total = float(vol.sum())
    return {
        "n_nodes": int(n_nodes),
        "n_tets": int(n_tets),
        "n_edges": int(n_edges),
        "n_dofs_p2": int(3 * (n_nodes + n_edges)),
        "min_edge_m": float(edge_len.min()),
        "max_edge_m": float(edge_len.max()),
        "h_rep_m": float((total / n_tets) ** (1.0 / 3.0)),
        "quality_min": float(quality.min()),
        "quality_mean": float(quality.mean()),
        "volume_m3": total,
        "min_tet_volume_m3": float(vol.min()),
    }


def _check_mesh(mesh, geometry) -> None:
    """Raise ValueError if the mesh is not the quarter box with all groups present."""
    stats_vol = float(_tet_volumes(mesh.p, mesh.t).sum())
    ref = geometry.model_volume_m3
    if not abs(stats_vol - ref) <= 1e-9 * ref:
        raise ValueError(f"mesh volume {stats_vol:.6e} m³ differs from the quarter layer's {ref:.6e} m³")
    lo, hi = mesh.p.min(axis=1), mesh.p.max(axis=1)
    ext = np.array(geometry.model_extent_m)
    if not (np.allclose(lo, 0.0, atol=1e-9 * ext.max()) and np.allclose(hi, ext, rtol=1e-9)):
        raise ValueError(f"mesh bounding box {lo}–{hi} m is not the quarter membrane {ext} m")
    missing = [b for b in BOUNDARY_NAMES if b not in (mesh.boundaries or {})]
    if missing:
        raise ValueError(f"mesh lacks boundaries {missing}")


def _read_cached(path: Path, geometry):
    import meshio

    # meshio.gmsh.read raises ReadError on a bad file (meshio.read would call sys.exit)
    m = meshio.gmsh.read(path)
    mesh = _from_meshio(m, geometry)
    _check_mesh(mesh, geometry)
    return mesh
