r"""The TBC transient by quadrature: time as the integral of dP2/F(P2) instead of time stepping.

The chamber equation of :mod:`coupling.system.tbc` is one autonomous scalar ODE,
dP2/dt = F(P2), and P2(t) is strictly monotone between the start a and the supply, so the
transient is the inverse of::

    t(P) = ∫_a^P dP'/F(P'),        m_in(P) = ∫_a^P ṁ(P')/F(P') dP'

computed by composite :data:`N_NODES`-point Gauss-Legendre on panels graded toward the singular
ends, refined by adaptive bisection (each round one vectorised evaluation of the integrand) to
``rtol``. :class:`QuadratureSolution` is the dense output: t and m_in anywhere from each panel's
interpolant, P2(t) by a safeguarded Newton inversion with no further evaluation of F.

The rule, its breakpoints and its acceptance test are described in docs/system-model.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.polynomial import legendre

__all__ = [
    "N_NODES",
    "MIN_PANELS",
    "Panels",
    "QuadratureSolution",
    "QuadratureError",
    "integrate_panels",
    "graded_breakpoints",
]

#: Gauss-Legendre nodes per panel (exact for polynomials of degree 2n − 1)
N_NODES = 8
#: even panels laid over [0, 1] before the adaptive rounds
MIN_PANELS = 16
#: the interpolant tested is the parent panel's, the one kept its halves': an interpolation error
#: ∝ hⁿ makes theirs about 2ⁿ = 256 times smaller, so the parent may miss the tolerance by 2ⁿ⁻² and
#: the halves still meet it with a margin of 4
DENSE_MARGIN = 2.0 ** (N_NODES - 2)
#: adaptive rounds before giving up
MAX_ROUNDS = 60
#: growth of the panels away from a singular point (graded_breakpoints)
GRADE_RATIO = 1.5
#: geometric levels toward an end whose singular point lies on it (distance 0): widths to 1.5^-85 ≈ 1e-15
GRADE_LEVELS = 85

_XI, _W = legendre.leggauss(N_NODES)
# Legendre coefficients of the interpolant through the Gauss nodes: c_k = (2k+1)/2 Σ_j w_j P_k(ξ_j) f_j
_TO_COEFFS = ((2.0 * np.arange(N_NODES) + 1.0) / 2.0)[:, None] * legendre.legvander(_XI, N_NODES - 1).T * _W
# the nodes of a panel's two halves in its own ξ (ξ/2 ∓ 1/2), and the panel's basis there
_HALF_XI = np.concatenate([0.5 * _XI - 0.5, 0.5 * _XI + 0.5])
_AT_HALVES = legendre.legvander(_HALF_XI, N_NODES - 1)


class QuadratureError(RuntimeError):
    """The adaptive rule did not meet its tolerance (an integrand that is not integrable or
    not resolvable in double precision)."""


def graded_breakpoints(singular_s: list[float]) -> np.ndarray:
    """Breakpoints in [0, 1]: geometric toward 0 and toward 1 from the nearest singular point
    on or beyond each end (``singular_s``, in the same s). A panel reaching from distance D
    to :data:`GRADE_RATIO`·D of the singular point has it (r + 1)/(r − 1) = 5 half widths from
    its centre, where a degree-7 interpolant of 1/D is already good to about 1e-8. An end with no
    singular point within half the interval gets none."""
    r = GRADE_RATIO
    pts = [0.0, 1.0]
    for end, inward in ((0.0, 1.0), (1.0, -1.0)):
        # distance from the end to the nearest singular point at or beyond it
        beyond = [inward * (end - s) for s in singular_s if inward * (end - s) >= 0.0]
        if not beyond:
            continue
        d = min(beyond)
        if d >= 0.5:
            continue
        if d > 0.0:
            k = np.arange(1, int(math.ceil(math.log((0.5 + d) / d) / math.log(r))) + 1)
            offsets = d * (r**k - 1.0)  # distance from the end, the singular point d beyond it
        else:
            offsets = 0.5 * r ** -np.arange(1, GRADE_LEVELS + 1, dtype=float)
        offsets = offsets[offsets < 0.5]
        pts.extend((end + inward * offsets).tolist())
    return np.unique(np.clip(pts, 0.0, 1.0))


@dataclass(frozen=True)
class Panels:
    """The accepted panels of :func:`integrate_panels`, in order over [0, 1].

    Attributes
    ----------
    lo, hi
        Panel ends in s, shape (K,).
    coeffs
        Legendre coefficients, shape (q, K, n), of each integrand's interpolant on each panel
        in the local coordinate ξ ∈ [−1, 1], already multiplied by the panel's half width (so
        the panel's integral is 2·coeffs[..., 0]).
    cumulative
        The integrals from 0 to each panel's start and to 1, shape (q, K + 1).
    evaluations, rounds
        Integrand evaluations (points) and adaptive rounds used.
    """

    lo: np.ndarray
    hi: np.ndarray
    coeffs: np.ndarray
    cumulative: np.ndarray
    evaluations: int
    rounds: int

    def partial(self, k: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """The integrals from 0 to the points ξ of panels ``k``, shape (q, len(k))."""
        v = legendre.legvander(xi, N_NODES)  # P_0 … P_n at ξ
        phi = np.empty((xi.size, N_NODES))
        phi[:, 0] = v[:, 1] + v[:, 0]  # ∫_{-1}^{ξ} P_0 = ξ + 1
        j = np.arange(1, N_NODES)
        phi[:, 1:] = (v[:, j + 1] - v[:, j - 1]) / (2.0 * j + 1.0)  # ∫_{-1}^{ξ} P_j
        return self.cumulative[:, k] + np.einsum("qkn,kn->qk", self.coeffs[:, k, :], phi)

    def density(self, k: np.ndarray, xi: np.ndarray, which: int = 0) -> np.ndarray:
        """The interpolated integrand ``which`` (times the half width) at ξ of panels ``k``."""
        v = legendre.legvander(xi, N_NODES - 1)
        return np.einsum("kn,kn->k", self.coeffs[which, k, :], v)


def integrate_panels(
    fun: Callable[[np.ndarray], np.ndarray], breakpoints: np.ndarray, *, rtol: float, max_rounds: int = MAX_ROUNDS
) -> Panels:
    """Adaptive composite Gauss-Legendre of the integrands ``fun(s) -> (q, len(s))`` over
    [0, 1] (module docstring, "Rule"). Each integrand must keep one sign on [0, 1].

    Raises
    ------
    QuadratureError
        A panel still failing the tolerance after ``max_rounds`` bisections.
    """
    lo = np.asarray(breakpoints[:-1], dtype=float)
    hi = np.asarray(breakpoints[1:], dtype=float)
    keep = hi > lo
    lo, hi = lo[keep], hi[keep]
    # the first round evaluates each panel's own nodes and its halves' at once (one call of the
    # integrand: a vectorised flow law costs about as much per call as per thousand points)
    both = _evaluate(fun, lo, hi, np.concatenate([_XI, _HALF_XI]))
    values, halves = both[:, :, :N_NODES], both[:, :, N_NODES:]
    evaluations = 3 * lo.size * N_NODES
    done_lo, done_hi, done_vals = [], [], []
    accepted = np.zeros(values.shape[0])  # Σ|integral| of the panels accepted so far, per integrand
    for rounds in range(1, max_rounds + 1):
        half = 0.5 * (hi - lo)
        mid = lo + half
        if rounds > 1:
            halves = _evaluate(fun, lo, hi, _HALF_XI)  # (q, K, 2n): the left half's nodes, then the right's
            evaluations += 2 * lo.size * N_NODES
        whole = half * np.einsum("qkn,n->qk", values, _W)
        left = 0.5 * half * np.einsum("qkn,n->qk", halves[:, :, :N_NODES], _W)
        right = 0.5 * half * np.einsum("qkn,n->qk", halves[:, :, N_NODES:], _W)
        split = left + right
        interp = np.einsum("qkn,mn->qkm", np.einsum("qkj,nj->qkn", values, _TO_COEFFS), _AT_HALVES)
        interp_err = half * np.max(np.abs(interp - halves), axis=2)
        # rtol of the panel's own integral, or a thousandth of rtol of the whole (a panel on an
        # integrable end singularity keeps its relative error under bisection; its absolute one
        # shrinks), with the panels accepted so far and the halves of those still open
        total = accepted + np.abs(split).sum(axis=1)
        tol = rtol * np.maximum(np.abs(split), 1e-3 * total[:, None])
        ok = np.all((np.abs(whole - split) <= tol) & (interp_err <= DENSE_MARGIN * tol), axis=0)
        ok |= (hi - lo) <= 4.0 * np.finfo(float).eps * np.maximum(np.abs(lo), np.abs(hi))  # cannot split further
        if np.any(ok):
            accepted = accepted + np.abs(split[:, ok]).sum(axis=1)
            for a, b, v in ((lo[ok], mid[ok], halves[:, ok, :N_NODES]), (mid[ok], hi[ok], halves[:, ok, N_NODES:])):
                done_lo.append(a)
                done_hi.append(b)
                done_vals.append(v)
        bad = ~ok
        if not np.any(bad):
            return _assemble(done_lo, done_hi, done_vals, evaluations, rounds)
        lo, hi = np.concatenate([lo[bad], mid[bad]]), np.concatenate([mid[bad], hi[bad]])
        values = np.concatenate([halves[:, bad, :N_NODES], halves[:, bad, N_NODES:]], axis=1)
    worst = float(lo[0])
    raise QuadratureError(
        f"the quadrature did not converge in {max_rounds} bisections (near s = {worst:.6g} of the "
        f"transient's pressure range; {lo.size} panel(s) still failing rtol = {rtol:g})"
    )


def _evaluate(fun, lo: np.ndarray, hi: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``fun`` at the nodes ξ of the panels [lo, hi], shape (q, K, len(ξ))."""
    s = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * xi[None, :]
    out = np.asarray(fun(s.ravel()), dtype=float)
    return out.reshape(out.shape[0], lo.size, xi.size)


