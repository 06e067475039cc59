r"""Per-actuator switching events of a network run, and the highest pump frequency.

For every actuator and every command of the solenoid(s) that drive its control line (the
solenoids in the same connected component), the event window runs from the command to the
next command of that line (or the end of the run). With P(t) the chamber gauge pressure and
P_s = P(t_command):

- direction ``close`` (valve energised: the chamber is pressurised towards the supply P1) or
  ``open`` (vented towards 0);
- ``T63``/``t97``: first crossing of P_s + f (P_target − P_s), f = 1 − e^(−1) and 1 − e^(−3.5)
  (the definitions of :mod:`coupling.system.response`), measured from the **command** (so they include
  the switching delay);
- ``t_close`` (close events): first time P ≥ the actuator's closing pressure: its
  ``closing_pressure_kpa``, else its valve design's computed closing when the design has a
  liquid side (:func:`coupling.commands.network.model.design_closing_level`), else the network's
  ``close_fraction`` × P1; ``t_open`` (open events): first time P ≤ the opening pressure
  (likewise, ``open_fraction`` × P1 by default); the note names the source;
- ``p_reached``: the highest (close) or lowest (open) P in the window.

The last window of a periodic schedule that the end of the run cuts short (the next command
lies after it) is marked ``truncated`` and not counted by :meth:`NetworkResult.all_reached`.

Crossings are root-found (Brent) on the solver's dense output after bracketing on a fine
sample; a threshold not crossed within the window is empty with the reason in ``note``.

:func:`max_frequency` finds, by bisection on a common speed-up factor of all periodic
schedules, the highest frequency at which every event of every actuator still reaches its
threshold (closing pressure in close events, opening pressure in open events) within its window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["NetworkResult", "evaluate", "max_frequency", "T63_FRACTION", "T97_FRACTION"]

T63_FRACTION = 1.0 - math.exp(-1.0)
T97_FRACTION = 1.0 - math.exp(-3.5)
_SAMPLES = 400


@dataclass(eq=False)
class NetworkResult:
    """A network run: the solution, the actuators' events and the mass balance (SI)."""

    network: object
    solution: object
    events: list[dict]
    mass_balance: dict
    stats: dict
    notes: list[str] = field(default_factory=list)

    @property
    def assembly(self):
        return self.solution.asm

    def all_reached(self, after_s: float = 0.0) -> bool:
        """Every close event reached its closing pressure and every open event its opening one
        (events commanded at or after ``after_s``; windows cut short by the end not counted)."""
        return all(
            (e["t_close_s"] if e["direction"] == "close" else e["t_open_s"]) is not None
            for e in self.events
            if not e["truncated"] and e["t_command_s"] >= after_s - 1e-12
        )

    def actuator_node(self, name: str) -> int:
        for i, acts in self.assembly.actuator_nodes.items():
            if any(a.name == name for a in acts):
                return i
        raise KeyError(name)


def _node_pressure(sol, i: int, t) -> np.ndarray:
    """Gauge pressure of node i at times t (from the dense output of its component)."""
    ph = sol.physics
    m = sol.node_y_at(i, t) * ph.m0[i]
    if i in ph.act:
        p = ph.invert_series(i, m)
    else:
        rho = m / ph.vol[i]
        p = rho * ph.rt if ph.n == 1.0 else ph.p_atm * (rho / ph.rho_atm) ** ph.n
    return p - ph.p_atm


def _crossing(sol, i: int, t0: float, t1: float, level: float, up: bool, ts, ps) -> float | None:
    """First time in [t0, t1] at which P_i crosses ``level`` (upwards if ``up``)."""
    from scipy.optimize import brentq

    s = (ps - level) if up else (level - ps)
    if s[0] >= 0:
        return t0
    hit = np.flatnonzero(s >= 0)
    if hit.size == 0:
        return None
    k = int(hit[0])
    ph = sol.physics
    guess = float(ps[k]) + ph.p_atm

    def g(t):
        m = sol.node_mass(i, t)
        if i in ph.act:
            p = ph.invert_one(i, m, guess)
        else:
            rho = m / ph.vol[i]
            p = rho * ph.rt if ph.n == 1.0 else ph.p_atm * (rho / ph.rho_atm) ** ph.n
        return p - ph.p_atm - level

    return float(brentq(g, ts[k - 1], ts[k], xtol=1e-12 * max(t1, 1e-9), rtol=1e-12))


def _line_solenoids(net, asm) -> dict[int, list[int]]:
    comp = asm.components
    out: dict[int, list[int]] = {}
    for k, node in enumerate(asm.valve_node):
        out.setdefault(comp[node], []).append(k)
    return out


def evaluate(net, sol) -> NetworkResult:
    """Events of every actuator (module docstring), the mass balance and the solver figures."""
    asm = sol.asm
    drivers = _line_solenoids(net, asm)
    events: list[dict] = []
    for node, acts in sorted(asm.actuator_nodes.items()):
        ks = drivers.get(asm.components[node], [])
        cmds = sorted((tc, k, s) for (k, tc, ts, s) in sol.switches if k in ks)
        # the command after the run (periodic schedules): tells whether the last window is cut short
        later = [
            c[0]
            for k in ks
            for c in net.solenoids[k].schedule.commands(
                sol.t_end_s + 2 * net.solenoids[k].schedule.period_s
                if net.solenoids[k].schedule.periodic
                else sol.t_end_s
            )
            if c[0] >= sol.t_end_s
        ]
        t_after = min(later) if later else None
        windows = []  # (e, t_command, t_next, solenoid, state, truncated, sample times, pressures)
        for e, (tc, k, state) in enumerate(cmds):
            t_next = cmds[e + 1][0] if e + 1 < len(cmds) else sol.t_end_s
            if t_next <= tc:
                continue
            truncated = e + 1 == len(cmds) and t_after is not None and t_after > sol.t_end_s
            t_next = min(t_next, sol.t_end_s)
            ts = _window_times(sol, tc, t_next)
            windows.append((e, tc, t_next, k, state, truncated, ts, _node_pressure(sol, node, ts)))
        for a in acts:
            for e, tc, t_next, k, state, truncated, ts, ps in windows:
                events.append(_event(net, sol, node, a, e, tc, t_next, k, state, ts, ps, truncated))
    return NetworkResult(net, sol, events, sol.mass_balance(), dict(sol.stats), list(asm.notes))


