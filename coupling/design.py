"""``Design``: every input of every stage, loaded from TOML, validated once.

A design file is TOML whose keys carry their display unit in the name (``thickness_um = 40``);
values are converted to SI on load, so everything inside pneumact is SI. Sections:
``[membrane] [material] [chamber] [channel] [gas] [valve] [fem] [system] [liquid] [operation]``. A file
starts from a preset (``preset = "physical"`` or ``"paper"``) and overrides what it lists.
Unknown sections or keys are errors (a misspelt key must not be silently ignored), and every
value is checked against its allowed range with a message naming the key, the value and the
range.

Presets
-------
``physical`` (the default)
    FEM membrane curve (large-deformation neo-Hookean), compliance argument P2, isothermal gas
    over chamber + channel, compressible valve flow (calibration A) and eq 2's channel resistance.
``paper``
    Liu, Li & Bao 2015 as printed: each assumption is a named setting — analytic membrane
    (eqs 4/9) with the paper's plane-strain modulus E' = E/(1 − ν)² evaluated at ν = 0.5,
    compliance frozen at ΔP_eval = P1 (model (i) of physics.md §3.3), no gas capacitance,
    constant Rw(opening) (eq 1, linear flow), and the printed Ri = 1.57e12 Pa·s/m³.

The membrane, material and mesh settings form the FEM's cache key (:meth:`Design.fem_key`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping

from fem.mesh import MembraneGeometry, MeshSettings, estimate_dofs
from pneumact_common.bounded import read_text


class DesignError(ValueError):
    """A design file or value is invalid; the message names the key, the value and the rule."""


# ---------------------------------------------------------------------------------------------
# key specifications: one table drives loading, validation, the commented template and saving


@dataclass(frozen=True)
class _Key:
    toml: str  # key in the TOML file (unit in the name)
    attr: str  # SI attribute of the section dataclass
    factor: float | None  # display -> SI factor; None for non-numeric values
    rule: str  # human-readable allowed range / choices
    check: Callable[[Any], bool]
    doc: str
    none_as: Any = None  # the file's spelling of the SI value None ("not set"), if the key has one


#: Largest magnitude a number may have anywhere in a design (a 401-digit TOML integer is refused,
#: not converted to an overflowing float).
_HUGE = 1e300


def _num(v) -> bool:
    """A finite real number (not a bool), small enough to become a float."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    if isinstance(v, int):
        return abs(v) <= _HUGE
    return math.isfinite(v)


def _pos(v) -> bool:
    return _num(v) and v > 0


def _nonneg(v) -> bool:
    return _num(v) and v >= 0


def _within(lo: float, hi: float, *, lo_open: bool = False) -> Callable[[Any], bool]:
    """``lo ≤ v ≤ hi`` (``lo < v`` with ``lo_open``): the sane physical range of a size."""
    return lambda v: _num(v) and (v > lo if lo_open else v >= lo) and v <= hi


def _values(check: Callable[[Any], bool], max_len: int) -> Callable[[Any], bool]:
    """A non-empty list of at most ``max_len`` values that each pass ``check``."""
    return lambda v: isinstance(v, list) and 0 < len(v) <= max_len and all(check(x) for x in v)


#: Most values in one of the operation lists (openings, supplies): every combination is a transient.
MAX_LIST_VALUES = 200
#: Allowed ``[liquid] seal_area_fraction`` (open area / undeformed channel area that counts as
#: sealed). The lower end is the open area of a gap as thin as the contact's penetration bound
#: (0.5 % of the depth, fem.contact) across the whole channel width: 0.005 w d, i.e. 0.0075 of a
#: parabolic section (0.005 of a rectangle). Below it the criterion measures the penalty, not the
#: membrane: on the push-up example the last pocket at a fraction of 1e-3 is 10 µm wide and 40 nm
#: thin (level 0, 12.5 kPa), while the contact penetrates up to 25 nm, and its located seal moves
#: 11.50 → 12.03 kPa from level 0 to 1 while at 3e-3 it moves the other way (9.98 → 9.58 kPa).
#: Above 0.1 a tenth of the channel is still open: not a seal.
SEAL_FRACTION_RANGE = (0.0075, 0.1)
#: Default limit of the FEM's unknowns (P2 displacement + P1 pressure), checked on load from the
#: mesh layout before anything is meshed; ``fem.max_dofs`` raises it. 1.5 million admits level 5
#: of the default membrane (1.40 million DOFs, several GB for the direct solver).
DEFAULT_MAX_DOFS = 1_500_000
#: Default mesh refinement ratio between levels (``fem.refinement_ratio``; :class:`fem.mesh.MeshSettings`).
DEFAULT_RATIO = MeshSettings.ratio

#: A design's name is its output folder ``results/<name>/`` and part of file names, so it must be
#: a safe file name on every system: 1–64 characters from ``A–Z a–z 0–9 . _ + -`` not starting
#: with ``.`` or ``-`` (no separators, no ``..``, no control or invisible characters).
NAME_RULE = "1–64 characters from A–Z a–z 0–9 . _ + -, not starting with . or -"
_NAME_RE = re.compile(r"[A-Za-z0-9_+][A-Za-z0-9._+-]{0,63}")


def name_ok(name) -> bool:
    """True if ``name`` is a safe design/study name (:data:`NAME_RULE`)."""
    return isinstance(name, str) and _NAME_RE.fullmatch(name) is not None


def safe_name(text: str) -> str:
    """A valid name made from ``text`` (a file's stem): other characters become ``_``."""
    out = re.sub(r"[^A-Za-z0-9._+-]", "_", text)[:64].lstrip(".-")
    return out if name_ok(out) else "design"


def _choice(*options: str) -> Callable[[Any], bool]:
    return lambda v: v in options


def _opt_pos(v) -> bool:
    return v is None or _pos(v)


def _k(toml, attr, factor, rule, check, doc, none_as=None):
    return _Key(toml, attr, factor, rule, check, doc, none_as)


def _finite(v) -> bool:
    return _num(v)  # a finite number that a float can hold (a 401-digit integer is not)


def _opt_finite(v) -> bool:
    return v is None or _finite(v)


def _opt_list(v) -> bool:
    return v is None or (isinstance(v, (list, tuple)) and len(v) > 0 and all(_finite(x) for x in v))


