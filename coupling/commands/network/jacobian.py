r"""Jacobians of the network right-hand side (:meth:`coupling.commands.network.solve._Physics.rhs`).

:class:`AnalyticJacobian` (the solver's default) differentiates the element laws in closed form,
in the scaled state y = [m_i/m_i⁰, ṁ_j/ṁ_j⁰, M_sup/M⁰, M_vent/M⁰] of :mod:`coupling.commands.network.solve`:

- node pressure from mass: ∂p_i/∂y_i = m_i⁰ / (dm/dp)_i with dm/dp = ρ'(p) V_i for a gas node and
  ρ'(p) (V_i + Σ Vm) + ρ(p) Σ C_m for an actuator node (C_m = dVm/dP, the membrane compliance;
  0 beyond the law's range, where Vm is held constant);
- laminar link ṁ = (p_a² − p_b²)/(2 R_s T R): ∂ṁ/∂p_a = p_a/(R_s T R), ∂ṁ/∂p_b = −p_b/(R_s T R)
  (physics.md §3.1);
- inertial tube segment L dṁ/dt = p_a − p_b − R ṁ/ρ̄, ρ̄ = (p_a + p_b)/(2 R_s T):
  ∂/∂p_a = (1 + R ṁ/(2 R_s T ρ̄²))/L, ∂/∂p_b = (−1 + R ṁ/(2 R_s T ρ̄²))/L, ∂/∂ṁ = −R/(ρ̄ L);
- solenoid flow (ISO 6358, the poppet surrogate, either in series with a lumped resistance): a
  one-sided difference of the scalar law in its outlet pressure, with the step the grouped
  difference below takes in that column (the ISO 6358 subsonic branch has an infinite slope at
  zero pressure drop, so no closed form is better behaved there).

The cumulative supplied/vented masses enter no right-hand side: their columns are zero.
:class:`GroupedJacobian` is the sparse finite-difference Jacobian on the same pattern (Curtis,
Powell & Reid 1974), kept as the independent check of the analytic one (tests) and as an option.
Both return a dense array (LSODA) or a CSC matrix (BDF, Radau).
"""

from __future__ import annotations

import numpy as np

__all__ = ["AnalyticJacobian", "GroupedJacobian", "FD_STEP"]

FD_STEP = 1.5e-8  # relative step of the finite differences (≈ √machine-ε)


class AnalyticJacobian:
    """∂f/∂y of :meth:`_Physics.rhs` in closed form (module docstring). The entries' positions
    are fixed by the assembly (both quadrature rows of every valve are kept, the inactive one
    0), so they are computed once and every evaluation only fills in the values."""

    def __init__(self, ph, dense: bool = False):
        self.ph, self.dense = ph, dense
        asm = ph.asm
        n, nq = self.n, self.nq = asm.n_nodes, ph.nq
        self.size = n + nq + 2
        lam = np.ones(asm.link_a.size, dtype=bool)
        lam[ph.inert] = False
        self.la, self.lb = asm.link_a[lam], asm.link_b[lam]
        self.c = ph.coef[lam]
        la, lb, ia, ib, k = self.la, self.lb, ph.ia, ph.ib, n + np.arange(nq)
        vn = np.array(asm.valve_node, dtype=int)
        sup, vent = np.full(vn.size, n + nq), np.full(vn.size, n + nq + 1)
        rows = [lb, lb, la, la, ib, ia, k, k, k, vn, sup, vent]
        cols = [la, lb, la, lb, k, k, ia, ib, k, vn, vn, vn]
        self.rows = np.concatenate(rows).astype(int)
        self.cols = np.concatenate(cols).astype(int)
        self.flat = self.rows * self.size + self.cols
        m0 = ph.m0
        # constant factors of the entries (module docstring)
        self.f_lam = (1.0 / m0[lb], 1.0 / m0[la])
        self.q_entries = np.concatenate([ph.q_scale / m0[ib], -ph.q_scale / m0[ia]])
        self.evaluations = 0

    def dp_dy(self, p: np.ndarray) -> np.ndarray:
        """∂p_i/∂y_i of every node at pressures p (module docstring)."""
        ph = self.ph
        dmdp = ph.drho_dp(p) * ph.vol
        for i in ph.act_idx:
            pi = float(p[i])
            P = pi - ph.p_atm
            vm = cm = 0.0
            for law, cap in ph.act_caps[int(i)]:
                vm += law.volume_m3(min(max(P, -cap), cap))
                if -cap < P < cap:
                    cm += law.compliance_m3_per_pa(P)
            dmdp[i] = ph.drho_dp(pi) * (ph.vol[i] + vm) + ph.rho(pi) * cm
        return ph.m0 / dmdp

    def __call__(self, t, y):
        ph, n, nq = self.ph, self.n, self.nq
        p = ph.pressures(y[:n] * ph.m0)
        g = self.dp_dy(p)
        la, lb = self.la, self.lb
        da = 2.0 * self.c * p[la] * g[la]  # ∂ṁ/∂y_a of the laminar links (ṁ out of a, into b)
        db = -2.0 * self.c * p[lb] * g[lb]  # ∂ṁ/∂y_b
        fb, fa = self.f_lam
        parts = [da * fb, db * fb, -da * fa, -db * fa]
        if nq:
            ia, ib, qs = ph.ia, ph.ib, ph.q_scale
            q = y[n : n + nq] * qs
            pa, pb = p[ia], p[ib]
            rho = (pa + pb) / (2.0 * ph.rt)
            R, L = ph.r_inert, ph.l_inert
            w = R * q / (2.0 * ph.rt * rho * rho)
            parts += [self.q_entries, (1.0 + w) / (L * qs) * g[ia], (-1.0 + w) / (L * qs) * g[ib], -R / (rho * L)]
        nv = len(ph.valves)
        dq = np.empty(nv)
        for kv, i in ph.valves:
            h = FD_STEP * max(abs(float(y[i])), 1.0)
            pi = float(p[i])
            dq[kv] = (ph.valve_flow(kv, pi + g[i] * h) - ph.valve_flow(kv, pi)) / h
        on = np.array(ph.valve_state, dtype=bool)
        vn = np.array(ph.asm.valve_node, dtype=int)
        parts += [dq / ph.m0[vn], np.where(on, dq, 0.0) / ph.M0, np.where(on, 0.0, -dq) / ph.M0]
        vals = np.concatenate(parts)
        self.evaluations += 1
        if self.dense:
            return np.bincount(self.flat, vals, minlength=self.size * self.size).reshape(self.size, self.size)
        from scipy.sparse import csc_matrix  # heavy: imported where used

        return csc_matrix((vals, (self.rows, self.cols)), shape=(self.size, self.size))


