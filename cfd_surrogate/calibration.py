"""Calibration of the poppet valve (:class:`cfd_surrogate.valve.PoppetValve`) to the paper's
total resistances.

:func:`calibrate_valve` fixes d_s and x_max (C_d = 0.7, land ratio 2) to the paper's total
resistances Rw = Ri + Rv(s, 80 kPa) by root finding (physics.md §4.1):

- preset ``"A"`` (two-point): Rw(1.0) = 2.87e13 and Rw(0.8) = 3.158e13 Pa·s/m³ (the latter from
  RwC0 = 0.6, physics.md §2.2);
- preset ``"B"`` (plateau): the curtain area equals the port area at s = 0.2 (so the valve is
  port-limited, "nearly constant above 20 %") and Rw(1.0) = 2.87e13.

The Ri to calibrate against is the one in use (eq 2 by default, the printed 1.57e12 under the
paper preset), so that either way Rw(1.0) and Rw(0.8) at 80 kPa are the paper's.

References
----------
.. [1] Liu, Li & Bao 2015, J. Lab. Autom., eq 1 and Fig 6c.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Mapping

from .gas import P_ATM_PA, Gas
from .valve import (
    DISCHARGE_COEFFICIENT,
    LAND_RATIO,
    PoppetValve,
    _check_nonnegative,
    _check_opening,
    _check_positive,
    _check_variant,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CalibrationPreset:
    """Targets of a valve calibration (total resistances Rw = Ri + Rv at ``dp_pa``).

    Parameters
    ----------
    name
        Preset name.
    kind
        ``"two-point"``: fit d_s and x_max to Rw(1.0) and Rw(``opening_2``);
        ``"plateau"``: A_c(``plateau_opening``) = A_p, and d_s from Rw(1.0).
    dp_pa
        Pressure drop of the targets [Pa] (80 kPa: an assumption, the paper does not state
        the ΔP of its Fig 6c; physics.md §4.1).
    rw_full_pa_s_per_m3
        Rw at full opening [Pa·s/m³] (2.87e13, the paper's Fig 6c).
    rw_2_pa_s_per_m3, opening_2
        Second point of the two-point kind (3.158e13 at 0.8, from RwC0 = 0.6).
    plateau_opening
        Opening at which the curtain area equals the port area (plateau kind).
    """

    name: str
    kind: str
    dp_pa: float = 80e3
    rw_full_pa_s_per_m3: float = 2.87e13
    rw_2_pa_s_per_m3: float = 3.158e13
    opening_2: float = 0.8
    plateau_opening: float = 0.2


#: Named calibrations (physics.md §4.1).
PRESETS: Mapping[str, CalibrationPreset] = MappingProxyType(
    {
        "A": CalibrationPreset("A", "two-point"),
        "B": CalibrationPreset("B", "plateau"),
    }
)


def total_resistance_pa_s_per_m3(
    valve: PoppetValve,
    opening: float,
    dp_pa: float,
    *,
    ri_pa_s_per_m3: float,
    variant: str,
    p_atm_pa: float = P_ATM_PA,
) -> float:
    """Rw = Ri + Rv(opening, ΔP) [Pa·s/m³] (Liu, Li & Bao 2015, eq 1); Rv as in
    :meth:`PoppetValve.resistance_pa_s_per_m3` (downstream ``p_atm_pa`` when compressible)."""
    return ri_pa_s_per_m3 + valve.resistance_pa_s_per_m3(opening, dp_pa, variant=variant, p_atm_pa=p_atm_pa)


def calibrate_valve(
    preset: str | CalibrationPreset = "A",
    *,
    variant: str = "compressible",
    ri_pa_s_per_m3: float,
    gas: Gas | None = None,
    slip: bool = False,
    discharge_coefficient: float = DISCHARGE_COEFFICIENT,
    land_ratio: float = LAND_RATIO,
    p_atm_pa: float = P_ATM_PA,
) -> PoppetValve:
    """Fit the port diameter and the stroke of a :class:`PoppetValve` to the paper's Rw.

    Parameters
    ----------
    preset
        ``"A"`` (two-point), ``"B"`` (plateau), or a :class:`CalibrationPreset`.
    variant
        Flow variant the targets are met in: ``"compressible"`` or ``"incompressible"``.
    ri_pa_s_per_m3
        The channel resistance in use [Pa·s/m³], ≥ 0: eq 2 (1.4976e10 for the paper's
        channel) by default in the project, or the printed 1.57e12 under the paper preset.
        The targets are totals Rw = Ri + Rv, so Rv(s, 80 kPa) = Rw_target − Ri.
    gas, slip, discharge_coefficient, land_ratio
        Passed to :class:`PoppetValve` (held fixed in the fit).
    p_atm_pa
        Downstream absolute pressure of the compressible resistance entries [Pa] (use the
        same value for :meth:`PoppetValve.table`).

    Returns
    -------
    PoppetValve
        The calibrated valve; its ``provenance`` records the preset, the targets and Ri.

    Raises
    ------
    ValueError
        Unknown preset or variant, or Ri ≥ a target.
    RuntimeError
        The targets cannot be met by this valve family (no sign change of the residual).

    Notes
    -----
    Two nested bracketed root finds (``scipy.optimize.brentq`` in log variables): the inner
    one finds d_s at a fixed stroke ratio β = x_max/d_s such that Rw(1.0) meets its target
    (Rv falls monotonically with size); the outer one (two-point kind) finds β such that
    Rw(opening_2)/Rw(1.0) meets the target ratio (the ratio falls monotonically from the
    laminar-gap limit (1/s)³ towards 1 as the curtain outgrows the port). The plateau kind
    fixes β = 1/(4 s_p) from π d_s (s_p x_max) = π d_s²/4.
    """
    from scipy.optimize import brentq

    if isinstance(preset, str):
        if preset not in PRESETS:
            raise ValueError(f"`preset` = {preset!r} is not one of {', '.join(map(repr, PRESETS))}")
        preset = PRESETS[preset]
    _check_variant(variant)
    ri = _check_nonnegative("ri_pa_s_per_m3", ri_pa_s_per_m3)
    gas = Gas() if gas is None else gas
    dp = _check_positive("dp_pa", preset.dp_pa)
    rw1 = _check_positive("rw_full_pa_s_per_m3", preset.rw_full_pa_s_per_m3)
    if ri >= rw1:
        raise ValueError(f"`ri_pa_s_per_m3` = {ri:g} must be below the target Rw(1.0) = {rw1:g} Pa·s/m³")
    base = PoppetValve(1e-6, 1e-6, discharge_coefficient, land_ratio, slip, gas)

    def valve(d, beta):
        return replace(base, port_diameter_m=d, stroke_max_m=beta * d)

    p_atm = _check_positive("p_atm_pa", p_atm_pa)

    def rw(v, s):
        return total_resistance_pa_s_per_m3(v, s, dp, ri_pa_s_per_m3=ri, variant=variant, p_atm_pa=p_atm)

    def diameter_for(beta):
        f = lambda logd: math.log(rw(valve(math.exp(logd), beta), 1.0) / rw1)  # noqa: E731
        lo, hi = math.log(1e-8), math.log(1e-2)
        if not f(lo) > 0.0 > f(hi):
            raise RuntimeError(f"Rw(1.0) = {rw1:g} Pa·s/m³ is not reachable with 10 nm < d_s < 1 cm")
        return math.exp(brentq(f, lo, hi, xtol=1e-14, rtol=1e-14))

    if preset.kind == "plateau":
        s_p = _check_opening(preset.plateau_opening)
        beta = 1.0 / (4.0 * s_p)
    elif preset.kind == "two-point":
        s2 = _check_opening(preset.opening_2)
        rw2 = _check_positive("rw_2_pa_s_per_m3", preset.rw_2_pa_s_per_m3)
        if not (s2 < 1.0 and rw2 > rw1):
            raise ValueError(
                f"two-point preset needs opening_2 < 1 and Rw(opening_2) > Rw(1.0); got "
                f"opening_2 = {s2}, Rw = {rw2:g} vs {rw1:g}"
            )

        def g(logbeta):
            beta_ = math.exp(logbeta)
            v = valve(diameter_for(beta_), beta_)
            return math.log(rw(v, s2) / rw2)

        lo, hi = math.log(1e-3), math.log(1e2)
        glo, ghi = g(lo), g(hi)
        if not glo > 0.0 > ghi:
            raise RuntimeError(
                f"Rw({s2}) = {rw2:g} with Rw(1.0) = {rw1:g} Pa·s/m³ is not reachable with "
                f"1e-3 < x_max/d_s < 100 (residual {glo:.3g}, {ghi:.3g})"
            )
        beta = math.exp(brentq(g, lo, hi, xtol=1e-13, rtol=1e-13))
    else:
        raise ValueError(f"preset kind {preset.kind!r} is not 'two-point' or 'plateau'")
    d = diameter_for(beta)
    prov = {
        "preset": preset.name,
        "kind": preset.kind,
        "variant": variant,
        "ri_pa_s_per_m3": ri,
        "dp_pa": dp,
        "rw_full_pa_s_per_m3": rw1,
        "p_atm_pa": p_atm,
    }
    if preset.kind == "two-point":
        prov.update(opening_2=preset.opening_2, rw_2_pa_s_per_m3=preset.rw_2_pa_s_per_m3)
    else:
        prov.update(plateau_opening=preset.plateau_opening)
    out = replace(valve(d, beta), provenance=prov)
    log.info("calibrated valve %s (%s): d_s = %.4g m, x_max = %.4g m", preset.name, variant, d, beta * d)
    return out
