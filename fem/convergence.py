"""Mesh-convergence study: Richardson extrapolation, observed order and Roache's GCI.

The three-grid procedure of Roache (1998, ch. 5) and Celik et al. (2008) on solutions of
successively refined meshes: the convergence ratio, the observed order, the extrapolated value
and the grid convergence index with its safety factor, per output pressure (:func:`level_gci`,
:func:`three_grid_estimate`, :func:`study_from_values`, :class:`ConvergenceResult`), and the
cheapest level whose GCI meets a tolerance (:func:`cheapest_level`).

``docs/fem.md`` ("fem.convergence") has the formulas, the classification of the ratio and the
references.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

logger = logging.getLogger(__name__)

#: Safety factor of the GCI for a three-grid study (Roache 1998; Celik et al. 2008).
SAFETY_FACTOR_THREE_GRIDS = 1.25

MONOTONE, OSCILLATORY, DIVERGENT, EXACT = "monotone", "oscillatory", "divergent", "exact"


def _ratio(name: str, r) -> float:
    r = float(r)
    if not (np.isfinite(r) and r > 1.0):
        raise ValueError(f"`{name}` = {r} is outside the allowed range {name} > 1 (grids must refine)")
    return r


def convergence_kind(phi1, phi2, phi3, *, zero_rtol: float = 1e-12) -> np.ndarray:
    """Classify three-grid convergence element-wise (Roache 1998, R = ε21/ε32).

    Returns an array of ``"monotone"`` (0 < R < 1), ``"oscillatory"`` (R < 0), ``"divergent"``
    (R ≥ 1 or ε32 = 0 ≠ ε21) or ``"exact"`` (ε21 = 0: the fine and medium grids agree to
    ``zero_rtol`` relative to the solution, e.g. an unloaded state).
    """
    phi1, phi2, phi3 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi1, phi2, phi3)))
    e21, e32 = phi2 - phi1, phi3 - phi2
    scale = np.maximum.reduce([np.abs(phi1), np.abs(phi2), np.abs(phi3)])
    zero21 = np.abs(e21) <= zero_rtol * scale
    zero32 = np.abs(e32) <= zero_rtol * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        R = np.where(zero32, np.inf, e21 / np.where(zero32, 1.0, e32))
    kind = np.where(R < 0, OSCILLATORY, np.where(R < 1, MONOTONE, DIVERGENT)).astype(object)
    kind[zero21] = EXACT
    return kind


def observed_order(phi1, phi2, phi3, r21, r32=None, *, max_iter: int = 200, tol: float = 1e-12):
    """Observed order of convergence p from three grids (Celik et al. 2008, eqs 2–3).

    Parameters
    ----------
    phi1, phi2, phi3
        Solutions on the fine, medium and coarse grids (scalars or arrays of the same shape).
    r21, r32
        Refinement ratios h2/h1 and h3/h2 (> 1); ``r32`` defaults to ``r21``.

    Returns
    -------
    numpy.ndarray
        p, NaN where it is undefined (``"exact"`` or ``"divergent"`` convergence, see
        :func:`convergence_kind`) or where the fixed-point iteration does not converge.
        For an oscillatory triple the value is Celik's (with s = −1) and should be read with
        the flag.

    Notes
    -----
    With r21 = r32 = r, q = 0 and p = ln((φ3 − φ2)/(φ2 − φ1))/ln r exactly.
    """
    r21 = _ratio("r21", r21)
    r32 = r21 if r32 is None else _ratio("r32", r32)
    phi1, phi2, phi3 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi1, phi2, phi3)))
    kind = convergence_kind(phi1, phi2, phi3)
    ok = (kind == MONOTONE) | (kind == OSCILLATORY)
    p = np.full(phi1.shape, np.nan)
    if not np.any(ok):
        return p
    e21 = (phi2 - phi1)[ok]
    e32 = (phi3 - phi2)[ok]
    s = np.sign(e32 / e21)
    lnq = np.log(np.abs(e32 / e21))
    ln21 = np.log(r21)
    pk = np.abs(lnq) / ln21
    converged = np.zeros(pk.shape, dtype=bool)
    for _ in range(max_iter):
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            q = np.log((r21**pk - s) / (r32**pk - s))
            new = np.abs(lnq + q) / ln21
        delta = np.abs(new - pk)
        pk = new
        converged = np.isfinite(pk) & (delta <= tol * np.maximum(1.0, pk))
        if np.all(converged | ~np.isfinite(pk)):
            break
    pk = np.where(converged, pk, np.nan)
    if np.any(~converged):
        logger.warning(
            "observed order: fixed-point iteration did not converge for %d value(s)", int((~converged).sum())
        )
    p[ok] = pk
    return p


def richardson_extrapolate(phi1, phi2, r21, p):
    """Richardson-extrapolated value φ_ext = (r21^p φ1 − φ2)/(r21^p − 1) (Celik eq 4)."""
    r21 = _ratio("r21", r21)
    phi1, phi2, p = (np.asarray(a, dtype=float) for a in (phi1, phi2, p))
    rp = r21**p
    return (rp * phi1 - phi2) / (rp - 1.0)


def gci_medium(phi1, phi2, r21, p, *, safety_factor: float = SAFETY_FACTOR_THREE_GRIDS):
    """GCI of the medium grid, Fs |(φ1 − φ2)/φ2| r21^p/(r21^p − 1), a fraction (Roache 1998's
    coarse-grid GCI of the grid pair 1–2)."""
    r21 = _ratio("r21", r21)
    if not safety_factor >= 1.0:
        raise ValueError(f"`safety_factor` = {safety_factor} is outside the allowed range Fs ≥ 1")
    phi1, phi2, p = (np.asarray(a, dtype=float) for a in (phi1, phi2, p))
    rp = r21**p
    with np.errstate(divide="ignore", invalid="ignore"):
        return safety_factor * np.abs((phi1 - phi2) / phi2) * rp / (rp - 1.0)


def gci_fine(phi1, phi2, r21, p, *, safety_factor: float = SAFETY_FACTOR_THREE_GRIDS):
    """Fine-grid convergence index GCI = Fs |(φ1 − φ2)/φ1| / (r21^p − 1), a fraction (Celik eq 5).

    Roache's GCI is an error band: the grid-converged value is expected in φ1 (1 ± GCI) with
    about 95 % confidence when p is in the asymptotic range.
    """
    r21 = _ratio("r21", r21)
    if not safety_factor >= 1.0:
        raise ValueError(f"`safety_factor` = {safety_factor} is outside the allowed range Fs ≥ 1")
    phi1, phi2, p = (np.asarray(a, dtype=float) for a in (phi1, phi2, p))
    with np.errstate(divide="ignore", invalid="ignore"):
        e_a = np.abs((phi1 - phi2) / phi1)
        return safety_factor * e_a / (r21**p - 1.0)


@dataclass(frozen=True, eq=False)
class ThreeGridEstimate:
    """The three-grid procedure applied element-wise (Celik et al. 2008, Table 1 layout).

    Attributes
    ----------
    phi1, phi2, phi3
        Fine, medium and coarse solutions.
    r21, r32
        Refinement ratios.
    order
        Observed order p (NaN where undefined).
    extrapolated
        φ_ext^21 (φ1 where convergence is ``"exact"``; NaN where divergent).
    rel_error_approx, rel_error_extrap
        e_a^21 and e_ext^21, fractions.
    gci
        GCI_fine^21, a fraction (0 where ``"exact"``; NaN where divergent).
    gci_medium
        The GCI of the medium grid φ2, a fraction (see :func:`gci_medium`).
    kind
        :func:`convergence_kind` of each element.
    """

    phi1: np.ndarray
    phi2: np.ndarray
    phi3: np.ndarray
    r21: float
    r32: float
    order: np.ndarray
    extrapolated: np.ndarray
    rel_error_approx: np.ndarray
    rel_error_extrap: np.ndarray
    gci: np.ndarray
    gci_medium: np.ndarray
    kind: np.ndarray


def three_grid_estimate(
    phi1, phi2, phi3, r21, r32=None, *, safety_factor: float = SAFETY_FACTOR_THREE_GRIDS
) -> ThreeGridEstimate:
    """Observed order, extrapolated value, relative errors and GCI of three grids.

    See the module docstring for the formulas; ``phi1`` is the finest grid.
    """
    r21 = _ratio("r21", r21)
    r32 = r21 if r32 is None else _ratio("r32", r32)
    phi1, phi2, phi3 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi1, phi2, phi3)))
    kind = convergence_kind(phi1, phi2, phi3)
    p = observed_order(phi1, phi2, phi3, r21, r32)
    ext = richardson_extrapolate(phi1, phi2, r21, p)
    gci = gci_fine(phi1, phi2, r21, p, safety_factor=safety_factor)
    gci2 = gci_medium(phi1, phi2, r21, p, safety_factor=safety_factor)
    exact = kind == EXACT
    ext = np.where(exact, phi1, ext)
    gci = np.where(exact, 0.0, gci)
    gci2 = np.where(exact, 0.0, gci2)
    with np.errstate(divide="ignore", invalid="ignore"):
        e_a = np.where(exact, 0.0, np.abs((phi1 - phi2) / phi1))
        e_ext = np.where(exact, 0.0, np.abs((ext - phi1) / ext))
    return ThreeGridEstimate(phi1.copy(), phi2.copy(), phi3.copy(), r21, r32, p, ext, e_a, e_ext, gci, gci2, kind)


# ---------------------------------------------------------------------------------------------
# the FEM mesh study


@dataclass(frozen=True, eq=False)
class ConvergenceResult:
    """Mesh-convergence study of the membrane sweep.

    Attributes
    ----------
    levels
        Mesh levels, coarse to fine.
    n_tets, n_dofs
        Tetrahedra and DOFs (all fields: displacement + pressure for the mixed formulation)
        per level, quarter model.
    h_rep_m
        Representative element size (V/N_tets)^(1/3) per level, in m (Celik eq 1).
    dp_pa
        Pressures common to all levels (reached by every sweep), in Pa.
    delta_max_m, volume_m3
        δmax and full-membrane V per level and pressure, shape ``(n_levels, n_pressures)``.
    delta, volume
        ``{level: ThreeGridEstimate}`` for every level that is the fine grid of a triple
        (the triple ``levels[i-2], levels[i-1], levels[i]``).
    curves
        ``{level: MembraneCurve}``, the full sweeps.
    seconds
        Wall time of each level's mesh + sweep, in s.
    """

    levels: tuple[int, ...]
    n_tets: np.ndarray
    n_dofs: np.ndarray
    h_rep_m: np.ndarray
    dp_pa: np.ndarray
    delta_max_m: np.ndarray
    volume_m3: np.ndarray
    delta: Mapping[int, ThreeGridEstimate]
    volume: Mapping[int, ThreeGridEstimate]
    curves: Mapping[int, object] = field(default_factory=dict)
    seconds: Mapping[int, float] = field(default_factory=dict)

    def index_of_pressure(self, dp_pa: float) -> int:
        """Index of ``dp_pa`` in :attr:`dp_pa` (exact to 1e-6 Pa), else ValueError."""
        i = int(np.argmin(np.abs(self.dp_pa - dp_pa)))
        if abs(self.dp_pa[i] - dp_pa) > 1e-6:
            raise ValueError(
                f"`dp_pa` = {dp_pa} Pa is not a pressure of the study ({self.dp_pa[0]:.0f} … {self.dp_pa[-1]:.0f} Pa)"
            )
        return i


def study_from_values(
    levels: Sequence[int],
    n_tets,
    h_rep_m,
    dp_pa,
    delta_max_m,
    volume_m3,
    *,
    n_dofs=None,
    curves=None,
    seconds=None,
    safety_factor: float = SAFETY_FACTOR_THREE_GRIDS,
) -> ConvergenceResult:
    """Assemble a :class:`ConvergenceResult` from per-level values (no FEM).

    ``h_rep_m`` must decrease with the level; ratios are r = h_coarse/h_fine of consecutive
    levels.
    """
    levels = tuple(int(v) for v in levels)
    if len(levels) < 3:
        raise ValueError(f"`levels` = {levels}: a convergence study needs at least 3 levels")
    h = np.asarray(h_rep_m, dtype=float)
    if h.shape != (len(levels),) or np.any(np.diff(h) >= 0):
        raise ValueError(f"`h_rep_m` = {h} must have one value per level and decrease strictly")
    delta_max_m = np.asarray(delta_max_m, dtype=float)
    volume_m3 = np.asarray(volume_m3, dtype=float)
    dp_pa = np.asarray(dp_pa, dtype=float)
    for name, arr in (("delta_max_m", delta_max_m), ("volume_m3", volume_m3)):
        if arr.shape != (len(levels), dp_pa.size):
            raise ValueError(f"`{name}` has shape {arr.shape}, expected {(len(levels), dp_pa.size)}")
    delta, volume = {}, {}
    for i in range(2, len(levels)):
        r21, r32 = h[i - 1] / h[i], h[i - 2] / h[i - 1]
        for out, arr in ((delta, delta_max_m), (volume, volume_m3)):
            out[levels[i]] = three_grid_estimate(arr[i], arr[i - 1], arr[i - 2], r21, r32, safety_factor=safety_factor)
    return ConvergenceResult(
        levels=levels,
        n_tets=np.asarray(n_tets, dtype=int),
        n_dofs=np.asarray(n_dofs if n_dofs is not None else np.zeros(len(levels)), dtype=int),
        h_rep_m=h,
        dp_pa=dp_pa,
        delta_max_m=delta_max_m,
        volume_m3=volume_m3,
        delta=delta,
        volume=volume,
        curves=dict(curves or {}),
        seconds=dict(seconds or {}),
    )


def level_gci(result: ConvergenceResult, quantity: str = "delta_max") -> dict:
    """The error band of every level that has one: ``{level: (gci, kind, order, source)}``.

    A level that is the medium grid of a triple ``levels[i-1], levels[i], levels[i+1]`` gets
    that triple's GCI_medium (Roache 1998's coarse-grid GCI of the pair), which uses the
    finest data available for it; otherwise the finest level gets the GCI_fine of the triple
    ending at it. ``source`` names the triple. Arrays run over :attr:`ConvergenceResult.dp_pa`.
    """
    table = {"delta_max": result.delta, "volume": result.volume}
    if quantity not in table:
        raise ValueError(f"`quantity` = {quantity!r} is not one of {sorted(table)}")
    est = table[quantity]
    lv = result.levels
    out = {}
    for i, level in enumerate(lv):
        if 0 < i < len(lv) - 1 and lv[i + 1] in est:
            e = est[lv[i + 1]]
            out[level] = (e.gci_medium, e.kind, e.order, f"medium grid of levels {lv[i - 1]}-{level}-{lv[i + 1]}")
        elif level in est:
            e = est[level]
            out[level] = (e.gci, e.kind, e.order, f"fine grid of levels {lv[i - 2]}-{lv[i - 1]}-{level}")
    return out


def cheapest_level(
    result: ConvergenceResult, *, dp_pa: float = 80e3, tolerance: float = 0.005, quantity: str = "delta_max"
) -> tuple[int | None, str]:
    """The coarsest level whose GCI of ``quantity`` at ``dp_pa`` is ≤ ``tolerance``.

    The GCI of a level is :func:`level_gci`'s (medium-grid GCI of the triple centred on it,
    else, for the finest level, the fine-grid GCI of the triple ending at it). Only a monotone triple qualifies (an
    oscillatory or divergent triple has no reliable error band; Celik et al. 2008).

    Returns
    -------
    (level, reason)
        The level (``None`` if none qualifies) and a one-line explanation with the numbers.

    Notes
    -----
    The GCI assumes the observed order is in the asymptotic range. On the membrane it is not
    quite: the singular corners where the clamp meets the faces pull the order down as the
    mesh refines (δmax at 70 kPa: p = 2.3 from levels 0–1–2, 1.4 from levels 1–2–3), so a band
    from the coarsest triple can be optimistic by about its own size.
    """
    if not 0 < tolerance < 1:
        raise ValueError(f"`tolerance` = {tolerance} is outside the allowed range 0 < tolerance < 1")
    bands = level_gci(result, quantity)
    j = result.index_of_pressure(dp_pa)
    notes = []
    for level in result.levels:
        if level not in bands:
            continue
        gci, kind, order, source = bands[level]
        g, k, p = float(gci[j]), kind[j], float(order[j])
        notes.append(f"level {level}: GCI {100 * g:.3g} % ({source}, p = {p:.2f}, {k})")
        if k in (MONOTONE, EXACT) and np.isfinite(g) and g <= tolerance:
            return level, (
                f"level {level} is the coarsest with GCI({quantity}, {dp_pa / 1e3:g} kPa) "
                f"= {100 * g:.3g} % ≤ {100 * tolerance:g} % ({'; '.join(notes)})"
            )
    return None, (
        f"no level has a monotone triple with GCI({quantity}, {dp_pa / 1e3:g} kPa) ≤ {100 * tolerance:g} % "
        f"(an oscillatory or divergent triple gives no error band; {'; '.join(notes)})"
    )
