r"""Time integration of a pneumatic network: node gas masses under switching valves.

State y = [m_i / m_i⁰ for every node i, ṁ_j / ṁ_j⁰ for every inertial tube segment j,
M_sup / M⁰, M_vent / M⁰]: the gas mass of each node scaled by its mass at rest (atmosphere,
relaxed membranes), the mass flow of segments with gas inertia (:mod:`coupling.commands.network.assembly`),
and the mass supplied through the solenoids and vented through them (quadratures). Mass balance of node i
(physics.md §3.1 for one
node, the TBC model)::

    dm_i/dt = Σ_links ± ṁ_link + Σ_valves at i ṁ_valve,     m_i = ρ(p_i) · (V_i + Σ Vm(P_i))

with ρ(p) = p/(R_s T) (isothermal) or ρ_atm (p/p_atm)^(1/γ) (adiabatic: each node's gas
compressed isentropically from the rest state; C_gas = V/(γ p) as the TBC's adiabatic model,
with heat from the inflow's own enthalpy not tracked), Vm(P) the membrane's swept volume at the
chamber gauge pressure P (the liquid side at 0 gauge, as in the TBC). p_i(m_i) is the root of
that monotone relation (closed form for nodes without a membrane, a safeguarded Newton
iteration otherwise). Every link flow enters two nodes with opposite signs and every valve flow
also enters a quadrature, so Σ m_i − M_sup + M_vent is a linear invariant of the ODE; linear
multistep (LSODA's Adams and BDF, scipy's BDF) and Runge-Kutta (Radau) methods preserve linear
invariants to round-off, which the mass-balance check reports.

Switching: the valve states are piecewise constant, so the run is split at every actual switch
(command + delay) and :func:`scipy.integrate.solve_ivp` restarts there, with the closed-form
Jacobian of :class:`coupling.commands.network.jacobian.AnalyticJacobian` (dense for LSODA, sparse on the
pattern of :meth:`Assembly.sparsity` for BDF and Radau). Crossing times are read from the
solvers' dense output by root finding.

Method: LSODA by default; ``method = "BDF"`` or ``"Radau"`` give the same results to the
tolerance (why LSODA: docs/commands.md, "pneumact network").
"""

from __future__ import annotations

import dataclasses
import math
import time
from bisect import bisect_right
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from pneumact_common.blas import single_thread_openblas

from .assembly import Assembly
from .jacobian import AnalyticJacobian

__all__ = ["NetworkSolution", "integrate"]


class NetworkSolveError(RuntimeError):
    """The ODE solver failed on a segment (its message is kept)."""


