"""The sections of a design that the FEM reads: membrane, material, FEM settings and the liquid
side (the others: :mod:`coupling.design.system_sections`). One frozen dataclass per TOML table,
each field one key declared with :func:`~coupling.design.keys.key` (SI default, TOML name, unit
factor, check, rule, doc, FEM input); ``section_doc`` is the section's line in the commented
template. :class:`~coupling.design.model.Design` lists the sections in file order."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from coupling.design.keys import (
    choice,
    finite,
    greater_than,
    integer,
    key,
    nonnegative,
    number_list,
    optional,
    positive,
    positive_below,
    within,
)
from coupling.design.material import LAW_KEYS, MATERIAL_LAWS, law_shear_modulus_pa
from fem.mesh import MeshSettings

__all__ = [
    "SEAL_FRACTION_RANGE",
    "STUDY_LEVELS_RULE",
    "study_levels_ok",
    "DEFAULT_MAX_DOFS",
    "DEFAULT_RATIO",
    "MembraneSpec",
    "MaterialSpec",
    "FemSpec",
    "LiquidSpec",
]

#: Allowed ``[liquid] seal_area_fraction``: from a gap as thin as the contact's penetration bound (below
#: it the criterion measures the penalty) to a tenth of the channel open (docs/design-keys.md).
SEAL_FRACTION_RANGE = (0.0075, 0.1)
#: Default limit of the FEM's unknowns (P2 displacement + P1 pressure): admits level 5 of the default membrane.
DEFAULT_MAX_DOFS = 1_500_000
#: Default mesh refinement ratio between levels (:class:`fem.mesh.MeshSettings`).
DEFAULT_RATIO = MeshSettings.ratio
#: The rule of ``[fem] study_levels``: what ``pneumact converge`` needs (three grids give an order).
STUDY_LEVELS_RULE = "[] (not set) or 3 or more distinct integers 0 … 6 in ascending order"


# when the FEM reads a key (``fem_input``): a liquid side, a channel, the bonded support
def _wetted(design) -> bool:
    return design.liquid.kind != "none"


def _hexahedral(design) -> bool:
    return design.fem.element != "tet"


def _channel(design) -> bool:
    return design.liquid.kind == "channel"


def _bonded(design) -> bool:
    return design.membrane.support == "bonded"


def study_levels_ok(v) -> bool:
    """``[]``, or a list of 3 or more integers 0 … 6 in strictly ascending order (:data:`STUDY_LEVELS_RULE`)."""
    level = integer(0, 6)
    return isinstance(v, list) and (
        not v or (len(v) >= 3 and all(level(x) for x in v) and all(a < b for a, b in zip(v, v[1:])))
    )


@dataclass(frozen=True)
class MembraneSpec:
    section_doc: ClassVar[str] = "PDMS membrane over the gas chamber (Table 1)"

    length_m: float = key(
        500e-6, "length_um", 1e-6, within(10, 20000), "10 … 20000", "membrane length lm (Table 1)", fem_input=True
    )
    width_m: float = key(
        200e-6, "width_um", 1e-6, within(10, 20000), "10 … 20000", "membrane width wm (Table 1)", fem_input=True
    )
    thickness_m: float = key(
        40e-6,
        "thickness_um",
        1e-6,
        within(1, 2000),
        "1 … 2000 (and the mesh within fem.max_dofs)",
        "membrane thickness tm (Table 1)",
        fem_input=True,
    )
    support: str = key(
        "clamped",
        "support",
        None,
        choice("clamped", "bonded"),
        '"clamped" or "bonded"',
        "clamped: the four outer faces fixed (the paper); bonded: the membrane layer continues "
        "past the gas chamber, bonded below outside the chamber and above outside the liquid footprint",
        fem_input=True,
    )
    margin_m: float = key(
        0.0,
        "margin_um",
        1e-6,
        nonnegative,
        "≥ 0 (0 = 2 × thickness_um)",
        "modelled layer beyond the chamber edge with the bonded support (2 × thickness is within "
        "0.2 % of a wider layer in δmax: docs/design-keys.md)",
        fem_input=_bonded,
    )

    @property
    def margin_or_default_m(self) -> float:
        """The bonded layer's margin: ``margin_m``, or 2 × thickness when 0."""
        return self.margin_m if self.margin_m > 0 else 2.0 * self.thickness_m