def _window_times(sol, tc: float, t_next: float) -> np.ndarray:
    """The sample times of an event window: a fine linear grid and the segment starts inside it."""
    return np.unique(
        np.concatenate([np.linspace(tc, t_next, _SAMPLES), [b for b in sol.seg_bounds if tc < b < t_next]])
    )


def _event(net, sol, node, act, e, tc, t_next, k, state, ts, ps, truncated=False) -> dict:
    """One actuator's event in [tc, t_next]; ``ts``/``ps``: the window's samples of its node's pressure."""
    sv = net.solenoids[k]
    p1 = net.supply_of(sv).pressure_pa
    p_start = float(ps[0])
    target = p1 if state else 0.0
    notes = []
    out = {
        "actuator": act.name,
        "event": e,
        "direction": "close" if state else "open",
        "solenoid": sv.name,
        "t_command_s": tc,
        "p_start_pa": p_start,
        "truncated": truncated,
    }
    for key, f in (("T63_s", T63_FRACTION), ("t97_s", T97_FRACTION)):
        lv = p_start + f * (target - p_start)
        t = _crossing(sol, node, tc, t_next, lv, state, ts, ps)
        out[key] = None if t is None else t - tc
        if t is None:
            notes.append(f"{key[:-2]} not reached")
    out["t_close_s"] = out["t_open_s"] = None
    if state:
        p_close = act.closing_pressure_pa if act.closing_pressure_pa is not None else net.close_fraction * p1
        src = act.closing_source if act.closing_pressure_pa is not None else f"{net.close_fraction:g} × supply"
        t = _crossing(sol, node, tc, t_next, p_close, True, ts, ps)
        out["t_close_s"] = None if t is None else t - tc
        notes.append(f"closed at P ≥ {p_close / 1e3:.4g} kPa ({src})" + ("" if t is not None else ": not reached"))
        out["p_reached_pa"] = float(ps.max())
    else:
        p_open = act.opening_pressure_pa if act.opening_pressure_pa is not None else net.open_fraction * p1
        src = act.opening_source if act.opening_pressure_pa is not None else f"{net.open_fraction:g} × supply"
        t = _crossing(sol, node, tc, t_next, p_open, False, ts, ps)
        out["t_open_s"] = None if t is None else t - tc
        notes.append(f"open at P ≤ {p_open / 1e3:.4g} kPa ({src})" + ("" if t is not None else ": not reached"))
        out["p_reached_pa"] = float(ps.min())
    if truncated:
        notes.append(
            f"window cut short by the end of the run at {t_next * 1e3:.6g} ms (not counted by the frequency search)"
        )
    elif any("not reached" in n for n in notes):
        notes.append(f"window ends at {t_next * 1e3:.6g} ms")
    out["note"] = "; ".join(notes)
    return out


def max_frequency(
    net, *, cycles: int = 3, warmup_cycles: int = 1, rel_tol: float = 0.01, method: str = "LSODA", progress=None
) -> dict:
    """Highest common frequency of the periodic schedules at which every event reaches its
    threshold (module docstring), judged on ``cycles`` cycles after ``warmup_cycles`` cycles
    from rest (``warmup_cycles = 0``: from rest, where a phase sequence may give a valve a
    shorter first window). Returns ``{"frequency_hz", "factor", "upper_hz", "trials": [...]}``;
    ``frequency_hz`` is that of the first solenoid's schedule (the phase sequence's)."""
    if not net.periodic:
        raise ValueError("max_frequency needs periodic or phase schedules on every solenoid")
    f0 = net.solenoids[0].schedule.frequency_hz
    trials = []

    def ok(factor: float) -> bool:
        fast = net.with_frequency_factor(factor)
        r = fast.simulate(cycles=cycles + warmup_cycles, method=method)
        good = r.all_reached(after_s=warmup_cycles * fast.period_s)
        trials.append({"frequency_hz": f0 * factor, "ok": good, "wall_s": r.stats["wall_s"]})
        if progress is not None:
            progress(1, f=f"{f0 * factor:.4g} Hz")
        return good

    lo, hi = None, None
    factor = 1.0
    for _ in range(40):
        if ok(factor):
            lo = factor
            if hi is not None:
                break
            factor *= 2.0
        else:
            hi = factor
            if lo is not None:
                break
            factor /= 2.0
    if lo is None or hi is None:
        raise RuntimeError("max_frequency: no bracket found within 2^±40 of the schedule's frequency")
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return {
        "frequency_hz": f0 * lo,
        "factor": lo,
        "upper_hz": f0 * hi,
        "cycles": cycles,
        "warmup_cycles": warmup_cycles,
        "trials": trials,
    }
