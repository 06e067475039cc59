r"""The throttle-blind-capacitor (TBC) system model: chamber pressure transients.

The chamber (gauge pressure P2) is fed from a supply step P1 through the valve and the gas channel
(inflation), or vented to atmosphere through the same path (deflation). The mass balance of the
gas downstream of the valve (docs/physics.md §3.1)::

    ( C_m + C_gas ) dp2/dt = Q2 ≡ ṁ / ρ(p2),        C_gas = Vg / (n p2),   C_m = dVm/dΔPm

with n = 1 (isothermal), γ (adiabatic) or ∞ (``gas_capacitance = "none"``, the paper's model).
:func:`simulate_transient` computes one transient: by default as the quadrature
t(P2) = ∫ dP/F(P) (``method = "quadrature"``, :mod:`coupling.system.tbc_quadrature`), or by time
stepping with scipy's ``solve_ivp`` (``"LSODA"``, ``"Radau"``, ``"BDF"``) in scaled variables.
Both stop at the settle level or at ``t_max_s``. Inflation starts from ``start_pressure_pa``
(the analytic compliance is infinite at 0). A failure raises :class:`TransientError` with the
solver's message; NaN is never returned.

The equation, its assumptions and the numerics are in docs/system-model.md.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from coupling.system.model import SystemModel, gas_capacitance_m3_per_pa  # noqa: F401 (SystemModel: the ODE's input)
from coupling.system.tbc_quadrature import (
    MIN_PANELS,
    QuadratureError,
    QuadratureSolution,
    graded_breakpoints,
    integrate_panels,
)
from pneumact_common.blas import single_thread_openblas

log = logging.getLogger(__name__)

__all__ = ["Transient", "TransientError", "simulate_transient"]


class TransientError(RuntimeError):
    """The ODE solver failed; carries the solver's message and what was computed."""

    def __init__(self, message: str, *, t_s=None, p2_gauge_pa=None):
        super().__init__(message)
        self.t_s = t_s
        self.p2_gauge_pa = p2_gauge_pa


@dataclass(frozen=True, eq=False)
class Transient:
    """One chamber-pressure transient (SI arrays on a common time grid).

    Attributes
    ----------
    t_s, p2_gauge_pa
        Time and gauge chamber pressure P2.
    volume_flow_m3_s
        Q2, volume flow into the chamber at chamber conditions (< 0 when venting).
    mass_flow_kg_s
        ṁ into the chamber.
    delta_max_m, volume_m3
        Membrane centre deflection and swept volume at ΔPm = P2.
    mass_in_kg
        ∫ṁ dt from 0 (the quadrature state).
    direction, supply_pa, p2_initial_pa
        ``"inflate"``/``"deflate"``, the supply P1 (for deflation: the pressure vented from)
        and P2(0) (the stated start pressure for inflation).
    crossings_s
        First time P2 crosses each requested level (``None`` if not within the run).
    levels_pa
        The requested levels (gauge Pa), same keys.
    stop_reason
        ``"settled"`` (the terminal event fired) or ``"reached t_max"``.
    model, membrane, flow
        Descriptions of the system model, the membrane law and the flow law.
    stats
        Solver statistics: ``nfev``, ``njev``, ``nlu``, ``n_steps``, ``wall_s`` (quadrature:
        ``nfev`` the points where F was evaluated, ``n_steps`` the panels, ``rounds`` the
        adaptive rounds; ``njev`` = ``nlu`` = 0).
    """

    t_s: np.ndarray
    p2_gauge_pa: np.ndarray
    volume_flow_m3_s: np.ndarray
    mass_flow_kg_s: np.ndarray
    delta_max_m: np.ndarray
    volume_m3: np.ndarray
    mass_in_kg: np.ndarray
    direction: str
    supply_pa: float
    p2_initial_pa: float
    crossings_s: Mapping[str, float | None]
    levels_pa: Mapping[str, float]
    stop_reason: str
    model: str
    membrane: str
    flow: str
    t_end_s: float
    stats: Mapping[str, float] = field(default_factory=dict)
    _sol: object = field(default=None, repr=False)

    def p2_at(self, t_s) -> np.ndarray | float:
        """P2 at any time within the run, from the solver's dense output (Pa)."""
        y = self._sol(np.asarray(t_s, dtype=float))
        return y[0] * self.stats["p_scale_pa"]

    def mass_in_at(self, t_s) -> np.ndarray | float:
        """∫ṁ dt at any time within the run (kg)."""
        y = self._sol(np.asarray(t_s, dtype=float))
        return y[1] * self.stats["m_scale_kg"]