@dataclass(frozen=True)
class MaterialSpec:
    """PDMS: the law and its coefficients (SI), ν, density, and an optional modulus band.

    ``young_pa`` is the neo-Hookean E, and for the other laws the small-strain E = 2μ(1 + ν) of
    their coefficients (derived here, so it always matches them). ``young_band``, set from a band
    ``young_mpa``, is ``("low_high", low_pa, high_pa)`` or ``("mean_sd", mean_pa, sd_pa)`` (small-strain E).
    """

    section_doc: ClassVar[str] = "PDMS (Table 2), nearly incompressible neo-Hookean in the FEM"
    section_note: ClassVar[str] = (
        "coefficients per law: "
        + "; ".join(f"{law}: {', '.join(k)}" for law, k in LAW_KEYS.items())
        + " (MPa; Ogden μ and α are lists)"
    )

    law: str = key(
        "neo_hookean",
        "law",
        None,
        choice(*MATERIAL_LAWS),
        " | ".join(f'"{x}"' for x in MATERIAL_LAWS),
        "hyperelastic law of the FEM (nearly incompressible, decoupled form; fem.material_laws)",
        fem_input=True,
    )
    young_pa: float = key(
        0.75e6,
        "young_mpa",
        1e6,
        within(1e-3, 1e4),
        "0.001 … 10000, or a band {low, high} / {mean, sd}",
        "Young's modulus E of PDMS (Table 2), neo_hookean only; as a band, e.g. {low = 1.3, high = 3.0} "
        "or {mean = 1.8, sd = 0.3}, every headline number gets its band (any law: all moduli scaled, no extra "
        "FEM solve; with a liquid side at pressure_kpa > 0, or first contact below 1 kPa, one FEM solve per end)",
        fem_input=True,
    )
    c10_pa: float | None = key(
        None,
        "c10_mpa",
        1e6,
        optional(finite),
        "Mooney–Rivlin ≥ 0, Yeoh > 0",
        "C10 of mooney_rivlin (c10 (I1 − 3) + c01 (I2 − 3)) and yeoh",
        fem_input=True,
    )
    c01_pa: float | None = key(
        None, "c01_mpa", 1e6, optional(finite), "≥ 0 (c10 + c01 > 0)", "C01 of mooney_rivlin", fem_input=True
    )
    c20_pa: float | None = key(
        None,
        "c20_mpa",
        1e6,
        optional(finite),
        "finite",
        "C20 of yeoh (c10 x + c20 x² + c30 x³, x = I1 − 3)",
        fem_input=True,
    )
    c30_pa: float | None = key(None, "c30_mpa", 1e6, optional(finite), "finite", "C30 of yeoh", fem_input=True)
    mu_pa: float | tuple[float, ...] | None = key(
        None,
        "mu_mpa",
        1e6,
        optional(lambda v: finite(v) or number_list(v)),
        "gent: > 0; ogden: a list of μ_p with μ_p α_p > 0",
        "gent: shear modulus μ (−μ Jm/2 ln(1 − (I1 − 3)/Jm)); ogden: μ_p of Σ 2μ_p/α_p² (Σ λ^α_p − 3)",
        fem_input=True,
    )
    jm: float | None = key(None, "jm", 1.0, optional(positive), "> 0", "gent: limit of I1 − 3", fem_input=True)
    alpha: tuple[float, ...] | None = key(
        None,
        "alpha",
        1.0,
        optional(number_list),
        "a list of α_p ≠ 0, as long as mu_mpa",
        "ogden: exponents α_p",
        fem_input=True,
    )
    poisson: float = key(
        0.499,
        "poisson",
        1.0,
        positive_below(0.5, inclusive=False),
        "0 < ν < 0.5",
        "Poisson ratio ν used by the FEM (Table 2); κ follows from the law's small-strain μ and ν",
        fem_input=True,
    )
    density_kg_m3: float = key(
        970.0,
        "density_kg_m3",
        1.0,
        within(1, 1e5),
        "1 … 100000",
        "PDMS density (Table 2 prints 0.97 kg/m³; 970 is meant)",
    )
    young_band: tuple | None = None  # set from young_mpa as a band (not a key of its own)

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


