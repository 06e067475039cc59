r"""Hydraulic resistance of a (partly closed) liquid channel: fully developed Stokes flow on its
open cross-section.

The axial velocity w(y, z) solves −Δw = G/μ on the open section A with w = 0 on the walls, so the
resistance per length is R' = μ / ∫_A φ dA [Pa·s/m⁴] (φ the solution for G/μ = 1). The section
lies between the deformed membrane's top surface z = b(y) and the channel ceiling z = c(y), both
sampled at the lateral coordinates y and taken piecewise linear between the samples; where
c > b it may split into several *pockets*, each solved on its own (the flows add), and a station
with no pocket has R' = ∞. Each pocket gets a mapped mesh of P2 triangles (scikit-fem): every
sample interval split into ``ny`` columns, every column into ``nz`` layers. With
``symmetric=True`` the samples start at the channel's centre plane y = 0 (a symmetry plane) and
the half-section's ∫φ dA is doubled.

:func:`line_resistance` integrates R' along the valved length (trapezoidal in the stations);
:func:`ceiling_profile` gives the ``"rectangular"`` and ``"rounded"`` (parabolic) channel
ceilings. The theory, its validity and its references are in docs/valve-closing.md.

This module never imports :mod:`fem` (docs/architecture.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumact_common.checks import check_positive as _check_positive

__all__ = [
    "PROFILES",
    "SectionFlow",
    "ceiling_profile",
    "undeformed_area",
    "open_pockets",
    "section_flow",
    "line_resistance",
]

#: Names of the channel cross-section profiles.
PROFILES = ("rectangular", "rounded")


def ceiling_profile(y_m: np.ndarray, width_m: float, depth_m: float, profile: str, base_m: float = 0.0) -> np.ndarray:
    """Ceiling height c(y) of a channel of ``width_m`` centred at y = 0 [m].

    ``"rectangular"``: c = base + depth for |y| ≤ w/2; ``"rounded"`` (parabolic reflowed
    resist): c = base + depth (1 − (2y/w)²). Outside the channel c = base (no gap).
    """
    width = _check_positive("width_m", width_m)
    depth = _check_positive("depth_m", depth_m)
    if profile not in PROFILES:
        raise ValueError(f"`profile` = {profile!r} is not one of {PROFILES}")
    y = np.asarray(y_m, dtype=float)
    s = np.abs(y) / (0.5 * width)
    if profile == "rectangular":
        d = np.where(s <= 1.0 + 1e-12, depth, 0.0)
    else:
        d = depth * np.clip(1.0 - s**2, 0.0, None)
    return base_m + d


def undeformed_area(width_m: float, depth_m: float, profile: str) -> float:
    """Open area of the undeformed section (flat membrane at the base) [m²]: w d for the
    rectangle, ∫ d (1 − (2y/w)²) dy = (2/3) w d for the parabolic rounded profile."""
    width = _check_positive("width_m", width_m)
    depth = _check_positive("depth_m", depth_m)
    if profile not in PROFILES:
        raise ValueError(f"`profile` = {profile!r} is not one of {PROFILES}")
    return width * depth * (1.0 if profile == "rectangular" else 2.0 / 3.0)


def open_pockets(y_m: np.ndarray, bottom_m: np.ndarray, top_m: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split the open section into pockets: ``[(y, gap), ...]`` with the gap c − b ≥ 0 linear
    between the returned samples, zero-gap crossings inserted, each pocket a maximal run of
    positive gap. A pocket ends at a zero-gap point or at the first/last sample (a vertical wall).
    """
    y = np.asarray(y_m, dtype=float)
    b = np.asarray(bottom_m, dtype=float)
    c = np.asarray(top_m, dtype=float)
    if y.ndim != 1 or y.size < 2 or b.shape != y.shape or c.shape != y.shape:
        raise ValueError("`y_m`, `bottom_m`, `top_m` must be 1-D arrays of one length ≥ 2")
    if not np.all(np.isfinite(y)) or not np.all(np.isfinite(b)) or not np.all(np.isfinite(c)):
        raise ValueError("`y_m`, `bottom_m`, `top_m` must be finite")
    if np.any(np.diff(y) <= 0):
        raise ValueError("`y_m` must be strictly ascending")
    g = c - b
    pockets: list[tuple[list, list]] = []
    cur_y: list[float] = []
    cur_g: list[float] = []

    def close() -> None:
        if len(cur_y) >= 2 and max(cur_g) > 0.0:
            pockets.append((np.array(cur_y), np.array(cur_g)))

    for i in range(y.size):
        gi = g[i]
        if i > 0:
            g0 = g[i - 1]
            if (g0 > 0.0) != (gi > 0.0) and g0 != 0.0 and gi != 0.0:
                yc = y[i - 1] + (y[i] - y[i - 1]) * g0 / (g0 - gi)  # crossing on the segment
                cur_y.append(yc)
                cur_g.append(0.0)
                if gi <= 0.0:
                    close()
                    cur_y, cur_g = [], []
                else:
                    cur_y, cur_g = [yc], [0.0]
        if gi > 0.0:
            cur_y.append(y[i])
            cur_g.append(gi)
        else:
            if cur_y:
                cur_y.append(y[i])
                cur_g.append(0.0)
                close()
            cur_y, cur_g = [y[i]], [0.0]
    close()
    # a pocket's y and gap; the bottom is needed only through the gap (translation in z)
    return [(py, np.clip(pg, 0.0, None)) for py, pg in pockets]