class _Rhs:
    """The right-hand side and its pieces (kept together so the outputs use the same code)."""

    def __init__(self, law, flow, model: SystemModel, p_supply_gauge_pa: float, p2_initial_pa: float, direction: str):
        self.law, self.flow, self.model = law, flow, model
        self.p_atm = model.p_atm_pa
        self.p_sup_abs = model.p_atm_pa + p_supply_gauge_pa
        self.p_sup_gauge = p_supply_gauge_pa
        self.p2_0_abs = model.p_atm_pa + p2_initial_pa
        self.n = model.index
        self.rs = model.gas.r_specific_j_kg_k
        self.T = model.gas.temperature_k
        self.v_fixed = model.fixed_gas_volume_m3
        self.deflate = direction == "deflate"
        self.dp_cap = law.dp_max_pa
        self.c_frozen = None
        if model.frozen_compliance:
            dp_eval = model.dp_eval_pa
            if dp_eval is None:
                dp_eval = p2_initial_pa if self.deflate else p_supply_gauge_pa
            self.dp_eval = float(dp_eval)
            self.c_frozen = float(law.compliance_m3_per_pa(self.dp_eval))
        if flow.kind not in ("volume", "mass"):
            raise ValueError(f"flow law kind = {flow.kind!r}; allowed: 'volume', 'mass'")

    def _clip(self, dp: float) -> float:
        # round-off overshoot beyond the law's range (checked before the run) is clipped
        return min(max(dp, -self.dp_cap), self.dp_cap)

    def pieces(self, P2: float):
        """(C_m, C_gas, Q2, ṁ) at gauge chamber pressure P2."""
        p2 = P2 + self.p_atm
        if p2 <= 0:
            raise FloatingPointError(f"absolute chamber pressure {p2} Pa ≤ 0")
        if self.c_frozen is not None:
            cm = self.c_frozen
        elif self.model.compliance_argument == "P2":
            cm = float(self.law.compliance_m3_per_pa(self._clip(P2)))
        else:
            cm = float(self.law.compliance_m3_per_pa(self._clip(self.p_sup_gauge - P2)))
        t_gas = self.T
        if self.n is None:
            cg = 0.0
        else:
            vg = self.v_fixed + float(self.law.volume_m3(self._clip(P2)))
            cg = vg / (self.n * p2)
            if self.deflate and self.n != 1.0:
                t_gas = self.T * (p2 / self.p2_0_abs) ** ((self.n - 1.0) / self.n)
        rho2 = p2 / (self.rs * t_gas)
        if self.flow.kind == "volume":
            q2 = float(self.flow.volume_flow_m3_s(self.p_sup_abs, p2))
            mdot = rho2 * q2
        else:
            mdot = float(self.flow.mass_flow_kg_s(self.p_sup_abs, p2))
            q2 = mdot / rho2
        return cm, cg, q2, mdot

    def flows(self, P2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q2, ṁ) at an array of gauge chamber pressures: what :meth:`pieces` gives, at once
        for a flow law that takes arrays (the same numbers), else point by point."""
        P2 = np.asarray(P2, dtype=float)
        if not getattr(self.flow, "accepts_arrays", False):
            q2, md = np.empty_like(P2), np.empty_like(P2)
            for i, p in enumerate(P2):
                _, _, q2[i], md[i] = self.pieces(float(p))
            return q2, md
        p2 = P2 + self.p_atm
        if np.any(p2 <= 0):
            raise FloatingPointError(f"absolute chamber pressure {p2[p2 <= 0][0]} Pa ≤ 0")
        t_gas = self.T
        if self.n is not None and self.deflate and self.n != 1.0:
            t_gas = self.T * (p2 / self.p2_0_abs) ** ((self.n - 1.0) / self.n)
        rho2 = p2 / (self.rs * t_gas)
        if self.flow.kind == "volume":
            q2 = np.asarray(self.flow.volume_flow_m3_s(self.p_sup_abs, p2), dtype=float) * np.ones_like(p2)
            return q2, rho2 * q2
        mdot = np.asarray(self.flow.mass_flow_kg_s(self.p_sup_abs, p2), dtype=float)
        return mdot / rho2, mdot

    def rates(self, P2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dP2/dt, ṁ) at an array of gauge chamber pressures: :meth:`dp2_dt` at once (the
        quadrature of :mod:`coupling.system.tbc_quadrature` evaluates all its nodes together)."""
        P2 = np.asarray(P2, dtype=float)
        q2, mdot = self.flows(P2)
        cap = self.dp_cap
        if self.c_frozen is not None:
            cm = np.full(P2.shape, self.c_frozen)
        elif self.model.compliance_argument == "P2":
            cm = np.asarray(self.law.compliance_m3_per_pa(np.clip(P2, -cap, cap)), dtype=float)
        else:
            cm = np.asarray(self.law.compliance_m3_per_pa(np.clip(self.p_sup_gauge - P2, -cap, cap)), dtype=float)
        if self.n is None:
            c = cm
        else:
            vg = self.v_fixed + np.asarray(self.law.volume_m3(np.clip(P2, -cap, cap)), dtype=float)
            c = cm + vg / (self.n * (P2 + self.p_atm))
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(np.isinf(c), 0.0, q2 / c)
        return rate, mdot

    def dp2_dt(self, P2: float) -> tuple[float, float]:
        cm, cg, q2, mdot = self.pieces(P2)
        c = cm + cg
        return (0.0 if math.isinf(c) else q2 / c), mdot