def _opt_number_or_list(v) -> bool:
    return v is None or _finite(v) or _opt_list(v)


#: Material laws and their coefficient keys (TOML); fem.material_laws implements them.
MATERIAL_LAWS = ("neo_hookean", "mooney_rivlin", "yeoh", "gent", "ogden")
LAW_KEYS: dict[str, tuple[str, ...]] = {
    "neo_hookean": ("young_mpa",),
    "mooney_rivlin": ("c10_mpa", "c01_mpa"),
    "yeoh": ("c10_mpa", "c20_mpa", "c30_mpa"),
    "gent": ("mu_mpa", "jm"),
    "ogden": ("mu_mpa", "alpha"),
}
_COEFFICIENT_KEYS = ("c10_mpa", "c01_mpa", "c20_mpa", "c30_mpa", "mu_mpa", "jm", "alpha")
_BAND_FORMS = {("high", "low"): "low_high", ("mean", "sd"): "mean_sd"}

#: Built-in membrane laws (any other value of ``system.membrane_law`` is a MembraneCurve CSV).
MEMBRANE_LAWS = ("fem", "analytic", "bulge_fit", "linear_fit")

_SPEC: dict[str, list[_Key]] = {
    "membrane": [
        _k("length_um", "length_m", 1e-6, "10 … 20000", _within(10, 20000), "membrane length lm (Table 1)"),
        _k("width_um", "width_m", 1e-6, "10 … 20000", _within(10, 20000), "membrane width wm (Table 1)"),
        _k(
            "thickness_um",
            "thickness_m",
            1e-6,
            "1 … 2000 (and the mesh within fem.max_dofs)",
            _within(1, 2000),
            "membrane thickness tm (Table 1)",
        ),
        _k(
            "support",
            "support",
            None,
            '"clamped" or "bonded"',
            _choice("clamped", "bonded"),
            "clamped: the four outer faces fixed (the paper); bonded: the membrane layer continues "
            "past the gas chamber, bonded below outside the chamber and above outside the liquid footprint",
        ),
        _k(
            "margin_um",
            "margin_m",
            1e-6,
            "≥ 0 (0 = 2 × thickness_um)",
            _nonneg,
            "modelled layer beyond the chamber edge with the bonded support (2 × thickness changes "
            "δmax by < 0.2 %: 0.04 % against 8 × thickness, level 0, 20 kPa)",
        ),
    ],
    "material": [
        _k(
            "law",
            "law",
            None,
            " | ".join(f'"{x}"' for x in MATERIAL_LAWS),
            _choice(*MATERIAL_LAWS),
            "hyperelastic law of the FEM (nearly incompressible, decoupled form; fem.material_laws)",
        ),
        _k(
            "young_mpa",
            "young_pa",
            1e6,
            "0.001 … 10000, or a band {low, high} / {mean, sd}",
            _within(1e-3, 1e4),
            "Young's modulus E of PDMS (Table 2), neo_hookean only; as a band, e.g. {low = 1.3, high = 3.0} "
            "or {mean = 1.8, sd = 0.3}, every headline number gets its band (any law: all moduli scaled, no extra "
            "FEM solve; with a liquid side at pressure_kpa > 0, or first contact below 1 kPa, one FEM solve per end)",
        ),
        _k(
            "c10_mpa",
            "c10_pa",
            1e6,
            "Mooney–Rivlin ≥ 0, Yeoh > 0",
            _opt_finite,
            "C10 of mooney_rivlin (c10 (I1 − 3) + c01 (I2 − 3)) and yeoh",
        ),
        _k("c01_mpa", "c01_pa", 1e6, "≥ 0 (c10 + c01 > 0)", _opt_finite, "C01 of mooney_rivlin"),
        _k("c20_mpa", "c20_pa", 1e6, "finite", _opt_finite, "C20 of yeoh (c10 x + c20 x² + c30 x³, x = I1 − 3)"),
        _k("c30_mpa", "c30_pa", 1e6, "finite", _opt_finite, "C30 of yeoh"),
        _k(
            "mu_mpa",
            "mu_pa",
            1e6,
            "gent: > 0; ogden: a list of μ_p with μ_p α_p > 0",
            _opt_number_or_list,
            "gent: shear modulus μ (−μ Jm/2 ln(1 − (I1 − 3)/Jm)); ogden: μ_p of Σ 2μ_p/α_p² (Σ λ^α_p − 3)",
        ),
        _k("jm", "jm", 1.0, "> 0", _opt_pos, "gent: limit of I1 − 3"),
        _k("alpha", "alpha", 1.0, "a list of α_p ≠ 0, as long as mu_mpa", _opt_list, "ogden: exponents α_p"),
        _k(
            "poisson",
            "poisson",
            1.0,
            "0 < ν < 0.5",
            lambda v: _pos(v) and v < 0.5,
            "Poisson ratio ν used by the FEM (Table 2); κ follows from the law's small-strain μ and ν",
        ),
        _k(
            "density_kg_m3",
            "density_kg_m3",
            1.0,
            "1 … 100000",
            _within(1, 1e5),
            "PDMS density (Table 2 prints 0.97 kg/m³; 970 is meant)",
        ),
    ],
    "chamber": [
        _k("length_um", "length_m", 1e-6, "1 … 100000", _within(1, 1e5), "gas chamber length la (Table 1)"),
        _k("width_um", "width_m", 1e-6, "1 … 100000", _within(1, 1e5), "gas chamber width wa (Table 1)"),
        _k("height_um", "height_m", 1e-6, "1 … 100000", _within(1, 1e5), "gas chamber height ha (Table 1)"),
        _k(
            "dead_volume_nl",
            "dead_volume_m3",
            1e-12,
            "0 … 1e9",
            _within(0, 1e9),
            "extra gas volume downstream of the valve (valve dead volume, fittings)",
        ),
    ],
    "channel": [
        _k("length_um", "length_m", 1e-6, "1 … 1e6", _within(1, 1e6), "gas channel length l0 (Table 1)"),
        _k("width_um", "width_m", 1e-6, "1 … 100000", _within(1, 1e5), "gas channel width w0 (Table 1)"),
        _k("height_um", "height_m", 1e-6, "1 … 100000", _within(1, 1e5), "gas channel height h0 (Table 1)"),
        _k(
            "resistance",
            "resistance",
            None,
            '"eq2" or "paper"',
            _choice("eq2", "paper"),
            'channel resistance Ri: "eq2" computes eq 2 (1.50e10 Pa·s/m³ for Table 1); '
            '"paper" uses the printed 1.57e12 (105× too large, physics.md §2)',
        ),
    ],
    "gas": [
        _k(
            "viscosity_upa_s",
            "viscosity_pa_s",
            1e-6,
            "0.1 … 1e6",
            _within(0.1, 1e6),
            "N2 dynamic viscosity (paper: 17.544 µPa·s)",
        ),
        _k(
            "density_kg_m3",
            "density_kg_m3",
            1.0,
            "0.001 … 10000",
            _within(1e-3, 1e4),
            "N2 reference density for volumetric flow (paper: 1.160 kg/m³)",
        ),
        _k("temperature_k", "temperature_k", 1.0, "1 … 5000", _within(1, 5000), "gas temperature"),
        _k("r_specific_j_kg_k", "r_specific_j_kg_k", 1.0, "1 … 1e6", _within(1, 1e6), "specific gas constant of N2"),
        _k("gamma", "gamma", 1.0, "1 < γ ≤ 3", _within(1, 3, lo_open=True), "heat capacity ratio"),
        _k(
            "p_atm_kpa",
            "p_atm_pa",
            1e3,
            "0.001 … 100000",
            _within(1e-3, 1e5),
            "ambient (atmospheric) pressure, absolute",
        ),
    ],
    "valve": [
        _k(
            "calibration",
            "calibration",
            None,
            '"A" or "B"',
            _choice("A", "B"),
            'valve surrogate calibration (physics.md §4): "A" two-point Rw(1.0) = 2.87e13, '
            'Rw(0.8) = 3.158e13 at 80 kPa; "B" plateau above 20 % opening',
        ),
        _k(
            "flow",
            "flow",
            None,
            '"compressible", "incompressible" or "linear"',
            _choice("compressible", "incompressible", "linear"),
            "flow law: compressible (isentropic orifice + laminar gap + channel), incompressible "
            "(eq 3, ρ = const), linear (constant Rw(opening), the paper)",
        ),
        _k(
            "slip",
            "slip",
            None,
            "true or false",
            lambda v: isinstance(v, bool),
            "first-order slip in the laminar seat gap",
        ),
        _k(
            "map_csv",
            "map_csv",
            None,
            "empty or a path to a .csv file",
            lambda v: isinstance(v, str) and (v == "" or v.lower().endswith(".csv")),
            "a user valve table (CSV: opening [-], dP [kPa], Rv [Pa·s/m³]) in place of the surrogate",
        ),
        _k(
            "rw_eval_kpa",
            "rw_eval_pa",
            1e3,
            "0 < p ≤ 100000",
            _within(0, 1e5, lo_open=True),
            "pressure at which the linear flow law freezes Rw(opening) (paper: 80 kPa)",
        ),
    ],
    "fem": [
        _k(
            "level",
            "level",
            None,
            "integer 0 … 6",
            lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 6,
            "mesh refinement level (each level refines every size by refinement_ratio)",
        ),
        _k(
            "refinement_ratio",
            "ratio",
            1.0,
            "1.2 … 2 (dimensionless)",
            _within(1.2, 2.0),
            "mesh refinement ratio r between consecutive levels: level ℓ multiplies every element count "
            "by r^ℓ, the unknowns by about r^(3ℓ) (1.5: level 2 has 11× the unknowns of level 0; 1.2: 3×); "
            "a convergence study (pneumact converge) compares levels of one ratio",
        ),
        _k(
            "dp_max_kpa",
            "dp_max_pa",
            1e3,
            "0 < ΔP ≤ 10000",
            _within(0, 1e4, lo_open=True),
            "largest membrane load of the FEM sweep",
        ),
        _k(
            "dp_step_kpa",
            "dp_step_pa",
            1e3,
            "0 < step ≤ 5 kPa and ≤ dp_max_kpa",
            lambda v: _pos(v) and v <= 5,
            "load-step size of the tabulated curve",
        ),
        _k(
            "load",
            "load",
            None,
            '"follower" or "dead"',
            _choice("follower", "dead"),
            "pressure load on the deformed face (follower) or the reference face (dead)",
        ),
        _k(
            "max_dofs",
            "max_dofs",
            None,
            "integer 1000 … 100000000",
            lambda v: isinstance(v, int) and not isinstance(v, bool) and 1000 <= v <= 100_000_000,
            "limit of the FEM's unknowns, checked from the mesh layout before meshing (memory ~ 4 kB per "
            "DOF with the direct solver); not part of the FEM result",
        ),
    ],
    "system": [
        _k(
            "membrane_law",
            "membrane_law",
            None,
            '"fem", "analytic", "bulge_fit", "linear_fit" or a path to a .csv file',
            lambda v: isinstance(v, str) and (v in MEMBRANE_LAWS or v.lower().endswith(".csv")),
            "membrane compliance law: our FEM curve, eqs 4/9, eq 12, 1.284 µm/kPa, or a MembraneCurve CSV",
        ),
        _k(
            "plane_strain_modulus",
            "plane_strain_modulus",
            None,
            '"paper" or "correct"',
            _choice("paper", "correct"),
            "E' for eqs 4/9: paper E/(1−ν)², correct E/(1−ν²)",
        ),
        _k(
            "plane_strain_poisson",
            "plane_strain_poisson",
            1.0,
            "0 < ν ≤ 0.5",
            lambda v: _pos(v) and v <= 0.5,
            "ν used in E' (the paper's calculation takes 0.5 although Table 2 says 0.499)",
        ),
        _k(
            "compliance_argument",
            "compliance_argument",
            None,
            '"P2" or "P1-P2"',
            _choice("P2", "P1-P2"),
            "membrane load argument of C: chamber pressure P2 (physical) or P1 − P2 (Fig 8a caption)",
        ),
        _k(
            "frozen_compliance",
            "frozen_compliance",
            None,
            "true or false",
            lambda v: isinstance(v, bool),
            "freeze C at ΔP_eval (model (i), the paper's eq 10/11)",
        ),
        _k(
            "dp_eval_kpa",
            "dp_eval_pa",
            1e3,
            "0 < ΔP ≤ 100000 (0 = use the supply P1)",
            _within(0, 1e5, lo_open=True),
            "ΔP at which a frozen C is evaluated; 0 means P1 (44.6 kPa reproduces the printed 0.477 ms)",
            none_as=0,
        ),
        _k(
            "gas_capacitance",
            "gas_capacitance",
            None,
            '"none", "isothermal" or "adiabatic"',
            _choice("none", "isothermal", "adiabatic"),
            "gas compressibility in the chamber (+ channel)",
        ),
        _k(
            "gas_volume",
            "gas_volume",
            None,
            '"chamber+channel" or "chamber"',
            _choice("chamber+channel", "chamber"),
            "gas volume downstream of the valve",
        ),
        _k(
            "start_pressure_pa",
            "start_pressure_pa",
            1.0,
            "0 … 1000",
            _within(0, 1e3),
            "initial chamber gauge pressure of inflation (the analytic C is infinite at 0)",
        ),
    ],
    "liquid": [
        _k(
            "kind",
            "kind",
            None,
            '"none", "plane" or "channel"',
            _choice("none", "plane", "channel"),
            "the liquid side: none (free membrane, today's results); plane (a rigid flat ceiling "
            "depth_um above the top face over the whole membrane: a liquid chamber, doormat seat); "
            "channel (a liquid channel crossing the membrane; top face bonded outside it)",
        ),
        _k(
            "depth_um",
            "depth_m",
            1e-6,
            "> 0",
            _pos,
            "gap from the membrane's top face to the ceiling (channel: its depth at the centre)",
        ),
        _k(
            "width_um",
            "width_m",
            1e-6,
            "> 0 and ≤ the membrane's extent across the channel",
            _pos,
            "liquid channel width (kind = channel)",
        ),
        _k(
            "direction",
            "direction",
            None,
            '"x" or "y"',
            _choice("x", "y"),
            "axis of the liquid channel: x along the membrane length, y along its width",
        ),
        _k(
            "profile",
            "profile",
            None,
            '"rectangular" or "rounded"',
            _choice("rectangular", "rounded"),
            "channel cross-section: rectangular, or rounded (reflowed resist, taken parabolic)",
        ),
        _k(
            "pressure_kpa",
            "pressure_pa",
            1e3,
            "≥ 0",
            _nonneg,
            "static liquid gauge pressure Pl on the wetted top face (opposes the gas)",
        ),
        _k("viscosity_mpa_s", "viscosity_pa_s", 1e-3, "> 0", _pos, "liquid viscosity (water: 1.0)"),
        _k(
            "closed_ratio",
            "closed_ratio",
            1.0,
            "> 1",
            lambda v: _pos(v) and v > 1,
            "R_liquid / R_open that counts as closed (the hydraulic closing pressure)",
        ),
        _k(
            "seal_area_fraction",
            "seal_area_fraction",
            1.0,
            f"{SEAL_FRACTION_RANGE[0]:g} … {SEAL_FRACTION_RANGE[1]:g}",
            _within(*SEAL_FRACTION_RANGE),
            "open area of the narrowest cross-section, as a fraction of the undeformed channel's, at "
            "or below which the channel counts as sealed (the seal closing pressure; an elastic "
            "membrane never fills a wedge corner exactly, so 'zero' needs a stated fraction)",
        ),
    ],
    "operation": [
        _k(
            "openings",
            "openings",
            None,
            f"a list of 1 … {MAX_LIST_VALUES} values 0 < s ≤ 1",
            _values(_within(0, 1, lo_open=True), MAX_LIST_VALUES),
            "valve openings to simulate",
        ),
        _k(
            "supplies_kpa",
            "supplies_pa",
            1e3,
            f"a list of 1 … {MAX_LIST_VALUES} values 0 < P1 ≤ 100000",
            _values(_within(0, 1e5, lo_open=True), MAX_LIST_VALUES),
            "supply (gauge) pressures P1",
        ),
        _k(
            "target_deflection_um",
            "target_deflection_m",
            1e-6,
            "0 < δ ≤ 100000",
            _within(0, 1e5, lo_open=True),
            "deflection whose arrival time t_target is reported (inflation)",
        ),
        _k(
            "release_deflection_um",
            "release_deflection_m",
            1e-6,
            "0 < δ ≤ 100000",
            _within(0, 1e5, lo_open=True),
            "deflection below which the membrane counts as released (deflation)",
        ),
        _k(
            "deflate",
            "deflate",
            None,
            "true or false",
            lambda v: isinstance(v, bool),
            "also simulate deflation (venting through the same path)",
        ),
    ],
}

