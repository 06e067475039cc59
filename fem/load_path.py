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

from fem.dense import dense_error_estimate, hermite, hermite_derivative, next_increment
from fem.forms import check_load
from fem.krylov import solve_preconditioned
from fem.linsolve import LinearSolver, make_solver
from fem.newton import _QUIET, NewtonOptions, NewtonResult, _check_count, _ScaledFactor, newton_solve
from pneumact_common.checks import is_number, is_positive

logger = logging.getLogger(__name__)

__all__ = [
    "LoadPathOptions",
    "ConvergedStep",
    "TablePoint",
    "LoadPath",
    "LoadStepDidNotConverge",
    "solve_load_path",
    "extrapolated_limit_pressure",
    "fold_pressure",
    "volume_rate",
]


@dataclass
class ConvergedStep:
    """One converged point of the load path (pressure in Pa, full DOF vector)."""

    dp_pa: float
    x: np.ndarray
    iterations: int
    residual_norm: float
    relative_residual: float
    seconds: float
    seconds_assembly: float
    seconds_solve: float
    factorizations: int = 0
    inertia: tuple[int, int] | None = None
    dxdp: np.ndarray | None = None  # path derivative dx/dΔp (full vector), when known


@dataclass
class TablePoint:
    """A state of the path at an output pressure: a converged step or a Hermite interpolant.

    ``step`` is the :class:`ConvergedStep` itself (``interpolated`` False) or the converged end of
    the interval the state was interpolated in.
    """

    dp_pa: float
    x: np.ndarray
    interpolated: bool
    step: ConvergedStep
    dxdp: np.ndarray | None = None  # path derivative (of the interpolant for an interpolated state)


@dataclass
class LoadPath:
    """Every converged step of a pressure-controlled path, and why it stopped.

    ``stop_reason`` is ``"reached dp_max"`` or ``"limit point"``; ``limit_pressure_pa`` is the
    last converged pressure when a limit point was detected (a lower bound of the true maximum
    within one minimum increment), else ``None``. ``table`` holds the states at the targets
    (converged or interpolated, ascending) and, at a limit point, the last converged state.
    """

    steps: list[ConvergedStep] = field(default_factory=list)
    table: list[TablePoint] = field(default_factory=list)
    stop_reason: str = ""
    limit_pressure_pa: float | None = None
    cutbacks: int = 0
    stiffness_ratio: list[float] = field(default_factory=list)
    rejected: int = 0  # converged adaptive steps redone smaller for the dense-output accuracy
    wasted_factorizations: int = 0  # factorisations of failed or rejected attempts
    krylov_corrections: int = 0  # Newton corrections solved by GMRES with the factor held, all attempts

    @property
    def dp_pa(self) -> np.ndarray:
        return np.array([s.dp_pa for s in self.steps])


class LoadStepDidNotConverge(RuntimeError):
    """A load step failed even at the minimum increment, away from a limit point.

    Attributes
    ----------
    dp_pa : the pressure (Pa) that did not converge.
    last_converged_dp_pa : the last converged pressure (Pa).
    u_last_converged : full DOF vector of the last converged state.
    residual_norms : scaled residual norms of the failed attempt.
    path : the :class:`LoadPath` of all converged steps so far.
    """

    def __init__(
        self,
        dp_pa: float,
        last_converged_dp_pa: float,
        u_last_converged: np.ndarray,
        residual_norms: Sequence[float],
        path: "LoadPath | None" = None,
        reason: str = "",
    ) -> None:
        self.dp_pa = float(dp_pa)
        self.last_converged_dp_pa = float(last_converged_dp_pa)
        self.u_last_converged = u_last_converged
        self.residual_norms = list(residual_norms)
        self.path = path
        norms = ", ".join(f"{r:.3g}" for r in self.residual_norms)
        super().__init__(
            f"ΔP = {self.dp_pa / 1e3:.6g} kPa did not converge (last converged "
            f"{self.last_converged_dp_pa / 1e3:.6g} kPa; |r| = [{norms}]{'; ' + reason if reason else ''})"
        )


