"""The only code that turns a :class:`~coupling.design.Design` into stage objects.

- the FEM inputs of the membrane (:func:`fem_inputs`) and the key of its cached curve
  (:func:`fem_cache_key`) and GCI table (:func:`gci_key`);
- the valve: the calibrated surrogate or the user's table, and the channel resistance Ri
  (:func:`valve_of`, :class:`ValveStage`);
- the membrane law, the flow family and the system model of :mod:`coupling.system`
  (:func:`membrane_law_of`, :func:`flow_family_of`, :func:`system_model_of`), all three at once
  with :func:`system_inputs`.

``run`` (:mod:`coupling.commands.run.pipeline`), the paper scenarios, the sweep points and the CLI's
``respond`` call these; none assembles "law + flow + model" by hand.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cfd_surrogate.calibration import calibrate_valve
from cfd_surrogate.channel import RI_PAPER_PA_S_PER_M3, channel_resistance
from cfd_surrogate.gas import Gas
from coupling.design import DEFAULT_RATIO, Design, fem_payload, with_changes
from coupling.files.membrane import read_membrane_csv
from coupling.files.valve import read_valve_map_csv
from coupling.system import compliance
from coupling.system.flow import FlowFamily
from coupling.system.model import SystemModel
from fem.curve import MembraneCurve, pressure_targets
from fem.material import DecoupledMaterial, NeoHooke
from fem.material_laws import make_material
from fem.mesh import MembraneGeometry, MeshSettings, cache_key

if TYPE_CHECKING:  # pragma: no cover
    from cfd_surrogate.valve import PoppetValve
    from cfd_surrogate.valve_map import ValveMap


__all__ = [
    "FEM_CACHE_VERSION",
    "CONTACT_SOLVER_VERSION",
    "ValveStage",
    "material_of",
    "fem_inputs",
    "LiquidSide",
    "liquid_side_of",
    "fem_cache_key",
    "fem_state_key",
    "limit_by_volume",
    "dimensionless_curve",
    "curve_for_design",
    "gci_key",
    "channel_resistance_of",
    "gas_of",
    "valve_variant",
    "valve_of",
    "membrane_law_of",
    "flow_family_of",
    "gas_volume_of",
    "system_model_of",
    "system_inputs",
]

#: Bump when the FEM solver or the cache key changes, so cached curves are not reused across it.
#: The mesher has its own version in the mesh key.
FEM_CACHE_VERSION = "6"
#: The same for the contact solver (fem.contact, fem.contact_sweep, the closing location): part of
#: the keys of designs with a liquid side only, so that the free membrane's cached curves stay.
CONTACT_SOLVER_VERSION = "5"

#: FEM inputs that scale out of the dimensionless FEM problem (fem_cache_key): the modulus and the
#: lengths (into ΔP/E and the shape ratios) and the load range and grid (the stored curve is mapped
#: and resampled). Every other FEM input enters the key as it is, so the cache can never return a
#: curve of a different dimensionless problem.
_SCALED_OUT = {
    "membrane": ("length_m", "width_m", "thickness_m"),
    "material": ("young_pa",),
    "fem": ("dp_max_pa", "dp_step_pa"),
}
_REF_THICKNESS_M = 40e-6  # canonical size of the mesh key (the mesh depends on the ratios only)


@dataclass
class ValveStage:
    """The design's valve: the calibrated surrogate (``valve``; ``None`` with a user table),
    its Rv(opening, ΔP) table (``valve_map``; filled by the valve stage for the surrogate),
    the channel resistance Ri, and the stage's time and files."""

    valve: "PoppetValve | None"
    valve_map: "ValveMap | None"
    ri_pa_s_per_m3: float
    seconds: float
    paths: dict = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# membrane


