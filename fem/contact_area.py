"""The contact area's sub-facet measure (:meth:`fem.contact.ContactTerm.contact_area`): lattices of
points on a reference facet, triangle or square, with their sub-triangles, and the exact area
fraction of a triangle where the linear interpolant of its vertex gaps is closed (marching
triangles)."""

from __future__ import annotations

import numpy as np

__all__ = ["facet_lattice", "square_lattice", "negative_fraction"]


def facet_lattice(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (i/n, j/n), i + j ≤ n, of the reference triangle ``(2, m)`` and the vertex
    indices ``(n², 3)`` of its n² sub-triangles."""
    idx = {}
    pts = []
    for j in range(n + 1):
        for i in range(n + 1 - j):
            idx[i, j] = len(pts)
            pts.append((i / n, j / n))
    tris = []
    for j in range(n):
        for i in range(n - j):
            tris.append((idx[i, j], idx[i + 1, j], idx[i, j + 1]))
            if i + j < n - 1:
                tris.append((idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]))
    return np.array(pts, dtype=float).T.copy(), np.array(tris, dtype=np.int64)


def square_lattice(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (i/n, j/n), 0 ≤ i, j ≤ n, of the reference square ``(2, (n+1)²)`` and the vertex
    indices ``(2n², 3)`` of the two triangles of each of its n² sub-squares (a quadrilateral
    facet of a hexahedral mesh; every sub-triangle has the same reference area)."""
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)  # [j, i]
    j, i = np.divmod(np.arange((n + 1) ** 2), n + 1)
    pts = np.stack([i / n, j / n]).astype(float)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    tris = np.concatenate([np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)])
    return pts, tris.astype(np.int64)


def negative_fraction(g: np.ndarray) -> np.ndarray:
    """Area fraction of each triangle where the linear interpolant of its vertex values
    ``g[..., 3]`` is ≤ 0 (exact: the zero line cuts off a similar triangle at one vertex)."""
    g = np.sort(g, axis=-1)
    a, b, c = g[..., 0], g[..., 1], g[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        one = np.where(a < 0.0, a * a / ((a - b) * (a - c)), 0.0)  # only the smallest ≤ 0
        two = np.where(c > 0.0, 1.0 - c * c / ((c - a) * (c - b)), 1.0)  # only the largest > 0
    return np.where(c <= 0.0, 1.0, np.where(a > 0.0, 0.0, np.where(b <= 0.0, two, one)))