@dataclass(frozen=True)
class FemSpec:
    section_doc: ClassVar[str] = "membrane FEM sweep"

    level: int = key(
        1,
        "level",
        None,
        integer(0, 6),
        "integer 0 … 6",
        "mesh refinement level (each level refines every size by refinement_ratio)",
        fem_input=True,
    )
    ratio: float = key(
        DEFAULT_RATIO,
        "refinement_ratio",
        1.0,
        within(1.2, 2.0),
        "1.2 … 2 (dimensionless)",
        "mesh refinement ratio r between consecutive levels: level ℓ multiplies every element count "
        "by r^ℓ, the unknowns by about r^(3ℓ) (1.5: level 2 has 11× the unknowns of level 0; 1.2: 3×); "
        "a convergence study (pneumact converge) compares levels of one ratio",
        fem_input=True,
    )
    element: str = key(
        "tet",
        "element",
        None,
        choice("tet", "hex"),
        '"tet" or "hex"',
        "cells of the mesh on the same node lines: tet (gmsh's tetrahedra, P2/P1 Taylor–Hood) or hex (one "
        "hexahedron per box, Q2/Q1 Taylor–Hood: the same unknowns; docs/fem.md, fem.mesh_hex)",
        fem_input=_hexahedral,
    )
    study_levels: tuple[int, ...] = key(
        (),
        "study_levels",
        None,
        study_levels_ok,
        STUDY_LEVELS_RULE,
        "the mesh levels of the design's convergence study, coarse to fine, that pneumact converge solves "
        "without --levels; `level` gets its GCI from it if it is one of them other than the coarsest",
        plan=True,
    )
    dp_max_pa: float = key(
        200e3,
        "dp_max_kpa",
        1e3,
        within(0, 1e4, lo_open=True),
        "0 < ΔP ≤ 10000",
        "largest membrane load of the FEM sweep",
        fem_input=True,
    )
    dp_step_pa: float = key(
        5e3,
        "dp_step_kpa",
        1e3,
        positive_below(5, inclusive=True),
        "0 < step ≤ 5 kPa and ≤ dp_max_kpa",
        "load-step size of the tabulated curve",
        fem_input=True,
    )
    dp_step_closed_pa: float = key(
        10e3,
        "dp_step_closed_kpa",
        1e3,
        within(0, 100, lo_open=True),
        "0 < step ≤ 100 kPa and ≥ dp_step_kpa",
        "largest load step once the valve has closed (a liquid side only: a rounded channel once the "
        "crown, seal and hydraulic pressures are passed, a rectangular channel or a plane once the "
        "membrane touches): the steps double from dp_step_kpa up to it, on the grid of multiples of it; "
        "= dp_step_kpa keeps every step at dp_step_kpa",
        fem_input=_wetted,
    )
    load: str = key(
        "follower",
        "load",
        None,
        choice("follower", "dead"),
        '"follower" or "dead"',
        "pressure load on the deformed face (follower) or the reference face (dead)",
        fem_input=True,
    )
    max_dofs: int = key(
        DEFAULT_MAX_DOFS,
        "max_dofs",
        None,
        integer(1000, 100_000_000),
        "integer 1000 … 100000000",
        "limit of the FEM's unknowns, checked from the mesh layout before meshing (memory ~ 4 kB per "
        "DOF with the direct solver); not part of the FEM result",
    )


@dataclass(frozen=True)
class LiquidSpec:
    section_doc: ClassVar[str] = "the liquid side of the valve: contact ceiling, liquid pressure, closing criterion"

    kind: str = key(
        "none",
        "kind",
        None,
        choice("none", "plane", "channel"),
        '"none", "plane" or "channel"',
        "the liquid side: none (free membrane); plane (a rigid flat ceiling "
        "depth_um above the top face over the whole membrane: a liquid chamber, doormat seat); "
        "channel (a liquid channel crossing the membrane; top face bonded outside it)",
        fem_input=_wetted,
    )
    depth_m: float = key(
        20e-6,
        "depth_um",
        1e-6,
        positive,
        "> 0",
        "gap from the membrane's top face to the ceiling (channel: its depth at the centre)",
        fem_input=_wetted,
    )
    width_m: float = key(
        100e-6,
        "width_um",
        1e-6,
        positive,
        "> 0 and ≤ the membrane's extent across the channel",
        "liquid channel width (kind = channel)",
        fem_input=_wetted,
    )
    direction: str = key(
        "x",
        "direction",
        None,
        choice("x", "y"),
        '"x" or "y"',
        "axis of the liquid channel: x along the membrane length, y along its width",
        fem_input=_wetted,
    )
    profile: str = key(
        "rounded",
        "profile",
        None,
        choice("rectangular", "rounded"),
        '"rectangular" or "rounded"',
        "channel cross-section: rectangular, or rounded (reflowed resist, taken parabolic)",
        fem_input=_wetted,
    )
    pressure_pa: float = key(
        0.0,
        "pressure_kpa",
        1e3,
        nonnegative,
        "≥ 0",
        "static liquid gauge pressure Pl on the wetted top face (opposes the gas)",
        fem_input=_wetted,
    )
    viscosity_pa_s: float = key(1.0e-3, "viscosity_mpa_s", 1e-3, positive, "> 0", "liquid viscosity (water: 1.0)")
    closed_ratio: float = key(
        1000.0,
        "closed_ratio",
        1.0,
        greater_than(1),
        "> 1",
        "R_liquid / R_open that counts as closed (the hydraulic closing pressure)",
        fem_input=_channel,
    )
    seal_area_fraction: float = key(
        1e-2,
        "seal_area_fraction",
        1.0,
        within(*SEAL_FRACTION_RANGE),
        f"{SEAL_FRACTION_RANGE[0]:g} … {SEAL_FRACTION_RANGE[1]:g}",
        "open area of the narrowest cross-section, as a fraction of the undeformed channel's, at "
        "or below which the channel counts as sealed (the seal closing pressure; an elastic "
        "membrane never fills a wedge corner exactly, so 'zero' needs a stated fraction)",
        fem_input=_channel,
    )
