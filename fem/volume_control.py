"""Volume-controlled continuation of the membrane path: through and past its pressure maximum.

Under pressure control a limit point cannot be passed (:mod:`fem.load_path`). With the swept
volume V prescribed instead (the work conjugate of the follower pressure) the maximum is an
ordinary point of the path: :func:`follow_volume` solves r(x, Δp) = 0, V(x) = V* by bordered
Newton corrections with the factor of K, by a :class:`VolumeOptions`, and returns a
:class:`VolumePath`; :func:`pressure_maximum` locates the maximum from its converged points,
:func:`extrapolated_maximum` estimates it from a path that ends short of it, and
:func:`volume_gradient` is a = ∂V/∂x.

``docs/fem.md`` ("fem.volume_control") has the bordering, the path slope and the references
(Crisfield 1991, §9.3; Riks 1979).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from fem.linsolve import make_solver
from fem.newton import _QUIET, _norm, _ScaledFactor
from pneumact_common.checks import check_integer, check_open_unit_interval

logger = logging.getLogger(__name__)

__all__ = [
    "VolumeOptions",
    "VolumePoint",
    "VolumePath",
    "extrapolated_maximum",
    "follow_volume",
    "pressure_maximum",
    "volume_gradient",
]


@dataclass(frozen=True)
class VolumePoint:
    """A converged state at a prescribed volume: pressure Pa, swept volume of the meshed part m³,
    dΔp/dV Pa/m³ (of the meshed part), Newton iterations, the state ``x`` and its pressure-path
    derivative ``dxdp`` = −K⁻¹ ∂r/∂Δp (full vector; unbounded at the maximum itself)."""

    dp_pa: float
    volume_m3: float
    dp_dv: float
    iterations: int
    x: np.ndarray = field(repr=False)
    dxdp: np.ndarray | None = field(repr=False, default=None)
    relative_residual: float = float("nan")  # ‖D r‖ / ‖D f_ref(Δp)‖ at convergence


@dataclass
class VolumePath:
    """The converged points of :func:`follow_volume` (ascending volume) and why it stopped:
    ``"past the maximum"`` or ``"step failed: <reason>"`` or ``"reached the last volume"``."""

    points: list[VolumePoint] = field(default_factory=list)
    stop_reason: str = ""
    cutbacks: int = 0

    @property
    def dp_pa(self) -> np.ndarray:
        return np.array([p.dp_pa for p in self.points])

    @property
    def volume_m3(self) -> np.ndarray:
        return np.array([p.volume_m3 for p in self.points])

    @property
    def dp_dv(self) -> np.ndarray:
        return np.array([p.dp_dv for p in self.points])


@dataclass(frozen=True)
class VolumeOptions:
    """Options of the volume-controlled continuation (:func:`follow_volume`).

    Attributes
    ----------
    max_steps
        Converged steps at most (an integer ≥ 1).
    past_maximum_steps, drop_fraction
        Stop once the pressure has fallen on ``past_maximum_steps`` (≥ 1) consecutive steps and
        by more than ``drop_fraction`` (in (0, 1)) of the largest pressure (the maximum is then
        bracketed).
    max_cutbacks
        How many times a volume increment may be halved after a failed step (≥ 0).
    rtol, max_iterations
        Newton tolerance and iteration limit of each step, as :class:`fem.newton.NewtonOptions`
        (full Newton: the tangent is refreshed every correction).
    solver
        Linear solver name for :func:`fem.linsolve.make_solver`.
    """

    max_steps: int = 40
    past_maximum_steps: int = 3
    drop_fraction: float = 0.002
    max_cutbacks: int = 4
    rtol: float = 1e-6
    max_iterations: int = 12
    solver: str = "auto"

    def __post_init__(self) -> None:
        check_integer("max_steps", self.max_steps, 1)
        check_integer("past_maximum_steps", self.past_maximum_steps, 1)
        check_open_unit_interval("drop_fraction", self.drop_fraction)
        check_integer("max_cutbacks", self.max_cutbacks, 0)
        check_open_unit_interval("rtol", self.rtol)
        check_integer("max_iterations", self.max_iterations, 1)
        if not isinstance(self.solver, str):
            raise ValueError(f"`solver` = {self.solver!r} must be a solver name")


def volume_gradient(system, x: np.ndarray, load: str = "follower") -> np.ndarray:
    """a = ∂V/∂x on the free DOFs of the meshed part: f_ext(x, 1 Pa) of the follower pressure
    (the pressure's virtual work is Δp δV), i.e. −∂r/∂Δp without extra terms."""
    return -system.load_derivative_free(x, 1.0, load)


def _bordered_newton(system, lin, scaled, x0, p0, v_target, options: VolumeOptions, load: str):
    """Newton on (r(x, Δp) = 0, V(x) = v_target) from (x0, p0); returns
    (x, p, dp/dV, dx/dΔp, iterations, ok, why), ``why`` being the relative residual once converged."""
    rtol, max_iterations = options.rtol, options.max_iterations
    d = scaled.d
    free = system.free_dofs
    x, p = np.array(x0, dtype=float, copy=True), float(p0)
    scale_v = abs(v_target)
    for it in range(max_iterations + 1):
        with np.errstate(**_QUIET):
            r, K = system.residual_and_tangent(x, p, load)
            g = system.load_derivative_free(x, p, load)
            v = system.swept_volume_quarter(x)
        norm = _norm(d * r)
        ref = system.reference_force_norm(max(abs(p), 1.0))
        if not (np.isfinite(norm) and np.isfinite(v)):
            return x, p, np.nan, None, it, False, "non-finite (det F ≤ 0 at a quadrature point)"
        try:
            scaled.factorize(lin, K)
            y1 = lin.solve(-(d * r))
            y2 = lin.solve(-(d * g))
        except Exception as exc:  # a failed factorisation is a failed step
            return x, p, np.nan, None, it, False, f"singular tangent ({exc})"
        a = -(d * g)  # D a, a = ∂V/∂x
        ay2 = float(a @ y2)
        dp_dv = 1.0 / ay2 if ay2 != 0 else np.inf  # of the converged state once the correction vanishes
        rel = norm / ref
        if norm <= rtol * ref and abs(v - v_target) <= 1e-9 * scale_v:
            dxdp = np.zeros_like(x)
            dxdp[free] = d * y2
            return x, p, dp_dv, dxdp, it, True, rel
        if it == max_iterations:
            break
        dp = ((v_target - v) - float(a @ y1)) / ay2
        dy = y1 + dp * y2
        if not np.all(np.isfinite(dy)):
            return x, p, np.nan, None, it, False, "non-finite correction"
        x[free] += d * dy
        p += dp
    return x, p, np.nan, None, max_iterations, False, "max iterations"


def follow_volume(
    system,
    x0: np.ndarray,
    dp0_pa: float,
    dv_m3: float,
    options: VolumeOptions | None = None,
    *,
    x_prev: np.ndarray | None = None,
    dp_prev_pa: float | None = None,
    load: str = "follower",
) -> VolumePath:
    """Continue the path from the converged state ``x0`` at ``dp0_pa`` in steps of swept volume.

    Parameters
    ----------
    system
        :class:`fem.forms.MembraneSystem` (follower pressure on its pressure face).
    x0, dp0_pa
        A converged state of the pressure-controlled path and its pressure (Pa).
    dv_m3
        Volume increment of the meshed part (m³, > 0); halved on a failed step up to
        ``options.max_cutbacks`` times, grown back after a success.
    options
        :class:`VolumeOptions`; default ``VolumeOptions()``.
    x_prev, dp_prev_pa
        An earlier converged state (optional): the first predictor is then the secant through both.
    load
        ``"follower"`` (the volume is the work conjugate of the follower pressure).

    Returns
    -------
    VolumePath
        The start state is its first point.
    """
    if not (np.isfinite(dv_m3) and dv_m3 > 0):
        raise ValueError(f"`dv_m3` = {dv_m3} is outside the allowed range 0 < dv < ∞ m³")
    if getattr(system, "terms", ()):
        raise ValueError(
            "volume control needs a system without extra terms (contact, liquid load): "
            "∂V/∂x = −∂r/∂Δp holds for the follower pressure alone"
        )
    options = VolumeOptions() if options is None else options
    max_cutbacks = options.max_cutbacks
    max_steps, past_maximum_steps, drop_fraction = options.max_steps, options.past_maximum_steps, options.drop_fraction
    lin = make_solver(options.solver)
    scaled = _ScaledFactor(system.dof_scale())
    path = VolumePath()
    x, p, rate, dxdp, _, ok, why = _bordered_newton(
        system, lin, scaled, x0, dp0_pa, system.swept_volume_quarter(x0), options, load
    )
    if not ok:
        path.stop_reason = f"start state not converged: {why}"
        return path
    path.points.append(VolumePoint(p, system.swept_volume_quarter(x), rate, 0, x, dxdp, why))
    prev = None
    if x_prev is not None and dp_prev_pa is not None:
        prev = (np.asarray(x_prev, dtype=float), float(dp_prev_pa), system.swept_volume_quarter(x_prev))
    step, cut, falling = dv_m3, 0, 0
    while len(path.points) <= max_steps:
        last = path.points[-1]
        v_target = last.volume_m3 + step
        if prev is not None and prev[2] < last.volume_m3:
            w = step / (last.volume_m3 - prev[2])  # secant predictor in V
            guess_x, guess_p = last.x + w * (last.x - prev[0]), last.dp_pa + w * (last.dp_pa - prev[1])
        else:
            guess_x, guess_p = last.x, last.dp_pa
        x, p, rate, dxdp, its, ok, why = _bordered_newton(
            system, lin, scaled, guess_x, guess_p, v_target, options, load
        )
        if not ok:
            if cut < max_cutbacks:
                step, cut = 0.5 * step, cut + 1
                path.cutbacks += 1
                logger.debug("V = %g m³ failed (%s); increment %g m³", v_target, why, step)
                continue
            path.stop_reason = f"step failed: {why}"
            return path
        prev = (last.x, last.dp_pa, last.volume_m3)
        path.points.append(VolumePoint(p, system.swept_volume_quarter(x), rate, its, x, dxdp, why))
        falling = falling + 1 if p < last.dp_pa else 0
        p_top = max(q.dp_pa for q in path.points)
        if falling >= past_maximum_steps and p < (1.0 - drop_fraction) * p_top:
            path.stop_reason = "past the maximum"
            return path
        if cut > 0:
            step, cut = 2.0 * step, cut - 1
    path.stop_reason = "reached the last volume"
    return path


def pressure_maximum(volume_m3, dp_pa, dp_dv=None) -> tuple[float, float] | None:
    """The maximum (V*, Δp*) of a path p(V) given at ascending volumes, or ``None`` if the
    pressure has no interior maximum among the points.

    With the path slopes ``dp_dv`` (dΔp/dV at each point), the cubic Hermite interpolant of the
    interval where the slope changes sign is maximised; without them, the parabola through the
    largest pressure and its two neighbours.
    """
    v, p = np.asarray(volume_m3, dtype=float), np.asarray(dp_pa, dtype=float)
    i = int(np.argmax(p))
    if i == 0 or i == p.size - 1:
        return None
    if dp_dv is not None:
        s = np.asarray(dp_dv, dtype=float)
        j = i if s[i] > 0 else i - 1  # the interval [j, j+1] where the slope changes sign
        if np.isfinite(s[j]) and np.isfinite(s[j + 1]) and s[j] > 0 >= s[j + 1]:
            h = v[j + 1] - v[j]
            vv = np.linspace(v[j], v[j + 1], 2001)
            t = (vv - v[j]) / h
            h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
            pp = h00 * p[j] + h10 * h * s[j] + h01 * p[j + 1] + h11 * h * s[j + 1]
            k = int(np.argmax(pp))
            return float(vv[k]), float(pp[k])
    a, b, c = np.polyfit(v[i - 1 : i + 2], p[i - 1 : i + 2], 2)
    if a >= 0:
        return float(v[i]), float(p[i])
    vs = -b / (2 * a)
    return float(vs), float(np.polyval([a, b, c], vs))


def extrapolated_maximum(volume_m3, dp_pa, dp_dv, n: int = 3) -> tuple[float, float] | None:
    """The maximum (V*, Δp*) of a path that ends short of it, from its slopes dΔp/dV, or ``None``.

    Near a simple limit point p ≈ p* − a (V − V*)², so the squared slope (dΔp/dV)² = 4a (p* − p)
    falls linearly to zero in p (the fold asymptotics of :func:`fem.load_path.fold_pressure`): a line
    is fitted to (p, (dΔp/dV)²) of the last ``n`` points, its zero is p*, and
    V* = V_last + 2 (p* − p_last)/(dΔp/dV)_last (the integral of dV = dp/slope along it).
    ``None`` if the squared slope is not falling. Its error grows with the distance to the
    maximum (on the bonded default membrane, level 0: −0.22 % from 140.3 kPa, −2.7 % from 130 kPa;
    benchmarks/bench_bonded_convergence.py prints it).
    """
    v, p, s = (np.asarray(a, dtype=float) for a in (volume_m3, dp_pa, dp_dv))
    ok = np.isfinite(s) & (s > 0)
    v, p, s = v[ok][-n:], p[ok][-n:], s[ok][-n:]
    if v.size < 2 or not (p[-1] > p[0] and s[-1] < s[0]):
        return None
    slope, intercept = np.polyfit(p - p[-1], s**2, 1)
    if not slope < 0:
        return None
    p_star = float(p[-1] - intercept / slope)
    if p_star < p[-1]:
        return None
    return float(v[-1] + 2.0 * (p_star - p[-1]) / s[-1]), p_star