_SECTION_DOC = {
    "membrane": "PDMS membrane over the gas chamber (Table 1)",
    "material": "PDMS (Table 2), nearly incompressible neo-Hookean in the FEM",
    "chamber": "gas chamber under the membrane (Table 1)",
    "channel": "gas channel between the valve and the chamber (Table 1, eq 2)",
    "gas": "the actuation gas, N2 (paper: μ at 25 °C, ρ at 1 atm)",
    "valve": "the supply valve (surrogate for the paper's Fluent runs, physics.md §4)",
    "fem": "membrane FEM sweep",
    "liquid": "the liquid side of the valve: contact ceiling, liquid pressure, closing criterion (issue 11)",
    "system": "throttle-blind-capacitor system model (physics.md §3)",
    "operation": "what to simulate",
}


def _section_class(name: str):
    return _SECTIONS[name]


@dataclass(frozen=True)
class MembraneSpec:
    length_m: float = 500e-6
    width_m: float = 200e-6
    thickness_m: float = 40e-6
    support: str = "clamped"
    margin_m: float = 0.0

    @property
    def margin_or_default_m(self) -> float:
        """The bonded layer's margin: ``margin_m``, or 2 × thickness when 0."""
        return self.margin_m if self.margin_m > 0 else 2.0 * self.thickness_m


