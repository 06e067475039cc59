"""Gas properties for the valve and channel models (nitrogen by default).

The paper (Liu, Li & Bao 2015, Table 2 text) gives N2 with μ = 17.544 µPa·s "at 25 °C" and
ρ = 1.160 kg/m³ "at standard atmospheric pressure". An ideal gas at 101325 Pa and 298.15 K has
ρ = p/(R_s T) = 1.145 kg/m³, so the paper's density belongs to ≈ 21 °C (a 1.3 % inconsistency,
physics.md §1). Both are kept: ``density_ref_kg_m3`` is the paper's convention for referring a
mass flow to a volume flow (what a flow sensor venting to atmosphere reports), while the
compressible relations use the ideal-gas law with ``r_specific_j_kg_k`` and ``temperature_k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneumact_common.checks import check_positive as _check_positive

#: Standard atmospheric pressure [Pa]; the downstream pressure of a valve-map entry.
P_ATM_PA = 101325.0


@dataclass(frozen=True)
class Gas:
    """An ideal gas with constant viscosity (SI; the suffix is the unit).

    Parameters
    ----------
    viscosity_pa_s
        Dynamic viscosity μ [Pa·s]. Default: N2, 17.544e-6 (Liu, Li & Bao 2015).
    density_ref_kg_m3
        Reference density ρ_ref [kg/m³] that converts mass flow to the volumetric flow of the
        paper's resistances (Q = ṁ/ρ_ref) and that eq 3 uses. Default: 1.160 (the paper).
    r_specific_j_kg_k
        Specific gas constant R_s [J/(kg·K)]. Default: N2, 296.8.
    temperature_k
        Gas temperature T [K] (isothermal flow; also the orifice's stagnation temperature).
        Default: 298.15.
    gamma
        Ratio of specific heats γ [-], > 1. Default: 1.4 (diatomic).
    """

    viscosity_pa_s: float = 17.544e-6
    density_ref_kg_m3: float = 1.160
    r_specific_j_kg_k: float = 296.8
    temperature_k: float = 298.15
    gamma: float = 1.4

    def __post_init__(self) -> None:
        for name in ("viscosity_pa_s", "density_ref_kg_m3", "r_specific_j_kg_k", "temperature_k"):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name)))
        g = float(self.gamma)
        if not (math.isfinite(g) and 1.0 < g <= 5.0 / 3.0):
            raise ValueError(f"`gamma` = {g} is outside the allowed range 1 < γ ≤ 5/3")
        object.__setattr__(self, "gamma", g)

    @property
    def rt_j_kg(self) -> float:
        """R_s·T [J/kg] = p/ρ of the ideal gas."""
        return self.r_specific_j_kg_k * self.temperature_k

    @property
    def critical_pressure_ratio(self) -> float:
        """Critical (choking) pressure ratio (2/(γ+1))^(γ/(γ−1)) [-]; 0.5283 for γ = 1.4."""
        g = self.gamma
        return (2.0 / (g + 1.0)) ** (g / (g - 1.0))

    def density_kg_m3(self, p_pa: float) -> float:
        """Ideal-gas density p/(R_s T) [kg/m³] at the absolute pressure ``p_pa``."""
        return _check_positive("p_pa", p_pa) / self.rt_j_kg

    def mean_free_path_m(self, p_pa: float) -> float:
        """Mean free path λ = (μ/p)·sqrt(π R_s T/2) [m] (hard-sphere estimate, physics.md §3.4).

        65 nm for N2 at 1 atm and 25 °C.
        """
        return self.viscosity_pa_s / _check_positive("p_pa", p_pa) * math.sqrt(math.pi * self.rt_j_kg / 2.0)