def simulate_transient(
    law,
    flow,
    model: SystemModel,
    *,
    supply_pa: float,
    direction: str = "inflate",
    levels_pa: Mapping[str, float] | None = None,
) -> Transient:
    """Integrate one inflation or deflation transient of the TBC model.

    Parameters
    ----------
    law
        A :class:`coupling.system.compliance.MembraneLaw`.
    flow
        A :class:`coupling.system.flow.FlowLaw` for one valve opening.
    model
        The :class:`SystemModel`.
    supply_pa
        Supply gauge pressure P1 > 0. Inflation: P2(0) = ``model.start_pressure_pa``, supply P1.
        Deflation: P2(0) = P1 (the inflated equilibrium), vented to atmosphere (0 gauge).
    direction
        ``"inflate"`` or ``"deflate"``.
    levels_pa
        Gauge pressures whose first crossing times are wanted, ``{name: level}``; crossings
        are found by solver events (upward for inflation, downward for deflation).

    Returns
    -------
    Transient

    Raises
    ------
    ValueError
        Bad input, or the supply exceeds the membrane law's range.
    TransientError
        The solver failed (its message is kept).
    """
    p1, p2_0, p_sup = _start(law, model, supply_pa, direction)
    rhs = _Rhs(law, flow, model, p_sup, p2_0, direction)
    _check_start_compliance(rhs, law, model, p2_0, p_sup, direction)
    p_s, m_s = _scales(law, model, p1, p2_0)
    levels = dict(levels_pa or {})
    settle = _settle_level(model, levels, p1, p2_0, direction)
    y0 = [p2_0 / p_s, 0.0]
    if model.method == "quadrature":
        dense, t_end, stop_reason, crossings, stats = _by_quadrature(
            rhs, law, model, p1, p2_0, p_sup, settle, levels, p_s, m_s, direction
        )
    else:
        names = list(levels)
        events = _events(levels, settle, p_s, direction)
        sol, wall = _integrate(_rate(rhs, p1, p2_0, p_sup, p_s, m_s), y0, events, model, p1, p_s, direction)
        dense, t_end = sol.sol, float(sol.t[-1])
        stop_reason = "settled" if sol.status == 1 else "reached t_max"
        crossings = _crossings(sol, levels, names, p2_0, direction)
        stats = {
            "nfev": int(sol.nfev),
            "njev": int(sol.njev),
            "nlu": int(sol.nlu),
            "n_steps": int(sol.t.size - 1),
            "wall_s": wall,
        }
    stats.update(p_scale_pa=p_s, m_scale_kg=m_s)
    t_out, P2, y = _samples(dense, crossings, y0, p_s, t_end, model.n_output)
    q2, md = rhs.flows(P2)
    dcl = np.clip(P2, -law.dp_max_pa, law.dp_max_pa)
    if rhs.c_frozen is not None:
        stats["c_frozen_m3_per_pa"] = rhs.c_frozen
        stats["dp_eval_pa"] = rhs.dp_eval
    return Transient(
        t_s=t_out,
        p2_gauge_pa=P2,
        volume_flow_m3_s=q2,
        mass_flow_kg_s=md,
        delta_max_m=np.asarray(law.delta_max_m(dcl), dtype=float),
        volume_m3=np.asarray(law.volume_m3(dcl), dtype=float),
        mass_in_kg=y[1] * m_s,
        direction=direction,
        supply_pa=p1,
        p2_initial_pa=p2_0,
        crossings_s=crossings,
        levels_pa={k: float(v) for k, v in levels.items()},
        stop_reason=stop_reason,
        model=model.description + (f"; start P2(0) = {p2_0:g} Pa" if direction == "inflate" else ""),
        membrane=law.description,
        flow=flow.description,
        t_end_s=t_end,
        stats=stats,
        _sol=dense,
    )