class GroupedJacobian:
    """Sparse finite-difference Jacobian of the RHS on the pattern of :meth:`Assembly.sparsity`
    (Curtis, Powell & Reid 1974: columns that share no row are perturbed together, so a
    Jacobian costs one RHS per colour, about 3 for a chain). The quadrature states' columns are
    structurally zero and are not perturbed (scipy's own num_jac would keep enlarging its step
    for such columns until it overflows on long runs)."""

    def __init__(self, fun, pattern, n_free: int, dense: bool = False):
        self.fun, self.dense = fun, dense
        pat = pattern.tocsc()
        self.n = pat.shape[0]
        self.rows = [pat.indices[pat.indptr[j] : pat.indptr[j + 1]] for j in range(n_free)]
        row_sets = [set(r.tolist()) for r in self.rows]
        groups: list[list[int]] = []
        used: list[set] = []
        for j in range(n_free):
            for g, u in zip(groups, used):
                if not (row_sets[j] & u):
                    g.append(j)
                    u |= row_sets[j]
                    break
            else:
                groups.append([j])
                used.append(set(row_sets[j]))
        self.groups = [np.array(g, dtype=int) for g in groups]
        self.coo_rows = np.concatenate([self.rows[j] for j in range(n_free)]) if n_free else np.zeros(0, int)
        self.coo_cols = (
            np.concatenate([np.full(self.rows[j].size, j) for j in range(n_free)]) if n_free else np.zeros(0, int)
        )
        self.pos = np.concatenate([[0], np.cumsum([r.size for r in self.rows])]).astype(int)
        self.evaluations = 0

    def __call__(self, t, y):
        f0 = self.fun(t, y)
        vals = np.empty(self.coo_rows.size)
        pos = self.pos
        for g in self.groups:
            h = FD_STEP * np.maximum(np.abs(y[g]), 1.0)
            yp = y.copy()
            yp[g] += h
            h = yp[g] - y[g]  # the step actually taken
            df = self.fun(t, yp) - f0
            for j, hj in zip(g, h):
                vals[pos[j] : pos[j + 1]] = df[self.rows[j]] / hj
        self.evaluations += 1
        if self.dense:
            out = np.zeros((self.n, self.n))
            out[self.coo_rows, self.coo_cols] = vals
            return out
        from scipy.sparse import csc_matrix  # heavy: imported where used

        return csc_matrix((vals, (self.coo_rows, self.coo_cols)), shape=(self.n, self.n))
