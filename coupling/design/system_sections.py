"""The sections of the system model, as :mod:`coupling.design.sections` declares the FEM's: the
gas chamber, the gas channel, the gas, the supply valve, the system model and what to simulate."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from coupling.design.keys import choice, flag, key, positive_below, values, within

__all__ = [
    "MEMBRANE_LAWS",
    "MAX_LIST_VALUES",
    "ChamberSpec",
    "GasChannelSpec",
    "GasSpec",
    "ValveSpec",
    "SystemSpec",
    "OperationSpec",
]

#: Built-in membrane laws (any other value of ``system.membrane_law`` is a MembraneCurve CSV).
MEMBRANE_LAWS = ("fem", "analytic", "bulge_fit", "linear_fit")
#: Most values in one of the operation lists (openings, supplies): every combination is a transient.
MAX_LIST_VALUES = 200

_BOOL = "true or false"


@dataclass(frozen=True)
class ChamberSpec:
    section_doc: ClassVar[str] = "gas chamber under the membrane (Table 1)"

    length_m: float = key(500e-6, "length_um", 1e-6, within(1, 1e5), "1 … 100000", "gas chamber length la (Table 1)")
    width_m: float = key(200e-6, "width_um", 1e-6, within(1, 1e5), "1 … 100000", "gas chamber width wa (Table 1)")
    height_m: float = key(100e-6, "height_um", 1e-6, within(1, 1e5), "1 … 100000", "gas chamber height ha (Table 1)")
    dead_volume_m3: float = key(
        0.0,
        "dead_volume_nl",
        1e-12,
        within(0, 1e9),
        "0 … 1e9",
        "extra gas volume downstream of the valve (valve dead volume, fittings)",
    )


@dataclass(frozen=True)
class GasChannelSpec:
    section_doc: ClassVar[str] = "gas channel between the valve and the chamber (Table 1, eq 2)"

    length_m: float = key(3000e-6, "length_um", 1e-6, within(1, 1e6), "1 … 1e6", "gas channel length l0 (Table 1)")
    width_m: float = key(100e-6, "width_um", 1e-6, within(1, 1e5), "1 … 100000", "gas channel width w0 (Table 1)")
    height_m: float = key(100e-6, "height_um", 1e-6, within(1, 1e5), "1 … 100000", "gas channel height h0 (Table 1)")
    resistance: str = key(
        "eq2",
        "resistance",
        None,
        choice("eq2", "paper"),
        '"eq2" or "paper"',
        'channel resistance Ri: "eq2" computes eq 2 (1.50e10 Pa·s/m³ for Table 1); '
        '"paper" uses the printed 1.57e12 (105× too large, physics.md §2)',
    )


@dataclass(frozen=True)
class GasSpec:
    section_doc: ClassVar[str] = "the actuation gas, N2 (paper: μ at 25 °C, ρ at 1 atm)"

    viscosity_pa_s: float = key(
        17.544e-6,
        "viscosity_upa_s",
        1e-6,
        within(0.1, 1e6),
        "0.1 … 1e6",
        "N2 dynamic viscosity (paper: 17.544 µPa·s)",
    )
    density_kg_m3: float = key(
        1.160,
        "density_kg_m3",
        1.0,
        within(1e-3, 1e4),
        "0.001 … 10000",
        "N2 reference density for volumetric flow (paper: 1.160 kg/m³)",
    )
    temperature_k: float = key(298.15, "temperature_k", 1.0, within(1, 5000), "1 … 5000", "gas temperature")
    r_specific_j_kg_k: float = key(
        296.8, "r_specific_j_kg_k", 1.0, within(1, 1e6), "1 … 1e6", "specific gas constant of N2"
    )
    gamma: float = key(1.4, "gamma", 1.0, within(1, 3, lo_open=True), "1 < γ ≤ 3", "heat capacity ratio")
    p_atm_pa: float = key(
        101325.0,
        "p_atm_kpa",
        1e3,
        within(1e-3, 1e5),
        "0.001 … 100000",
        "ambient (atmospheric) pressure, absolute",
    )


@dataclass(frozen=True)
class ValveSpec:
    section_doc: ClassVar[str] = "the supply valve (surrogate for the paper's Fluent runs, physics.md §4)"

    calibration: str = key(
        "A",
        "calibration",
        None,
        choice("A", "B"),
        '"A" or "B"',
        'valve surrogate calibration (physics.md §4): "A" two-point Rw(1.0) = 2.87e13, '
        'Rw(0.8) = 3.158e13 at 80 kPa; "B" plateau above 20 % opening',
    )
    flow: str = key(
        "compressible",
        "flow",
        None,
        choice("compressible", "incompressible", "linear"),
        '"compressible", "incompressible" or "linear"',
        "flow law: compressible (isentropic orifice + laminar gap + channel), incompressible "
        "(eq 3, ρ = const), linear (constant Rw(opening), the paper)",
    )
    slip: bool = key(False, "slip", None, flag, _BOOL, "first-order slip in the laminar seat gap")
    map_csv: str = key(
        "",
        "map_csv",
        None,
        lambda v: isinstance(v, str) and (v == "" or v.lower().endswith(".csv")),
        "empty or a path to a .csv file",
        "a user valve table (CSV: opening [-], dP [kPa], Rv [Pa·s/m³]) in place of the surrogate",
        file=True,
    )
    rw_eval_pa: float = key(
        80e3,
        "rw_eval_kpa",
        1e3,
        within(0, 1e5, lo_open=True),
        "0 < p ≤ 100000",
        "pressure at which the linear flow law freezes Rw(opening) (paper: 80 kPa)",
    )


@dataclass(frozen=True)
class SystemSpec:
    section_doc: ClassVar[str] = "throttle-blind-capacitor system model (physics.md §3)"

    membrane_law: str = key(
        "fem",
        "membrane_law",
        None,
        lambda v: isinstance(v, str) and (v in MEMBRANE_LAWS or v.lower().endswith(".csv")),
        '"fem", "analytic", "bulge_fit", "linear_fit" or a path to a .csv file',
        "membrane compliance law: our FEM curve, eqs 4/9, eq 12, 1.284 µm/kPa, or a MembraneCurve CSV",
        file=True,
    )
    plane_strain_modulus: str = key(
        "correct",
        "plane_strain_modulus",
        None,
        choice("paper", "correct"),
        '"paper" or "correct"',
        "E' for eqs 4/9: paper E/(1−ν)², correct E/(1−ν²)",
    )
    plane_strain_poisson: float = key(
        0.499,
        "plane_strain_poisson",
        1.0,
        positive_below(0.5, inclusive=True),
        "0 < ν ≤ 0.5",
        "ν used in E' (the paper's calculation takes 0.5 although Table 2 says 0.499)",
    )
    compliance_argument: str = key(
        "P2",
        "compliance_argument",
        None,
        choice("P2", "P1-P2"),
        '"P2" or "P1-P2"',
        "membrane load argument of C: chamber pressure P2 (physical) or P1 − P2 (Fig 8a caption)",
    )
    frozen_compliance: bool = key(
        False, "frozen_compliance", None, flag, _BOOL, "freeze C at ΔP_eval (model (i), the paper's eq 10/11)"
    )
    dp_eval_pa: float | None = key(
        None,
        "dp_eval_kpa",
        1e3,
        within(0, 1e5, lo_open=True),
        "0 < ΔP ≤ 100000 (0 = use the supply P1)",
        "ΔP at which a frozen C is evaluated; 0 means P1 (44.6 kPa reproduces the printed 0.477 ms)",
        none_as=0,
    )
    gas_capacitance: str = key(
        "isothermal",
        "gas_capacitance",
        None,
        choice("none", "isothermal", "adiabatic"),
        '"none", "isothermal" or "adiabatic"',
        "gas compressibility in the chamber (+ channel)",
    )
    gas_volume: str = key(
        "chamber+channel",
        "gas_volume",
        None,
        choice("chamber+channel", "chamber"),
        '"chamber+channel" or "chamber"',
        "gas volume downstream of the valve",
    )
    start_pressure_pa: float = key(
        0.01,
        "start_pressure_pa",
        1.0,
        within(0, 1e3),
        "0 … 1000",
        "initial chamber gauge pressure of inflation (the analytic C is infinite at 0)",
    )


@dataclass(frozen=True)
class OperationSpec:
    section_doc: ClassVar[str] = "what to simulate"

    openings: tuple[float, ...] = key(
        (0.2, 0.4, 0.6, 0.8, 1.0),
        "openings",
        None,
        values(within(0, 1, lo_open=True), MAX_LIST_VALUES),
        f"a list of 1 … {MAX_LIST_VALUES} values 0 < s ≤ 1",
        "valve openings to simulate",
    )
    supplies_pa: tuple[float, ...] = key(
        (20e3, 50e3, 80e3, 110e3, 150e3, 200e3),
        "supplies_kpa",
        1e3,
        values(within(0, 1e5, lo_open=True), MAX_LIST_VALUES),
        f"a list of 1 … {MAX_LIST_VALUES} values 0 < P1 ≤ 100000",
        "supply (gauge) pressures P1",
    )
    target_deflection_m: float = key(
        100e-6,
        "target_deflection_um",
        1e-6,
        within(0, 1e5, lo_open=True),
        "0 < δ ≤ 100000",
        "deflection whose arrival time t_target is reported (inflation)",
    )
    release_deflection_m: float = key(
        10e-6,
        "release_deflection_um",
        1e-6,
        within(0, 1e5, lo_open=True),
        "0 < δ ≤ 100000",
        "deflection below which the membrane counts as released (deflation)",
    )
    deflate: bool = key(True, "deflate", None, flag, _BOOL, "also simulate deflation (venting through the same path)")