# ---------------------------------------------------------------------------------------------
# the steps of simulate_transient


def _start(law, model: SystemModel, supply_pa: float, direction: str) -> tuple[float, float, float]:
    """(P1, P2(0), supply gauge pressure) of the transient, after checking the inputs."""
    if direction not in ("inflate", "deflate"):
        raise ValueError(f"`direction` = {direction!r}; allowed: 'inflate', 'deflate'")
    p1 = float(supply_pa)
    if not (math.isfinite(p1) and p1 > 0):
        raise ValueError(f"`supply_pa` = {supply_pa!r} is outside the allowed range 0 < P1 < inf")
    if p1 > law.dp_max_pa:
        raise ValueError(
            f"supply P1 = {p1 / 1e3:g} kPa exceeds the range of membrane law {law.name!r} "
            f"(ΔP ≤ {law.dp_max_pa / 1e3:g} kPa"
            + (f"; {law.range_note}" if getattr(law, "range_note", "") else "")
            + ")"
        )
    if direction == "inflate":
        p2_0 = float(model.start_pressure_pa)
        if p2_0 >= p1:
            raise ValueError(f"`start_pressure_pa` = {p2_0} must be below the supply P1 = {p1} Pa")
        return p1, p2_0, p1
    return p1, p1, 0.0


def _check_start_compliance(rhs: _Rhs, law, model: SystemModel, p2_0: float, p_sup: float, direction: str) -> None:
    """Inflation cannot start where the compliance is infinite (module docstring, "Singular start")."""
    c_m0 = (
        rhs.c_frozen
        if rhs.c_frozen is not None
        else float(law.compliance_m3_per_pa(p2_0 if model.compliance_argument == "P2" else p_sup - p2_0))
    )
    if direction == "inflate" and math.isinf(c_m0):
        raise ValueError(
            f"`start_pressure_pa` = {p2_0} Pa: membrane law {law.name!r} has an infinite compliance there, "
            "so dP2/dt = 0 and P2 never leaves it; start from a small positive pressure"
        )


def _scales(law, model: SystemModel, p1: float, p2_0: float) -> tuple[float, float]:
    """The state scales P_s and m_s that make both states O(1) (module docstring, "Numerics")."""
    p_s = max(p1, p2_0, 1.0)
    v_scale = model.fixed_gas_volume_m3 + float(law.volume_m3(min(p_s, law.dp_max_pa)))
    if not v_scale > 0:
        v_scale = 1e-12  # no gas volume at all: any positive scale of the mass quadrature will do
    m_s = (model.p_atm_pa + p_s) * v_scale / (model.gas.r_specific_j_kg_k * model.gas.temperature_k)
    return p_s, m_s