@dataclass(frozen=True)
class LiquidSpec:
    kind: str = "none"
    depth_m: float = 20e-6
    width_m: float = 100e-6
    direction: str = "x"
    profile: str = "rounded"
    pressure_pa: float = 0.0
    viscosity_pa_s: float = 1.0e-3
    closed_ratio: float = 1000.0
    seal_area_fraction: float = 1e-2


@dataclass(frozen=True)
class MaterialSpec:
    """PDMS: the law and its coefficients (SI), ν, density, and an optional modulus band.

    ``young_pa`` is the neo-Hookean E, and for the other laws the small-strain E = 2μ(1 + ν) of
    their coefficients (derived here, so it always matches them). ``young_band`` is
    ``("low_high", low_pa, high_pa)`` or ``("mean_sd", mean_pa, sd_pa)`` (small-strain E).
    """

    young_pa: float = 0.75e6
    poisson: float = 0.499
    density_kg_m3: float = 970.0
    law: str = "neo_hookean"
    c10_pa: float | None = None
    c01_pa: float | None = None
    c20_pa: float | None = None
    c30_pa: float | None = None
    mu_pa: float | tuple[float, ...] | None = None
    jm: float | None = None
    alpha: tuple[float, ...] | None = None
    young_band: tuple | None = None

    def __post_init__(self) -> None:
        if self.law != "neo_hookean":
            mu = law_shear_modulus_pa(self)
            if mu is not None and mu > 0 and isinstance(self.poisson, (int, float)):
                object.__setattr__(self, "young_pa", float(f"{2.0 * mu * (1.0 + self.poisson):.12g}"))

    @property
    def shear_modulus_pa(self) -> float:
        """Small-strain shear modulus μ of the law (what makes designs with different laws comparable)."""
        mu = law_shear_modulus_pa(self)
        return self.young_pa / (2.0 * (1.0 + self.poisson)) if mu is None else mu