def material_of(design: Design) -> DecoupledMaterial:
    """The FEM material of ``[material]``: neo-Hookean from E and ν, or the law of
    :mod:`fem.material_laws` with its coefficients and κ from its small-strain μ and ν."""
    m = design.material
    if m.law == "neo_hookean":
        return NeoHooke.from_young_poisson(m.young_pa, m.poisson)
    if m.law == "mooney_rivlin":
        coeffs = {"c10_pa": m.c10_pa, "c01_pa": m.c01_pa}
    elif m.law == "yeoh":
        coeffs = {"c10_pa": m.c10_pa, "c20_pa": m.c20_pa, "c30_pa": m.c30_pa}
    elif m.law == "gent":
        coeffs = {"mu_pa": m.mu_pa, "jm": m.jm}
    else:
        coeffs = {"mu_terms_pa": tuple(m.mu_pa), "alpha": tuple(m.alpha)}
    return make_material(m.law, m.poisson, **coeffs)


def fem_inputs(design: Design) -> tuple[MembraneGeometry, MeshSettings, DecoupledMaterial]:
    """(MembraneGeometry, MeshSettings, material) of the design (:func:`material_of`): the
    support of ``[membrane]`` and the liquid footprint of ``[liquid]`` (plane: the chamber's;
    channel: the channel's)."""
    m, liq = design.membrane, design.liquid
    footprint = {"none": "none", "plane": "chamber", "channel": "channel"}[liq.kind]
    geometry = MembraneGeometry(
        length_m=m.length_m,
        width_m=m.width_m,
        thickness_m=m.thickness_m,
        support=m.support,
        margin_m=m.margin_or_default_m if m.support == "bonded" else 0.0,
        liquid=footprint,
        liquid_width_m=liq.width_m if liq.kind == "channel" else None,
        liquid_direction=liq.direction,
    )
    settings = MeshSettings(level=design.fem.level, ratio=design.fem.ratio, element=design.fem.element)
    return geometry, settings, material_of(design)


def limit_by_volume(design: Design) -> bool:
    """Whether the design's sweep goes on by volume control where pressure control ends
    (:func:`fem.sweep.sweep_membrane`'s ``limit_by_volume``): the bonded layer without a liquid
    side, whose pressure-controlled path ends short of its maximum at the finer mesh levels.
    The clamped box keeps its pressure-controlled curves."""
    return design.membrane.support == "bonded" and design.liquid.kind == "none"


def fem_cache_key(design: Design) -> str:
    """Key of the design's *dimensionless* FEM problem, under which its curve is cached.

    For a neo-Hookean solid at fixed ν the curve depends only on ΔP/E and the shape
    (:meth:`fem.curve.MembraneCurve.scaled`): the key holds the FEM inputs of the design
    (:func:`coupling.design.fem_payload`) without those in ``_SCALED_OUT``, the shape ratios
    length/thickness and width/thickness, the moduli over E, the mesh key of the shape at a
    canonical size and :data:`FEM_CACHE_VERSION`. A sweep over E or a uniform size change then
    reuses one solve. Level 0 is the same mesh at every refinement ratio (each count is
    multiplied by ratio**level), so at level 0 the ratio is not part of the key.
    """
    m = design.membrane
    t = m.thickness_m
    payload = {
        section: {k: v for k, v in values.items() if k not in _SCALED_OUT.get(section, ())}
        for section, values in fem_payload(design).items()
    }
    if design.fem.level == 0:
        payload["fem"].pop("ratio")
    payload["material"] = _dimensionless_material(payload["material"], design.material.young_pa)
    payload["shape"] = {
        "length_over_thickness": f"{m.length_m / t:.12g}",
        "width_over_thickness": f"{m.width_m / t:.12g}",
    }
    geometry, settings, _ = fem_inputs(design)
    if settings.level == 0:
        settings = dataclasses.replace(settings, ratio=DEFAULT_RATIO)
    unit = MembraneGeometry(
        length_m=float(f"{_REF_THICKNESS_M * m.length_m / t:.12g}"),
        width_m=float(f"{_REF_THICKNESS_M * m.width_m / t:.12g}"),
        thickness_m=_REF_THICKNESS_M,
    )
    payload["mesh"] = cache_key(unit, settings)
    payload["version"] = FEM_CACHE_VERSION
    if design.liquid.kind != "none":
        payload["contact_version"] = CONTACT_SOLVER_VERSION
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _dimensionless_material(fields: dict, young_pa: float) -> dict:
    """The material part of the dimensionless key: a law's coefficients in Pa relative to E (its
    small-strain E for the laws other than neo-Hookean, :class:`coupling.design.MaterialSpec`),
    since the exact modulus scaling maps designs that differ by a common factor onto one solve."""
    out = {}
    for k, v in fields.items():
        if k.endswith("_pa"):
            v = [f"{x / young_pa:.12g}" for x in v] if isinstance(v, (tuple, list)) else f"{v / young_pa:.12g}"
        out[k] = v
    return out


