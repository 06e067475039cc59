"""The linear triangles of the deformed pressure face, for the swept volume's independent check
(:meth:`fem.sweep.MembraneMeasures.volume_check_m3`): the four sub-triangles of each P2 triangle of
a tetrahedral mesh, the eight of the 2 × 2 sub-squares of each Q2 face of a hexahedral one, all
counter-clockwise seen from +z."""

from __future__ import annotations

import numpy as np

__all__ = ["pressure_face_triangles", "orient_up", "quad_triangles"]


def pressure_face_triangles(system) -> np.ndarray:
    """Linear sub-triangles (3, ntri) of the P2 pressure-face triangles (node indices),
    oriented counter-clockwise seen from +z in the reference configuration (of a hexahedral
    mesh: the eight triangles of the four sub-squares of each Q2 face, :func:`quad_triangles`)."""
    m = system.mesh
    if m.facets.shape[0] == 4:
        return orient_up(system, quad_triangles(system))
    facets = system.facet_basis.find
    v = m.facets[:, facets]  # (3, nf)
    e = m.f2e[:, facets]  # (3, nf) edge indices
    ev = np.sort(m.edges[:, e], axis=0)  # (2, 3, nf)
    nv = m.nvertices

    def mid(a, b):
        pair = np.sort(np.stack([v[a], v[b]]), axis=0)  # (2, nf)
        hit = np.all(ev == pair[:, None, :], axis=0)  # (3, nf)
        assert np.all(hit.sum(axis=0) == 1)
        return nv + e[np.argmax(hit, axis=0), np.arange(v.shape[1])]

    if system.u_order == 2:
        m01, m12, m02 = mid(0, 1), mid(1, 2), mid(0, 2)
        tris = np.concatenate(
            [
                np.stack([v[0], m01, m02]),
                np.stack([m01, v[1], m12]),
                np.stack([m02, m12, v[2]]),
                np.stack([m01, m12, m02]),
            ],
            axis=1,
        )
    else:
        tris = v
    return orient_up(system, tris)


def orient_up(system, tris: np.ndarray) -> np.ndarray:
    """``tris`` (3, ntri) reordered counter-clockwise seen from +z in the reference configuration."""
    X = system.node_locations()
    a, b, c = X[:, tris[0]], X[:, tris[1]], X[:, tris[2]]
    area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    neg = area < 0
    tris[1:, neg] = tris[2:0:-1, neg]
    return tris


def quad_triangles(system) -> np.ndarray:
    """(3, 8 nf) node indices of the triangles of the 2 × 2 sub-squares of each Q2 (or, with
    linear elements, of each) rectangular pressure-face facet of a hexahedral mesh, found by the
    nodes' reference coordinates (the face is the plane z = 0, its facets axis-aligned)."""
    m = system.mesh
    X = system.node_locations()
    facets = system.facet_basis.find
    P = m.p[:2, m.facets[:, facets]]  # (2, 4, nf)
    lo, hi = P.min(axis=1), P.max(axis=1)
    scale = float(np.max(np.ptp(m.p, axis=1)))
    on_face = np.flatnonzero(np.abs(X[2] - m.p[2].min()) <= 1e-9 * scale)
    grid = 1e-9 * scale
    index = {
        (int(round(px / grid)), int(round(py / grid))): int(i)
        for i, px, py in zip(on_face, X[0, on_face], X[1, on_face])
    }
    k = 3 if system.u_order == 2 else 2
    w = np.linspace(0.0, 1.0, k)
    xs = lo[0][None, :] + w[:, None] * (hi[0] - lo[0])[None, :]  # (k, nf)
    ys = lo[1][None, :] + w[:, None] * (hi[1] - lo[1])[None, :]
    node = np.empty((k, k, facets.size), dtype=np.int64)  # [i along x, j along y, facet]
    for f in range(facets.size):
        for i in range(k):
            for j in range(k):
                node[i, j, f] = index[(int(round(xs[i, f] / grid)), int(round(ys[j, f] / grid)))]
    tris = []
    for i in range(k - 1):
        for j in range(k - 1):
            a, b, c, d = node[i, j], node[i + 1, j], node[i + 1, j + 1], node[i, j + 1]
            tris += [np.stack([a, b, c]), np.stack([a, c, d])]
    return np.concatenate(tris, axis=1)