def _rate(rhs: _Rhs, p1: float, p2_0: float, p_sup: float, p_s: float, m_s: float):
    """The scaled right-hand side ``fun(t, y)`` for :func:`scipy.integrate.solve_ivp`, which
    refuses a P2 outside the band between the start and the supply and a non-finite rate."""
    # P2 must stay between its start and the supply (ṁ vanishes at p2 = p_supply); a 1 %
    # excursion beyond that band means a flow law that is not monotone, or a solver blow-up
    lo = min(p2_0, p_sup) - 0.01 * abs(p1)
    hi = max(p2_0, p_sup) + 0.01 * abs(p1)

    def fun(t, y):
        P2 = float(y[0]) * p_s  # a Python float: the same product, cheaper arithmetic downstream
        if not lo <= P2 <= hi:
            raise FloatingPointError(
                f"P2 = {P2:.6g} Pa at t = {t:.6g} s left the band [{lo:.6g}, {hi:.6g}] Pa between the "
                "start and the supply pressure (a flow law that is not monotone in the pressure difference?)"
            )
        d, mdot = rhs.dp2_dt(P2)
        r = [d / p_s, mdot / m_s]
        if not (math.isfinite(r[0]) and math.isfinite(r[1])):
            raise FloatingPointError(f"non-finite rate at t = {t:.6g} s, P2 = {P2:.6g} Pa (dP2/dt = {d}, ṁ = {mdot})")
        return r

    return fun


def _settle_level(model: SystemModel, levels: Mapping[str, float], p1: float, p2_0: float, direction: str) -> float:
    """Where the terminal event stops the run: the settle fraction of the step, moved beyond
    any requested level that lies inside the step."""
    f = model.settle_fraction
    settle = f * p1 if direction == "inflate" else (1.0 - f) * p2_0
    for lv in levels.values():
        if direction == "inflate" and p2_0 < lv < p1:
            settle = max(settle, 0.5 * (lv + p1))
        elif direction == "deflate" and 0.0 < lv < p2_0:
            settle = min(settle, 0.5 * lv)
    return settle


def _events(levels: Mapping[str, float], settle: float, p_s: float, direction: str) -> list:
    """One non-terminal event per requested level, then the terminal settle event; all fire in
    the direction of the transient (upward for inflation)."""
    sign = 1.0 if direction == "inflate" else -1.0
    events = []
    for name in levels:
        lv = float(levels[name])
        ev = (lambda lv_: lambda t, y: y[0] * p_s - lv_)(lv)
        ev.terminal = False
        ev.direction = sign
        events.append(ev)
    stop = lambda t, y: y[0] * p_s - settle  # noqa: E731
    stop.terminal = True
    stop.direction = sign
    events.append(stop)
    return events


def _integrate(fun, y0, events, model: SystemModel, p1: float, p_s: float, direction: str):
    """``solve_ivp`` with dense output and events; a failure is a :class:`TransientError`
    carrying the solver's message. Returns (solution, wall seconds)."""
    from scipy.integrate import solve_ivp

    single_thread_openblas()

    t0 = time.perf_counter()
    try:
        sol = solve_ivp(
            fun,
            (0.0, model.t_max_s),
            y0,
            method=model.method,
            dense_output=True,
            events=events,
            rtol=model.rtol,
            atol=model.atol,
        )
    except (FloatingPointError, OverflowError, ZeroDivisionError) as exc:
        raise TransientError(
            f"{direction} at P1 = {p1 / 1e3:g} kPa: solve_ivp ({model.method}) stopped: {exc}"
        ) from exc
    wall = time.perf_counter() - t0
    if not sol.success:
        raise TransientError(
            f"{direction} at P1 = {p1 / 1e3:g} kPa: solve_ivp ({model.method}) failed: {sol.message}",
            t_s=sol.t,
            p2_gauge_pa=sol.y[0] * p_s,
        )
    return sol, wall