def fem_state_key(design: Design) -> str:
    """Key of the design's own deformed state (``state-<key>.vtu``): its FEM inputs as they are
    (the state is in metres and pascals, so it is not shared across scaled designs)."""
    geometry, settings, _ = fem_inputs(design)
    parts = [design.fem_key(), cache_key(geometry, settings), FEM_CACHE_VERSION]
    if design.liquid.kind != "none":
        parts.append(CONTACT_SOLVER_VERSION)
    text = "|".join(parts)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class LiquidSide:
    """The liquid side of the design for the FEM with contact (SI): the ceiling's kind,
    depth, width, axis and profile, the liquid pressure, and for a channel the valved length
    (the membrane's extent along the channel axis), viscosity, closed ratio and the seal's
    area fraction."""

    kind: str
    depth_m: float
    width_m: float
    direction: str
    profile: str
    pressure_pa: float
    viscosity_pa_s: float
    closed_ratio: float
    top_m: float
    valved_length_m: float
    seal_area_fraction: float = 1e-2


def liquid_side_of(design: Design) -> LiquidSide | None:
    """The :class:`LiquidSide` of the design, ``None`` for ``liquid.kind = "none"``."""
    liq, m = design.liquid, design.membrane
    if liq.kind == "none":
        return None
    along = m.length_m if liq.direction == "x" else m.width_m
    return LiquidSide(
        liq.kind,
        liq.depth_m,
        liq.width_m,
        liq.direction,
        liq.profile,
        liq.pressure_pa,
        liq.viscosity_pa_s,
        liq.closed_ratio,
        m.thickness_m,
        along,
        liq.seal_area_fraction,
    )


def dimensionless_curve(curve: MembraneCurve, design: Design) -> MembraneCurve:
    """The design's FEM curve in the units of its dimensionless problem: ΔP/E, lengths/thickness."""
    E, t = design.material.young_pa, design.membrane.thickness_m
    return curve.scaled(
        1.0 / E,
        1.0 / t,
        provenance={"solved_for": {"young_pa": E, "thickness_m": t, "state_key": fem_state_key(design)}},
    )


def curve_for_design(stored: MembraneCurve, design: Design) -> MembraneCurve | None:
    """The dimensionless ``stored`` curve mapped to the design's E and size and resampled on its
    pressure grid (0, Δ, …, dp_max, :func:`fem.curve.pressure_targets`; cubic Hermite with the
    stored path derivatives), or ``None`` if the stored curve stops below the design's dp_max
    while it reached its own dp_max (then the design needs a longer solve)."""
    E, t = design.material.young_pa, design.membrane.thickness_m
    mapped = stored.scaled(
        E,
        t,
        provenance={
            "design_fem_key": design.fem_key(),
            "young_pa": E,
            "poisson": design.material.poisson,
            "mapped_to": {"young_pa": E, "thickness_m": t},
        },
    )
    dp_max, step = design.fem.dp_max_pa, design.fem.dp_step_pa
    targets = pressure_targets(dp_max, step)
    end = mapped.dp_max_pa
    tol = 1e-9 * step
    if end < dp_max - tol and stored.stop_reason == "reached dp_max":
        return None
    if end >= dp_max - tol:  # covers the design's range: truncate at its dp_max
        stop = None if math.isclose(end, dp_max, rel_tol=0, abs_tol=tol) else "reached dp_max"
        return mapped.resampled(targets, stop_reason=stop)
    grid = targets[targets < end - tol]
    return mapped.resampled(list(grid) + [end])


