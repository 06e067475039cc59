"""The choices of the throttle-blind-capacitor model that the ODE of :mod:`coupling.system.tbc`
reads (physics.md §3.1), and the gas capacitance C_gas = V/(n p)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cfd_surrogate.gas import Gas
from pneumact_common.checks import check_nonnegative as _nonnegative
from pneumact_common.checks import check_positive as _positive

__all__ = ["SystemModel", "gas_capacitance_m3_per_pa"]

_CHOICES = {
    "compliance_argument": ("P2", "P1-P2"),
    "gas_capacitance": ("none", "isothermal", "adiabatic"),
    "method": ("quadrature", "LSODA", "Radau", "BDF"),
}


def gas_capacitance_m3_per_pa(volume_m3: float, p_abs_pa: float, polytropic_index: float) -> float:
    """Pneumatic capacitance of a gas volume, C_gas = V/(n p) [m³/Pa] (physics.md §3.1):
    the volume of gas at p that enters per unit pressure rise under p V^n = const."""
    return volume_m3 / (polytropic_index * p_abs_pa)


@dataclass(frozen=True)
class SystemModel:
    """What the TBC ODE reads (SI), validated on construction. A design's model is built by
    :func:`coupling.build.system_model_of` (the presets live in :mod:`coupling.design`); tests
    and scripts build one explicitly or with :func:`dataclasses.replace`.

    Parameters
    ----------
    fixed_gas_volume_m3
        V_fixed, the gas volume downstream of the valve besides the membrane's swept volume
        (chamber, channel, dead volume as the design places the valve) [m³], ≥ 0. With a
        mass-flow law and 0 this is physics.md §3.3 model (ii-c), "no gas" but the membrane's.
    gas_volume_label
        What V_fixed is, for :attr:`description` (e.g. ``"chamber+channel"``).
    compliance_argument
        ``"P2"``: C_m(P2), the membrane load (physical). ``"P1-P2"``: C_m(|P_supply − P2|),
        the Fig 8a caption read literally (physics.md §2.2, model ii-b). Deflection and
        volume outputs always use P2.
    frozen_compliance
        Freeze C_m at ``dp_eval_pa`` (model (i), eqs 10-11).
    dp_eval_pa
        ΔP at which a frozen C_m is evaluated; ``None`` = the supply P1 (inflation) or P2(0)
        (deflation). 44.6 kPa reproduces the printed T = 0.477 ms.
    gas_capacitance
        ``"none"`` (paper), ``"isothermal"`` (default; thermal relaxation ≈ 0.1-0.2 ms ≪ fill
        time, physics.md §3.1) or ``"adiabatic"`` (n = γ; the fast bound).
    polytropic_index
        Override of n for ``"adiabatic"`` (1 < n ≤ γ); ``None`` = γ of ``gas``.
    p_atm_pa
        Ambient pressure (absolute) = supply pressure while venting.
    gas
        :class:`cfd_surrogate.gas.Gas` (N2: T = 298.15 K, R_s = 296.8, μ = 17.544e-6,
        ρ_ref = 1.160, γ = 1.4).
    start_pressure_pa
        Initial gauge chamber pressure of inflation (≥ 0; > 0 needed with a compliance that
        is infinite at 0 and no gas capacitance).
    settle_fraction
        The terminal event: inflation stops at P2 = f·P1, deflation at P2 = (1 − f)·P2(0).
    t_max_s
        Hard end of the integration; thresholds not crossed by then are "not reached".
    method
        ``"quadrature"`` (default): the transient as t(P2) = ∫ dP/F(P), adaptive Gauss-Legendre
        (:mod:`coupling.system.tbc_quadrature`); ``"LSODA"``, ``"Radau"``, ``"BDF"``: time
        stepping by scipy's ``solve_ivp`` (:mod:`coupling.system.tbc`, "Numerics").
    rtol, atol
        Relative tolerance of either method; ``atol``: absolute tolerance of the time stepper in
        its scaled variables (the quadrature needs none: its integrands keep one sign).
    n_output
        Number of evenly spaced output samples (event times are added).
    """

    fixed_gas_volume_m3: float
    gas_volume_label: str = ""
    compliance_argument: str = "P2"
    frozen_compliance: bool = False
    dp_eval_pa: float | None = None
    gas_capacitance: str = "isothermal"
    polytropic_index: float | None = None
    p_atm_pa: float = 101325.0
    gas: Gas = field(default_factory=Gas)
    start_pressure_pa: float = 0.01
    settle_fraction: float = 0.999
    t_max_s: float = 10.0
    rtol: float = 1e-8
    atol: float = 1e-12
    method: str = "quadrature"
    n_output: int = 401

    def __post_init__(self) -> None:
        for name, allowed in _CHOICES.items():
            v = getattr(self, name)
            if v not in allowed:
                raise ValueError(f"`{name}` = {v!r}; allowed: {', '.join(map(repr, allowed))}")
        if not isinstance(self.frozen_compliance, bool):
            raise ValueError(f"`frozen_compliance` = {self.frozen_compliance!r}; allowed: True, False")
        for name in ("p_atm_pa", "t_max_s"):
            _positive(name, getattr(self, name))
        for name in ("fixed_gas_volume_m3", "start_pressure_pa"):
            _nonnegative(name, getattr(self, name))
        if self.dp_eval_pa is not None and not (math.isfinite(self.dp_eval_pa) and self.dp_eval_pa > 0):
            raise ValueError(f"`dp_eval_pa` = {self.dp_eval_pa!r} is outside the allowed range: None or > 0")
        if self.polytropic_index is not None and not (1.0 < self.polytropic_index <= self.gas.gamma):
            raise ValueError(
                f"`polytropic_index` = {self.polytropic_index!r} is outside the allowed range "
                f"1 < n ≤ γ = {self.gas.gamma}"
            )
        if not (0.5 < self.settle_fraction < 1.0):
            raise ValueError(f"`settle_fraction` = {self.settle_fraction!r} is outside the allowed range 0.5 < f < 1")
        if not (0 < self.rtol < 1e-2 and 0 < self.atol < 1e-2):
            raise ValueError(f"`rtol` = {self.rtol!r}, `atol` = {self.atol!r}: allowed 0 < tol < 1e-2")
        if not (isinstance(self.n_output, int) and self.n_output >= 2):
            raise ValueError(f"`n_output` = {self.n_output!r} is outside the allowed range: an integer ≥ 2")

    # -- derived ---------------------------------------------------------------------------
    @property
    def index(self) -> float | None:
        """Polytropic index n of the gas, ``None`` for no gas capacitance."""
        if self.gas_capacitance == "none":
            return None
        if self.gas_capacitance == "isothermal":
            return 1.0
        return self.gas.gamma if self.polytropic_index is None else float(self.polytropic_index)

    @property
    def description(self) -> str:
        """The model's choices, one line (the ``model`` column of the outputs)."""
        c = f"C({self.compliance_argument})"
        if self.frozen_compliance:
            at = "P1" if self.dp_eval_pa is None else f"{self.dp_eval_pa / 1e3:g} kPa"
            c = f"C frozen at ΔP = {at}"
        if self.gas_capacitance == "none":
            g = "no gas capacitance"
        else:
            g = f"{self.gas_capacitance} gas (n = {self.index:g}) over {self.gas_volume_label}"
        return f"{c}; {g}"
