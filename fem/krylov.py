"""Linear solves with the tangent of one state and the factor of another: preconditioned GMRES.

The load stepper (:mod:`fem.load_path`) keeps a factorised tangent K₀ across Newton corrections
(modified Newton). When that factor no longer contracts the residual fast enough, the Newton
solver (:func:`fem.newton.newton_solve`) assembles the tangent K at the current iterate and,
instead of factorising it, solves K δ = −r by GMRES (Saad & Schultz 1986) preconditioned with the
factor held: K₀⁻¹ is an excellent preconditioner of a nearby K, so GMRES on the
left-preconditioned system

    K₀⁻¹ K δ = K₀⁻¹ b

converges in a few iterations, each one back-substitution with the factor held and one sparse
product with K. That is an (inexact) Newton correction (Dembo, Eisenstat & Steihaug 1982) at
the cost of a few substitutions instead of a factorisation; a factorisation is made only when
GMRES does not converge in its iteration budget. The same serves the path derivative
x' = −K⁻¹ ∂r/∂Δp at a state whose tangent was not factorised. Everything here works on the
solver's scaled variables (the matrix D K D, see :mod:`fem.newton`), so the norms are
dimensionless.

References
----------
.. [1] Y. Saad, M. H. Schultz, "GMRES: a generalized minimal residual algorithm for solving
   nonsymmetric linear systems", SIAM J. Sci. Stat. Comput. 7 (1986) 856–869.
.. [2] R. S. Dembo, S. C. Eisenstat, T. Steihaug, "Inexact Newton methods", SIAM J. Numer.
   Anal. 19 (1982) 400–408.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse.linalg as spl

__all__ = ["KrylovResult", "solve_preconditioned"]


@dataclass
class KrylovResult:
    """Solution of a preconditioned solve and what it cost.

    ``products``: products A v (one measures the residual of y₀ = M b, then one per GMRES
    iteration); each comes with one back-substitution with M, and one more for M b.
    ``relative_residual``: ‖M (b − A y)‖ / ‖M b‖ of the returned ``y`` (GMRES's own estimate
    after its iterations); ``converged``: whether it is ≤ the tolerance.
    """

    y: np.ndarray
    products: int
    relative_residual: float
    converged: bool


def _norm(v: np.ndarray) -> float:
    return float(np.sqrt(np.einsum("i,i->", v, v)))  # no BLAS (see fem.newton._norm)


def solve_preconditioned(
    product: Callable[[np.ndarray], np.ndarray],
    precondition: Callable[[np.ndarray], np.ndarray],
    b: np.ndarray,
    *,
    rtol: float,
    maxiter: int,
) -> KrylovResult:
    """Solve A y = b for y with A v = ``product(v)`` and the approximate inverse M =
    ``precondition`` (a back-substitution with a nearby factor): GMRES on M A y = M b from
    y₀ = M b, stopped at ‖M (b − A y)‖ ≤ ``rtol`` ‖M b‖ or after ``maxiter`` GMRES iterations
    (no restart). Raises nothing: the caller decides what an unconverged solve means."""
    mb = precondition(b)
    ref = _norm(mb)
    if not np.isfinite(ref) or ref == 0.0:
        return KrylovResult(mb, 0, 0.0 if ref == 0.0 else np.inf, ref == 0.0)
    r0 = mb - precondition(product(mb))
    rel = _norm(r0) / ref
    if not np.isfinite(rel):
        return KrylovResult(mb, 1, np.inf, False)
    if rel <= rtol:
        return KrylovResult(mb, 1, rel, True)
    n = b.size
    operator = spl.LinearOperator((n, n), matvec=lambda v: precondition(product(v)), dtype=float)
    last = {"products": 1, "norm": rel}

    def record(pr_norm):
        last["products"] += 1
        last["norm"] = float(pr_norm)

    # the correction e of y = M b + e solves M A e = r0: GMRES from zero on it, to rtol·‖M b‖
    # (its own estimate of the preconditioned residual, no further product to check it)
    e, _ = spl.gmres(
        operator, r0, rtol=rtol / rel, atol=0.0, restart=maxiter, maxiter=1, callback=record, callback_type="pr_norm"
    )
    rel_out = last["norm"] * rel
    y = mb + e
    ok = bool(np.all(np.isfinite(y)) and rel_out <= rtol)
    return KrylovResult(y, last["products"], rel_out, ok)