def law_shear_modulus_pa(m: "MaterialSpec") -> float | None:
    """Small-strain μ of the law's coefficients: 2(c10 + c01), 2 c10, μ, Σ μ_p (None for neo_hookean
    or incomplete coefficients)."""
    try:
        if m.law == "mooney_rivlin":
            return 2.0 * (m.c10_pa + m.c01_pa)
        if m.law == "yeoh":
            return 2.0 * m.c10_pa
        if m.law == "gent":
            return float(m.mu_pa)
        if m.law == "ogden":
            return float(sum(m.mu_pa))
    except TypeError:
        return None
    return None


def _check_material(m: MaterialSpec) -> None:
    """The law's coefficients: present, no others, in range (one-line errors naming the key)."""
    need = LAW_KEYS[m.law]
    attr = {k.toml: k.attr for k in _SPEC["material"]}
    for key in _COEFFICIENT_KEYS:
        value = getattr(m, attr[key])
        if key in need and value is None:
            raise DesignError(f'`material.{key}` is missing: law "{m.law}" needs {", ".join(need)}')
        if key not in need and value is not None:
            raise DesignError(f'`material.{key}` is not a coefficient of law "{m.law}" (its keys: {", ".join(need)})')

    def bad(key, value, rule):
        raise DesignError(f"`material.{key}` = {value!r} is outside the allowed range: {rule}")

    mpa = lambda v: _round(v / 1e6)  # noqa: E731
    if m.law == "mooney_rivlin":
        for key, v in (("c10_mpa", m.c10_pa), ("c01_mpa", m.c01_pa)):
            if v < 0:
                bad(key, mpa(v), "≥ 0")
        if not m.c10_pa + m.c01_pa > 0:
            bad("c10_mpa", mpa(m.c10_pa), "c10 + c01 > 0")
    elif m.law == "yeoh":
        if not m.c10_pa > 0:
            bad("c10_mpa", mpa(m.c10_pa), "> 0")
    elif m.law == "gent":
        if isinstance(m.mu_pa, tuple) or not m.mu_pa > 0:
            bad("mu_mpa", m.mu_pa if isinstance(m.mu_pa, tuple) else mpa(m.mu_pa), 'a number > 0 for law "gent"')
    elif m.law == "ogden":
        mus = m.mu_pa if isinstance(m.mu_pa, tuple) else (m.mu_pa,)
        if len(mus) != len(m.alpha):
            raise DesignError(f"`material.mu_mpa` has {len(mus)} values but `material.alpha` has {len(m.alpha)}")
        for p, (mu, a) in enumerate(zip(mus, m.alpha)):
            if a == 0 or not mu * a > 0:
                raise DesignError(
                    f"`material.mu_mpa`[{p}] = {mpa(mu)!r}, `material.alpha`[{p}] = {a!r}: "
                    "need α ≠ 0 and μ·α > 0 (a stable Ogden term)"
                )
        if not sum(mus) > 0:
            bad("mu_mpa", [mpa(x) for x in mus], "Σ μ_p > 0")
    band = m.young_band
    if band is not None:
        form, a, b = band
        if form == "low_high" and not (0 < a <= b):
            raise DesignError(f"`material.young_mpa` = {{low = {mpa(a)}, high = {mpa(b)}}}: need 0 < low ≤ high")
        if form == "mean_sd" and not (a > 0 and 0 <= b and a - 2.5 * b > 0):
            raise DesignError(
                f"`material.young_mpa` = {{mean = {mpa(a)}, sd = {mpa(b)}}}: need mean > 0 and "
                "0 ≤ sd < mean/2.5 (the 2.5–97.5 % band must stay positive)"
            )
        # another law's nominal E is that of its coefficients: it must lie in the band (the band's
        # numbers are the min–max over the nominal and both ends)
        lo, hi = (a, b) if form == "low_high" else (a - 1.959963984540054 * b, a + 1.959963984540054 * b)
        if m.law != "neo_hookean" and not (lo * (1 - 1e-9) <= m.young_pa <= hi * (1 + 1e-9)):
            raise DesignError(
                f"`material.young_mpa` band {mpa(lo)}–{mpa(hi)} MPa does not contain the small-strain "
                f"E = {mpa(m.young_pa)} MPa of law \"{m.law}\"'s coefficients (the band's nominal): "
                "scale the coefficients into the band, or move the band"
            )


@dataclass(frozen=True)
class ChamberSpec:
    length_m: float = 500e-6
    width_m: float = 200e-6
    height_m: float = 100e-6
    dead_volume_m3: float = 0.0


@dataclass(frozen=True)
class ChannelSpec:
    length_m: float = 3000e-6
    width_m: float = 100e-6
    height_m: float = 100e-6
    resistance: str = "eq2"