#: Where the current-stiffness parameter S falls below this, the path turns towards a limit point
#: and the dense-output tolerance is multiplied by :data:`TURNING_TOL_FACTOR`. Measured at level 1
#: (default design, against a solve converged at every 5 kPa): one tolerance of 2e-5 everywhere,
#: 31 factorisations and a largest table error of 8.2e-5 in δmax; 1e-4 on the stiff path and
#: 2e-5 where it turns, 28 factorisations and 1.7e-4 (at 145 kPa); 1e-4 everywhere, a step from 130 to 157 kPa
#: across the turn and 1.7e-3 at 160 kPa; 2e-4 on the stiff path, 31 factorisations (failed steps
#: near the limit).
TURNING_STIFFNESS_RATIO = 0.9
TURNING_TOL_FACTOR = 0.2

#: GMRES iterations allowed for a Newton correction with the factor held (instead of a
#: refresh, :func:`fem.newton.newton_solve`), and the relative residual of the path
#: derivative solved the same way (:meth:`_PathStepper.derivative`).
KRYLOV_MAXITER = 12
DERIVATIVE_RTOL = 1e-4
#: Systems from this many free DOFs refresh by GMRES (``krylov_maxiter`` of
#: :func:`solve_load_path`): a GMRES correction costs a tangent assembly and a few
#: back-substitutions, a refresh a factorisation, and the factorisation grows faster with the
#: size. Measured (default design, adaptive steps, idle 2-core machine, back to back): level 1
#: (11 401 free DOFs; factorisation 105 ms, substitution 8 ms) 5.67-5.80 s with GMRES refreshes
#: against 5.4 s without (24 against 28 factorisations, but 6 more tangents and 35 more
#: substitutions); level 2 (37 810; 1.09 s and 35 ms) to 130 kPa 17 instead of 24
#: factorisations.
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
        ``None``: :data:`KRYLOV_MAXITER` GMRES iterations instead of a refresh for a system of at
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
        path is stiff; × :data:`TURNING_TOL_FACTOR` once S < :data:`TURNING_STIFFNESS_RATIO`.
    snap_stiffness_ratio
        Adaptive steps only: once S falls below this ratio (≥ 0) each step ends on the first
        output target it would pass (:func:`_snap_to_target`), so the targets there are
        converged states, not interpolants. 0 never snaps.
    """

    newton: NewtonOptions = field(default_factory=_path_newton)
    predictor_order: int = 2
    max_cutbacks: int = 6
    limit_stiffness_ratio: float = 0.3
    limit_cutbacks: int = 4
    max_step_pa: float | None = None
    dense_tol: float = 1e-4
    snap_stiffness_ratio: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.newton, NewtonOptions):
            raise ValueError(f"`newton` = {self.newton!r} must be a NewtonOptions")
        if isinstance(self.predictor_order, bool) or self.predictor_order not in (0, 1, 2):
            raise ValueError(f"`predictor_order` = {self.predictor_order!r} is outside the allowed values 0, 1, 2")
        _check_count("max_cutbacks", self.max_cutbacks, 0)
        if not (is_positive(self.limit_stiffness_ratio) and self.limit_stiffness_ratio <= 1):
            raise ValueError(
                f"`limit_stiffness_ratio` = {self.limit_stiffness_ratio!r} is outside the allowed range: "
                "a number in (0, 1]"
            )
        _check_count("limit_cutbacks", self.limit_cutbacks, 0)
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


def extrapolated_limit_pressure(dp_pa: Sequence[float], volume: Sequence[float], n: int = 4) -> float | None:
    """Estimate of the limit (maximum) pressure from the end of a p(V) path, Pa.

    The secant stiffnesses k = Δp/ΔV of the last ``n`` steps are fitted linearly in V; if k
    falls (by > 1 % over the fitted points), its zero V* is the limit point and p_lim ≈ p_last + k_last (V* −
    V_last)/2 (the area
    under the linear k). ``None`` if the stiffness is not falling.
    """
    p, v = np.asarray(dp_pa, dtype=float), np.asarray(volume, dtype=float)
    if p.size < n + 1:
        return None
    k = np.diff(p[-(n + 1) :]) / np.diff(v[-(n + 1) :])
    vm = 0.5 * (v[-(n + 1) :][1:] + v[-(n + 1) :][:-1])
    slope, intercept = np.polyfit(vm, k, 1)
    if not slope * (vm[-1] - vm[0]) < -0.01 * abs(k[-1]) or k[-1] <= 0:
        return None  # the stiffness is not falling measurably
    v_star = -intercept / slope
    return float(p[-1] + 0.5 * k[-1] * max(v_star - v[-1], 0.0))


def volume_rate(system, x: np.ndarray, dxdp: np.ndarray) -> float:
    """dV/dΔp of the meshed part at the state ``x`` along its path derivative ``dxdp``: the central
    difference of the cubic V(x) (``system.swept_volume_quarter``), exact to round-off."""
    n_u = _n_u(system, x)
    eps = 1e-4 * float(np.max(np.abs(x[:n_u])) or 1.0) / float(np.max(np.abs(dxdp[:n_u])) or 1.0)
    vol = system.swept_volume_quarter
    return (vol(x + eps * dxdp) - vol(x - eps * dxdp)) / (2 * eps)


def fold_pressure(p0: float, rate0: float, p1: float, rate1: float) -> float | None:
    """Limit (fold) pressure extrapolated from two path rates dV/dΔp, Pa, or ``None``.

    Near a quadratic turning point of the pressure–volume path, p ≈ p* − a (V − V*)², so
    g = (dV/dΔp)⁻² = 4a (p* − p) falls linearly to zero at p* (Crisfield 1991, §9.4): the secant
    of g through (p₀, g₀) and (p₁, g₁) meets zero at p* = p₁ + g₁ (p₁ − p₀)/(g₀ − g₁).
    ``None`` unless p₁ > p₀, both rates are positive and g falls.
    """
    if not (rate0 > 0 and rate1 > 0 and p1 > p0):
        return None
    g0, g1 = rate0**-2, rate1**-2
    if not g1 < g0:
        return None
    return float(p1 + g1 * (p1 - p0) / (g0 - g1))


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


class _PathStepper:
    """State of one :func:`solve_load_path` run: the path, the solver and its factor, the secant
    stiffness of p(V) for the limit-point test, and the table of output states."""

    def __init__(
        self,
        system,
        load: str,
        lin: LinearSolver,
        newton_options: NewtonOptions,
        options: LoadPathOptions,
        on_step=None,
        on_point=None,
    ):
        self.system, self.load, self.lin = system, load, lin
        self.newton_options = newton_options
        self.limit_ratio = options.limit_stiffness_ratio
        self.snap_ratio = options.snap_stiffness_ratio
        self.on_step, self.on_point = on_step, on_point
        self.path = LoadPath()
        self.has_factor = False
        self.scaled = _ScaledFactor(system.dof_scale())
        self.volumes: list[float] = []
        self.k_max = 0.0
        # a stable state of the mixed system has exactly n_p negative eigenvalues (those of the
        # pressure block −M/κ; Haynsworth inertia additivity): more means an unstable condensed stiffness
        self.n_constraint_modes = int(getattr(system, "n_p", 0))

    def newton(
        self, guess: np.ndarray, dp: float, fresh: bool = False, max_factorizations: int | None = None
    ) -> NewtonResult:
        """Newton at ``dp`` from ``guess``; ``fresh``: factorise the tangent at the guess first
        (the factor held, if any, stays valid for a derivative if the solve needs none);
        ``max_factorizations`` overrides that of the Newton options."""
        options = self.newton_options
        if max_factorizations is not None:
            options = dataclasses.replace(options, max_factorizations=max_factorizations)
        res = newton_solve(
            self.system,
            guess,
            dp,
            options,
            load=self.load,
            solver=self.lin,
            solver_has_factor=self.has_factor and not fresh,
            scaled=self.scaled,
        )
        self.path.krylov_corrections += res.krylov_corrections
        self.has_factor = (self.has_factor or res.factorizations > 0) and res.reason != "singular tangent"
        return res

    def derivative(self, x: np.ndarray, dp: float, refresh: bool | None, tangent=None):
        """dx/dΔp at the converged ``x`` = −K⁻¹ ∂r/∂Δp, with the tangent refreshed at ``x`` if asked
        (exact derivative and inertia), with the factor held (``False``), or not at all (``None``:
        fixed steps, whose Lagrange predictor needs no derivative). ``tangent``: the scaled
        tangent of the Newton solve's last GMRES correction (:class:`NewtonResult`), if any; the
        derivative is then solved with it by GMRES preconditioned with the factor held, to
        :data:`DERIVATIVE_RTOL` (refreshed at ``x`` if that fails). Returns
        ``(dxdp or None, inertia or None, seconds assembly, seconds solve, factorisations)``."""
        if refresh is None or not hasattr(self.system, "load_derivative_free") or not (refresh or self.has_factor):
            return None, None, 0.0, 0.0, 0
        d, inertia, n_fact = self.scaled.d, None, 0
        t0 = time.perf_counter()
        with np.errstate(**_QUIET):
            K = self.system.residual_and_tangent(x, dp, self.load)[1] if refresh else None
            g = self.system.load_derivative_free(x, dp, self.load)
        t1 = time.perf_counter()
        try:
            if K is not None:
                inertia = self.scaled.factorize(self.lin, K)
                self.has_factor, n_fact = True, 1
                y = self.lin.solve(-(d * g))
            elif tangent is not None:
                # the Newton solve corrected with GMRES: its factor is not of a nearby state
                out = solve_preconditioned(
                    tangent.dot,
                    self.lin.solve,
                    -(d * g),
                    rtol=DERIVATIVE_RTOL,
                    maxiter=self.newton_options.krylov_maxiter or 1,
                )
                if not out.converged:
                    return self.derivative(x, dp, True)
                y = out.y
            else:
                y = self.lin.solve(-(d * g))
        except Exception as exc:
            logger.debug("tangent solve for dx/dΔp failed at ΔP = %g Pa: %s", dp, exc)
            self.has_factor = False
            return None, None, t1 - t0, time.perf_counter() - t1, n_fact
        dxdp = np.zeros_like(x)
        dxdp[self.system.free_dofs] = d * y
        return (dxdp if np.all(np.isfinite(dxdp)) else None), inertia, t1 - t0, time.perf_counter() - t1, n_fact

    def accept(self, dp: float, res: NewtonResult, seconds: float, refresh: bool | None) -> ConvergedStep:
        dxdp, inertia, s_asm, s_sol, n_fact = self.derivative(res.x, dp, refresh, res.tangent)
        step = ConvergedStep(
            dp,
            res.x,
            res.iterations,
            res.residual_norms[-1],
            res.residual_norms[-1] / res.reference_norm,
            seconds + s_asm + s_sol,
            res.seconds_assembly + s_asm,
            res.seconds_solve + s_sol,
            res.factorizations + n_fact,
            inertia if inertia is not None else res.inertia,
            dxdp,
        )
        previous = self.path.steps[-1] if self.path.steps else None
        self.path.steps.append(step)
        self.volumes.append(self.system.swept_volume_quarter(step.x))
        if previous is not None:
            dv = self.volumes[-1] - self.volumes[-2]
            k = (dp - previous.dp_pa) / dv if dv > 0 else 0.0
            self.k_max = max(self.k_max, k)
            self.path.stiffness_ratio.append(k / self.k_max if self.k_max > 0 else 1.0)
        if self.on_step is not None:
            self.on_step(step)
        return step

    def fold_estimate(self) -> float | None:
        """:func:`fold_pressure` from the last two converged steps with a path derivative, Pa, or
        ``None`` (derived when asked: it is reported with a limit point, not used to step)."""
        steps = [s for s in self.path.steps[-2:] if s.dxdp is not None]
        if len(steps) < 2:
            return None
        (p0, r0), (p1, r1) = ((s.dp_pa, volume_rate(self.system, s.x, s.dxdp)) for s in steps)
        return fold_pressure(p0, r0, p1, r1)

    def emit(
        self, dp: float, x: np.ndarray, interpolated: bool, step: ConvergedStep, dxdp: np.ndarray | None = None
    ) -> None:
        point = TablePoint(float(dp), x, interpolated, step, step.dxdp if not interpolated else dxdp)
        self.path.table.append(point)
        if self.on_point is not None:
            self.on_point(point)

    def emit_interval(self, targets: np.ndarray, start: int, tol: float) -> int:
        """Table points at the targets[start:] in (previous step, last step]; returns the next index."""
        s1 = self.path.steps[-1]
        s0 = self.path.steps[-2]
        i = start
        while i < targets.size and targets[i] <= s1.dp_pa + tol:
            t = float(targets[i])
            if abs(t - s1.dp_pa) <= tol:
                self.emit(t, s1.x, False, s1)
            elif s0.dxdp is not None and s1.dxdp is not None:
                args = (s0.dp_pa, s0.x, s0.dxdp, s1.dp_pa, s1.x, s1.dxdp, t)
                self.emit(t, hermite(*args), True, s1, hermite_derivative(*args))
            else:  # no derivatives: linear interpolation (only for systems without load_derivative_free)
                w = (t - s0.dp_pa) / (s1.dp_pa - s0.dp_pa)
                self.emit(t, (1 - w) * s0.x + w * s1.x, True, s1)
            i += 1
        return i

    def limit_point(self, step: ConvergedStep) -> bool:
        """After a converged step: stop at a limit point (extra negative eigenvalue of the
        tangent, or current stiffness ratio S < limit_stiffness_ratio / 10)?"""
        path = self.path
        if step.inertia is not None and step.inertia[1] > self.n_constraint_modes:
            path.stop_reason, path.limit_pressure_pa = "limit point", step.dp_pa
            logger.info(
                "limit point: tangent lost positive definiteness at ΔP = %g Pa (%d negative eigenvalues, %d expected)",
                step.dp_pa,
                step.inertia[1],
                self.n_constraint_modes,
            )
            return True
        ratio = path.stiffness_ratio[-1] if path.stiffness_ratio else 1.0
        if ratio < self.limit_ratio / 10:
            path.stop_reason, path.limit_pressure_pa = "limit point", step.dp_pa
            logger.info("limit point: current stiffness %.3g of its maximum at ΔP = %g Pa", ratio, step.dp_pa)
            return True
        return False

    def near_limit(self) -> bool:
        return bool(self.path.stiffness_ratio) and self.path.stiffness_ratio[-1] < self.limit_ratio

    def dense_tolerance(self, tol: float) -> float:
        """The dense-output tolerance at this point of the path: ``tol`` while the path is stiff
        (S ≥ :data:`TURNING_STIFFNESS_RATIO`), ``tol`` × :data:`TURNING_TOL_FACTOR` once it turns
        towards a limit point, where the error estimate of the Hermite extrapolation (an
        asymptotic one, for a smooth path) underestimates the error of the next interval."""
        ratio = self.path.stiffness_ratio[-1] if self.path.stiffness_ratio else 1.0
        return tol if ratio >= TURNING_STIFFNESS_RATIO else tol * TURNING_TOL_FACTOR

    def snapping(self) -> bool:
        """Whether adaptive steps land on the output targets (S < ``snap_stiffness_ratio``)."""
        return bool(self.path.stiffness_ratio) and self.path.stiffness_ratio[-1] < self.snap_ratio

    def give_up(self, dp: float, res: NewtonResult) -> None:
        """A step failed at the smallest increment: a limit point if the stiffness is low, else raise."""
        path, last = self.path, self.path.steps[-1]
        ratio = path.stiffness_ratio[-1] if path.stiffness_ratio else 1.0
        if ratio < self.limit_ratio:
            path.stop_reason, path.limit_pressure_pa = "limit point", last.dp_pa
            logger.info("limit point at ΔP = %g Pa (stiffness ratio %.3g; %s)", last.dp_pa, ratio, res.reason)
            return
        extra = ""
        if res.inertia is not None and res.inertia[1] > self.n_constraint_modes:
            extra = (
                f"; the tangent has {res.inertia[1] - self.n_constraint_modes} negative eigenvalue(s) "
                "beyond the pressure block while the global stiffness is not lost: a local "
                "instability (e.g. strongly compressed, distorted elements)"
            )
        p_lim = extrapolated_limit_pressure(path.dp_pa, self.volumes)
        if p_lim is not None:
            extra += f"; extrapolated limit pressure ≈ {p_lim / 1e3:.4g} kPa"
        raise LoadStepDidNotConverge(
            dp,
            last.dp_pa,
            last.x,
            res.residual_norms,
            path,
            f"{res.reason}; current stiffness ratio {ratio:.3g}{extra}",
        )


def _cut_increment(
    step: float, spacing: float, max_cutbacks: int, limit_cutbacks: int, near_limit: bool
) -> float | None:
    """Half the increment, or ``None`` below the floor spacing / 2**max_cutbacks (near a limit
    point, spacing / 2**min(max_cutbacks, limit_cutbacks): the maximum cannot be passed anyway)."""
    floor = spacing / 2 ** (min(max_cutbacks, limit_cutbacks) if near_limit else max_cutbacks)
    return step / 2 if step / 2 >= floor * (1 - 1e-12) else None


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
    lin = make_solver(solver) if isinstance(solver, str) else solver
    newton = options.newton
    krylov_maxiter = newton.krylov_maxiter
    if krylov_maxiter is None:
        krylov_maxiter = KRYLOV_MAXITER if int(getattr(system, "n_free", 0)) >= KRYLOV_MIN_FREE_DOFS else 0
    newton = dataclasses.replace(newton, krylov_maxiter=int(krylov_maxiter) if newton.reuse_factorization else 0)
    run = _PathStepper(system, load, lin, newton, options, on_step, on_point)
    spacing = float(np.min(np.diff(targets))) if targets.size > 1 else 0.0
    max_step_pa = options.max_step_pa
    dense = max_step_pa is not None and targets.size > 1 and max_step_pa > spacing * (1 + 1e-12)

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
    from an earlier step, a derivative from that factor predicts worse (measured: 166 against
    132 iterations for 30 steps of 5 kPa, level 1)."""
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
    Measured (level 1, default design): 6 failed attempts near the limit before, 2 after, the
    limit pressure 0.16 % lower (168.13 → 167.86 kPa; the fold extrapolated from the path
    derivatives, :meth:`_PathStepper.fold_estimate`, is 169.3–170 kPa: the path ends at a local
    failure by the clamp before the fold).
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
        # the tangent at the predictor (a full-Newton first correction); two refreshes at most: a
        # step that needs more is cheaper cut (near a limit point, measured: failing attempts
        # with four cost 11 of 35 factorisations at level 0)
        res = run.newton(guess, dp, fresh=True, max_factorizations=2)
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
        # has a Hermite predictor and an error estimate (growing blindly was rejected, measured)
        grown = next_increment(h, error, run.dense_tolerance(tol)) if error is not None else h
        if res.iterations > max(4, run.newton_options.max_iterations // 2):
            grown = min(grown, h)  # a hard step: do not grow
        step = min(max(grown, floor), max_step)


def _snap_to_target(targets: np.ndarray, p_last: float, dp: float, eps: float) -> float:
    """The end of a step from ``p_last`` towards ``dp`` that lands on the output targets: the first
    target in (p_last, dp] if there is one; else, when the next target lies less than half a step
    beyond ``dp``, the midpoint to it (so that the next step reaches it without a sliver step);
    else ``dp``. Near a limit point the Hermite interpolant of the turning path is not within the
    dense tolerance (measured at level 1: 1.7e-3 at 160 kPa with ``dense_tol`` 1e-4)."""
    ahead = targets[targets > p_last + eps]
    if not ahead.size:
        return dp
    first = float(ahead[0])
    if first <= dp + eps:
        return first
    if first < dp + 0.5 * (dp - p_last):
        return p_last + 0.5 * (first - p_last)
    return dp


def _n_u(system, x: np.ndarray) -> int:
    """Number of displacement DOFs at the start of the vector (all of it for a system without n_u)."""
    return int(getattr(system, "n_u", x.size))


def _tabulate_end(run: _PathStepper) -> None:
    """At a limit point, the last converged state ends the table (if not already a target)."""
    last = run.path.steps[-1]
    if not run.path.table or run.path.table[-1].dp_pa < last.dp_pa:
        run.emit(last.dp_pa, last.x, False, last)