class _Physics:
    """Node pressures from masses, and the right-hand side."""

    def __init__(self, net, asm: Assembly):
        self.net, self.asm = net, asm
        g = net.gas
        self.rt = g.rt_j_kg
        self.p_atm = net.p_atm_pa
        self.n = 1.0 if net.gas_model == "isothermal" else g.gamma
        self.rho_atm = self.p_atm / self.rt
        self.vol = asm.volume_m3
        self.act = {k: [a.law for a in v] for k, v in asm.actuator_nodes.items()}
        self.act_idx = np.array(sorted(self.act), dtype=int)
        self.act_caps = {k: [(law, float(law.dp_max_pa)) for law in v] for k, v in self.act.items()}
        groups: dict[int, tuple] = {}
        for j, i in enumerate(self.act_idx):
            for law in self.act[int(i)]:
                groups.setdefault(id(law), (law, []))[1].append(j)
        self.groups = [(law, np.array(rows, dtype=int)) for law, rows in groups.values()]
        self.guess = np.full(self.act_idx.size, self.p_atm)
        self.m0 = np.array([self.rho(self.p_atm) * (self.vol[i] + self._vm(i, 0.0)) for i in range(asm.n_nodes)])
        self.M0 = float(self.m0.sum())
        self.coef = 1.0 / (2.0 * self.rt * asm.link_r)
        self.inert = asm.inertial
        self.nq = int(self.inert.size)
        # flow scale of an inertial link: its laminar flow at Δ(p²) = p_atm²
        self.q_scale = self.coef[self.inert] * self.p_atm**2
        self.valve_state = [False] * len(net.solenoids)
        self.sup_abs = [self.p_atm + net.supply_of(sv).pressure_pa for sv in net.solenoids]
        # the RHS's fixed arrays: link ends, inertial links' ends and laws, the signed incidence
        # matrix (dense for small networks: one product instead of two bincounts)
        n = asm.n_nodes
        self.ia, self.ib = asm.link_a[self.inert], asm.link_b[self.inert]
        self.r_inert, self.l_inert = asm.link_r[self.inert], asm.link_l[self.inert]
        self.incidence = None
        if n <= 400:
            inc = np.zeros((n, asm.link_a.size))
            np.add.at(inc, (asm.link_b, np.arange(asm.link_a.size)), 1.0)
            np.add.at(inc, (asm.link_a, np.arange(asm.link_a.size)), -1.0)
            self.incidence = inc
        self.valves = list(enumerate(asm.valve_node))

    # gas law ---------------------------------------------------------------------------------
    def rho(self, p):
        if self.n == 1.0:
            return p / self.rt
        return self.rho_atm * (p / self.p_atm) ** (1.0 / self.n)

    def drho_dp(self, p):
        if self.n == 1.0:
            return 1.0 / self.rt
        return self.rho(p) / (self.n * p)

    def _vm(self, i, P):
        return sum(float(law.volume_m3(self._clip(law, P))) for law in self.act.get(i, ()))

    @staticmethod
    def _clip(law, P):
        cap = law.dp_max_pa
        return min(max(P, -cap), cap)

    def pressures(self, m: np.ndarray) -> np.ndarray:
        """Absolute node pressures [Pa] from node masses [kg]."""
        rho = m / self.vol
        if self.n == 1.0:
            p = rho * self.rt
        else:
            p = self.p_atm * (np.maximum(rho, 0.0) / self.rho_atm) ** self.n
        if self.act_idx.size:
            p[self.act_idx] = self._invert(m[self.act_idx])
        return p

    def _law_sums(self, P: np.ndarray):
        """Σ Vm and Σ C of the membranes of every actuator node at gauge pressures P (one
        vectorised call per distinct law object)."""
        vm = np.zeros_like(P)
        cm = np.zeros_like(P)
        for law, rows in self.groups:
            cap = law.dp_max_pa
            x = np.clip(P[rows], -cap, cap)
            vm[rows] += np.asarray(law.volume_m3(x), dtype=float)
            cm[rows] += np.asarray(law.compliance_m3_per_pa(x), dtype=float)
        return vm, cm

    def _invert(self, m: np.ndarray) -> np.ndarray:
        """p of the actuator nodes with ρ(p)(V + Vm(p − p_atm)) = m: Newton from the last root
        per node in scalar floats (the FEM law's scalar fast path), a bracketed root find for a
        node where Newton fails (e.g. the analytic law's cube root at ΔP = 0)."""
        out = np.empty(m.size)
        for j in range(m.size):
            out[j] = self.invert_one(int(self.act_idx[j]), float(m[j]), float(self.guess[j]), j)
        self.guess = out
        return out

    def invert_one(self, i: int, mj: float, p: float, j: int | None = None) -> float:
        """Absolute pressure of actuator node i holding gas mass ``mj``, Newton from ``p``."""
        iso = self.n == 1.0
        rt, p_atm = self.rt, self.p_atm
        laws = self.act_caps[i]
        V = float(self.vol[i])
        for _ in range(20):
            P = p - p_atm
            vm = 0.0
            for law, cap in laws:
                vm += law.volume_m3(min(max(P, -cap), cap))
            rho = p / rt if iso else self.rho(p)
            r = rho * (V + vm) - mj
            if abs(r) <= 1e-13 * mj:
                return p
            cm = 0.0
            for law, cap in laws:
                cm += law.compliance_m3_per_pa(min(max(P, -cap), cap))
            d = (V + vm) / rt + rho * cm if iso else self.drho_dp(p) * (V + vm) + rho * cm
            if not (math.isfinite(d) and d > 0):
                break
            p_new = p - r / d
            if not p_new > 0:
                break
            p = p_new
        if j is None:
            j = int(np.flatnonzero(self.act_idx == i)[0])
        return self._invert_scalar(j, mj)

    def invert_series(self, i: int, m: np.ndarray) -> np.ndarray:
        """Absolute pressure of actuator node i for each of the masses ``m`` (vectorised Newton
        from the gas-only pressure, scalar root finds where it does not converge)."""
        V = self.vol[i]
        laws = self.act[i]
        p = np.maximum(m / V * self.rt, 0.5 * self.p_atm)
        for _ in range(50):
            P = p - self.p_atm
            vm = sum(np.asarray(law.volume_m3(np.clip(P, -law.dp_max_pa, law.dp_max_pa)), float) for law in laws)
            cm = sum(
                np.asarray(law.compliance_m3_per_pa(np.clip(P, -law.dp_max_pa, law.dp_max_pa)), float) for law in laws
            )
            d = self.drho_dp(p) * (V + vm) + self.rho(p) * cm
            if not np.all(np.isfinite(d) & (d > 0)):
                break
            r = self.rho(p) * (V + vm) - m
            if np.all(np.abs(r) <= 1e-13 * m):
                return p
            p = np.maximum(p - r / d, 0.5 * p)
        j = int(np.flatnonzero(self.act_idx == i)[0])
        return np.array([self._invert_scalar(j, float(x)) for x in m])

    def _invert_scalar(self, j: int, m: float) -> float:
        from scipy.optimize import brentq

        i = int(self.act_idx[j])
        V = self.vol[i]
        f = lambda p: self.rho(p) * (V + self._vm(i, p - self.p_atm)) - m  # noqa: E731
        return brentq(f, 0.2 * self.p_atm, 20.0 * self.p_atm, xtol=1e-14 * self.p_atm, rtol=1e-14)

    def stored_mass(self, p_abs: np.ndarray) -> np.ndarray:
        return np.array(
            [self.rho(p_abs[i]) * (self.vol[i] + self._vm(i, p_abs[i] - self.p_atm)) for i in range(self.asm.n_nodes)]
        )

    # flows -----------------------------------------------------------------------------------
    def valve_flow(self, k: int, p_out: float) -> float:
        """Signed ṁ from the valve's active port (supply or vent) into its outlet node [kg/s]."""
        from scipy.optimize import brentq

        sv = self.net.solenoids[k]
        p_b = self.sup_abs[k] if self.valve_state[k] else self.p_atm
        r = self.asm.valve_series_r[k]
        if sv.flow == "poppet":
            return sv.law.mass_flow_kg_s(p_b, p_out, sv.opening, ri_pa_s_per_m3=r, channel_after=True)
        if r == 0.0 or p_b == p_out:
            return sv.law.mass_flow_kg_s(p_b, p_out, self.net.gas.temperature_k)
        c = 1.0 / (2.0 * self.rt * r)
        g = lambda pm: sv.law.mass_flow_kg_s(p_b, pm, self.net.gas.temperature_k) - c * (pm * pm - p_out * p_out)  # noqa: E731
        pm = brentq(g, min(p_b, p_out), max(p_b, p_out), xtol=1e-13 * p_b, rtol=1e-14)
        return c * (pm * pm - p_out * p_out)

    def rhs(self, t, y):
        n, nq = self.asm.n_nodes, self.nq
        p = self.pressures(y[:n] * self.m0)
        p2 = p * p
        a, b = self.asm.link_a, self.asm.link_b
        md = self.coef * (p2[a] - p2[b])
        out = np.empty(n + nq + 2)
        if nq:
            q = y[n : n + nq] * self.q_scale
            pa, pb = p[self.ia], p[self.ib]
            rho = (pa + pb) / (2.0 * self.rt)
            out[n : n + nq] = (pa - pb - self.r_inert * q / rho) / (self.l_inert * self.q_scale)
            md[self.inert] = q
        if self.incidence is not None:
            dm = self.incidence @ md
        else:
            dm = np.bincount(b, md, minlength=n) - np.bincount(a, md, minlength=n)
        sup = vent = 0.0
        for k, i in self.valves:
            q = self.valve_flow(k, float(p[i]))
            dm[i] += q
            if self.valve_state[k]:
                sup += q
            else:
                vent -= q
        out[:n] = dm / self.m0
        out[-2] = sup / self.M0
        out[-1] = vent / self.M0
        return out