@dataclass(frozen=True)
class GasSpec:
    viscosity_pa_s: float = 17.544e-6
    density_kg_m3: float = 1.160
    temperature_k: float = 298.15
    r_specific_j_kg_k: float = 296.8
    gamma: float = 1.4
    p_atm_pa: float = 101325.0


@dataclass(frozen=True)
class ValveSpec:
    calibration: str = "A"
    flow: str = "compressible"
    slip: bool = False
    map_csv: str = ""
    rw_eval_pa: float = 80e3


@dataclass(frozen=True)
class FemSpec:
    level: int = 1
    dp_max_pa: float = 200e3
    dp_step_pa: float = 5e3
    load: str = "follower"
    max_dofs: int = DEFAULT_MAX_DOFS
    ratio: float = DEFAULT_RATIO


@dataclass(frozen=True)
class SystemSpec:
    membrane_law: str = "fem"
    plane_strain_modulus: str = "correct"
    plane_strain_poisson: float = 0.499
    compliance_argument: str = "P2"
    frozen_compliance: bool = False
    dp_eval_pa: float | None = None  # None: at the supply P1 (written 0 in the file)
    gas_capacitance: str = "isothermal"
    gas_volume: str = "chamber+channel"
    start_pressure_pa: float = 0.01


@dataclass(frozen=True)
class OperationSpec:
    openings: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0)
    supplies_pa: tuple[float, ...] = (20e3, 50e3, 80e3, 110e3, 150e3, 200e3)
    target_deflection_m: float = 100e-6
    release_deflection_m: float = 10e-6
    deflate: bool = True


_SECTIONS = {
    "membrane": MembraneSpec,
    "material": MaterialSpec,
    "chamber": ChamberSpec,
    "channel": ChannelSpec,
    "gas": GasSpec,
    "valve": ValveSpec,
    "fem": FemSpec,
    "system": SystemSpec,
    "liquid": LiquidSpec,
    "operation": OperationSpec,
}


@dataclass(frozen=True)
class Design:
    """Every input of every stage (SI). Build with :func:`preset`, :func:`load_design` or
    :func:`dataclasses.replace`; validated on construction."""

    name: str = "default"
    preset: str = "physical"
    membrane: MembraneSpec = field(default_factory=MembraneSpec)
    material: MaterialSpec = field(default_factory=MaterialSpec)
    chamber: ChamberSpec = field(default_factory=ChamberSpec)
    channel: ChannelSpec = field(default_factory=ChannelSpec)
    gas: GasSpec = field(default_factory=GasSpec)
    valve: ValveSpec = field(default_factory=ValveSpec)
    fem: FemSpec = field(default_factory=FemSpec)
    system: SystemSpec = field(default_factory=SystemSpec)
    liquid: LiquidSpec = field(default_factory=LiquidSpec)
    operation: OperationSpec = field(default_factory=OperationSpec)

    def __post_init__(self) -> None:
        if not name_ok(self.name):
            raise DesignError(f"`name` = {_short(self.name)}: must be a safe file name, {NAME_RULE}")
        if not isinstance(self.preset, str) or self.preset not in PRESETS:
            raise DesignError(f"`preset` = {self.preset!r}: allowed values are {', '.join(PRESETS)}")
        for sec, keys in _SPEC.items():
            obj = getattr(self, sec)
            for key in keys:
                value = getattr(obj, key.attr)
                if value is None and key.none_as is not None:
                    continue
                shown = _to_display(value, key)
                shown = list(shown) if isinstance(shown, tuple) else shown
                if not key.check(shown):
                    raise DesignError(f"`{sec}.{key.toml}` = {_short(shown)} is outside the allowed range: {key.rule}")
        liq, mem = self.liquid, self.membrane
        if liq.kind == "channel":
            across = mem.width_m if liq.direction == "x" else mem.length_m
            if liq.width_m > across * (1 + 1e-12):
                raise DesignError(
                    f"`liquid.width_um` = {_round(liq.width_m / 1e-6)!r} is outside the allowed range: "
                    f"≤ the membrane's extent across a channel along {liq.direction} "
                    f"({_round(across / 1e-6)} µm)"
                )
        if liq.kind != "none" and self.system.membrane_law != "fem":
            raise DesignError(
                f'`liquid.kind` = {liq.kind!r} needs `system.membrane_law` = "fem" (contact is '
                f"an FEM result), got {self.system.membrane_law!r}"
            )
        if self.fem.dp_step_pa > self.fem.dp_max_pa:
            raise DesignError(
                f"`fem.dp_step_kpa` = {_round(self.fem.dp_step_pa / 1e3)} is larger than "
                f"`fem.dp_max_kpa` = {_round(self.fem.dp_max_pa / 1e3)}; allowed: step ≤ dp_max_kpa"
            )
        _check_material(self.material)
        self._check_mesh_size()

    def _check_mesh_size(self) -> None:
        """The FEM's unknowns, estimated from the mesh layout (no meshing), within fem.max_dofs."""
        m = self.membrane
        n = estimate_dofs(
            MembraneGeometry(m.length_m, m.width_m, m.thickness_m),
            MeshSettings(level=self.fem.level, ratio=self.fem.ratio),
        )
        if n > self.fem.max_dofs:
            raise DesignError(
                f"`fem.level` = {self.fem.level} (refinement_ratio {_round(self.fem.ratio)}) with the "
                f"membrane {_round(m.length_m * 1e6)} × "
                f"{_round(m.width_m * 1e6)} × {_round(m.thickness_m * 1e6)} µm gives about {n:,} FEM unknowns, more "
                f"than the limit `fem.max_dofs` = {self.fem.max_dofs:,}; use a lower level or a thicker membrane, or "
                f"raise fem.max_dofs (memory ~ 4 kB per unknown)"
            )

    # -- derived ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The design as display-unit TOML-like data (what :func:`save_design` writes)."""
        out: dict[str, Any] = {"name": self.name, "preset": self.preset}
        for sec, keys in _SPEC.items():
            obj = getattr(self, sec)
            out[sec] = {k.toml: _to_display(getattr(obj, k.attr), k) for k in keys}
            out[sec] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in out[sec].items() if v is not None}
        mat = self.material
        if mat.young_band is not None:
            form, a, b = mat.young_band
            names = ("low", "high") if form == "low_high" else ("mean", "sd")
            out["material"]["young_mpa"] = {names[0]: _round(a / 1e6), names[1]: _round(b / 1e6)}
        elif mat.law != "neo_hookean":
            del out["material"]["young_mpa"]  # derived from the coefficients
        return out

    def fem_key(self) -> str:
        """Hash of everything the FEM curve depends on (membrane, material, FEM settings)."""
        payload = {s: dataclasses.asdict(getattr(self, s)) for s in ("membrane", "material", "fem")}
        payload["material"].pop("density_kg_m3", None)  # statics: density plays no part
        payload["fem"].pop("max_dofs", None)  # a limit, not an input of the result
        if self.fem.ratio == DEFAULT_RATIO:  # designs with the default ratio keep their key
            payload["fem"].pop("ratio")
        if self.membrane.support == "clamped":  # the clamped box keeps its key
            payload["membrane"].pop("support")
            payload["membrane"].pop("margin_m")
        if self.liquid.kind != "none":  # the ceiling and Pl change the curve; the viscosity does not
            liq = dataclasses.asdict(self.liquid)
            liq.pop("viscosity_pa_s")
            if self.liquid.kind != "channel":  # a plane has no seal or hydraulic: its key stays as it was
                liq.pop("closed_ratio")
                liq.pop("seal_area_fraction")
            # a channel's curve carries its seal and hydraulic pressures, located on the FEM path for
            # these two criteria (provenance seal_pa, hydraulic_pa): both belong to its key
            payload["liquid"] = liq
        payload["material"].pop("young_band", None)  # the band scales the nominal curve: no FEM input
        # unused coefficients (and the default law) are left out: neo-Hookean keys stay as they were
        payload["material"] = {
            k: v for k, v in payload["material"].items() if v is not None and not (k == "law" and v == "neo_hookean")
        }
        text = json.dumps(payload, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _short(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a 5000-character name stays one short line)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # nested too deeply
        return f"<a {type(value).__name__}>"
    return _cut(text, limit)


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 5] + " …" + text[-3:]