def _by_quadrature(
    rhs: _Rhs,
    law,
    model: SystemModel,
    p1: float,
    p2_0: float,
    p_sup: float,
    settle: float,
    levels: Mapping[str, float],
    p_s: float,
    m_s: float,
    direction: str,
):
    """The transient as the quadrature t(P2) = ∫ dP/F, m_in = ∫ ṁ/F dP from P2(0) to the settle
    level (:mod:`coupling.system.tbc_quadrature`); returns (dense output, t_end, stop reason,
    crossings, stats) as the time-stepping branch does."""
    t0 = time.perf_counter()
    a, span = p2_0, settle - p2_0

    def integrands(s: np.ndarray) -> np.ndarray:
        P2 = a + span * s
        try:
            rate, mdot = rhs.rates(P2)
        except (FloatingPointError, OverflowError, ZeroDivisionError) as exc:
            raise TransientError(f"{direction} at P1 = {p1 / 1e3:g} kPa: {exc}") from exc
        bad = ~(np.isfinite(rate) & np.isfinite(mdot) & (rate * span > 0))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise TransientError(
                f"{direction} at P1 = {p1 / 1e3:g} kPa: dP2/dt = {rate[i]:.6g} Pa/s at P2 = {P2[i]:.6g} Pa, so the "
                f"chamber cannot get from {p2_0:.6g} Pa to {settle:.6g} Pa (a flow law that is not monotone in the "
                "pressure difference, or an infinite compliance?)"
            )
        return np.stack([span / rate, span * mdot / rate])

    def to_s(pressures) -> list[float]:
        return [(float(x) - a) / span for x in pressures]

    knots = np.asarray(getattr(law, "knots_pa", ()), dtype=float)
    kinks = list(knots) + ([p_sup - k for k in knots] if model.compliance_argument != "P2" else [])
    inner = [x for x in to_s(kinks) + to_s(levels.values()) if 0.0 < x < 1.0]
    # the integrand is singular at P2 = p_sup (no flow) and, for a compliance infinite at ΔP = 0
    # (C0·ΔP^(-2/3)), where the compliance's argument vanishes; elsewhere 1/F is smooth
    singular = [p_sup]
    c_zero = p_sup if model.compliance_argument != "P2" else 0.0
    if rhs.c_frozen is None and not math.isfinite(float(law.compliance_m3_per_pa(0.0))):
        singular.append(c_zero)
    breakpoints = np.unique(
        np.concatenate([graded_breakpoints(to_s(singular)), np.linspace(0.0, 1.0, MIN_PANELS + 1), inner])
    )
    try:
        panels = integrate_panels(integrands, breakpoints, rtol=model.rtol)
    except QuadratureError as exc:
        raise TransientError(f"{direction} at P1 = {p1 / 1e3:g} kPa: {exc}") from exc
    dense = QuadratureSolution(panels, a, settle, p_s, m_s)
    t_settle = dense.t_total
    settled = t_settle <= model.t_max_s
    t_end = t_settle if settled else float(model.t_max_s)
    crossings: dict[str, float | None] = {}
    for name, lv in levels.items():
        lv = float(lv)
        already = (p2_0 >= lv) if direction == "inflate" else (p2_0 <= lv)
        inside = (lv - a) / span
        t = 0.0 if already else (float(dense.t_at_s(inside)[0]) if 0.0 < inside <= 1.0 else None)
        crossings[name] = t if t is None or t <= t_end else None
    stats = {
        "nfev": int(panels.evaluations),
        "njev": 0,
        "nlu": 0,
        "n_steps": int(panels.lo.size),
        "rounds": int(panels.rounds),
        "wall_s": time.perf_counter() - t0,
    }
    return dense, t_end, ("settled" if settled else "reached t_max"), crossings, stats


def _crossings(sol, levels: Mapping[str, float], names, p2_0: float, direction: str) -> dict[str, float | None]:
    """First crossing time of each level from the solver's events (0 if the start is already
    past it, ``None`` if not reached)."""
    crossings: dict[str, float | None] = {}
    for k, name in enumerate(names):
        lv = float(levels[name])
        already = (p2_0 >= lv) if direction == "inflate" else (p2_0 <= lv)
        te = sol.t_events[k]
        crossings[name] = 0.0 if already else (float(te[0]) if te.size else None)
    return crossings


def _samples(dense, crossings, y0, p_s: float, t_end: float, n_output: int):
    """The output times (an even grid plus the crossing times), P2 there (from the dense output
    ``dense(t) -> scaled state``) and the scaled state."""
    grid = np.linspace(0.0, t_end, n_output)
    extra = [v for v in crossings.values() if v is not None]
    t_out = np.unique(np.concatenate([grid, np.asarray(extra, dtype=float)]))
    y = dense(t_out)
    y[:, 0] = y0  # the dense output reproduces y0 to round-off; make it exact
    return t_out, y[0] * p_s, y
