r"""Physical poppet-valve surrogate: mass flow ṁ(p_up, p_down, opening) and Rv(opening, ΔP).

It replaces the paper's Fluent runs (Liu, Li & Bao 2015, eq 3 and Fig 6) with the poppet model of
docs/physics.md §4.1: a poppet over a round seat port of diameter d_s with stroke x = s·x_max, an
inertial (orifice) part of effective area C_dA (curtain and port in series) and a laminar radial
gap over the seat land, R_gap = 6 μ ln(r_o/r_i)/(π x³), optionally with first-order slip.

Two flow variants (docs/physics.md §3.1):

- **incompressible** (the paper's convention, ρ = 1.160 kg/m³): ΔP = (Ri + R_gap) Q + ρ Q²/(2 (C_dA)²),
  solved in closed form;
- **compressible**: isentropic orifice with choking, isothermal laminar gap and (optionally) the
  channel in series, solved as one monotone root find on ṁ (the laminar elements marched in closed
  form from both ends; Newton safeguarded by bisection inside a bracket).

Reverse flow (p_down > p_up, venting) passes the same elements in the opposite order and gives a
negative ṁ; the orifice discharges with the same C_dA in both directions. Valve-map resistances
Rv(s, ΔP) are valve-only, ΔP/Q with Q = ṁ/ρ_ref (ρ_ref = 1.160 kg/m³); the compressible entry
has upstream p_atm + ΔP and downstream p_atm. The calibration to the paper's resistances is
:mod:`cfd_surrogate.calibration`.

References
----------
.. [1] Liu, Li & Bao 2015, J. Lab. Autom., eq 1–3 and Fig 6.
.. [2] H. Bruus, *Theoretical Microfluidics*, Oxford 2008, ch. 3 and 4.
.. [3] F. M. White, *Fluid Mechanics*, ch. 9 (isentropic flow, choking); *Viscous Fluid Flow*
   (laminar duct and gap flows).
.. [4] G. Karniadakis, A. Beskok, N. Aluru, *Microflows and Nanoflows*, 2005, ch. 4
   (first-order slip in pressure-driven gas flow).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from pneumact_common.checks import check_nonnegative as _check_nonnegative
from pneumact_common.checks import check_positive as _check_positive

from .gas import P_ATM_PA, Gas
from .valve_kernel import FlowKernel
from .valve_map import ValveMap

log = logging.getLogger(__name__)

#: Flow variants of the valve model.
VARIANTS = ("compressible", "incompressible")

#: Default discharge coefficient of the curtain and port (physics.md §4.1).
DISCHARGE_COEFFICIENT = 0.7
#: Default ratio of the seat-land outer to inner radius r_o/r_i (physics.md §4.1).
LAND_RATIO = 2.0

#: Default grid of a valve map: openings [-] and valve pressure drops [Pa] (physics.md §4.2).
DEFAULT_OPENINGS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
DEFAULT_DPS_PA = (5e3, 10e3, 20e3, 40e3, 60e3, 80e3, 100e3, 120e3, 150e3, 200e3)

_REL_TOL = 1e-13  # relative convergence of the ṁ iteration
_MAX_ITER = 100


def _check_opening(opening: float) -> float:
    s = float(opening)
    if not (0.0 < s <= 1.0):
        raise ValueError(f"`opening` = {s} is outside the allowed range 0 < opening ≤ 1")
    return s


def _check_variant(variant: str) -> str:
    if variant not in VARIANTS:
        raise ValueError(f"`variant` = {variant!r} is not one of {', '.join(map(repr, VARIANTS))}")
    return variant


@dataclass(frozen=True)
class PoppetValve:
    """A poppet (flapper) valve over a round seat port (physics.md §4.1; SI, suffix = unit).

    Parameters
    ----------
    port_diameter_m
        Seat port diameter d_s [m], > 0.
    stroke_max_m
        Stroke at full opening x_max [m], > 0; the stroke is x = opening·x_max.
    discharge_coefficient
        C_d of the curtain and the port, 0 < C_d ≤ 1. Default 0.7.
    land_ratio
        Seat land outer/inner radius r_o/r_i, > 1. Default 2.
    slip
        First-order slip in the laminar gap (conductance × (1 + 6λ/x)). Default False.
    gas
        Gas properties (:class:`~cfd_surrogate.gas.Gas`, N2 by default).
    provenance
        How the valve was obtained (e.g. the calibration preset and its targets); not
        compared.

    Raises
    ------
    ValueError
        A parameter is outside its range (the message names it).

    Notes
    -----
    First-order slip is a correction valid for gap Knudsen numbers λ/x ≲ 0.1. With the
    calibrated sizes (x_max ≈ 1.7 µm) Kn ≈ 0.04 at full opening but ≈ 0.4–0.8 at s = 0.05–0.1,
    where the slip result is only indicative (transition regime).
    """

    port_diameter_m: float
    stroke_max_m: float
    discharge_coefficient: float = DISCHARGE_COEFFICIENT
    land_ratio: float = LAND_RATIO
    slip: bool = False
    gas: Gas = field(default_factory=Gas)
    provenance: Mapping[str, object] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("port_diameter_m", _check_positive("port_diameter_m", self.port_diameter_m))
        set_("stroke_max_m", _check_positive("stroke_max_m", self.stroke_max_m))
        cd = float(self.discharge_coefficient)
        if not (0.0 < cd <= 1.0):
            raise ValueError(f"`discharge_coefficient` = {cd} is outside the allowed range 0 < C_d ≤ 1")
        set_("discharge_coefficient", cd)
        lr = float(self.land_ratio)
        if not (math.isfinite(lr) and lr > 1.0):
            raise ValueError(f"`land_ratio` = {lr} is outside the allowed range r_o/r_i > 1")
        set_("land_ratio", lr)
        if not isinstance(self.slip, (bool, np.bool_)):
            raise ValueError(f"`slip` = {self.slip!r} must be True or False")
        set_("slip", bool(self.slip))
        if not isinstance(self.gas, Gas):
            raise ValueError(f"`gas` must be a cfd_surrogate.gas.Gas, got {type(self.gas).__name__}")
        set_("provenance", dict(self.provenance))
        # derived constants of the scalar kernel (not fields)
        g = self.gas.gamma
        set_("_rt", self.gas.rt_j_kg)
        set_("_k_orifice", 2.0 * g / ((g - 1.0) * self.gas.rt_j_kg))
        set_("_pr_crit", self.gas.critical_pressure_ratio)
        set_("_psi_crit", _psi(self.gas.critical_pressure_ratio, g))
        set_("_c_slip", self.gas.viscosity_pa_s * math.sqrt(math.pi * self.gas.rt_j_kg / 2.0))

    # ------------------------------------------------------------------ geometry
    @property
    def port_area_m2(self) -> float:
        """Port area A_p = π d_s²/4 [m²]."""
        return math.pi * self.port_diameter_m**2 / 4.0

    def stroke_m(self, opening: float) -> float:
        """Stroke x = opening·x_max [m]."""
        return _check_opening(opening) * self.stroke_max_m

    def curtain_area_m2(self, opening: float) -> float:
        """Curtain area A_c = π d_s x [m²]."""
        return math.pi * self.port_diameter_m * self.stroke_m(opening)

    def effective_area_m2(self, opening: float) -> float:
        """Effective orifice area C_dA with 1/(C_dA)² = 1/(C_d A_c)² + 1/(C_d A_p)² [m²].

        Notes
        -----
        This is eq 3's Av/√ε (Liu, Li & Bao 2015): only this combination is identifiable.
        """
        ac, ap = self.curtain_area_m2(opening), self.port_area_m2
        return self.discharge_coefficient * ac * ap / math.hypot(ac, ap)

    def gap_resistance_pa_s_per_m3(self, opening: float, *, p_mean_pa: float | None = None) -> float:
        """Laminar radial-gap resistance R_gap = 6 μ ln(r_o/r_i)/(π x³) [Pa·s/m³].

        Parameters
        ----------
        opening
            Opening degree s, 0 < s ≤ 1.
        p_mean_pa
            Mean absolute gas pressure in the gap [Pa], used only when ``slip`` is set: the
            resistance is then divided by 1 + 6 λ(p_mean)/x. Default p_atm.
        """
        x = self.stroke_m(opening)
        r = 6.0 * self.gas.viscosity_pa_s * math.log(self.land_ratio) / (math.pi * x**3)
        if self.slip:
            p = P_ATM_PA if p_mean_pa is None else _check_positive("p_mean_pa", p_mean_pa)
            r /= 1.0 + 6.0 * self.gas.mean_free_path_m(p) / x
        return r

    # ------------------------------------------------------------------ flows
    def mass_flow_kg_s(
        self,
        p_up_pa,
        p_down_pa,
        opening,
        *,
        ri_pa_s_per_m3: float = 0.0,
        channel_after: bool = True,
    ):
        """Compressible mass flow through the valve (and the channel, if given) [kg/s].

        Parameters
        ----------
        p_up_pa, p_down_pa
            Absolute pressures [Pa] on the supply side and on the chamber side, > 0.
        opening
            Opening degree s, 0 < s ≤ 1.
        ri_pa_s_per_m3
            Channel resistance Ri (eq 2) in series with the valve [Pa·s/m³], ≥ 0; 0 = valve
            only. The channel carries the isothermal laminar law ṁ = (p_a² − p_b²)/(2 R_s T Ri).
        channel_after
            True: the channel lies between the valve and the chamber (the paper's layout:
            supply → valve → channel → chamber). False: supply → channel → valve → chamber.

        Returns
        -------
        float or numpy.ndarray
            ṁ > 0 from ``p_up`` to ``p_down``, < 0 for reverse flow, exactly 0 when the
            pressures are equal. Arguments broadcast; a float for scalar arguments.

        Notes
        -----
        Isentropic orifice with choking + isothermal laminar gap (+ channel) in series,
        solved as one monotone root find on ṁ (module docstring; physics.md §3.1). Smooth
        (C¹ through the choking point, linear near zero flow because the laminar elements
        dominate there) and strictly monotone in the pressure difference.
        """
        ri = _check_nonnegative("ri_pa_s_per_m3", ri_pa_s_per_m3)
        if isinstance(p_up_pa, float | int) and isinstance(p_down_pa, float | int) and isinstance(opening, float | int):
            return self._mass_flow_scalar(float(p_up_pa), float(p_down_pa), float(opening), ri, channel_after)
        pu, pd, s = np.broadcast_arrays(
            np.asarray(p_up_pa, dtype=float), np.asarray(p_down_pa, dtype=float), np.asarray(opening, dtype=float)
        )
        out = np.empty(pu.shape)
        bad = ~((s > 0.0) & (s <= 1.0))
        if np.any(bad):
            raise ValueError(f"`opening` = {s[bad].flat[0]} is outside the allowed range 0 < opening ≤ 1")
        for si in np.unique(s):  # one kernel per opening, each on its pressures at once
            at = s == si
            out[at] = self.flow_kernel(float(si), ri_pa_s_per_m3=ri, channel_after=channel_after).array(pu[at], pd[at])
        return float(out) if out.ndim == 0 else out

    def flow_kernel(self, opening: float, *, ri_pa_s_per_m3: float = 0.0, channel_after: bool = True):
        """The series flow of one opening set up once (:class:`cfd_surrogate.valve_kernel.FlowKernel`):
        ``kernel.scalar(p_up, p_down)`` is :meth:`mass_flow_kg_s` for floats without the per-call
        set-up, ``kernel.array(p_up, p_down)`` the same root find vectorised over arrays."""
        return FlowKernel(self, opening, ri_pa_s_per_m3=ri_pa_s_per_m3, channel_after=channel_after)

    def _mass_flow_scalar(self, p_up: float, p_down: float, s: float, ri: float, channel_after: bool) -> float:
        return FlowKernel(self, s, ri_pa_s_per_m3=ri, channel_after=channel_after).scalar(p_up, p_down)

    def _series_flow(self, p_h: float, p_l: float, cda2: float, up: tuple, down: tuple) -> float:
        """ṁ ≥ 0 from p_h to p_l through ``up`` laminar elements (ordered from the high end),
        the orifice, and ``down`` laminar elements (ordered from the low end); each laminar
        element is (R, K): (P_in² − P_out²) = 2 R_s T R ṁ with P = p + K/2."""
        rt = self._rt
        gamma = self.gas.gamma
        e = (gamma - 1.0) / gamma
        pr_c = self._pr_crit
        psi_c = self._psi_crit
        ck = cda2 * self._k_orifice
        dp_total = p_h - p_l

        def residual(m):
            # march down from the high end: p_a and dp_a/dm
            drop_up, pa, dpa = 0.0, p_h, 0.0
            for r, k in up:
                pin = pa + 0.5 * k
                arg = pin * pin - 2.0 * rt * r * m
                if arg <= 0.25 * k * k:
                    return None
                pout = math.sqrt(arg)
                d = 2.0 * rt * r * m / (pin + pout)
                drop_up += d
                dpa = (pin * dpa - rt * r) / pout
                pa = p_h - drop_up
            drop_dn, pb, dpb = 0.0, p_l, 0.0
            for r, k in down:
                pout = pb + 0.5 * k
                pin = math.sqrt(pout * pout + 2.0 * rt * r * m)
                d = 2.0 * rt * r * m / (pin + pout)
                drop_dn += d
                dpb = (pout * dpb + rt * r) / pin
                pb = p_l + drop_dn
            diff = dp_total - drop_up - drop_dn
            if diff <= 0.0:
                return None
            delta = diff / pa
            if 1.0 - delta <= pr_c:  # choked: ṁ_o = C_dA p_a sqrt(k ψ_c)
                f = pa * pa * psi_c
                df = 2.0 * pa * psi_c * dpa
            else:
                pr = 1.0 - delta
                one_minus = -math.expm1(e * math.log1p(-delta))  # 1 − pr^((γ−1)/γ), no cancellation
                psi = pr ** (2.0 / gamma) * one_minus
                dpsi = (2.0 / gamma) * pr ** (2.0 / gamma - 1.0) - ((gamma + 1.0) / gamma) * pr ** (1.0 / gamma)
                f = pa * pa * psi
                df = (2.0 * pa * psi - pb * dpsi) * dpa + pa * dpsi * dpb
            return ck * f - m * m, ck * df - 2.0 * m

        # orifice alone across the full difference
        delta = dp_total / p_h
        if 1.0 - delta <= pr_c:
            m_orifice = math.sqrt(ck * p_h * p_h * psi_c)
        else:
            psi = (1.0 - delta) ** (2.0 / gamma) * -math.expm1(e * math.log1p(-delta))
            m_orifice = math.sqrt(ck * p_h * p_h * psi)
        # laminar elements alone (an upper bound with slip: the slip factor at its maximum, p_l)
        r_lam = 0.0
        for r, k in up + down:
            r_lam += r / (1.0 + k / (2.0 * p_l))
        if r_lam == 0.0:
            return m_orifice
        m_laminar = dp_total * (p_h + p_l) / (2.0 * rt * r_lam)
        lo, hi = 0.0, min(m_orifice, m_laminar)
        # start at the incompressible series solution of Δp = a Q² + b Q in mass-flow form
        m = 2.0 / (1.0 / m_laminar + math.sqrt(1.0 / m_laminar**2 + 4.0 / m_orifice**2))
        hi_tried = False
        for _ in range(_MAX_ITER):
            res = residual(m)
            if res is None:  # beyond the feasible range: ṁ too large
                hi = m
                m_new = 0.5 * (lo + hi)
            else:
                r2, dr2 = res
                if r2 == 0.0:
                    return m
                if r2 > 0.0:
                    lo = m
                else:
                    hi = m
                if dr2 < 0.0:
                    step = -r2 / dr2
                    if abs(step) <= _REL_TOL * m:  # Newton has converged
                        return min(max(m + step, lo), hi)
                    m_new = m + step
                else:
                    m_new = 0.5 * (lo + hi)
                if m_new >= hi and not hi_tried:
                    # the root may sit on the bracket end (choked orifice, no upstream element)
                    m_new, hi_tried = hi, True
                elif not (lo < m_new < hi):
                    m_new = 0.5 * (lo + hi)
            if hi - lo <= _REL_TOL * hi:
                return 0.5 * (lo + hi)
            m = m_new
        raise RuntimeError(
            f"valve flow did not converge in {_MAX_ITER} iterations (p_h = {p_h} Pa, p_l = {p_l} Pa, "
            f"bracket [{lo}, {hi}] kg/s)"
        )

    def volume_flow_incompressible_m3_s(
        self,
        dp_pa,
        opening,
        *,
        ri_pa_s_per_m3: float = 0.0,
        rho_kg_m3: float | None = None,
    ):
        """Volume flow of the incompressible series model (eq 1–3, paper convention) [m³/s].

        Solves ΔP = (Ri + R_gap) Q + ρ Q²/(2 (C_dA)²) in closed form,
        Q = 2ΔP/(b + sqrt(b² + 4 a |ΔP|)) with a = ρ/(2 (C_dA)²), b = Ri + R_gap
        (physics.md §3.1); signed like ΔP.

        Parameters
        ----------
        dp_pa
            Total pressure difference across channel + valve [Pa] (any sign).
        opening
            Opening degree s, 0 < s ≤ 1.
        ri_pa_s_per_m3
            Channel resistance in series [Pa·s/m³], ≥ 0.
        rho_kg_m3
            Density of eq 3 [kg/m³]; default the gas's reference density (1.160 for N2).
        """
        ri = _check_nonnegative("ri_pa_s_per_m3", ri_pa_s_per_m3)
        rho = self.gas.density_ref_kg_m3 if rho_kg_m3 is None else _check_positive("rho_kg_m3", rho_kg_m3)
        if isinstance(dp_pa, float | int) and isinstance(opening, float | int):  # fast scalar path
            s, dp = float(opening), float(dp_pa)
            if not (0.0 < s <= 1.0):
                raise ValueError(f"`opening` = {s} is outside the allowed range 0 < opening ≤ 1")
            if not math.isfinite(dp):
                raise ValueError(f"`dp_pa` = {dp} is not a finite number")
            a = rho / (2.0 * self.effective_area_m2(s) ** 2)
            b = ri + self.gap_resistance_pa_s_per_m3(s)
            return math.copysign(2.0 * abs(dp) / (b + math.sqrt(b * b + 4.0 * a * abs(dp))), dp) if dp else 0.0
        scalar = np.ndim(dp_pa) == 0 and np.ndim(opening) == 0
        dp, s = np.broadcast_arrays(np.asarray(dp_pa, dtype=float), np.asarray(opening, dtype=float))
        if np.any(~np.isfinite(dp)):
            raise ValueError(f"`dp_pa` = {dp[~np.isfinite(dp)].flat[0]} is not a finite number")
        bad = ~((s > 0.0) & (s <= 1.0))
        if np.any(bad):
            raise ValueError(f"`opening` = {s[bad].flat[0]} is outside the allowed range 0 < opening ≤ 1")
        x = s * self.stroke_max_m
        ac = math.pi * self.port_diameter_m * x
        ap = self.port_area_m2
        cda2 = (self.discharge_coefficient * ac * ap) ** 2 / (ac * ac + ap * ap)
        r_gap = 6.0 * self.gas.viscosity_pa_s * math.log(self.land_ratio) / (math.pi * x**3)
        if self.slip:
            r_gap = r_gap / (1.0 + 6.0 * self.gas.mean_free_path_m(P_ATM_PA) / x)
        a = rho / (2.0 * cda2)
        b = ri + r_gap
        adp = np.abs(dp)
        q = np.sign(dp) * 2.0 * adp / (b + np.sqrt(b * b + 4.0 * a * adp))
        return float(q) if scalar else q

    # ------------------------------------------------------------------ resistances
    def resistance_pa_s_per_m3(self, opening, dp_pa, *, variant: str = "compressible", p_atm_pa: float = P_ATM_PA):
        """Valve-only resistance Rv = ΔP/Q [Pa·s/m³] (physics.md §4.1).

        Parameters
        ----------
        opening
            Opening degree s, 0 < s ≤ 1.
        dp_pa
            Pressure drop across the valve [Pa], > 0.
        variant
            ``"compressible"``: Q = ṁ(p_atm + ΔP → p_atm)/ρ_ref; ``"incompressible"``: the
            closed form of eq 3 with the laminar gap, ρ = ρ_ref.
        p_atm_pa
            Downstream absolute pressure of the compressible variant [Pa].
        """
        _check_variant(variant)
        scalar = np.ndim(dp_pa) == 0 and np.ndim(opening) == 0
        if scalar and variant == "compressible":
            # the scalar root find: the array one pays its set-up and per-iteration array work
            # whatever the size, and the calibration's nested root finds call this many times
            dp, p_atm = float(dp_pa), _check_positive("p_atm_pa", p_atm_pa)
            if not (math.isfinite(dp) and dp > 0.0):
                raise ValueError(f"`dp_pa` = {dp} is outside the allowed range: a finite ΔP > 0 Pa")
            return dp / (self.mass_flow_kg_s(p_atm + dp, p_atm, float(opening)) / self.gas.density_ref_kg_m3)
        s, dp = np.broadcast_arrays(np.asarray(opening, dtype=float), np.asarray(dp_pa, dtype=float))
        bad = ~(np.isfinite(dp) & (dp > 0.0))
        if np.any(bad):
            raise ValueError(f"`dp_pa` = {dp[bad].flat[0]} is outside the allowed range: a finite ΔP > 0 Pa")
        if variant == "incompressible":
            q = self.volume_flow_incompressible_m3_s(dp, s)
        else:
            p_atm = _check_positive("p_atm_pa", p_atm_pa)
            q = self.mass_flow_kg_s(p_atm + dp, np.full(dp.shape, p_atm), s) / self.gas.density_ref_kg_m3
        rv = dp / q
        return float(rv) if scalar else rv

    def table(
        self,
        openings: Sequence[float] = DEFAULT_OPENINGS,
        dps_pa: Sequence[float] = DEFAULT_DPS_PA,
        variant: str = "compressible",
        *,
        p_atm_pa: float = P_ATM_PA,
    ) -> ValveMap:
        """The resistance map Rv(opening, ΔP) of this valve as a :class:`ValveMap`.

        Parameters
        ----------
        openings, dps_pa
            Grid axes (strictly ascending; 0 < s ≤ 1, ΔP > 0 Pa).
        variant
            ``"compressible"`` or ``"incompressible"`` (see :meth:`resistance_pa_s_per_m3`).
        """
        _check_variant(variant)
        s = np.asarray(openings, dtype=float)
        dp = np.asarray(dps_pa, dtype=float)
        rv = self.resistance_pa_s_per_m3(s[:, None], dp[None, :], variant=variant, p_atm_pa=p_atm_pa)
        prov = {
            "model": "cfd_surrogate.valve.PoppetValve",
            "variant": variant,
            "port_diameter_m": self.port_diameter_m,
            "stroke_max_m": self.stroke_max_m,
            "discharge_coefficient": self.discharge_coefficient,
            "land_ratio": self.land_ratio,
            "slip": self.slip,
            "p_atm_pa": p_atm_pa,
            "density_ref_kg_m3": self.gas.density_ref_kg_m3,
        }
        prov.update({f"calibration_{k}": v for k, v in self.provenance.items()})
        return ValveMap(opening=s, dp_pa=dp, rv_pa_s_per_m3=rv, provenance=prov)


def _psi(pr: float, gamma: float) -> float:
    """Isentropic nozzle function pr^(2/γ) − pr^((γ+1)/γ)."""
    return pr ** (2.0 / gamma) - pr ** ((gamma + 1.0) / gamma)
