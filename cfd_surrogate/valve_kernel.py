r"""The compressible series flow of one valve opening, set up once and evaluated many times.

:meth:`cfd_surrogate.valve.PoppetValve.mass_flow_kg_s` recomputes the opening's geometry
(curtain and port areas, C_dA, the gap resistance) and checks its arguments on every call. A
transient of the system model asks for ṁ(p_supply, p2) at one opening hundreds of times, and
its output samples ask for it on a whole array of chamber pressures. :class:`FlowKernel` holds
the elements of one opening (C_dA², the laminar elements in both flow directions) and gives

- :meth:`FlowKernel.scalar`: the same root find as the valve's scalar path
  (:meth:`PoppetValve._series_flow`, one monotone Newton iteration on ṁ safeguarded by
  bisection, physics.md §3.1), without the per-call set-up;
- :meth:`FlowKernel.array`: the same iteration run on numpy arrays, every element with its
  own bracket [lo, hi], Newton step, bisection fallback and convergence test
  (|step| ≤ 1e-13 ṁ or a bracket narrower than 1e-13 of its upper end). Its ṁ agree with the
  scalar path's to the iteration tolerance (≲ 1e-12 relative;
  tests/cfd_surrogate/test_valve_kernel.py).

The residual is the one of :mod:`cfd_surrogate.valve` (its module docstring): march the laminar
elements in closed form from both ends, p_in² − p_out² = 2 R_s T R ṁ (P = p + K/2 with slip),
then r(ṁ) = ṁ_o(p_a, p_b)² − ṁ², with the isentropic orifice with choking
(White, *Fluid Mechanics*, ch. 9).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FlowKernel"]

_REL_TOL = 1e-13  # as cfd_surrogate.valve._REL_TOL
_MAX_ITER = 100


class FlowKernel:
    """ṁ(p_up, p_down) [kg/s] through ``valve`` at one ``opening`` with the channel ``ri`` in series.

    Parameters
    ----------
    valve
        A :class:`cfd_surrogate.valve.PoppetValve`.
    opening
        Opening degree s, 0 < s ≤ 1.
    ri_pa_s_per_m3
        Channel resistance in series [Pa·s/m³], ≥ 0 (0 = valve only).
    channel_after
        As in :meth:`PoppetValve.mass_flow_kg_s`.
    """

    def __init__(self, valve, opening: float, *, ri_pa_s_per_m3: float = 0.0, channel_after: bool = True):
        s = float(opening)
        if not (0.0 < s <= 1.0):
            raise ValueError(f"`opening` = {s} is outside the allowed range 0 < opening ≤ 1")
        ri = float(ri_pa_s_per_m3)
        if not (math.isfinite(ri) and ri >= 0.0):
            raise ValueError(f"`ri_pa_s_per_m3` = {ri} is outside the allowed range: a finite number ≥ 0")
        self.valve = valve
        x = s * valve.stroke_max_m
        ac = math.pi * valve.port_diameter_m * x
        ap = valve.port_area_m2
        self.cda2 = (valve.discharge_coefficient * ac * ap) ** 2 / (ac * ac + ap * ap)
        r_gap = 6.0 * valve.gas.viscosity_pa_s * math.log(valve.land_ratio) / (math.pi * x**3)
        k_gap = 12.0 * valve._c_slip / x if valve.slip else 0.0
        gap = (r_gap, k_gap)
        chan = ((ri, 0.0),) if ri > 0.0 else ()
        # forward: supply -> [channel] -> orifice -> gap -> [channel] -> chamber
        self.fwd = (() if channel_after else chan, (chan + (gap,)) if channel_after else (gap,))
        # reverse: chamber -> [channel] -> gap -> orifice -> [channel] -> supply
        self.rev = ((chan + (gap,)) if channel_after else (gap,), () if channel_after else chan)

    # ------------------------------------------------------------------ scalar
    def scalar(self, p_up: float, p_down: float) -> float:
        """ṁ > 0 from ``p_up`` to ``p_down`` (absolute Pa, finite, > 0), < 0 for reverse flow."""
        if not (0.0 < p_up < math.inf):
            raise ValueError(f"`p_up_pa` = {p_up} is outside the allowed range: a finite pressure > 0 Pa")
        if not (0.0 < p_down < math.inf):
            raise ValueError(f"`p_down_pa` = {p_down} is outside the allowed range: a finite pressure > 0 Pa")
        if p_up > p_down:
            return self.valve._series_flow(p_up, p_down, self.cda2, *self.fwd)
        if p_up < p_down:
            return -self.valve._series_flow(p_down, p_up, self.cda2, *self.rev)
        return 0.0

    # ------------------------------------------------------------------ arrays
    def array(self, p_up, p_down) -> np.ndarray:
        """ṁ for broadcast arrays of absolute pressures (the same rules as :meth:`scalar`)."""
        pu, pd = np.broadcast_arrays(np.asarray(p_up, dtype=float), np.asarray(p_down, dtype=float))
        for name, p in (("p_up_pa", pu), ("p_down_pa", pd)):
            bad = ~(np.isfinite(p) & (p > 0.0))
            if np.any(bad):
                raise ValueError(f"`{name}` = {p[bad].flat[0]} is outside the allowed range: a finite pressure > 0 Pa")
        out = np.zeros(pu.shape)
        fwd, rev = pu > pd, pu < pd
        if np.any(fwd):
            out[fwd] = self._series_array(pu[fwd], pd[fwd], *self.fwd)
        if np.any(rev):
            out[rev] = -self._series_array(pd[rev], pu[rev], *self.rev)
        return out

    def _residual(self, m, p_h, p_l, up, down):
        """(r, dr/dṁ, feasible) of the series at trial flows ``m`` (arrays)."""
        v = self.valve
        rt, gamma = v._rt, v.gas.gamma
        e = (gamma - 1.0) / gamma
        ok = np.ones(m.shape, dtype=bool)
        drop_up, pa, dpa = np.zeros(m.shape), p_h, np.zeros(m.shape)
        for r, k in up:
            pin = pa + 0.5 * k
            arg = pin * pin - 2.0 * rt * r * m
            ok &= arg > 0.25 * k * k
            pout = np.sqrt(np.where(ok, arg, 1.0))
            drop_up = drop_up + 2.0 * rt * r * m / (pin + pout)
            dpa = (pin * dpa - rt * r) / pout
            pa = p_h - drop_up
        drop_dn, pb, dpb = np.zeros(m.shape), p_l, np.zeros(m.shape)
        for r, k in down:
            pout = pb + 0.5 * k
            pin = np.sqrt(pout * pout + 2.0 * rt * r * m)
            drop_dn = drop_dn + 2.0 * rt * r * m / (pin + pout)
            dpb = (pout * dpb + rt * r) / pin
            pb = p_l + drop_dn
        diff = (p_h - p_l) - drop_up - drop_dn
        ok &= diff > 0.0
        pa = np.where(ok, pa, 1.0)
        delta = np.where(ok, diff, 0.0) / pa
        choked = 1.0 - delta <= v._pr_crit
        pr = np.where(choked, 1.0, 1.0 - delta)
        one_minus = -np.expm1(e * np.log1p(-np.where(choked, 0.0, delta)))
        psi = pr ** (2.0 / gamma) * one_minus
        dpsi = (2.0 / gamma) * pr ** (2.0 / gamma - 1.0) - ((gamma + 1.0) / gamma) * pr ** (1.0 / gamma)
        psi_c = v._psi_crit
        f = np.where(choked, pa * pa * psi_c, pa * pa * psi)
        df = np.where(choked, 2.0 * pa * psi_c * dpa, (2.0 * pa * psi - pb * dpsi) * dpa + pa * dpsi * dpb)
        ck = self.cda2 * v._k_orifice
        return ck * f - m * m, ck * df - 2.0 * m, ok

    def _series_array(self, p_h, p_l, up, down) -> np.ndarray:
        """ṁ ≥ 0 from p_h to p_l (arrays, p_h > p_l): the iteration of ``PoppetValve._series_flow``
        element by element."""
        v = self.valve
        rt, gamma, pr_c = v._rt, v.gas.gamma, v._pr_crit
        e = (gamma - 1.0) / gamma
        ck = self.cda2 * v._k_orifice
        dp_total = p_h - p_l
        delta = dp_total / p_h
        choked = 1.0 - delta <= pr_c
        with np.errstate(invalid="ignore", divide="ignore"):
            psi = np.where(
                choked,
                v._psi_crit,
                (1.0 - np.where(choked, 0.0, delta)) ** (2.0 / gamma)
                * -np.expm1(e * np.log1p(-np.where(choked, 0.0, delta))),
            )
        m_orifice = np.sqrt(ck * p_h * p_h * psi)
        r_lam = np.zeros(p_h.shape)
        for r, k in up + down:
            r_lam = r_lam + r / (1.0 + k / (2.0 * p_l))
        if not (up or down):
            return m_orifice
        m_laminar = dp_total * (p_h + p_l) / (2.0 * rt * r_lam)
        lo, hi = np.zeros(p_h.shape), np.minimum(m_orifice, m_laminar)
        m = 2.0 / (1.0 / m_laminar + np.sqrt(1.0 / m_laminar**2 + 4.0 / m_orifice**2))
        out = np.full(p_h.shape, np.nan)
        active = np.ones(p_h.shape, dtype=bool)
        hi_tried = np.zeros(p_h.shape, dtype=bool)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            for _ in range(_MAX_ITER):
                r2, dr2, ok = self._residual(m, p_h, p_l, up, down)
                infeasible = active & ~ok
                hi = np.where(infeasible, m, hi)
                fe = active & ok
                exact = fe & (r2 == 0.0)
                out = np.where(exact, m, out)
                lo = np.where(fe & (r2 > 0.0), m, lo)
                hi = np.where(fe & (r2 < 0.0), m, hi)
                newton = fe & ~exact & (dr2 < 0.0)
                step = np.where(newton, -r2 / np.where(newton, dr2, -1.0), 0.0)
                conv = newton & (np.abs(step) <= _REL_TOL * m)
                out = np.where(conv, np.minimum(np.maximum(m + step, lo), hi), out)
                active &= ~(exact | conv)
                mid = 0.5 * (lo + hi)
                m_new = np.where(newton, m + step, mid)
                try_hi = fe & active & (m_new >= hi) & ~hi_tried
                hi_tried |= try_hi
                outside = fe & ~try_hi & ~((lo < m_new) & (m_new < hi))
                m_new = np.where(try_hi, hi, np.where(outside | infeasible, mid, m_new))
                narrow = active & (hi - lo <= _REL_TOL * hi)
                out = np.where(narrow, mid, out)
                active &= ~narrow
                if not active.any():
                    return out
                m = np.where(active, m_new, m)
        i = int(np.flatnonzero(active)[0])
        raise RuntimeError(
            f"valve flow did not converge in {_MAX_ITER} iterations (p_h = {p_h[i]} Pa, p_l = {p_l[i]} Pa, "
            f"bracket [{lo[i]}, {hi[i]}] kg/s)"
        )
