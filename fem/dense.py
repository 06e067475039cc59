r"""Cubic Hermite dense output and predictor of a pressure-controlled load path.

Between two converged states with their path derivatives x' = dx/dΔp, the cubic Hermite
interpolant (:func:`hermite`, :func:`hermite_derivative`) tabulates the state at any pressure in
between; the same cubic extrapolated from the previous interval predicts the next step, and its
error measured after convergence estimates the interpolation error of the new interval
(:func:`dense_error_estimate`), from which :func:`next_increment` chooses the next step
(:func:`fem.load_path.solve_load_path`).

``docs/fem.md`` ("fem.dense") has the error formulas and the step rule, with their references
(Hairer, Nørsett & Wanner 1993, §II.6).
"""

from __future__ import annotations

import numpy as np

__all__ = ["hermite", "hermite_derivative", "dense_error_estimate", "next_increment"]


def hermite(
    p0: float, x0: np.ndarray, d0: np.ndarray, p1: float, x1: np.ndarray, d1: np.ndarray, p: float
) -> np.ndarray:
    """Cubic Hermite polynomial through (p0, x0, x0' = d0) and (p1, x1, d1), evaluated at ``p``.

    Interpolates for p0 ≤ p ≤ p1 and extrapolates outside. Reproduces cubics exactly.
    """
    h = p1 - p0
    if h == 0.0:
        raise ValueError("`p0` and `p1` must differ")
    t = (p - p0) / h
    h00 = (1 + 2 * t) * (1 - t) ** 2
    h10 = t * (1 - t) ** 2
    h01 = t * t * (3 - 2 * t)
    h11 = t * t * (t - 1)
    return h00 * x0 + (h10 * h) * d0 + h01 * x1 + (h11 * h) * d1


def hermite_derivative(
    p0: float, x0: np.ndarray, d0: np.ndarray, p1: float, x1: np.ndarray, d1: np.ndarray, p: float
) -> np.ndarray:
    """d/dp of :func:`hermite` at ``p``."""
    h = p1 - p0
    if h == 0.0:
        raise ValueError("`p0` and `p1` must differ")
    t = (p - p0) / h
    return (6 * t * t - 6 * t) * (x0 - x1) / h + (3 * t * t - 4 * t + 1) * d0 + (3 * t * t - 2 * t) * d1


def dense_error_estimate(predicted: np.ndarray, converged: np.ndarray, h_prev: float, h: float) -> float:
    """Relative error of the Hermite interpolant on the new interval, from the predictor error.

    ``predicted`` is the cubic Hermite extrapolation of the previous interval (length
    ``h_prev``) to the new state ``converged`` (interval length ``h``); the error norm is the
    largest component difference relative to the largest component of ``converged`` (module
    docstring).
    """
    scale = float(np.max(np.abs(converged)))
    if scale == 0.0:
        return 0.0
    e_pred = float(np.max(np.abs(converged - predicted))) / scale
    return e_pred * h * h / (16.0 * (h_prev + h) ** 2)


def next_increment(
    h: float, error: float, tol: float, *, safety: float = 0.9, grow: float = 2.0, shrink: float = 0.5
) -> float:
    """Step-size update h (tol / error)^(1/4) · ``safety``, limited to [``shrink`` h, ``grow`` h]."""
    if error <= 0.0:
        return grow * h
    return h * min(grow, max(shrink, safety * (tol / error) ** 0.25))