def _si(value, factor: float) -> float:
    """Display value -> SI, rounded to 12 significant digits (40 µm is exactly 40e-6 m)."""
    return float(f"{float(value) * factor:.12g}")


def with_changes(design: Design, section: str, **changes) -> Design:
    """A copy of ``design`` with keyword ``changes`` (SI attribute names) to one section,
    validated like any design: ``with_changes(d, "fem", level=2)``."""
    return replace(design, **{section: replace(getattr(design, section), **changes)})


def _to_display(value, key: _Key):
    if value is None and key.none_as is not None:
        return key.none_as
    if key.factor is None or value is None:
        return value
    if isinstance(value, (tuple, list)):
        return tuple(_round(v / key.factor) for v in value)
    return _round(value / key.factor)


def _round(x: float) -> float:
    """Undo floating noise of the unit conversion (40e-6 / 1e-6 = 40.00000000000001)."""
    r = float(f"{x:.12g}")
    return int(r) if r.is_integer() and abs(r) < 1e15 else r


# ---------------------------------------------------------------------------------------------
# presets


def _physical() -> Design:
    return Design(name="default", preset="physical")


def _paper() -> Design:
    return Design(
        name="paper",
        preset="paper",
        channel=ChannelSpec(resistance="paper"),
        valve=ValveSpec(flow="linear", rw_eval_pa=80e3),
        system=SystemSpec(
            membrane_law="analytic",
            plane_strain_modulus="paper",
            plane_strain_poisson=0.5,
            compliance_argument="P2",
            frozen_compliance=True,
            dp_eval_pa=None,
            gas_capacitance="none",
        ),
    )


PRESETS: dict[str, Callable[[], Design]] = {"physical": _physical, "paper": _paper}

#: The paper preset's assumptions, each a named setting (for summaries).
PAPER_ASSUMPTIONS: dict[str, str] = {
    "channel.resistance": "Ri = 1.57e12 Pa·s/m³ as printed (eq 2 gives 1.50e10: 105× smaller)",
    "system.membrane_law": "analytic plane-strain membrane (eqs 4/9) instead of an FEM of the plate",
    "system.plane_strain_modulus": "E' = E/(1 − ν)² (the standard plane-strain modulus is E/(1 − ν²), 3× softer)",
    "system.plane_strain_poisson": "ν = 0.5 in E' (Table 2 gives 0.499)",
    "system.frozen_compliance": "C frozen at C0·ΔP_eval^(-2/3), ΔP_eval = P1 (eqs 10/11, model (i))",
    "system.gas_capacitance": "no gas compressibility (the chamber gas is an 'air capacitor' 9–23× the membrane's)",
    "valve.flow": "constant Rw(opening) frozen at 80 kPa (linear flow; eq 3 makes Rv flow-dependent)",
}


