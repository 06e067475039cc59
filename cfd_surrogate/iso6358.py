r"""ISO 6358 flow rating of a pneumatic valve: sonic conductance C and critical pressure ratio b.

Valve datasheets rate a component by ISO 6358-1:2013 (Pneumatic fluid power -- Determination
of flow-rate characteristics of components using compressible fluids). With upstream
stagnation state (p1, T1), downstream pressure p2, reference density ρ0 = 1.185 kg/m³ at
T0 = 293.15 K (ANR, ISO 8778: p0 = 100 kPa, T0 = 293.15 K, 65 % RH), the mass flow is

- **choked** (p2/p1 ≤ b):   q_m = C ρ0 p1 √(T0/T1);
- **subsonic** (b < p2/p1 ≤ 0.999):
  q_m = C ρ0 p1 √(T0/T1) · [1 − ((p2/p1 − b)/(1 − b))²]^m,
  with the subsonic index m (0.5 for the elliptic law of the 1989 edition, the default);
- **laminar** (0.999 < p2/p1 ≤ 1): the 2013 edition replaces the ellipse, whose slope is
  infinite at p2 = p1, by the straight line through zero at p2/p1 = 1 that joins it at 0.999:
  q_m = C ρ0 p1 √(T0/T1) · (1 − p2/p1)/(1 − 0.999) · [1 − ((0.999 − b)/(1 − b))²]^m.

C is in m³/(s·Pa) (datasheets give dm³/(s·bar): 1 dm³/(s·bar) = 1e-8 m³/(s·Pa)); b is
dimensionless, 0 ≤ b < 0.999. An ideal convergent nozzle of throat area A has b = 0.528 and
C = A √(γ/(R T0)) (2/(γ+1))^((γ+1)/(2(γ−1))) / ρ0 (isentropic flow, White, *Fluid Mechanics*,
ch. 9), which the tests use as the independent check of the choked formula.

This module knows no network: :class:`Iso6358Valve.mass_flow_kg_s` is signed (positive from
the first to the second pressure, negative for reverse flow through the same rating, exactly
0 at equal pressures), which is what a 3/2 solenoid valve between a supply (or a vent) and its
outlet needs. The upstream temperature T1 defaults to the gas temperature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneumact_common.checks import check_positive as _check_positive

__all__ = ["Iso6358Valve", "RHO0_KG_M3", "T0_K", "LAMINAR_RATIO", "DM3_S_BAR"]

#: ISO 8778 reference atmosphere (ANR) density and temperature used by ISO 6358.
RHO0_KG_M3 = 1.185
T0_K = 293.15
#: Pressure ratio above which ISO 6358-1:2013 uses its linear (laminar) branch.
LAMINAR_RATIO = 0.999
#: 1 dm³/(s·bar) in m³/(s·Pa) (the datasheet unit of C).
DM3_S_BAR = 1e-3 / 1e5


@dataclass(frozen=True)
class Iso6358Valve:
    """A component rated by ISO 6358-1:2013 (module docstring).

    Parameters
    ----------
    sonic_conductance_m3_s_pa
        C [m³/(s·Pa)], > 0.
    critical_ratio
        b [-], 0 ≤ b < 0.999.
    subsonic_index
        m [-], > 0 (0.5 = the classic ellipse).
    temperature_k
        Upstream stagnation temperature T1 [K] used when a call does not give one.
    """

    sonic_conductance_m3_s_pa: float
    critical_ratio: float = 0.5
    subsonic_index: float = 0.5
    temperature_k: float = T0_K

    def __post_init__(self) -> None:
        _check_positive("sonic_conductance_m3_s_pa", self.sonic_conductance_m3_s_pa)
        _check_positive("subsonic_index", self.subsonic_index)
        _check_positive("temperature_k", self.temperature_k)
        b = self.critical_ratio
        if not (isinstance(b, (int, float)) and math.isfinite(b) and 0.0 <= b < LAMINAR_RATIO):
            raise ValueError(f"`critical_ratio` = {b!r} is outside the allowed range 0 ≤ b < {LAMINAR_RATIO}")

    def choked_flow_kg_s(self, p_up_pa: float, temperature_k: float | None = None) -> float:
        """q_m* = C ρ0 p1 √(T0/T1), the flow for p2/p1 ≤ b [kg/s]."""
        t1 = self.temperature_k if temperature_k is None else temperature_k
        return self.sonic_conductance_m3_s_pa * RHO0_KG_M3 * p_up_pa * math.sqrt(T0_K / t1)

    def flow_fraction(self, ratio: float) -> float:
        """q_m/q_m* as a function of r = p2/p1 ∈ [0, 1] (the three branches)."""
        b, m = self.critical_ratio, self.subsonic_index
        if ratio <= b:
            return 1.0
        if ratio <= LAMINAR_RATIO:
            x = (ratio - b) / (1.0 - b)
            return (1.0 - x * x) ** m
        x = (LAMINAR_RATIO - b) / (1.0 - b)
        return (1.0 - ratio) / (1.0 - LAMINAR_RATIO) * (1.0 - x * x) ** m

    def mass_flow_kg_s(self, p_from_pa: float, p_to_pa: float, temperature_k: float | None = None) -> float:
        """Signed mass flow from ``p_from_pa`` to ``p_to_pa`` (absolute, > 0) [kg/s]."""
        if not (0.0 < p_from_pa < math.inf and 0.0 < p_to_pa < math.inf):
            raise ValueError(
                f"pressures {p_from_pa!r}, {p_to_pa!r} Pa are outside the allowed range: finite absolute pressures > 0"
            )
        if p_from_pa == p_to_pa:
            return 0.0
        if p_from_pa > p_to_pa:
            return self.choked_flow_kg_s(p_from_pa, temperature_k) * self.flow_fraction(p_to_pa / p_from_pa)
        return -self.choked_flow_kg_s(p_to_pa, temperature_k) * self.flow_fraction(p_from_pa / p_to_pa)

    @property
    def description(self) -> str:
        return (
            f"ISO 6358 C = {self.sonic_conductance_m3_s_pa / DM3_S_BAR:.4g} dm³/(s·bar), "
            f"b = {self.critical_ratio:g}, m = {self.subsonic_index:g}"
        )
