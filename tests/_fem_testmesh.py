"""Structured, graded quarter-membrane box meshes for the fem tests (no gmsh; fast)."""

import numpy as np
import skfem


def graded(n: int, length: float, ratio: float = 1.0) -> np.ndarray:
    """n + 1 nodes on [0, length]; element sizes shrink geometrically by `ratio` towards `length`."""
    if ratio == 1.0:
        return np.linspace(0.0, length, n + 1)
    s = np.linspace(0.0, 1.0, n + 1)
    q = ratio
    return length * (1.0 - q**s) / (1.0 - q)


def quarter_box(
    nx=5,
    ny=3,
    nz=2,
    *,
    length_m=500e-6,
    width_m=200e-6,
    thickness_m=40e-6,
    grade=0.5,
    cells="tet",
    clamped=True,
):
    """Quarter membrane x ∈ [0, l/2], y ∈ [0, w/2], z ∈ [0, t] with the mesh contract's boundaries:
    a :class:`skfem.MeshTet` (``cells="tet"``) or :class:`skfem.MeshHex` (``"hex"``) of the boxes;
    ``clamped=False`` leaves the ``clamped`` group empty (free lateral faces)."""
    lx, ly, lz = length_m / 2, width_m / 2, thickness_m
    kind = {"tet": skfem.MeshTet, "hex": skfem.MeshHex}[cells]
    m = kind.init_tensor(graded(nx, lx, grade), graded(ny, ly, grade), np.linspace(0, lz, nz + 1))
    tol = 1e-9 * lx
    return m.with_boundaries(
        {
            "symmetry_x": lambda x: np.abs(x[0]) < tol,
            "symmetry_y": lambda x: np.abs(x[1]) < tol,
            "clamped": lambda x: ((np.abs(x[0] - lx) < tol) | (np.abs(x[1] - ly) < tol)) & clamped,
            "pressure_face": lambda x: np.abs(x[2]) < tol,
            "top_face": lambda x: np.abs(x[2] - lz) < tol,
        }
    )