def _pocket_mesh(y: np.ndarray, gap: np.ndarray, ny: int, nz: int):
    """Mapped triangle mesh of one pocket (bottom at z = 0, top at z = gap, linear in y)."""
    from skfem import MeshTri

    t = np.linspace(0.0, 1.0, ny + 1)[1:]
    ys = [y[:1]]
    for k in range(y.size - 1):
        ys.append(y[k] + (y[k + 1] - y[k]) * t)
    yy = np.concatenate(ys)
    hh = np.interp(yy, y, gap)
    ncol = yy.size
    zeta = np.linspace(0.0, 1.0, nz + 1)
    # node index of (column i, layer j); a zero-height column is a single node
    index = np.empty((ncol, nz + 1), dtype=np.int64)
    pts = []
    n = 0
    for i in range(ncol):
        if hh[i] <= 0.0:
            index[i, :] = n
            pts.append((yy[i], 0.0))
            n += 1
        else:
            index[i, :] = n + np.arange(nz + 1)
            pts.extend((yy[i], hh[i] * zj) for zj in zeta)
            n += nz + 1
    p = np.ascontiguousarray(np.array(pts, dtype=float).T)
    a, b_, c_, d_ = index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]
    tri = np.concatenate([np.stack([a, b_, c_], 0).reshape(3, -1), np.stack([a, c_, d_], 0).reshape(3, -1)], axis=1)
    good = (tri[0] != tri[1]) & (tri[1] != tri[2]) & (tri[0] != tri[2])
    tri = tri[:, good]
    area = 0.5 * (
        (p[0, tri[1]] - p[0, tri[0]]) * (p[1, tri[2]] - p[1, tri[0]])
        - (p[0, tri[2]] - p[0, tri[0]]) * (p[1, tri[1]] - p[1, tri[0]])
    )
    tri = np.ascontiguousarray(tri[:, area > 0.0])
    return MeshTri(p, tri)


@dataclass(frozen=True)
class SectionFlow:
    """Fully developed flow on one cross-section (SI).

    Attributes
    ----------
    flow_integral_m4
        ∫_A φ dA over all pockets (full section): Q = (G/μ) · this.
    open_area_m2
        Area of the open section (full section).
    n_pockets
        Number of separate open regions (of the sampled part; a pocket cut by the symmetry
        plane counts once).
    """

    flow_integral_m4: float
    open_area_m2: float
    n_pockets: int

    def resistance_per_length(self, viscosity_pa_s: float) -> float:
        """R' = μ / ∫φ dA [Pa·s/m⁴]; ``inf`` for a closed section."""
        mu = _check_positive("viscosity_pa_s", viscosity_pa_s)
        return mu / self.flow_integral_m4 if self.flow_integral_m4 > 0.0 else float("inf")


