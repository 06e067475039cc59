"""Pressure-controlled load path: load stepping with cutbacks, adaptive steps with dense output,
and limit-point detection.

:func:`solve_load_path` follows a *system* with the interface of
:class:`fem.forms.MembraneSystem` (``residual_and_tangent(x, dp_pa, load)``, ``residual_free``,
``dof_scale()``, ``reference_force_norm(dp_pa)``, ``free_dofs``, ``swept_volume_quarter``,
optionally ``load_derivative_free(x, dp_pa, load)`` = ∂r/∂Δp for the tangent predictor and dense
output) through ascending target pressures, each step a :func:`fem.newton.newton_solve`, by a
:class:`LoadPathOptions`, and returns a :class:`LoadPath`. A step that fails at the smallest
increment away from a limit point raises :class:`LoadStepDidNotConverge`. Extra terms (contact,
liquid load) enter through the system's assembly, not through the solver.

``docs/fem.md`` ("fem.load_path") has the scaling, the predictors, the refresh rule, the
limit-point test and the cost model, with their references (Crisfield 1991, ch. 9; Bergan et
al. 1978).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from fem.dense import dense_error_estimate, hermite, next_increment
from fem.forms import check_load
from fem.linsolve import LinearSolver, make_solver
from fem.load_path_state import (
    KRYLOV_MAXITER,
    ConvergedStep,
    LoadPath,
    LoadStepDidNotConverge,
    TablePoint,
    _n_u,
    _PathStepper,
    extrapolated_limit_pressure,
    fold_pressure,
    volume_rate,
)
from fem.newton import NewtonOptions
from pneumact_common.checks import check_integer, is_number, is_positive

logger = logging.getLogger(__name__)

__all__ = [
    "KRYLOV_MIN_FREE_DOFS",
    "LoadPathOptions",
    "ConvergedStep",
    "TablePoint",
    "LoadPath",
    "LoadStepDidNotConverge",
    "solve_load_path",
    "step_newton_options",
    "extrapolated_limit_pressure",
    "fold_pressure",
    "volume_rate",
]


#: Systems from this many free DOFs refresh by GMRES (``krylov_maxiter`` ``None`` of
#: :class:`LoadPathOptions`): a GMRES correction costs a tangent assembly and a few
#: back-substitutions, a refresh a factorisation, and the factorisation grows faster with the
#: size (``docs/fem.md``, "fem.load_path").
KRYLOV_MIN_FREE_DOFS = 20_000


def _path_newton() -> NewtonOptions:
    return NewtonOptions(reuse_factorization=True, krylov_maxiter=None)


@dataclass(frozen=True)
class LoadPathOptions:
    """Options of a pressure-controlled load path (:func:`solve_load_path`).

    Attributes
    ----------
    newton
        :class:`fem.newton.NewtonOptions` of every step. Default: modified Newton with refresh
        across iterations and load steps (``reuse_factorization=True``) and ``krylov_maxiter``
        ``None``: :data:`fem.load_path_state.KRYLOV_MAXITER` GMRES iterations instead of a refresh for a system of at
        least :data:`KRYLOV_MIN_FREE_DOFS` free DOFs, else 0 (always 0 without
        ``reuse_factorization``).
    predictor_order
        0 (previous state), 1 or 2: with 0 the previous state is the guess; otherwise, with
        adaptive steps, the Hermite/tangent predictor, with fixed steps the Lagrange
        extrapolation of this order.
    max_cutbacks
        How many times an increment may be halved (an integer ≥ 0); the minimum increment is
        the target spacing / 2**max_cutbacks.
    limit_stiffness_ratio
        Threshold of the current-stiffness parameter S for declaring a limit point, in (0, 1].
    limit_cutbacks
        Near a limit point (S < ``limit_stiffness_ratio``) at most this many halvings are
        tried (an integer ≥ 0; the limit pressure is then resolved to spacing / 2**limit_cutbacks).
    max_step_pa
        ``None``: every target is a converged step. A value above the target spacing (Pa, > 0):
        adaptive steps up to this size, the targets in between tabulated by the cubic Hermite
        dense output.
    dense_tol
        Tolerance (> 0) of the dense-output error estimate (largest displacement-component error
        relative to the largest displacement; :func:`fem.dense.dense_error_estimate`) while the
        path is stiff; × ``TURNING_TOL_FACTOR`` once S < ``TURNING_STIFFNESS_RATIO``
        (:mod:`fem.load_path_state`).
    snap_stiffness_ratio
        Adaptive steps only: once S falls below this ratio (≥ 0) each step ends on the first
        output target it would pass (:func:`_snap_to_target`), so the targets there are
        converged states, not interpolants. 0 never snaps.
    factor_each_step
        Adaptive steps with ``reuse_factorization`` only. ``True`` (default): the tangent is
        factorised at every step's predictor. ``False``: the factor is held across steps: a step
        starts with modified Newton corrections with it, refreshes by GMRES preconditioned with
        it (GMRES on: ``krylov_maxiter`` :data:`fem.load_path_state.KRYLOV_MAXITER` unless
        given), and the path derivative at the converged state is solved by GMRES with that
        state's tangent (to :data:`fem.load_path_state.DERIVATIVE_RTOL`); a factorisation only
        where GMRES fails, and a solver made by name factorises in single precision (it only
        corrects and preconditions). Fewer factorisations; the step control, fed exact
        derivatives, would take longer steps than the dense tolerance allows, so that tolerance
        is multiplied by :data:`fem.load_path_state.HELD_TOL_FACTOR` (``docs/fem.md``,
        "fem.load_path").
    """

    newton: NewtonOptions = field(default_factory=_path_newton)
    predictor_order: int = 2
    max_cutbacks: int = 6
    limit_stiffness_ratio: float = 0.3
    limit_cutbacks: int = 4
    max_step_pa: float | None = None
    dense_tol: float = 1e-4
    snap_stiffness_ratio: float = 0.5
    factor_each_step: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.factor_each_step, bool):
            raise ValueError(f"`factor_each_step` = {self.factor_each_step!r} must be True or False")
        if not isinstance(self.newton, NewtonOptions):
            raise ValueError(f"`newton` = {self.newton!r} must be a NewtonOptions")
        if isinstance(self.predictor_order, bool) or self.predictor_order not in (0, 1, 2):
            raise ValueError(f"`predictor_order` = {self.predictor_order!r} is outside the allowed values 0, 1, 2")
        check_integer("max_cutbacks", self.max_cutbacks, 0)
        if not (is_positive(self.limit_stiffness_ratio) and self.limit_stiffness_ratio <= 1):
            raise ValueError(
                f"`limit_stiffness_ratio` = {self.limit_stiffness_ratio!r} is outside the allowed range: "
                "a number in (0, 1]"
            )
        check_integer("limit_cutbacks", self.limit_cutbacks, 0)
        if self.max_step_pa is not None and not is_positive(self.max_step_pa):
            raise ValueError(
                f"`max_step_pa` = {self.max_step_pa!r} Pa is outside the allowed range: None or a finite number > 0"
            )
        if not is_positive(self.dense_tol):
            raise ValueError(f"`dense_tol` = {self.dense_tol!r} is outside the allowed range: a finite number > 0")
        if not (is_number(self.snap_stiffness_ratio) and self.snap_stiffness_ratio >= 0):
            raise ValueError(
                f"`snap_stiffness_ratio` = {self.snap_stiffness_ratio!r} is outside the allowed range: "
                "a finite number ≥ 0"
            )


def _extrapolate(steps: list[ConvergedStep], dp_pa: float, order: int) -> np.ndarray:
    """Lagrange extrapolation of the state to ``dp_pa`` through the last ``order + 1`` steps."""
    pts = steps[-(order + 1) :]
    ps = [s.dp_pa for s in pts]
    x = np.zeros_like(pts[-1].x)
    for i, si in enumerate(pts):
        w = 1.0
        for j, pj in enumerate(ps):
            if j != i:
                w *= (dp_pa - pj) / (ps[i] - pj)
        x += w * si.x
    return x


def _predict(steps: list[ConvergedStep], dp_pa: float, order: int) -> tuple[np.ndarray, bool]:
    """Predictor of the state at ``dp_pa`` and whether it is the cubic Hermite extrapolation.

    Cubic Hermite through the last two converged states and their derivatives when both are
    known, else the tangent (Euler) step from the last state when its derivative is known, else
    the Lagrange extrapolation of order ``order`` (at most the number of steps − 1).
    """
    last = steps[-1]
    if len(steps) >= 2 and last.dxdp is not None and steps[-2].dxdp is not None and order > 0:
        prev = steps[-2]
        return hermite(prev.dp_pa, prev.x, prev.dxdp, last.dp_pa, last.x, last.dxdp, dp_pa), True
    if last.dxdp is not None and order > 0:
        return last.x + (dp_pa - last.dp_pa) * last.dxdp, False
    return _extrapolate(steps, dp_pa, min(order, len(steps) - 1)), False


def _cut_increment(
    step: float, spacing: float, max_cutbacks: int, limit_cutbacks: int, near_limit: bool
) -> float | None:
    """Half the increment, or ``None`` below the floor spacing / 2**max_cutbacks (near a limit
    point, spacing / 2**min(max_cutbacks, limit_cutbacks): the maximum cannot be passed anyway)."""
    floor = spacing / 2 ** (min(max_cutbacks, limit_cutbacks) if near_limit else max_cutbacks)
    return step / 2 if step / 2 >= floor * (1 - 1e-12) else None


def step_newton_options(newton: NewtonOptions, n_free: int, *, hold: bool = False) -> NewtonOptions:
    """The Newton options a load step solves with: ``krylov_maxiter`` ``None`` (or 0 with the
    factor held across steps) resolved by the system's size, :data:`KRYLOV_MAXITER` GMRES
    iterations from :data:`KRYLOV_MIN_FREE_DOFS` free DOFs, and no GMRES without factor reuse."""
    krylov_maxiter = newton.krylov_maxiter
    if krylov_maxiter is None or (hold and krylov_maxiter == 0):
        krylov_maxiter = KRYLOV_MAXITER if n_free >= KRYLOV_MIN_FREE_DOFS or hold else 0
    return dataclasses.replace(newton, krylov_maxiter=int(krylov_maxiter) if newton.reuse_factorization else 0)


def solve_load_path(
    system,
    dp_targets_pa: Sequence[float],
    options: LoadPathOptions | None = None,
    *,
    load: str = "follower",
    x0: np.ndarray | None = None,
    solver: LinearSolver | str = "auto",
    on_step: Callable[[ConvergedStep], None] | None = None,
    on_point: Callable[[TablePoint], None] | None = None,
) -> LoadPath:
    """Follow the pressure-controlled path through the ascending ``dp_targets_pa``.

    Parameters
    ----------
    system
        :class:`fem.forms.MembraneSystem`.
    dp_targets_pa
        Ascending pressures (Pa) at which states are wanted; the first may be 0. Every target
        is reached unless the path stops at a limit point.
    options
        :class:`LoadPathOptions` (Newton options, predictor, cutbacks, adaptive steps and dense
        output, limit-point thresholds); default ``LoadPathOptions()``.
    load
        ``"follower"`` or ``"dead"``.
    x0
        Converged state at ``dp_targets_pa[0]`` if known (default: solve from zero).
    solver
        Solver name for :func:`fem.linsolve.make_solver` or a solver instance.
    on_step
        Called with each :class:`ConvergedStep` as soon as it converges (a progress report reads
        its ``dp_pa``).
    on_point
        Called with each :class:`TablePoint` as soon as it is known (stream to disk here).

    Returns
    -------
    LoadPath
        All converged steps and the table of states at the targets (with fixed steps, every
        converged step, including intermediate cutback steps).

    Raises
    ------
    LoadStepDidNotConverge
        When a step fails at the minimum increment and no limit point is indicated. The
        exception carries the path so far.
    ValueError
        For non-ascending targets or a bad ``load``.
    """
    check_load(load)
    options = LoadPathOptions() if options is None else options
    targets = np.asarray(dp_targets_pa, dtype=float)
    if targets.ndim != 1 or targets.size < 1 or np.any(np.diff(targets) <= 0):
        raise ValueError("`dp_targets_pa` must be a non-empty, strictly ascending 1-D sequence of pressures")
    newton = options.newton
    n_free = int(getattr(system, "n_free", 0))
    spacing = float(np.min(np.diff(targets))) if targets.size > 1 else 0.0
    max_step_pa = options.max_step_pa
    dense = max_step_pa is not None and targets.size > 1 and max_step_pa > spacing * (1 + 1e-12)
    hold = not options.factor_each_step and dense and newton.reuse_factorization
    newton = step_newton_options(newton, n_free, hold=hold)
    if isinstance(solver, str):
        lin = make_solver(solver, precision="single" if hold else "double")
    else:
        lin = solver
    run = _PathStepper(system, load, lin, newton, options, on_step, on_point, hold_factor=hold)

    t0 = time.perf_counter()
    start = system.zero_state() if x0 is None else np.asarray(x0, dtype=float)
    res = run.newton(start, float(targets[0]))
    if not res.converged:
        raise LoadStepDidNotConverge(targets[0], 0.0, start, res.residual_norms, run.path, res.reason)
    first = run.accept(float(targets[0]), res, time.perf_counter() - t0, refresh=True if dense else None)
    run.emit(first.dp_pa, first.x, False, first)
    if targets.size > 1:
        if dense:
            _dense_steps(run, targets, spacing, float(max_step_pa), options)
        else:
            _fixed_steps(run, targets, options)
    if not run.path.stop_reason:
        run.path.stop_reason = "reached dp_max"
    return run.path


def _fixed_steps(run: _PathStepper, targets: np.ndarray, options: LoadPathOptions) -> None:
    """Every target a converged step; cutbacks insert intermediate steps (all tabulated). The
    predictor is the Lagrange extrapolation (no derivative solve): with small steps and a factor
    from an earlier step, a derivative from that factor predicts worse (``docs/fem.md``)."""
    order, max_cutbacks, limit_cutbacks = options.predictor_order, options.max_cutbacks, options.limit_cutbacks
    for i in range(1, targets.size):
        target = float(targets[i])
        spacing = target - float(targets[i - 1])
        step = spacing
        while run.path.steps[-1].dp_pa < target:
            last = run.path.steps[-1]
            dp = min(last.dp_pa + step, target)
            if target - dp < 1e-9 * spacing:
                dp = target
            guess = _extrapolate(run.path.steps, dp, min(order, len(run.path.steps) - 1))
            t0 = time.perf_counter()
            res = run.newton(guess, dp)
            if not res.converged:
                run.path.wasted_factorizations += res.factorizations
            if res.converged:
                new = run.accept(dp, res, time.perf_counter() - t0, refresh=None)
                run.emit(dp, new.x, False, new)
                if run.limit_point(new):
                    return
                step = min(2 * step, spacing)  # grow back after a cutback
                continue
            smaller = _cut_increment(step, spacing, max_cutbacks, limit_cutbacks, run.near_limit())
            if smaller is not None:
                step = smaller
                run.path.cutbacks += 1
                logger.debug("ΔP = %g Pa failed (%s); cutting the increment to %g Pa", dp, res.reason, step)
                continue
            run.give_up(dp, res)
            return


def _dense_steps(
    run: _PathStepper, targets: np.ndarray, spacing: float, max_step: float, options: LoadPathOptions
) -> None:
    """Adaptive steps up to ``max_step`` with the tangent refreshed at every converged state; the
    targets in between are tabulated by the cubic Hermite dense output (module notes).

    Near a limit point (S < ``limit_stiffness_ratio``) the pressure of the lowest failed attempt
    bounds the path: the next step goes at most half way to it, and the path ends when that is
    less than the limit resolution (the output spacing / 2**limit_cutbacks; the output spacing is
    the largest target interval, so that the quartered first interval does not refine it).
    """
    tol, order = options.dense_tol, options.predictor_order
    max_cutbacks, limit_cutbacks = options.max_cutbacks, options.limit_cutbacks
    end = float(targets[-1])
    eps = 1e-9 * spacing
    step = spacing
    next_target = 1
    output_spacing = float(np.max(np.diff(targets)))
    limit_floor = output_spacing / 2 ** min(max_cutbacks, limit_cutbacks)
    p_fail = np.inf  # lowest pressure that failed near the limit point
    while run.path.steps[-1].dp_pa < end - eps:
        last = run.path.steps[-1]
        if run.near_limit() and np.isfinite(p_fail):
            step = min(step, 0.5 * (p_fail - last.dp_pa))
            if step < limit_floor * (1 - 1e-12):
                run.path.stop_reason, run.path.limit_pressure_pa = "limit point", last.dp_pa
                logger.info(
                    "limit point at ΔP = %g Pa: ΔP = %g Pa failed, the limit resolution is %g Pa "
                    "(stiffness ratio %.3g; fold estimate %s Pa)",
                    last.dp_pa,
                    p_fail,
                    limit_floor,
                    run.path.stiffness_ratio[-1],
                    run.fold_estimate(),
                )
                _tabulate_end(run)
                return
        dp = min(last.dp_pa + step, end)
        if end - dp < eps:
            dp = end
        if run.snapping():
            dp = _snap_to_target(targets, last.dp_pa, dp, eps)
        h = dp - last.dp_pa
        guess, is_hermite = _predict(run.path.steps, dp, order) if order else (last.x, False)
        t0 = time.perf_counter()
        # the tangent at the predictor (a full-Newton first correction), unless the factor is held
        # across steps; two refreshes at most: a step that needs more is cheaper cut (docs/fem.md)
        res = run.newton(guess, dp, fresh=not run.hold_factor, max_factorizations=2)
        if not res.converged:
            run.path.wasted_factorizations += res.factorizations
            near = run.near_limit()
            if near:
                p_fail = min(p_fail, dp)
            smaller = _cut_increment(step, limit_floor if near else spacing, max_cutbacks, limit_cutbacks, near)
            if smaller is not None:
                step = smaller
                run.path.cutbacks += 1
                logger.debug("ΔP = %g Pa failed (%s); cutting the increment to %g Pa", dp, res.reason, step)
                continue
            run.give_up(dp, res)
            if run.path.stop_reason:
                _tabulate_end(run)
            return
        floor = limit_floor if run.near_limit() else spacing / 2**max_cutbacks
        error = None
        if is_hermite:
            h_prev = last.dp_pa - run.path.steps[-2].dp_pa
            error = dense_error_estimate(guess[: _n_u(run.system, guess)], res.x[: _n_u(run.system, guess)], h_prev, h)
            tol_here = run.dense_tolerance(tol)
            if error > 4 * tol_here and h / 2 >= floor * (1 - 1e-12) and not run.near_limit():
                # (near a limit point the path is singular in Δp: shrink the next step instead)
                run.path.rejected += 1
                run.path.wasted_factorizations += res.factorizations
                step = max(next_increment(h, error, tol_here), floor)  # too coarse for the table: redo smaller
                logger.debug("ΔP = %g Pa: dense-output error %.2g > %.2g; step %g Pa", dp, error, tol, step)
                continue
        new = run.accept(dp, res, time.perf_counter() - t0, refresh=False)
        next_target = run.emit_interval(targets, next_target, eps)
        if run.limit_point(new):
            _tabulate_end(run)
            return
        # after the first (Euler-predicted) step the same increment again, so that the next one
        # has a Hermite predictor and an error estimate
        grown = next_increment(h, error, run.dense_tolerance(tol)) if error is not None else h
        if res.iterations > max(4, run.newton_options.max_iterations // 2):
            grown = min(grown, h)  # a hard step: do not grow
        step = min(max(grown, floor), max_step)


def _snap_to_target(targets: np.ndarray, p_last: float, dp: float, eps: float) -> float:
    """The end of a step from ``p_last`` towards ``dp`` that lands on the output targets: the first
    target in (p_last, dp] if there is one; else, when the next target lies less than half a step
    beyond ``dp``, the midpoint to it (so that the next step reaches it without a sliver step);
    else ``dp``. Near a limit point the Hermite interpolant of the turning path is not within the
    dense tolerance (``docs/fem.md``)."""
    ahead = targets[targets > p_last + eps]
    if not ahead.size:
        return dp
    first = float(ahead[0])
    if first <= dp + eps:
        return first
    if first < dp + 0.5 * (dp - p_last):
        return p_last + 0.5 * (first - p_last)
    return dp


def _tabulate_end(run: _PathStepper) -> None:
    """At a limit point, the last converged state ends the table (if not already a target)."""
    last = run.path.steps[-1]
    if not run.path.table or run.path.table[-1].dp_pa < last.dp_pa:
        run.emit(last.dp_pa, last.x, False, last)