def gci_key(design: Design) -> str:
    """Key of the GCI table of the design's membrane (:mod:`coupling.files.gci`): its FEM key
    at level 0, so that every level of one membrane shares one table."""
    return with_changes(design, "fem", level=0).fem_key()


def law_curve(design: Design, curve: "MembraneCurve") -> "MembraneCurve":
    """The curve the compliance law reads. With a liquid side, δmax and V are held by the
    ceiling once the membrane touches: within the penetration bound they may stall or dip by
    round-off of the contact solve, so the law takes their running maxima, made strictly
    increasing by 1e-12 of the final value per step (far below the FEM's accuracy). The curve's
    own provenance decides too: a contact curve read by a variant without a liquid side (the
    summary's attribution runs the paper preset on the design's FEM curve) is treated alike."""
    contact = str((curve.provenance or {}).get("contact", "none")) not in ("none", "")
    if design.liquid.kind == "none" and not contact:
        return curve

    def mono(a):
        a = np.maximum.accumulate(np.asarray(a, dtype=float))
        return a + np.arange(a.size) * 1e-12 * max(abs(float(a[-1])), 1e-30)

    top = None if curve.delta_max_top_m is None else mono(curve.delta_max_top_m)
    return dataclasses.replace(
        curve, delta_max_m=mono(curve.delta_max_m), swept_volume_m3=mono(curve.swept_volume_m3), delta_max_top_m=top
    )


def membrane_law_of(design: Design, curve: "MembraneCurve | None" = None) -> compliance.MembraneLaw:
    """The membrane compliance law named by ``system.membrane_law`` (a law name, or the path
    of a membrane-curve CSV read with :func:`coupling.files.membrane.read_membrane_csv`)."""
    law = design.system.membrane_law
    m, mat = design.membrane, design.material
    if law == "fem":
        if curve is None:
            raise ValueError('`system.membrane_law` = "fem" needs the FEM curve (run the membrane stage)')
        return compliance.FemCurveLaw(law_curve(design, curve))
    if law == "analytic":
        return compliance.AnalyticLaw(
            length_m=m.length_m,
            width_m=m.width_m,
            thickness_m=m.thickness_m,
            young_pa=mat.young_pa,
            poisson=design.system.plane_strain_poisson,
            modulus=design.system.plane_strain_modulus,
        )
    if law == "bulge_fit":
        return compliance.BulgeFitLaw(length_m=m.length_m, width_m=m.width_m)
    if law == "linear_fit":
        return compliance.LinearFitLaw(length_m=m.length_m, width_m=m.width_m)
    return compliance.FemCurveLaw(read_membrane_csv(law, increasing=True), name=f"curve {Path(law).name}")


# ---------------------------------------------------------------------------------------------
# valve, channel, gas


def channel_resistance_of(design: Design) -> float:
    """Ri: eq 2 (Bruus' series) for the design's channel, or the paper's printed 1.57e12."""
    if design.channel.resistance == "paper":
        return RI_PAPER_PA_S_PER_M3  # = coupling.reference.PAPER["ri"] (cfd_surrogate cannot import it)
    c = design.channel
    return channel_resistance(c.length_m, c.width_m, c.height_m, design.gas.viscosity_pa_s)