def section_flow(
    y_m: np.ndarray, bottom_m: np.ndarray, top_m: np.ndarray, *, symmetric: bool = False, ny: int = 4, nz: int = 8
) -> SectionFlow:
    """Solve −Δφ = 1, φ = 0 on the walls, on the open section between ``bottom_m`` and ``top_m``.

    Parameters
    ----------
    y_m
        Lateral coordinates of the samples, strictly ascending [m].
    bottom_m, top_m
        Membrane top surface b(y) and channel ceiling c(y) at the samples [m].
    symmetric
        The samples cover the half section y ≥ 0 and y = ``y_m[0]`` = 0 is a symmetry plane
        (natural condition there; the integrals are doubled).
    ny, nz
        Columns per sample interval and layers across the gap (mesh density; ≥ 1).

    Returns
    -------
    SectionFlow
    """
    from skfem import Basis, ElementTriP2, condense, solve
    from skfem.models.poisson import laplace, unit_load

    if isinstance(ny, bool) or int(ny) != ny or ny < 1 or isinstance(nz, bool) or int(nz) != nz or nz < 1:
        raise ValueError(f"`ny` = {ny}, `nz` = {nz}: both must be integers ≥ 1")
    y = np.asarray(y_m, dtype=float)
    if symmetric and not abs(y[0]) <= 1e-12 * max(1.0, float(np.ptp(y))):
        raise ValueError(f"`y_m[0]` = {y[0]} must be 0 (the symmetry plane) with symmetric=True")
    pockets = open_pockets(y, bottom_m, top_m)
    total_flow = 0.0
    total_area = 0.0
    for py, pg in pockets:
        mesh = _pocket_mesh(py, pg, int(ny), int(nz))
        basis = Basis(mesh, ElementTriP2())
        K = laplace.assemble(basis)
        f = unit_load.assemble(basis)
        facets = mesh.boundary_facets()
        if symmetric and py[0] == y[0] and pg[0] > 0.0:
            mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
            facets = facets[mid[0] > py[0] + 1e-12 * (py[-1] - py[0])]
        D = basis.get_dofs(facets).all()
        phi = solve(*condense(K, f, D=D))
        total_flow += float(f @ phi)  # ∫ φ dA (unit load tested with φ)
        total_area += float(np.sum(0.5 * (pg[1:] + pg[:-1]) * np.diff(py)))
    factor = 2.0 if symmetric else 1.0
    return SectionFlow(factor * total_flow, factor * total_area, len(pockets))


def line_resistance(x_m: np.ndarray, resistance_per_length_pa_s_per_m4: np.ndarray) -> float:
    """R = ∫ R'(x) dx by the trapezoidal rule over the stations ``x_m`` [Pa·s/m³].

    ``inf`` if any station is closed (R' = ∞): no flow passes the valve.
    """
    x = np.asarray(x_m, dtype=float)
    r = np.asarray(resistance_per_length_pa_s_per_m4, dtype=float)
    if x.ndim != 1 or x.size < 2 or r.shape != x.shape or np.any(np.diff(x) <= 0):
        raise ValueError("`x_m` must be strictly ascending with ≥ 2 stations, one R' per station")
    if np.any(np.isnan(r)) or np.any(r <= 0.0):
        raise ValueError("`resistance_per_length_pa_s_per_m4` must be > 0 (inf for a closed station)")
    if np.any(np.isinf(r)):
        return float("inf")
    return float(np.sum(0.5 * (r[1:] + r[:-1]) * np.diff(x)))
