r"""Exact modulus scaling of a membrane curve, and the inverse fit of a law to bulge-test data.

Modulus scaling. Let every modulus of a hyperelastic law (all coefficients in Pa and κ, at fixed
ν and fixed dimensionless parameters Jm, α_p) be multiplied by s > 0. The energy then is s ψ, so
the equilibrium equations Div P(F) = 0 with the follower load Δp cof F · N on the face are those
of the original law at load Δp/s: the deformation is the same (the problem is homogeneous of
degree one in the moduli and the load; e.g. Ogden 1984, *Non-linear Elastic Deformations*, §6.2).
Hence, exactly,

.. math::

    \delta_{sE}(\Delta p) = \delta_E(\Delta p / s), \qquad V_{sE}(\Delta p) = V_E(\Delta p / s),

and a limit pressure scales with s. :func:`scale_curve` applies it to a
:class:`fem.curve.MembraneCurve` (no FEM solve).

Inverse fit. :func:`fit_modulus` finds the scale s (so E = s E₀) that makes a computed curve
best reproduce bulge data δmax(Δp_i) in the least-squares sense, with the curve interpolated by
a monotone cubic (PCHIP, Fritsch & Carlson 1980) in Δp; its standard error is the linearised
one of :func:`scipy.optimize.least_squares`. The scale cannot make the curve reach pressures
beyond its own last point: s ≥ max Δp_i / Δp_max, reported as ``at_bound`` when active.
:func:`fit_shape_and_modulus` adds one shape parameter (e.g. c20/c10 of Yeoh, or c01/c10 of
Mooney–Rivlin): one FEM solve per shape value, the modulus by scaling, the shape by a bounded
scalar minimisation (Brent, :func:`scipy.optimize.minimize_scalar`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from fem.curve import MembraneCurve

__all__ = ["scale_curve", "ModulusFit", "fit_modulus", "ShapeFit", "fit_shape_and_modulus"]


def scale_curve(curve: MembraneCurve, factor: float) -> MembraneCurve:
    """The curve of the same membrane with every modulus multiplied by ``factor`` (> 0): Δp × factor
    (:meth:`fem.curve.MembraneCurve.scaled` at unit length factor; path derivatives / factor)."""
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"`factor` = {factor} is outside the allowed range 0 < factor < ∞")
    scale = float(factor) * float(curve.provenance.get("modulus_scale", 1.0))
    return curve.scaled(float(factor), 1.0, provenance={"modulus_scale": scale})


@dataclass(frozen=True)
class ModulusFit:
    """Result of :func:`fit_modulus`: E = scale × E₀ and the residual of δmax (SI)."""

    scale: float
    scale_se: float
    rms_residual_m: float
    max_abs_residual_m: float
    residual_m: np.ndarray
    at_bound: bool
    n_points: int


def _check_data(dp_pa, delta_m):
    dp, d = np.asarray(dp_pa, dtype=float), np.asarray(delta_m, dtype=float)
    if dp.ndim != 1 or dp.shape != d.shape or dp.size < 2:
        raise ValueError(f"`dp_pa` and `delta_m` must be 1-D of one length ≥ 2, got {dp.shape}, {d.shape}")
    if not (np.all(np.isfinite(dp)) and np.all(np.isfinite(d)) and np.all(dp >= 0)):
        raise ValueError("`dp_pa` must be finite and ≥ 0, `delta_m` finite")
    return dp, d


def fit_modulus(curve: MembraneCurve, dp_pa, delta_m, *, scale_bounds=(1e-3, 1e3)) -> ModulusFit:
    """Least-squares modulus scale s making ``scale_curve(curve, s)`` match δmax data.

    Parameters
    ----------
    curve
        A computed curve at modulus E₀ (its δmax against Δp).
    dp_pa, delta_m
        Bulge data: loads (Pa, ≥ 0) and centre deflections (m).
    scale_bounds
        Search range of s; the lower end is raised to max Δp / curve.dp_max_pa.
    """
    from scipy.interpolate import PchipInterpolator
    from scipy.optimize import least_squares

    dp, d = _check_data(dp_pa, delta_m)
    lo, hi = float(scale_bounds[0]), float(scale_bounds[1])
    if not (0 < lo < hi):
        raise ValueError(f"`scale_bounds` = {scale_bounds} must satisfy 0 < low < high")
    reach = float(dp.max() / curve.dp_max_pa)
    lo = max(lo, reach)
    if lo >= hi:
        raise ValueError(f"the curve ends at {curve.dp_max_pa:g} Pa: scales up to {hi:g} cannot reach {dp.max():g} Pa")
    interp = PchipInterpolator(curve.dp_pa, curve.delta_max_m, extrapolate=False)

    def residual(z):
        q = np.minimum(dp / np.exp(z[0]), curve.dp_max_pa)  # guards the bound's rounding
        return interp(q) - d

    # start: the best of a log-spaced scan (the problem is one-dimensional and may be non-convex)
    grid = np.geomspace(lo, hi, 64)
    costs = [float(np.sum(residual([np.log(s)]) ** 2)) for s in grid]
    z0 = np.log(grid[int(np.argmin(costs))])
    sol = least_squares(
        residual, [z0], bounds=([np.log(lo)], [np.log(hi)]), xtol=1e-14, ftol=1e-14, gtol=1e-14, method="trf"
    )
    s = float(np.exp(sol.x[0]))
    r = sol.fun
    k = r.size
    s2 = float(r @ r) / max(k - 1, 1)
    jz = sol.jac[:, 0]
    se = float(s * np.sqrt(s2 / float(jz @ jz))) if float(jz @ jz) > 0 else float("nan")
    at_bound = bool(np.isclose(s, lo, rtol=1e-6) and lo == reach)
    return ModulusFit(s, se, float(np.sqrt(np.mean(r**2))), float(np.max(np.abs(r))), r, at_bound, k)


@dataclass(frozen=True)
class ShapeFit:
    """Result of :func:`fit_shape_and_modulus`."""

    shape: float
    modulus: ModulusFit
    n_solves: int
    evaluated: tuple  # (shape, rms residual) of every FEM solve


def fit_shape_and_modulus(
    solve: Callable[[float], MembraneCurve], dp_pa, delta_m, shape_bounds, *, xatol: float = 1e-3, maxiter: int = 12
) -> ShapeFit:
    """Fit one shape parameter by FEM solves and the modulus by exact scaling.

    ``solve(shape)`` returns the FEM curve of the law with that shape at a reference modulus;
    each call is one FEM solve (``n_solves`` of them, typically 8–12).
    """
    from scipy.optimize import minimize_scalar

    dp, d = _check_data(dp_pa, delta_m)
    evaluated, fits = [], {}

    def cost(shape):
        fit = fit_modulus(solve(float(shape)), dp, d)
        fits[float(shape)] = fit
        evaluated.append((float(shape), fit.rms_residual_m))
        return fit.rms_residual_m

    minimize_scalar(cost, bounds=shape_bounds, method="bounded", options={"xatol": xatol, "maxiter": maxiter})
    best = min(fits, key=lambda k: fits[k].rms_residual_m)
    return ShapeFit(best, fits[best], len(evaluated), tuple(evaluated))