def gas_of(design: Design) -> Gas:
    """The :class:`cfd_surrogate.gas.Gas` of the design's ``[gas]`` table."""
    g = design.gas
    return Gas(
        viscosity_pa_s=g.viscosity_pa_s,
        density_ref_kg_m3=g.density_kg_m3,
        r_specific_j_kg_k=g.r_specific_j_kg_k,
        temperature_k=g.temperature_k,
        gamma=g.gamma,
    )


def valve_variant(design: Design) -> str:
    """The flow variant the valve is calibrated and tabulated in (the paper's linear flow and
    eq 3 use the incompressible convention)."""
    return "compressible" if design.valve.flow == "compressible" else "incompressible"


def valve_of(design: Design) -> ValveStage:
    """The design's valve: the calibrated surrogate (physics.md §4) or the user's table, and Ri."""
    ri = channel_resistance_of(design)
    if design.valve.map_csv:
        return ValveStage(None, read_valve_map_csv(design.valve.map_csv), ri, 0.0)
    valve = calibrate_valve(
        design.valve.calibration,
        variant=valve_variant(design),
        ri_pa_s_per_m3=ri,
        gas=gas_of(design),
        slip=design.valve.slip,
        p_atm_pa=design.gas.p_atm_pa,
    )
    return ValveStage(valve, None, ri, 0.0)


def flow_family_of(design: Design, valve: ValveStage) -> FlowFamily:
    """The flow law per valve opening (``valve.flow`` of the design) through the design's valve."""
    if valve.valve is not None:
        return FlowFamily.from_valve(
            valve.valve, design.valve.flow, ri_pa_s_per_m3=valve.ri_pa_s_per_m3, rw_eval_pa=design.valve.rw_eval_pa
        )
    return FlowFamily.from_valve_map(
        valve.valve_map, design.valve.flow, ri_pa_s_per_m3=valve.ri_pa_s_per_m3, rw_eval_pa=design.valve.rw_eval_pa
    )


# ---------------------------------------------------------------------------------------------
# system model


def gas_volume_of(design: Design) -> tuple[float, str]:
    """V_fixed of the design and what it is: the gas downstream of the valve besides the
    membrane's swept volume (``system.gas_volume``: chamber, + channel; + the dead volume)."""
    ch, cn, where = design.chamber, design.channel, design.system.gas_volume
    v = ch.dead_volume_m3
    if where != "membrane":
        v += ch.length_m * ch.width_m * ch.height_m
    if where == "chamber+channel":
        v += cn.length_m * cn.width_m * cn.height_m
    label = where + (f" + {ch.dead_volume_m3 * 1e12:g} nL dead volume" if ch.dead_volume_m3 else "")
    return v, label


def system_model_of(design: Design) -> SystemModel:
    """The :class:`coupling.system.tbc.SystemModel` of the design (what the ODE reads)."""
    s = design.system
    volume, label = gas_volume_of(design)
    return SystemModel(
        fixed_gas_volume_m3=volume,
        gas_volume_label=label,
        compliance_argument=s.compliance_argument,
        frozen_compliance=s.frozen_compliance,
        dp_eval_pa=s.dp_eval_pa,
        gas_capacitance=s.gas_capacitance,
        p_atm_pa=design.gas.p_atm_pa,
        gas=gas_of(design),
        start_pressure_pa=s.start_pressure_pa,
    )


def system_inputs(
    design: Design, curve: "MembraneCurve | None" = None, valve: ValveStage | None = None
) -> tuple[compliance.MembraneLaw, FlowFamily, SystemModel]:
    """(membrane law, flow family, system model) of the design: what the response study of
    :mod:`coupling.system.response` takes. ``valve`` reuses a valve already built (else
    :func:`valve_of`); ``curve`` is the FEM curve for ``system.membrane_law = "fem"``."""
    if valve is None:
        valve = valve_of(design)
    return membrane_law_of(design, curve), flow_family_of(design, valve), system_model_of(design)
