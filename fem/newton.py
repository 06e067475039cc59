"""One Newton–Raphson solve at fixed pressure, full or modified (factor reuse with refresh).

Used by the load stepper :func:`fem.load_path.solve_load_path` (``docs/fem.md``, "Load path",
for the scaling D, the convergence test and the cost model). Generic over a *system* with
``residual_and_tangent(x, dp_pa, load)``, ``residual_free(x, dp_pa, load)``, ``dof_scale()``,
``reference_force_norm(dp_pa)`` and ``free_dofs`` (:class:`fem.forms.MembraneSystem`), and
optionally ``step_limit(x, dx_free)``: the fraction in (0, 1] of a correction to take
(:meth:`fem.contact.ContactSystem.step_limit`; without it every correction is taken whole).

References
----------
.. [1] M. A. Crisfield, *Non-linear Finite Element Analysis of Solids and Structures*, vol. 1,
   Wiley 1991, §9.3 (modified Newton).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from fem.forms import check_load
from fem.krylov import solve_preconditioned
from fem.linsolve import LinearSolver, make_solver
from pneumact_common.checks import check_integer, check_open_unit_interval, check_positive

logger = logging.getLogger(__name__)

__all__ = ["NewtonOptions", "NewtonResult", "newton_solve"]


@dataclass
class NewtonResult:
    """Outcome of one Newton solve at fixed pressure.

    Attributes
    ----------
    x : full DOF vector of the last iterate.
    converged : whether ‖D r‖ ≤ rtol ‖D f_ref‖ was reached.
    iterations : Newton iterations (linear solves) performed.
    residual_norms : scaled residual norm ‖D r‖ before each iteration and after the last one.
    reference_norm : ‖D f_ref‖, the norm scale of the tolerance.
    reason : ``"converged"``, ``"max iterations"``, ``"diverged"`` or ``"non-finite"``.
    seconds_assembly, seconds_solve : wall time spent in assembly and in factor + solve.
    factorizations : number of tangent factorisations.
    inertia : (positive, negative) eigenvalue counts of the last tangent factorised in this
        solve, when the solver provides them (PARDISO, symmetric), else ``None``.
    krylov_corrections, krylov_products : corrections solved by GMRES with the factor held
        (instead of a refresh), and their products with the tangent (:mod:`fem.krylov`).
    tangent : the scaled tangent D K D of the last GMRES correction (``None`` if none): the
        factor held is not that of a nearby state, and the caller's path derivative solves
        with this operator (:meth:`fem.load_path_state._PathStepper.derivative`).
    """

    x: np.ndarray
    converged: bool
    iterations: int
    residual_norms: list[float]
    reference_norm: float
    reason: str
    seconds_assembly: float = 0.0
    seconds_solve: float = 0.0
    factorizations: int = 0
    inertia: tuple[int, int] | None = None
    krylov_corrections: int = 0
    krylov_products: int = 0
    tangent: object | None = None


_QUIET = {"invalid": "ignore", "divide": "ignore", "over": "ignore"}

#: Relative (preconditioned) residual of a GMRES Newton correction (:func:`newton_solve`): the
#: forcing term of the inexact Newton method (Dembo, Eisenstat & Steihaug 1982); each correction
#: then contracts the residual by about this factor or better, far below ``reuse_contraction``.
KRYLOV_RTOL = 1e-3


@dataclass(frozen=True)
class NewtonOptions:
    """Options of one Newton solve (:func:`newton_solve`).

    Attributes
    ----------
    rtol
        Relative tolerance on the scaled residual: converged when ‖D r‖ ≤ rtol ‖D f_ref‖
        (``docs/fem.md``, "Load path"). A number in (0, 1).
    max_iterations
        Maximum number of corrections (an integer ≥ 1).
    divergence_factor
        The solve is abandoned when ‖D r‖ exceeds this factor times its initial value (> 1).
    reuse_factorization
        ``False``: full Newton (tangent assembled and factorised every iteration; quadratic
        convergence). ``True``: *modified* Newton with refresh — a correction uses the factor
        already held by the solver (from an earlier iterate or load step) as long as each such
        correction reduces the residual by at least the factor ``reuse_contraction``; otherwise
        the tangent is re-assembled and re-factorised at the current iterate. The converged
        state satisfies the same tolerance; only the cost differs (a residual evaluation and a
        back-substitution instead of a tangent assembly and a factorisation).
    reuse_contraction
        Contraction per correction required to keep a stale factor, in (0, 1).
    max_factorizations
        With ``reuse_factorization``: give up (``"diverged"``) instead of a further refresh
        after this many factorisations (the load stepper then cuts the increment); ≥ 1.
    krylov_maxiter
        With ``reuse_factorization``: where the factor held would be refreshed, the tangent at
        the iterate is assembled but not factorised, and the correction is solved by GMRES
        preconditioned with the factor held (:func:`fem.krylov.solve_preconditioned`, to the
        relative residual ``krylov_rtol``, at most ``krylov_maxiter`` iterations); the rest of
        the solve then makes full (inexact) Newton corrections the same way. Only when GMRES
        does not converge is the tangent factorised. 0 (default): refresh by factorising.
        ``None``: chosen by the load path by the size of the system
        (:func:`fem.load_path.solve_load_path`); :func:`newton_solve` alone takes it as 0.
    krylov_rtol
        Relative (preconditioned) residual of a GMRES correction, in (0, 1).
    krylov_first
        With ``krylov_maxiter`` > 0 and a factor held on entry: the first correction is a GMRES
        correction on the tangent at the start (preconditioned with the factor held) instead of a
        modified-Newton correction with the factor alone. For a contact step that first
        correction is undone in every step, since the factor held knows nothing of the points
        about to touch (``docs/fem.md``, "Contact").
    """

    rtol: float = 1e-6
    max_iterations: int = 12
    divergence_factor: float = 1e3
    reuse_factorization: bool = False
    reuse_contraction: float = 0.3
    max_factorizations: int = 4
    krylov_maxiter: int | None = 0
    krylov_rtol: float = KRYLOV_RTOL
    krylov_first: bool = False

    def __post_init__(self) -> None:
        check_open_unit_interval("rtol", self.rtol)
        check_integer("max_iterations", self.max_iterations, 1)
        check_positive("divergence_factor", self.divergence_factor)
        if not self.divergence_factor > 1:
            raise ValueError(
                f"`divergence_factor` = {self.divergence_factor!r} is outside the allowed range: a finite number > 1"
            )
        if not isinstance(self.reuse_factorization, bool):
            raise ValueError(f"`reuse_factorization` = {self.reuse_factorization!r} must be True or False")
        check_open_unit_interval("reuse_contraction", self.reuse_contraction)
        check_integer("max_factorizations", self.max_factorizations, 1)
        if self.krylov_maxiter is not None:
            check_integer("krylov_maxiter", self.krylov_maxiter, 0)
        check_open_unit_interval("krylov_rtol", self.krylov_rtol)
        if not isinstance(self.krylov_first, bool):
            raise ValueError(f"`krylov_first` = {self.krylov_first!r} must be True or False")


def _norm(v: np.ndarray) -> float:
    """Euclidean norm without BLAS: numpy's OpenBLAS threads its dot product at this size, and
    on a busy machine each call then waits for a core."""
    return float(np.sqrt(np.einsum("i,i->", v, v)))


class _ScaledFactor:
    """Factorise the scaled tangent D K D (the CSR data scaled in place: same pattern every time)."""

    def __init__(self, d: np.ndarray) -> None:
        self.d = d
        self._scale: np.ndarray | None = None

    def scale(self, K):
        """D K D, in place (``K`` is a freshly assembled CSR matrix of the fixed pattern)."""
        if self._scale is None or self._scale.size != K.data.size:
            rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
            self._scale = self.d[rows] * self.d[K.indices]
        K.data *= self._scale
        return K

    def factorize(self, solver: LinearSolver, K, *, already_scaled: bool = False) -> tuple[int, int] | None:
        solver.factorize(K if already_scaled else self.scale(K))
        return getattr(solver, "inertia", None)


def _accepts(norm: float, norms: list[float], it: int, stalled: bool, rtol: float, ref: float) -> bool:
    """Convergence test: ‖D r‖ ≤ rtol ‖D f_ref‖, or a residual at its round-off floor.

    The second test accepts a residual within min(1e3 rtol, 1e-5) of the load once corrections no
    longer change the state (``stalled``) or the residual no longer falls (the assembly of large,
    cancelling element forces has a floor; it rises near a limit point).
    """
    floor_tol = min(1e3 * rtol, 1e-5) * ref
    at_floor = it >= 3 and norm > 0.5 * norms[-3] and norm <= floor_tol
    return norm <= rtol * ref or ((stalled or at_floor) and norm <= floor_tol)


def _diverging(norm: float, norms: list[float], it: int, divergence_factor: float, shortened: bool = False) -> bool:
    """Residual far above its start, or two successive increases (no quadratic convergence to
    come) unless one of the two followed a shortened correction (the system limited it: the
    residual of a step into contact may rise while the contact set settles)."""
    if it > 0 and norm > divergence_factor * norms[0]:
        return True
    return it >= 3 and not shortened and norms[-1] > norms[-2] > norms[-3]


def newton_solve(
    system,
    x0: np.ndarray,
    dp_pa: float,
    options: NewtonOptions | None = None,
    *,
    load: str = "follower",
    solver: LinearSolver | None = None,
    solver_has_factor: bool = False,
    scaled: "_ScaledFactor | None" = None,
) -> NewtonResult:
    """Newton–Raphson for r(x) = f_int(x) − f_ext(x, Δp) = 0 at fixed ``dp_pa`` (Pa).

    Parameters
    ----------
    system
        :class:`fem.forms.MembraneSystem` (or the same interface).
    x0
        Full DOF vector of the initial guess (the predictor).
    dp_pa
        Pressure in Pa.
    load
        ``"follower"`` (default) or ``"dead"``.
    solver
        A :class:`fem.linsolve.LinearSolver`; default ``make_solver("auto")``.
    options
        :class:`NewtonOptions` (tolerance, iteration limit, factor reuse, GMRES); default
        ``NewtonOptions()``.
    solver_has_factor
        Whether ``solver`` holds a usable factor on entry (only with ``reuse_factorization``).
    scaled
        The caller's :class:`_ScaledFactor` for this system (the load stepper reuses one across
        steps: the scaling of the CSR data is computed once).

    Returns
    -------
    NewtonResult
        Not raising: the caller (the load stepper) decides what a failure means.
    """
    check_load(load)
    options = NewtonOptions() if options is None else options
    rtol, max_iterations, divergence_factor = options.rtol, options.max_iterations, options.divergence_factor
    reuse_factorization, reuse_contraction = options.reuse_factorization, options.reuse_contraction
    max_factorizations, krylov_rtol = options.max_factorizations, options.krylov_rtol
    krylov_maxiter = options.krylov_maxiter or 0
    solver = make_solver("auto") if solver is None else solver
    d = system.dof_scale()
    ref = system.reference_force_norm(dp_pa)
    scaled = _ScaledFactor(d) if scaled is None else scaled
    x = np.array(x0, dtype=float, copy=True)
    norms: list[float] = []
    seconds = {"assembly": 0.0, "solve": 0.0}
    reason = "max iterations"
    stalled = False
    use_stale = bool(reuse_factorization and solver_has_factor)  # correct with the factor held
    factorizations = 0
    inertia = None
    last_stale = False
    x_prev = x
    krylov = {"mode": False, "corrections": 0, "products": 0, "tangent": None}
    if options.krylov_first and use_stale and krylov_maxiter:
        krylov["mode"] = True  # the first correction by GMRES on the tangent at x0
    refreshes = 0  # factorisations, and GMRES corrections that did not contract (Newton is not converging)
    last_krylov = False
    step_limit = getattr(system, "step_limit", None)
    shortened = [False, False]  # whether the last two corrections were shortened by step_limit

    def assemble(state: np.ndarray, with_tangent: bool):
        t0 = time.perf_counter()
        with np.errstate(**_QUIET):
            out = (
                system.residual_and_tangent(state, dp_pa, load)
                if with_tangent
                else (system.residual_free(state, dp_pa, load), None)
            )
        seconds["assembly"] += time.perf_counter() - t0
        return out

    def krylov_correction(K, b):
        """GMRES on the scaled K with the factor held, or ``None`` (K is then scaled: factorise
        it with ``already_scaled``)."""
        A = scaled.scale(K)
        out = solve_preconditioned(A.dot, solver.solve, b, rtol=krylov_rtol, maxiter=krylov_maxiter)
        krylov["products"] += out.products
        if not out.converged:
            krylov["mode"] = False
            return None
        krylov.update(mode=True, tangent=A, corrections=krylov["corrections"] + 1)
        return out.y

    def result(converged: bool, why: str) -> NewtonResult:
        return NewtonResult(
            x,
            converged,
            len(norms) - 1,
            norms,
            ref,
            why,
            seconds["assembly"],
            seconds["solve"],
            factorizations,
            inertia,
            krylov["corrections"],
            krylov["products"],
            krylov["tangent"],
        )

    for it in range(max_iterations + 1):
        r, K = assemble(x, not (reuse_factorization and use_stale) or krylov["mode"])
        norm = _norm(d * r)
        norms.append(norm)
        refresh = False  # this correction replaces the factor held (or, with GMRES, corrects without it)
        if last_stale and not (np.isfinite(norm) and norm <= norms[-2]):
            # a correction with a factor from another state made things worse: undo it and
            # refresh the tangent at the previous iterate instead of declaring divergence
            if refreshes >= max_factorizations and not krylov_maxiter:
                reason = "diverged"
                break
            x, norms[-1] = x_prev, norms[-2]
            r, K = assemble(x, True)
            norm, use_stale, refresh = norms[-1], False, True
        elif not np.isfinite(norm):
            reason = "non-finite"
            break
        elif _accepts(norm, norms, it, stalled, rtol, ref):
            return result(True, "converged")
        elif _diverging(norm, norms, it, divergence_factor, any(shortened)):
            reason = "diverged"
            break
        elif last_krylov and norm > reuse_contraction * norms[-2]:
            # a Newton correction (GMRES) that did not contract: as costly a sign as a refresh
            refreshes += 1
            if refreshes >= max_factorizations:
                reason = "diverged"
                break
        if it == max_iterations:
            break
        if reuse_factorization and use_stale and not krylov["mode"] and it > 0 and norm > reuse_contraction * norms[-2]:
            # the stale factor contracts too slowly: refresh the tangent at this iterate
            if refreshes >= max_factorizations and not krylov_maxiter:
                reason = "diverged"  # fresh tangents did not help either: cut the step instead
                break
            r, K = assemble(x, True)
            use_stale, refresh = False, True
        t0 = time.perf_counter()
        try:
            y = None
            is_scaled = False
            if K is not None and krylov_maxiter and (refresh or krylov["mode"]):
                y = krylov_correction(K, -(d * r))
                is_scaled = True
                use_stale = use_stale or y is not None
            if y is None:
                if K is not None:
                    if is_scaled and refreshes >= max_factorizations:
                        reason = "diverged"  # GMRES failed and the factorisations are spent: cut the step
                        seconds["solve"] += time.perf_counter() - t0
                        break
                    inertia = scaled.factorize(solver, K, already_scaled=is_scaled)
                    factorizations += 1
                    refreshes += 1
                    krylov["tangent"] = None  # the factor is now of this state: derivatives use it
                    use_stale = reuse_factorization  # keep this factor for the next corrections
                y = solver.solve(-(d * r))
        except Exception as exc:  # a singular or failed factorisation is a failed step, not a crash
            logger.debug("linear solve failed at ΔP = %g Pa: %s", dp_pa, exc)
            reason = "singular tangent"
            seconds["solve"] += time.perf_counter() - t0
            break
        seconds["solve"] += time.perf_counter() - t0
        if not np.all(np.isfinite(y)):
            reason = "non-finite"
            break
        last_stale = K is None  # this correction used a factor computed at another state
        last_krylov = K is not None and krylov["mode"]
        x_prev = x.copy()
        dx = d * y
        alpha = 1.0 if step_limit is None else step_limit(x, dx)
        shortened = [shortened[1], alpha < 1.0]
        x[system.free_dofs] += dx if alpha >= 1.0 else alpha * dx
        stalled = _norm(y) <= 1e-10 * (1.0 + _norm(x[system.free_dofs] / d))
    return result(False, reason)
