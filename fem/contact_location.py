"""Where a contact sweep's state changes between its load steps: the pressure of first contact
(:func:`touch_pressure`) and the pressure at which a measure of the contact state crosses a
threshold (:func:`locate_transition`), each trial a solve on the sweep's path.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fem.contact import ContactFailure, ContactSystem
from fem.contact_sweep import ContactOptions, ContactStart, ContactSweep, solve_contact_at
from fem.linsolve import make_solver
from fem.newton import NewtonOptions, newton_solve
from pneumact_common.checks import check_integer, check_positive

__all__ = ["Transition", "TransitionOptions", "locate_transition", "touch_pressure"]

_METHODS = ("bisection", "regula_falsi")


@dataclass(frozen=True)
class TransitionOptions:
    """Options of :func:`locate_transition`.

    Attributes
    ----------
    method
        ``"bisection"``: halve the bracket until it is ≤ ``tol_pa`` (for a measure that stays at
        its threshold past the root, e.g. −open area); ``"regula_falsi"``: Illinois regula falsi
        on a measure that passes through 0 smoothly, bisection while an end is infinite.
    tol_pa
        Width of the bracket (or the estimate's correction) to stop at, Pa (> 0).
    max_trials
        Trial solves at most (an integer ≥ 1).
    contact
        :class:`fem.contact_sweep.ContactOptions` of each trial's contact solve
        (:func:`fem.contact_sweep.solve_contact_at`).
    reuse_lower_end
        ``False`` (default): each trial augments its start, the bracket's lower end, before the
        step to the trial pressure (a lower end that stays is augmented again by the next
        trial). ``True``: the first lower end (a sweep step) is augmented once, and a trial
        state that becomes the lower end is taken as it is: each trial augments only at its own
        pressure. Both stop each augmentation by ``contact``; the located pressures agree to the
        tolerance where the re-solves reach their target (``docs/fem.md``, "Contact").
    """

    method: str = "bisection"
    tol_pa: float = 10.0
    max_trials: int = 40
    contact: ContactOptions = field(default_factory=ContactOptions)
    reuse_lower_end: bool = False

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"`method` = {self.method!r} is not one of {_METHODS}")
        check_positive("tol_pa", self.tol_pa, "Pa")
        check_integer("max_trials", self.max_trials, 1)
        if not isinstance(self.contact, ContactOptions):
            raise ValueError(f"`contact` = {self.contact!r} must be a ContactOptions")
        if not isinstance(self.reuse_lower_end, bool):
            raise ValueError(f"`reuse_lower_end` = {self.reuse_lower_end!r} must be True or False")


def touch_pressure(
    system: ContactSystem, result: ContactSweep, *, rtol: float = 1e-4, newton_rtol: float = 1e-8, solver=None
) -> float | None:
    """The pressure of first contact [Pa]; ``None`` if the sweep never touches.

    Before first contact the solution is the free one, so the touch pressure is the root of
    g_min(ΔP), the smallest gap of the *free* solution over the contact quadrature points
    (contact suspended, :meth:`ContactSystem.contact_suspended`), between the last step without
    and the first step with contact. Found by the Illinois variant of regula falsi (Dahlquist &
    Björck, *Numerical Methods*, §6.2.3) to ``rtol`` in ΔP; each trial is a modified-Newton solve
    with the sweep's solver from the interpolated free states of the bracket.
    """
    pts = result.sweep.points
    on = [s.penetration_max_m > 0.0 for s in result.states]
    if not any(on):
        return None
    i = on.index(True)
    if i == 0:
        return float(pts[0].dp_pa)
    lin = solver if solver is not None else (result.linear_solver or make_solver("auto"))
    saved = system._lam
    system.reset_multipliers()  # before first contact every multiplier is 0
    try:
        with system.contact_suspended():
            return _touch_root(
                system,
                lin,
                float(pts[i - 1].dp_pa),
                pts[i - 1].state,
                float(pts[i].dp_pa),
                pts[i].state,
                rtol,
                newton_rtol,
            )
    finally:
        system._lam = saved


def _free_solve(system, lin, guess, dp, newton_rtol, lo):
    res = newton_solve(
        system,
        guess,
        dp,
        NewtonOptions(rtol=newton_rtol, max_iterations=25, reuse_factorization=True),
        solver=lin,
        solver_has_factor=getattr(lin, "_K", None) is not None,
    )
    if not res.converged:
        raise ContactFailure(
            dp,
            lo[0],
            lo[1],
            res.residual_norms,
            None,
            f"contact failure: the touch-pressure search did not converge ({res.reason})",
        )
    return res.x


def _touch_root(system, lin, lo, x_lo, hi, x_hi, rtol, newton_rtol):
    a, xa = lo, x_lo
    fa = float(system.gap(xa).min())
    b = hi
    xb = _free_solve(system, lin, x_hi, b, newton_rtol, (lo, x_lo))
    fb = float(system.gap(xb).min())
    if not (fa > 0.0 and fb <= 0.0):
        return 0.5 * (a + b)  # no sign change of the free gap: the bracket's midpoint
    side = 0
    for _ in range(60):
        c = b - fb * (b - a) / (fb - fa)
        c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
        xc = _free_solve(system, lin, xa + (xb - xa) * (c - a) / (b - a), c, newton_rtol, (lo, x_lo))
        fc = float(system.gap(xc).min())
        slope = (fb - fa) / (b - a)
        if fc > 0.0:
            a, fa, xa = c, fc, xc
            if side < 0:
                fb *= 0.5
            side = -1
        else:
            b, fb, xb = c, fc, xc
            if side > 0:
                fa *= 0.5
            side = 1
        if b - a <= rtol * b or abs(fc / slope) <= 0.5 * rtol * c:
            return c
    return 0.5 * (a + b)


@dataclass(frozen=True)
class Transition:
    """Where a measure of the contact state crosses its threshold on the path (Pa): ``dp_pa``
    with the bracket ``[low_pa, high_pa]`` that holds it (``high_pa − low_pa`` ≤ the tolerance
    asked for, or the regula-falsi estimate's own bound), and the number of trial solves."""

    dp_pa: float
    low_pa: float
    high_pa: float
    trials: int

    @property
    def half_width_pa(self) -> float:
        return 0.5 * (self.high_pa - self.low_pa)


def locate_transition(
    system: ContactSystem,
    result: ContactSweep,
    index: int,
    value,
    options: TransitionOptions | None = None,
    *,
    solver=None,
) -> Transition:
    """The pressure in (p[index−1], p[index]] where ``value(x)`` first reaches 0 from below
    (``value`` < 0 at step index−1, ≥ 0 at step index; it may be +inf), each trial a contact
    solve of :func:`solve_contact_at` from the current lower end of the bracket (its state and
    multipliers: the path is followed upward; with the penalty its Newton starts from the state
    interpolated linearly between the bracket's two ends), by ``options`` (:class:`TransitionOptions`;
    ``solver``: a linear solver instance, default the sweep's).

    ``method = "bisection"``: halve the bracket until it is ≤ ``tol_pa`` (for a measure that
    stays at its threshold past the root, e.g. −open area: the first load with no open area);
    the estimate is the bracket's midpoint. ``"regula_falsi"``: Illinois regula falsi (Dahlquist
    & Björck §6.2.3) on a measure that passes through 0 smoothly (e.g. ln R/R_open − ln ratio),
    bisection while an end is infinite; stops when the bracket or the estimate's correction is
    ≤ ``tol_pa``. The system's multipliers are restored afterwards.
    """
    options = TransitionOptions() if options is None else options
    method, tol_pa, max_trials = options.method, options.tol_pa, options.max_trials
    pts = result.sweep.points
    if not 0 < index < len(pts):
        raise ValueError(f"`index` = {index} is outside 1 … {len(pts) - 1}")
    lin = solver if solver is not None else (result.linear_solver or make_solver("auto"))
    saved = system._lam
    a, xa, la = float(pts[index - 1].dp_pa), pts[index - 1].state, result.multipliers[index - 1]
    b, xb = float(pts[index].dp_pa), pts[index].state
    fa, fb = float(value(xa)), float(value(pts[index].state))
    if not (fa < 0.0 <= fb):
        raise ValueError(f"the measure does not cross 0 between steps {index - 1} and {index} ({fa:g}, {fb:g})")
    trials, side, c = 0, 0, 0.5 * (a + b)
    reuse = options.reuse_lower_end
    try:
        if reuse:  # the sweep's state at the lower end, augmented once for every trial
            xa, la = solve_contact_at(
                system, result, index, a, options.contact, start=ContactStart(xa, la, a), solver=lin
            )
        while trials < max_trials and b - a > tol_pa:
            if method == "regula_falsi" and np.isfinite(fb):
                c = b - fb * (b - a) / (fb - fa)
                c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
            else:
                c = 0.5 * (a + b)
            xc, lc = solve_contact_at(
                system,
                result,
                index,
                c,
                options.contact,
                start=ContactStart(xa, la, a, guess=xa + (xb - xa) * ((c - a) / (b - a))),
                solver=lin,
                augment_start=not reuse,
            )
            fc = float(value(xc))
            trials += 1
            slope = (fb - fa) / (b - a) if np.isfinite(fb) else None
            if fc < 0.0:
                a, fa, xa, la = c, fc, xc, lc
                if method == "regula_falsi" and side < 0:
                    fb *= 0.5
                side = -1
            else:
                b, fb, xb = c, fc, xc
                if method == "regula_falsi" and side > 0:
                    fa *= 0.5
                side = 1
            if (
                method == "regula_falsi"
                and slope is not None
                and np.isfinite(fc)
                and slope > 0
                and abs(fc / slope) <= 0.5 * tol_pa
            ):
                return Transition(c, a, b, trials)
    finally:
        system._lam = saved
    return Transition(0.5 * (a + b) if method == "bisection" else c, a, b, trials)