@dataclass(eq=False)
class NetworkSolution:
    """The integrated network: dense solution per segment and what the outputs need (SI)."""

    asm: Assembly
    physics: _Physics
    t_end_s: float
    seg_bounds: list[float]  # every segment start (all components)
    parts: list  # _Part per connected component
    switches: list[tuple[int, float, float, bool]]  # (solenoid, t_command, t_switch, state)
    stats: dict = field(default_factory=dict)

    def y_at(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = self.asm.n_nodes
        out = np.zeros((n + 2, t.size))
        for part in self.parts:
            if part.sols is None:
                out[part.nodes, :] = 1.0
                continue
            w = part.m_scale / self.physics.M0
            seg = np.clip(np.searchsorted(part.bounds, t, side="right") - 1, 0, len(part.sols) - 1)
            for k in np.unique(seg):
                cols = np.flatnonzero(seg == k)
                yk = np.asarray(part.sols[k](t[cols])).reshape(-1, cols.size)
                out[np.ix_(part.nodes, cols)] = yk[: part.nodes.size]
                out[n:, cols] += yk[-2:] * w
        return out

    @cached_property
    def _node_rows(self) -> dict[int, tuple[_Part, int]]:
        """Node → (the component part that holds it, its row in that part)."""
        return {int(g): (part, r) for part in self.parts for r, g in enumerate(part.nodes)}

    def _part_of(self, i: int) -> tuple[_Part, int]:
        try:
            return self._node_rows[int(i)]
        except KeyError:
            raise KeyError(i) from None

    def node_y_at(self, i: int, t) -> np.ndarray:
        """Row i of :meth:`y_at` (node i's scaled mass at times t), from its component's dense output only."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        part, r = self._part_of(i)
        if part.sols is None:
            return np.ones(t.size)
        out = np.empty(t.size)
        seg = np.clip(np.searchsorted(part.bounds, t, side="right") - 1, 0, len(part.sols) - 1)
        for k in np.unique(seg):
            cols = np.flatnonzero(seg == k)
            out[cols] = np.asarray(part.sols[k](t[cols])).reshape(-1, cols.size)[r]
        return out

    def node_mass(self, i: int, t: float) -> float:
        """Gas mass of node i at time t (only its component's dense output is evaluated)."""
        part, r = self._part_of(i)
        if part.sols is None:
            return float(self.physics.m0[i])
        return float(part.y(float(t))[r]) * float(self.physics.m0[i])

    def masses_at(self, t) -> np.ndarray:
        y = self.y_at(t)
        return y[:-2] * self.physics.m0[:, None]

    def pressure_gauge_at(self, t) -> np.ndarray:
        """Gauge pressure of every node [Pa], shape (nodes, times)."""
        m = self.masses_at(t)
        return np.column_stack([self.physics.pressures(m[:, j].copy()) for j in range(m.shape[1])]) - self.physics.p_atm

    def node_pressure(self, i: int, t: float) -> float:
        return float(self.pressure_gauge_at(t)[i, 0])

    def mass_balance(self) -> dict:
        """Stored-mass change against the net supplied mass over the run (kg)."""
        y0, y1 = self.y_at(0.0)[:, 0], self.y_at(self.t_end_s)[:, 0]
        n = self.asm.n_nodes
        stored = float(np.dot(y1[:n] - y0[:n], self.physics.m0))
        inflow = float((y1[n] - y0[n]) * self.physics.M0 - (y1[n + 1] - y0[n + 1]) * self.physics.M0)
        through = float((y1[n] + y1[n + 1]) * self.physics.M0)
        scale = max(abs(stored), abs(inflow), through, 1e-300)
        return {
            "stored_change_kg": stored,
            "net_inflow_kg": inflow,
            "supplied_kg": float(y1[n] * self.physics.M0),
            "vented_kg": float(y1[n + 1] * self.physics.M0),
            "relative_error": abs(stored - inflow) / scale,
        }


def _sub_assembly(asm: Assembly, nodes: np.ndarray, valves: list[int]) -> Assembly:
    """The part of ``asm`` on ``nodes`` (a connected component) with the solenoids ``valves``."""
    where = {int(g): i for i, g in enumerate(nodes)}
    keep = [j for j, (a, b) in enumerate(zip(asm.link_a, asm.link_b)) if int(a) in where and int(b) in where]
    return Assembly(
        node_names=[asm.node_names[g] for g in nodes],
        volume_m3=asm.volume_m3[nodes],
        actuator_nodes={where[g]: v for g, v in asm.actuator_nodes.items() if g in where},
        link_a=np.array([where[int(asm.link_a[j])] for j in keep], dtype=int),
        link_b=np.array([where[int(asm.link_b[j])] for j in keep], dtype=int),
        link_r=asm.link_r[keep],
        link_l=asm.link_l[keep],
        valve_node=[where[asm.valve_node[k]] for k in valves],
        valve_series_r=[asm.valve_series_r[k] for k in valves],
        segments={},
        pieces=[],
        components=[0] * len(nodes),
    )


@dataclass(eq=False)
class _Part:
    """One connected component's piecewise dense solution (None: no valve, it stays at rest)."""

    nodes: np.ndarray
    bounds: list[float]
    sols: list | None
    m_scale: float  # its quadratures' mass scale

    def y(self, t: float) -> np.ndarray:
        k = min(max(bisect_right(self.bounds, t) - 1, 0), len(self.sols) - 1)
        return self.sols[k](t)


def _integrate_part(net, asm: Assembly, t_end_s: float, method: str, stats: dict, progress) -> tuple:
    from scipy.integrate import solve_ivp

    ph = _Physics(net, asm)
    switches = sorted(
        ((k, tc, ts, s) for k, sv in enumerate(net.solenoids) for tc, ts, s in sv.actual_switches(t_end_s)),
        key=lambda x: (x[2], x[0]),
    )
    bounds = sorted({0.0, t_end_s} | {ts for _, _, ts, _ in switches if 0.0 < ts < t_end_s})
    n = asm.n_nodes
    y = np.ones(n + ph.nq + 2)
    y[n:] = 0.0  # link flows and quadratures start at 0
    jac = AnalyticJacobian(ph, dense=method == "LSODA")
    sols = []
    sw = 0
    for a, b in zip(bounds[:-1], bounds[1:]):
        while sw < len(switches) and switches[sw][2] <= a:
            ph.valve_state[switches[sw][0]] = switches[sw][3]
            sw += 1
        try:
            sol = solve_ivp(ph.rhs, (a, b), y, method=method, jac=jac, dense_output=True, rtol=net.rtol, atol=net.atol)
        except (FloatingPointError, ValueError, ZeroDivisionError) as exc:
            raise NetworkSolveError(
                f"solve_ivp ({method}) stopped in [{a * 1e3:.6g}, {b * 1e3:.6g}] ms: {exc}"
            ) from exc
        if not sol.success:
            raise NetworkSolveError(f"solve_ivp ({method}) failed in [{a * 1e3:.6g}, {b * 1e3:.6g}] ms: {sol.message}")
        y = sol.y[:, -1].copy()
        sols.append(sol.sol)
        stats["segments"] += 1
        stats["steps"] += int(sol.t.size - 1)
        stats["nfev"] += int(sol.nfev)
        stats["njev"] += int(sol.njev)
        stats["nlu"] += int(sol.nlu)
        if progress is not None:
            progress(1, t_ms=f"{b * 1e3:.4g}")
    stats["states"] += ph.nq
    return bounds[:-1], sols, ph.M0


def integrate(net, asm: Assembly, t_end_s: float, *, method: str = "LSODA", progress=None) -> NetworkSolution:
    """Integrate ``net`` over [0, t_end] from rest (module docstring). Connected components that
    share no node (the three lines of a pump) are independent ODE systems and are integrated
    one by one, each restarted only at its own valves' switches."""
    if method not in ("BDF", "Radau", "LSODA"):
        raise ValueError(f"`method` = {method!r}; allowed: 'LSODA', 'BDF', 'Radau'")
    single_thread_openblas()  # the same answer for any core count (pneumact_common.blas)
    ph = _Physics(net, asm)
    switches = []
    for k, sv in enumerate(net.solenoids):
        for tc, ts, s in sv.actual_switches(t_end_s):
            switches.append((k, tc, ts, s))
    switches.sort(key=lambda x: (x[2], x[0]))
    n = asm.n_nodes
    stats = {"states": n + 2, "nodes": n, "components": 0, "segments": 0, "steps": 0, "nfev": 0, "njev": 0, "nlu": 0}
    comps = np.asarray(asm.components)
    parts = []
    t0 = time.perf_counter()
    for c in sorted(set(asm.components)):
        nodes = np.flatnonzero(comps == c)
        valves = [k for k, i in enumerate(asm.valve_node) if comps[i] == c]
        stats["components"] += 1
        if not valves:
            parts.append(_Part(nodes, [0.0], None, 1.0))
            continue
        sub_net = dataclasses.replace(net, solenoids=tuple(net.solenoids[k] for k in valves))
        bounds, sols, m_scale = _integrate_part(
            sub_net, _sub_assembly(asm, nodes, valves), t_end_s, method, stats, progress
        )
        parts.append(_Part(nodes, bounds, sols, m_scale))
    stats["wall_s"] = time.perf_counter() - t0
    bounds = sorted({b for p in parts for b in p.bounds})
    return NetworkSolution(asm, ph, t_end_s, bounds, parts, switches, stats)
