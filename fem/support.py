"""Support and footprints of the membrane layer: node lines of the mapped mesh and the split of
its faces into loaded, wetted and bonded parts.

Two supports (:class:`fem.mesh.MembraneGeometry.support`): ``"clamped"`` (the box over the gas
chamber, its outer faces fixed) and ``"bonded"`` (a layer that continues ``margin_m`` beyond the
chamber, bonded outside the chamber footprint on its bottom face and outside the liquid footprint
on its top face). :func:`axis_nodes` places the node lines so that the footprint edges are mesh
lines, :func:`liquid_half_widths` gives the liquid footprint, :func:`split_faces` splits the
boundary facets into the named groups of :mod:`fem.mesh`.

``docs/fem.md`` ("fem.support") has the footprints and the face groups in full.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_nodes", "liquid_half_widths", "split_faces"]


def _clamp_map(s: np.ndarray, beta: float) -> np.ndarray:
    return 1.0 - (1.0 - s) ** beta


def _face_map(s: np.ndarray, beta: float) -> np.ndarray:
    lower = 0.5 * (2.0 * np.minimum(s, 0.5)) ** beta
    upper = 1.0 - 0.5 * (2.0 * (1.0 - np.maximum(s, 0.5))) ** beta
    return np.where(s <= 0.5, lower, upper)


#: Node lines of the family kept past the edge of the liquid footprint under a bonded top face,
#: in membrane thicknesses (:func:`axis_nodes`, ``keep_m``).
BONDED_TOP_KEEP_THICKNESSES = 2.0
#: Elements (at level 0; × r^level, rounded) from the last kept node line of a segment under the
#: bonded top to its end, growing geometrically (:func:`axis_nodes`, ``keep_m``).
BONDED_TOP_COUNT = 3
#: Largest ratio of neighbouring element sizes there: the count grows until the geometric
#: ratio is at most this (a bound on the mesh's gradation).
BONDED_TOP_MAX_GROWTH = 2.0


def _geometric_sum(h0: float, q: float, n: int) -> float:
    """h0 (q + q² + … + qⁿ)."""
    return h0 * n if q == 1.0 else h0 * (q ** (n + 1) - q) / (q - 1.0)


def _geometric_tail(start: float, h0: float, end: float, n: int) -> np.ndarray:
    """``n`` node positions after ``start`` up to ``end`` (the last), element sizes h0·qⁱ
    (i = 1…n) with q ≥ 1 solved so that they fill the length, n raised until
    q ≤ :data:`BONDED_TOP_MAX_GROWTH`; fewer, equal elements of about ``h0`` when the length is
    shorter than n·h0."""
    length = end - start
    if length <= n * h0:
        n = max(1, int(round(length / h0)))
        return start + length * np.arange(1, n + 1) / n
    while _geometric_sum(h0, BONDED_TOP_MAX_GROWTH, n) < length:
        n += 1
    lo, hi = 1.0, BONDED_TOP_MAX_GROWTH
    for _ in range(200):  # bisection on the sum of the geometric sizes
        q = 0.5 * (lo + hi)
        lo, hi = (q, hi) if _geometric_sum(h0, q, n) < length else (lo, q)
    sizes = h0 * q ** np.arange(1, n + 1)
    out = start + np.cumsum(sizes * (length / sizes.sum()))
    out[-1] = end
    return out


def axis_nodes(
    breaks: list[float],
    size0: float,
    beta: float,
    factor: float,
    margin_m: float = 0.0,
    keep_m: float = np.inf,
) -> np.ndarray:
    """Node positions along one axis of the quarter model, from 0 to ``breaks[-1] + margin_m``.

    ``breaks`` are the singular lines inside the chamber half-extent, ascending, the last one
    the chamber edge. The first segment is graded toward its end, later ones toward both ends,
    the margin mirrors the last segment (the element sizes at the bond edge match on both
    sides) and continues with the last mirrored size. Level-0 count of a segment of length L:
    round(β L / size0) (the map's largest element is β L / n); every count is multiplied by
    ``factor`` = r^level and rounded.

    ``keep_m`` (finite for a segment under a bonded top face, i.e. every segment after the
    first): such a segment keeps its node lines within ``keep_m`` of its start, the edge of the
    liquid footprint where the membrane bends, and continues to its end with
    round(:data:`BONDED_TOP_COUNT` × ``factor``) elements (more where their ratio would exceed
    :data:`BONDED_TOP_MAX_GROWTH`) growing geometrically from the last kept size. Bonded on one
    face and loaded on the other, the layer there is held within about a thickness of that edge
    (the decay length of an edge load in a layer, Saint-Venant), so its far part needs few
    elements; ``docs/fem.md`` ("fem.support") has the measurements.
    """
    nodes = [np.zeros(1)]
    start = 0.0
    for k, end in enumerate(breaks):
        length = end - start
        n = max(1, int(round(max(1, int(round(beta * length / size0))) * factor)))
        s = np.arange(1, n + 1) / n
        g = _clamp_map(s, beta) if k == 0 else _face_map(s, beta)
        seg = start + length * g
        if k > 0 and start + keep_m < end:
            kept = seg[seg <= start + keep_m * (1.0 + 1e-9)]
            m = max(1, int(round(BONDED_TOP_COUNT * factor)))
            if kept.size and kept.size + m < n:
                h0 = kept[-1] - (kept[-2] if kept.size > 1 else start)
                seg = np.concatenate([kept, _geometric_tail(kept[-1], h0, end, m)])
        nodes.append(seg)
        start = end
    if margin_m > 0.0:
        # the margin mirrors the last segment's nodes across the chamber edge (the same element
        # sizes on both sides of the bond edge, refined with them), continued with its largest
        # element up to the margin's end
        edge = breaks[-1]
        seg_start = breaks[-2] if len(breaks) > 1 else 0.0
        d = np.sort(edge - np.concatenate([[seg_start], nodes[-1]]))  # distances from the edge
        d = d[(d > 0.0) & (d < margin_m)]
        h_last = float(np.diff(np.concatenate([[0.0], d]))[-1]) if d.size else margin_m
        extra = np.arange(1, int(np.ceil(max(margin_m - (d[-1] if d.size else 0.0), 0.0) / h_last)) + 1)
        out = np.concatenate([d, (d[-1] if d.size else 0.0) + h_last * extra])
        out = out[out < margin_m * (1.0 - 1e-9)]
        if out.size and margin_m - out[-1] < 0.5 * (out[-1] - (out[-2] if out.size > 1 else 0.0)):
            out = out[:-1]  # no sliver at the margin's end
        nodes.append(edge + np.append(out, margin_m))
    x = np.concatenate(nodes)
    x[-1] = breaks[-1] + margin_m
    return x


def liquid_half_widths(geometry) -> tuple[float, float]:
    """Half extents (x, y) of the liquid footprint in the quarter model, m (``inf``: unbounded,
    along a channel's axis or everywhere without a layer above)."""
    hx, hy = geometry.length_m / 2.0, geometry.width_m / 2.0
    if geometry.liquid == "none":
        return np.inf, np.inf
    if geometry.liquid == "chamber":
        return hx, hy
    half = geometry.liquid_width_m / 2.0
    return (np.inf, half) if geometry.liquid_direction == "x" else (half, np.inf)


def split_faces(p: np.ndarray, facets: np.ndarray, boundaries: dict, geometry) -> dict:
    """Move the bonded facets of ``pressure_face`` and ``top_face`` into ``clamped``.

    Parameters
    ----------
    p, facets
        Mesh points ``(3, n)`` and facet vertex indices ``(3, nf)``.
    boundaries
        Name → facet indices of the whole faces (from the mesher).
    geometry
        :class:`fem.mesh.MembraneGeometry`.
    """
    hx, hy = geometry.length_m / 2.0, geometry.width_m / 2.0
    lx, ly = liquid_half_widths(geometry)
    tol = 1e-9 * max(hx, hy)
    out = dict(boundaries)
    moved = [out["clamped"]]
    for name, (ax, ay) in (("pressure_face", (hx, hy)), ("top_face", (lx, ly))):
        f = out[name]
        c = p[:, facets[:, f]].mean(axis=1)
        inside = (c[0] < ax + tol) & (c[1] < ay + tol)
        out[name] = f[inside]
        moved.append(f[~inside])
    out["clamped"] = np.sort(np.concatenate(moved)).astype(np.int64)
    for name in ("pressure_face", "top_face"):
        if out[name].size == 0:
            raise ValueError(f"the {name} has no facet inside its footprint")
    return out