def preset(name: str = "physical") -> Design:
    """A built-in design: ``"physical"`` (default) or ``"paper"``."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise DesignError(f"preset `{name}` is unknown; allowed: {', '.join(PRESETS)}") from None


# ---------------------------------------------------------------------------------------------
# TOML


def design_from_mapping(data: Mapping[str, Any], *, source: str = "design") -> Design:
    """Build a Design from parsed TOML data (display units in the key names)."""
    data = dict(data)
    unknown_top = set(data) - {"name", "preset", *_SPEC}
    if unknown_top:
        raise DesignError(
            f"{source}: unknown key(s) {sorted(unknown_top)}; allowed: name, preset, "
            + ", ".join(f"[{s}]" for s in _SPEC)
        )
    preset_name = data.get("preset", "physical")
    if not isinstance(preset_name, str) or preset_name not in PRESETS:
        raise DesignError(
            f"{source}: `preset` = {_short(preset_name)}; allowed values are " + ", ".join(f'"{p}"' for p in PRESETS)
        )
    base = preset(preset_name)
    changes: dict[str, Any] = {"preset": preset_name}
    if "name" in data:
        if not name_ok(data["name"]):
            raise DesignError(f"{source}: `name` = {_short(data['name'])} must be a safe file name, {NAME_RULE}")
        changes["name"] = data["name"]
    for sec, keys in _SPEC.items():
        if sec not in data:
            continue
        table = data[sec]
        if not isinstance(table, Mapping):
            raise DesignError(f"{source}: `{sec}` must be a table ([{sec}])")
        by_toml = {k.toml: k for k in keys}
        unknown = set(table) - set(by_toml)
        if unknown:
            raise DesignError(f"{source}: unknown key(s) in [{sec}]: {sorted(unknown)}; allowed: {', '.join(by_toml)}")
        sec_changes = {}
        if sec == "material":
            table = dict(table)
            sec_changes.update(_material_changes(table, base.material, source))
        for toml_key, value in table.items():
            key = by_toml[toml_key]
            if key.none_as is not None and value == key.none_as and not isinstance(value, bool):
                sec_changes[key.attr] = None
                continue
            probe = list(value) if isinstance(value, (list, tuple)) else value
            if not key.check(probe):
                raise DesignError(
                    f"{source}: `{sec}.{toml_key}` = {_short(value)} is outside the allowed range: {key.rule}"
                )
            if key.factor is None:
                si = value
            elif isinstance(value, list):
                si = tuple(_si(v, key.factor) for v in value)
            else:
                si = _si(value, key.factor)
            if isinstance(si, list):
                si = tuple(si)
            sec_changes[key.attr] = si
        changes[sec] = replace(getattr(base, sec), **sec_changes)
    try:
        return replace(base, **changes)
    except DesignError as exc:
        raise DesignError(f"{source}: {exc}") from None


def _material_changes(table: dict, base: MaterialSpec, source: str) -> dict:
    """The [material] keys that are not plain numbers: a new ``law`` clears the base's
    coefficients, ``young_mpa`` as a band ({low, high} or {mean, sd}) becomes ``young_band`` and
    its nominal value. Consumes those entries from ``table``."""
    changes: dict[str, Any] = {}
    law = table.get("law", base.law)
    if "law" in table and table["law"] != base.law:
        changes.update({k.attr: None for k in _SPEC["material"] if k.toml in _COEFFICIENT_KEYS})
        changes["young_band"] = None
    young = table.get("young_mpa")
    if isinstance(young, Mapping):
        form = _BAND_FORMS.get(tuple(sorted(young)))
        if form is None or not all(_pos(v) or (k == "sd" and v == 0) for k, v in young.items()):
            raise DesignError(
                f"{source}: `material.young_mpa` = {young!r} is outside the allowed range: a number "
                "> 0, {low = .., high = ..} or {mean = .., sd = ..} in MPa (values > 0, sd ≥ 0)"
            )
        a, b = (young["low"], young["high"]) if form == "low_high" else (young["mean"], young["sd"])
        changes["young_band"] = (form, _si(a, 1e6), _si(b, 1e6))
        changes["young_pa"] = _si((a + b) / 2 if form == "low_high" else a, 1e6)
        del table["young_mpa"]
    elif young is not None:
        if law != "neo_hookean":
            raise DesignError(
                f'{source}: `material.young_mpa` = {young!r}: law "{law}" takes its modulus from '
                "its coefficients (E = 2μ(1 + ν)); give young_mpa only as a band {low, high} or "
                '{mean, sd}, or use law = "neo_hookean"'
            )
        changes["young_band"] = None
    return changes


#: Largest design or study file read (a design is ~5 kB; anything this big is not one).
MAX_TOML_BYTES = 1_000_000


def read_toml(path: str | Path, *, what: str = "design file", error: type[Exception] = DesignError) -> dict:
    """Parse a TOML file (UTF-8, a byte-order mark allowed as in the CSV readers); a missing,
    unreadable, oversized, non-UTF-8 or bad TOML file raises ``error`` naming the file."""
    path = Path(path)
    text = read_text(path, max_bytes=MAX_TOML_BYTES, what=what, error=error)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise error(f"{path}: not valid TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:  # tomllib's int(): an integer of more than 4300 digits
        raise error(f"{path}: not valid TOML: {' '.join(str(exc).split()[:12])}") from None
    return data


def load_design(path: str | Path) -> Design:
    """Read a TOML design file; errors name the file, the key, the value and the range.

    File paths in the design (``system.membrane_law`` as a CSV, ``valve.map_csv``) are taken
    relative to the design file's folder, stored absolute, and must exist.
    """
    path = Path(path)
    data = read_toml(path)
    data.setdefault("name", safe_name(path.stem))
    design = design_from_mapping(data, source=str(path))
    changes = {}
    for sec, attr, toml_key in (("system", "membrane_law", "membrane_law"), ("valve", "map_csv", "map_csv")):
        value = getattr(getattr(design, sec), attr)
        if not value or value in MEMBRANE_LAWS:
            continue
        file = Path(value) if Path(value).is_absolute() else (path.parent / value)
        if not file.is_file():
            raise DesignError(f"{path}: `{sec}.{toml_key}` = {_short(value)}: file {_cut(str(file), 200)} not found")
        changes.setdefault(sec, {})[attr] = str(file.resolve())
    for sec, kw in changes.items():
        design = replace(design, **{sec: replace(getattr(design, sec), **kw)})
    return design


def design_toml(design: Design, *, commented: bool = True) -> str:
    """The design as TOML text, every key with a comment giving its meaning and allowed range."""
    d = design.to_dict()
    lines = [
        "# pneumact design file. Keys carry their unit in the name; SI is used inside.",
        "# Start from a preset and override what you need: unknown keys are errors.",
        f"name = {_toml_value(d['name'])}  # output folder results/<name>/: {NAME_RULE}",
        f'preset = {_toml_value(d["preset"])}  # "physical" (default) or "paper"',
    ]
    for sec, keys in _SPEC.items():
        lines.append("")
        if commented:
            lines.append(f"# {_SECTION_DOC[sec]}")
        lines.append(f"[{sec}]")
        for key in keys:
            if key.toml not in d[sec]:  # a coefficient the design's law does not use: documented only
                if commented:
                    lines.append(f"# {key.toml} = ...  # {key.doc}; allowed: {key.rule}")
                continue
            val = d[sec][key.toml]
            line = f"{key.toml} = {_toml_value(val)}"
            if commented:
                line += f"  # {key.doc}; allowed: {key.rule}"
            lines.append(line)
        if sec == "material" and commented:
            lines.append(
                "# coefficients per law: "
                + "; ".join(f"{law}: {', '.join(k)}" for law, k in LAW_KEYS.items())
                + " (MPa; Ogden μ and α are lists)"
            )
    return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):  # TOML also forbids a raw DEL (U+007F), which json leaves as it is
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return repr(v)