def _assemble(done_lo, done_hi, done_vals, evaluations: int, rounds: int) -> Panels:
    lo, hi = np.concatenate(done_lo), np.concatenate(done_hi)
    vals = np.concatenate(done_vals, axis=1)
    order = np.argsort(lo, kind="stable")
    lo, hi, vals = lo[order], hi[order], vals[:, order, :]
    half = 0.5 * (hi - lo)
    coeffs = np.einsum("qkj,nj->qkn", vals, _TO_COEFFS) * half[None, :, None]
    cumulative = np.concatenate([np.zeros((vals.shape[0], 1)), np.cumsum(2.0 * coeffs[:, :, 0], axis=1)], axis=1)
    return Panels(lo, hi, coeffs, cumulative, evaluations, rounds)


class QuadratureSolution:
    """The dense output of a quadrature transient: ``sol(t) -> [P2/P_s, m_in/m_s]`` (the layout
    of :class:`scipy.integrate.OdeSolution`, so :class:`coupling.system.tbc.Transient` reads
    either), for 0 ≤ t ≤ the end of the run.

    Parameters
    ----------
    panels
        :func:`integrate_panels` of (dt/ds, dm_in/ds) over s ∈ [0, 1].
    a, b
        P2 at s = 0 and s = 1 (Pa).
    p_scale, m_scale
        The state scales of the output.
    """

    def __init__(self, panels: Panels, a: float, b: float, p_scale: float, m_scale: float):
        self.panels, self.a, self.b = panels, float(a), float(b)
        self.p_scale, self.m_scale = float(p_scale), float(m_scale)

    @property
    def t_total(self) -> float:
        """t at s = 1 (the settle level)."""
        return float(self.panels.cumulative[0, -1])

    def t_at_s(self, s) -> np.ndarray:
        """t at the points ``s`` ∈ [0, 1] (array): the integrated interpolant of their panel."""
        p = self.panels
        s = np.atleast_1d(np.asarray(s, dtype=float))
        k = np.clip(np.searchsorted(p.lo, s, side="right") - 1, 0, p.lo.size - 1)
        xi = np.clip(2.0 * (s - p.lo[k]) / (p.hi[k] - p.lo[k]) - 1.0, -1.0, 1.0)
        return p.partial(k, xi)[0]

    def _locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, panel, ξ) where the transient is at the times ``t``: the panel from the
        cumulative times, then Newton on the panel's integrated interpolant, kept inside the
        panel's bracket (bisection where a step leaves it)."""
        p = self.panels
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(p.cumulative[0], t, side="right") - 1, 0, p.lo.size - 1)
        t_lo, t_hi = p.cumulative[0, k], p.cumulative[0, k + 1]
        lo_x, hi_x = -np.ones(t.shape), np.ones(t.shape)
        span = np.where(t_hi > t_lo, t_hi - t_lo, 1.0)
        xi = np.clip(2.0 * (t - t_lo) / span - 1.0, -1.0, 1.0)
        tol = 1e-15 * np.maximum(np.abs(t_hi), 1e-300)
        for _ in range(60):
            r = p.partial(k, xi)[0] - t
            lo_x = np.where(r < 0, xi, lo_x)
            hi_x = np.where(r > 0, xi, hi_x)
            d = p.density(k, xi)
            step = np.where(d > 0, -r / np.where(d > 0, d, 1.0), 0.0)
            new = xi + step
            outside = ~((new > lo_x) & (new < hi_x)) | (d <= 0)
            new = np.where(outside, 0.5 * (lo_x + hi_x), new)
            converged = (np.abs(r) <= tol) | (hi_x - lo_x <= 1e-15)
            xi = np.where(converged, xi, new)
            if np.all(converged):
                break
        return p.lo[k] + 0.5 * (xi + 1.0) * (p.hi[k] - p.lo[k]), k, xi

    def __call__(self, t) -> np.ndarray:
        t_arr = np.asarray(t, dtype=float)
        s, k, xi = self._locate(t_arr)
        m = self.panels.partial(k, xi)[1]
        y = np.stack([(self.a + (self.b - self.a) * s) / self.p_scale, m / self.m_scale])
        return y.reshape((2,) + t_arr.shape)
