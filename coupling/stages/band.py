"""The band that the PDMS modulus puts on the main job's headline numbers.

``[material] young_mpa = {low = 1.3, high = 3.0}`` or ``{mean = 1.8, sd = 0.3}`` (small-strain
E; :class:`coupling.design.MaterialSpec`). The FEM is solved once, at the nominal E, up to
``fem.dp_max`` × E_nominal/E_low (:func:`fem_design_for_band`); the curves at the band's ends follow
from it by the modulus scaling of :func:`fem.bulge_fit.scale_curve` where that is exact
(:func:`scaling_is_exact`), else by one FEM sweep per end (:func:`band_studies`), and the system
model is run on each curve. The ends are E = low and E = high, or mean ∓ 1.96 sd (the 2.5 % and
97.5 % quantiles of a normal E); the band of every headline number is the min–max of its values at
the nominal E and both ends. Why the scaling is exact, when a liquid side breaks it, and what a
band costs per law: docs/commands.md ("The material band").
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping

from coupling.build import law_curve, system_inputs
from coupling.design import with_changes
from coupling.system.closing import DEFINITIONS
from coupling.system.compliance import FemCurveLaw, dp_for_delta_max_pa
from coupling.system.response import run_response_study
from fem.bulge_fit import scale_curve
from fem.curve import pressure_targets

__all__ = [
    "BAND_METRICS",
    "Z975",
    "CONTACT_PENALTY_FLOOR_PA",
    "ModulusBand",
    "modulus_band",
    "fem_design_for_band",
    "scaling_is_exact",
    "scale_band_curve",
    "end_design",
    "band_curves",
    "envelope",
    "band_columns",
    "valve_time_band_columns",
    "BandResult",
    "band_studies",
    "headline_band_rows",
    "band_cost_text",
]

#: Response-time metrics that get a band in response.csv.
BAND_METRICS = ("T63", "t90", "t97", "t_target")
#: The 97.5 % quantile of the standard normal distribution.
Z975 = 1.959963984540054
#: The absolute floor of the contact penalty ε = max(|ΔP|, P_l, floor)/(ζ h) of
#: :meth:`fem.contact.ContactSystem.penalty`.
CONTACT_PENALTY_FLOOR_PA = 1e3


@dataclass(frozen=True)
class ModulusBand:
    """Small-strain E at the nominal point and at the band's ends (Pa), and how it was given."""

    nominal_pa: float
    low_pa: float
    high_pa: float
    description: str

    @property
    def factors(self) -> dict[str, float]:
        """Modulus scale of each end relative to the nominal E (the FEM's)."""
        return {"low": self.low_pa / self.nominal_pa, "high": self.high_pa / self.nominal_pa}


def modulus_band(material) -> ModulusBand | None:
    """The band of a :class:`coupling.design.MaterialSpec`, or ``None`` without one."""
    band = material.young_band
    if band is None:
        return None
    form, a, b = band
    nominal = float(material.young_pa)
    if form == "low_high":
        return ModulusBand(nominal, a, b, f"E = {a / 1e6:.4g}–{b / 1e6:.4g} MPa")
    lo, hi = a - Z975 * b, a + Z975 * b
    return ModulusBand(
        nominal,
        lo,
        hi,
        f"E = {a / 1e6:.4g} ± {b / 1e6:.4g} MPa (normal; 2.5–97.5 % band {lo / 1e6:.4g}–{hi / 1e6:.4g} MPa)",
    )


def fem_design_for_band(design):
    """The design whose FEM sweep serves the band: ``fem.dp_max`` × E_nominal/E_low, so that the
    softest end's scaled curve still covers the design's ``fem.dp_max`` (unchanged without a
    band, when the low end is the nominal E, e.g. a zero-width band, or with a liquid pressure
    P_l > 0, whose ends are solved on their own: :func:`scaling_is_exact`)."""
    band = modulus_band(design.material)
    if band is None or band.low_pa >= band.nominal_pa:
        return design
    if design.liquid.kind != "none" and design.liquid.pressure_pa > 0:
        return design
    # the design's own load grid 0, Δ, …, dp_max continued by whole steps Δ, so that the extended
    # sweep passes through the design's loads (a contact sweep is then the same computation up to
    # dp_max: the same closing pressures as without a band), to the first grid load at or above
    # dp_max·E_nom/E_low (a hair above: the scaled end is not below dp_max by rounding)
    dp_max, step = design.fem.dp_max_pa, design.fem.dp_step_pa
    n = len(pressure_targets(dp_max, step)) - 1
    delta = dp_max / n
    m = math.ceil(n * band.nominal_pa / band.low_pa * (1 + 1e-9) - 1e-6)
    return with_changes(design, "fem", dp_max_pa=float(f"{m * delta:.12g}"), dp_step_pa=float(f"{delta:.12g}"))


_NO_TOUCH_RECORD = object()


def scaling_is_exact(design, curve, band: ModulusBand) -> tuple[bool, str]:
    """Whether the band's ends follow from the nominal ``curve`` by the exact modulus scaling
    (docs/commands.md, "The material band"), and why (one sentence)."""
    if design.liquid.kind == "none":
        return True, "a free membrane: ΔP/E at fixed shape (every modulus scaled together)"
    pl = float(design.liquid.pressure_pa)
    if pl > 0:
        return False, (
            f"the liquid pressure P_l = {pl / 1e3:.4g} kPa does not scale with E (P_l/E changes "
            "along the band), so the contact curve does not scale"
        )
    touch = curve.provenance.get("touch_pa", _NO_TOUCH_RECORD)
    if touch is _NO_TOUCH_RECORD:
        return False, "the contact curve does not record its touch pressure, so the scaling cannot be checked"
    if touch is None:
        return True, "P_l = 0 and no contact within the sweep: the free-membrane scaling"
    lowest = float(touch) * min(1.0, *band.factors.values())
    if lowest * (1 - 1e-3) >= CONTACT_PENALTY_FLOOR_PA:
        return True, (
            f"P_l = 0 and first contact at ≥ {lowest / 1e3:.4g} kPa at every E of the band, above the "
            f"contact penalty's {CONTACT_PENALTY_FLOOR_PA / 1e3:g} kPa floor: the penalty ∝ ΔP in every "
            "contact state, so the contact curve scales exactly"
        )
    return False, (
        f"first contact at {lowest / 1e3:.4g} kPa at the softest E, below the contact penalty's "
        f"{CONTACT_PENALTY_FLOOR_PA / 1e3:g} kPa floor (ε = max(|ΔP|, P_l, 1 kPa)/(ζ h) does not scale there)"
    )


def scale_band_curve(curve, factor: float):
    """:func:`fem.bulge_fit.scale_curve` (which maps the pressure diagnostics of a contact
    curve, ``*_pa``: the largest contact pressure, × ``factor``; areas and R_liquid, geometry and
    viscosity only, stay), with its touch, seal and hydraulic pressures × ``factor`` too. Exact
    only where :func:`scaling_is_exact` says so."""
    c = scale_curve(curve, factor)
    prov = dict(c.provenance)
    for key in ("touch_pa", "crown_pa", "seal_pa", "hydraulic_pa"):
        if prov.get(key) is not None:
            prov[key] = float(prov[key]) * factor
    for key in ("crown_bracket_pa", "seal_bracket_pa", "hydraulic_bracket_pa"):
        if prov.get(key) is not None:
            prov[key] = [float(v) * factor for v in prov[key]]
    return dataclasses.replace(c, provenance=prov)


def _times(value, factor: float):
    return tuple(v * factor for v in value) if isinstance(value, (tuple, list)) else value * factor


def end_design(design, young_pa: float):
    """The design at one end of its band, without a band: neo-Hookean E = ``young_pa``; the other
    laws with every modulus coefficient (``*_pa``) × young_pa/E_nominal (small-strain E = young_pa)."""
    m = design.material
    if m.law == "neo_hookean":
        return with_changes(design, "material", young_pa=float(young_pa), young_band=None)
    f = float(young_pa) / float(m.young_pa)
    changes = {
        k: _times(getattr(m, k), f)
        for k in ("c10_pa", "c01_pa", "c20_pa", "c30_pa", "mu_pa")
        if getattr(m, k) is not None
    }
    return with_changes(design, "material", young_band=None, **changes)


def band_curves(curve, band: ModulusBand) -> dict:
    """``{"low": curve at E_low, "high": curve at E_high}`` by exact scaling of the nominal ``curve``."""
    return {end: scale_band_curve(curve, f) for end, f in band.factors.items()}


def envelope(values) -> tuple[float | None, float | None]:
    """(min, max) of the values that are defined; (None, None) if any is None (not reached at
    some E: the band is open on that side, reported empty)."""
    vals = list(values)
    if any(v is None for v in vals):
        return None, None
    return min(vals), max(vals)


def band_columns(studies: Mapping[str, object]) -> dict[str, list]:
    """Extra response.csv columns ``<metric>_band_low``/``_high`` (s), in the order of the
    nominal study's cases. ``studies`` maps ``"nominal"``, ``"low"``, ``"high"`` to
    :class:`coupling.system.response.ResponseStudy` objects of the same cases."""
    nominal = studies["nominal"]
    others = [studies[k] for k in ("low", "high")]
    cols: dict[str, list] = {f"{m}_band_{e}": [] for m in BAND_METRICS for e in ("low", "high")}
    for c in nominal.cases:
        cases = [c] + [s.case(c.opening, c.supply_pa, c.direction) for s in others]
        for m in BAND_METRICS:
            vals = [None if k.times is None else k.times.get(m) for k in cases]
            lo, hi = envelope(vals)
            cols[f"{m}_band_low"].append(lo)
            cols[f"{m}_band_high"].append(hi)
    return cols


def valve_time_band_columns(nominal_study, valve_times: Mapping[str, list]) -> dict[str, list]:
    """Extra response.csv columns ``t_close_band_low``/``_high`` (inflation rows) and
    ``t_open_band_low``/``_high`` (deflation rows), s, in the order of the nominal study's cases.
    ``valve_times`` maps ``"nominal"``, ``"low"``, ``"high"`` to the rows of
    :func:`coupling.stages.closing.valve_times` (one per opening × supply)."""
    by_key = {k: {(r["opening"], r["supply_pa"]): r for r in rows} for k, rows in valve_times.items()}
    cols: dict[str, list] = {f"{m}_band_{e}": [] for m in ("t_close", "t_open") for e in ("low", "high")}
    for c in nominal_study.cases:
        metric = "t_close" if c.direction == "inflate" else "t_open"
        rows = [by_key[k].get((c.opening, c.supply_pa)) for k in ("nominal", "low", "high")]
        lo, hi = (None, None) if any(r is None for r in rows) else envelope(r[f"{metric}_s"] for r in rows)
        other = "t_open" if metric == "t_close" else "t_close"
        cols[f"{metric}_band_low"].append(lo)
        cols[f"{metric}_band_high"].append(hi)
        cols[f"{other}_band_low"].append(None)
        cols[f"{other}_band_high"].append(None)
    return cols


@dataclass
class BandResult:
    """The band evaluated: curves and response studies at the nominal E and both ends; with a
    liquid side also the closing pressures and valve times of each (filled by the caller:
    :func:`coupling.commands.run.band_stage.band_stage`)."""

    band: ModulusBand
    curves: dict  # "nominal" / "low" / "high" -> fem.curve.MembraneCurve
    studies: dict  # "nominal" / "low" / "high" -> coupling.system.response.ResponseStudy
    seconds: float
    exact: bool = True  # the ends by exact scaling (else their own FEM solves)
    exact_reason: str = ""
    fem_solves: int = 0  # FEM sweeps the band needed beyond the nominal one (0 or 2)
    fem_cached: int = 0  # of those, how many came from the cache
    closings: dict = field(default_factory=dict)  # key -> coupling.system.closing.ClosingPressures
    valve_times: dict = field(default_factory=dict)  # key -> rows of coupling.stages.closing.valve_times
    paths: dict = field(default_factory=dict)


def band_studies(
    design,
    curve,
    valve,
    nominal_study,
    band: ModulusBand,
    *,
    progress: Callable[..., None] | None = None,
    solve_curve: Callable[..., tuple] | None = None,
) -> BandResult:
    """Run the design's response study on the curves of both band ends: by exact scaling of
    ``curve`` where :func:`scaling_is_exact` holds (no FEM solve), else
    ``solve_curve(end_design)`` → (curve, cached) for each end (its own FEM sweep)."""
    t0 = time.perf_counter()
    op = design.operation
    directions = tuple(sorted({c.direction for c in nominal_study.cases}, key=("inflate", "deflate").index))
    exact, reason = scaling_is_exact(design, curve, band)
    curves = {"nominal": curve}
    solves = cached = 0
    if exact:
        curves.update(band_curves(curve, band))
    else:
        if solve_curve is None:
            raise ValueError(f"the material band needs an FEM solve at each end ({reason}); no solver was given")
        for end in ("low", "high"):
            curves[end], hit = solve_curve(end_design(design, getattr(band, f"{end}_pa")))
            solves += 1
            cached += int(bool(hit))
    studies = {"nominal": nominal_study}
    for end in ("low", "high"):
        law, family, model = system_inputs(design, curves[end], valve)
        studies[end] = run_response_study(
            law,
            family,
            model,
            nominal_study.openings,
            nominal_study.supplies_pa,
            directions=directions,
            target_deflection_m=op.target_deflection_m,
            release_deflection_m=op.release_deflection_m,
            progress=progress,
        )
    return BandResult(
        band,
        curves,
        studies,
        time.perf_counter() - t0,
        exact=exact,
        exact_reason=reason,
        fem_solves=solves,
        fem_cached=cached,
    )


def band_cost_text(result: BandResult) -> str:
    """One sentence: what the band cost in FEM solves, and why."""
    if result.exact:
        return (
            f"The band cost 0 extra FEM solves: its ends follow from the nominal curve by exact "
            f"scaling ({result.exact_reason})."
        )
    fresh = result.fem_solves - result.fem_cached
    return (
        f"The band cost {result.fem_solves} extra FEM solves ({fresh} in this run, {result.fem_cached} from the cache, "
        f"each under its end's own key): {result.exact_reason}."
    )


def _fmt(v, unit: str, scale: float, digits: str = ".4g") -> str:
    return "not reached" if v is None else f"{v * scale:{digits}} {unit}"


def headline_band_rows(result: BandResult, design) -> list[tuple[str, str, str, str, str]]:
    """Rows (quantity, nominal E, E_low, E_high, band) of the headline numbers."""
    laws = {k: FemCurveLaw(law_curve(design, c)) for k, c in result.curves.items()}  # contact: running maxima
    keys = ("nominal", "low", "high")
    rows = []

    def row(name, vals, unit, scale, missing=None):
        lo, hi = envelope(vals)
        band_txt = "open (not reached at some E)" if lo is None else f"{lo * scale:.4g}–{hi * scale:.4g} {unit}"
        if lo is not None and vals[0] != sorted(vals)[1]:  # monotone in E ⇔ the nominal is the middle value
            band_txt += " (not monotone in E over the three values)"
        cells = [_fmt(v, unit, scale) if v is not None or missing is None else missing[i] for i, v in enumerate(vals)]
        rows.append((name, *cells, band_txt))

    for p in design.operation.supplies_pa:
        # (1e-9: the scaled end of a curve extended by fem_design_for_band lands on dp_max up to rounding)
        vals = [
            float(laws[k].delta_max_m(min(p, laws[k].dp_max_pa))) if p <= laws[k].dp_max_pa * (1 + 1e-9) else None
            for k in keys
        ]
        row(f"δmax at the supply P1 = {p / 1e3:g} kPa", vals, "µm", 1e6)
    target = design.operation.target_deflection_m
    row(
        f"ΔP for δmax = {target * 1e6:g} µm",
        [dp_for_delta_max_pa(laws[k], target) for k in keys],
        "kPa",
        1e-3,
        missing=[f"not reached up to {laws[k].dp_max_pa / 1e3:.4g} kPa (the FEM range)" for k in keys],
    )
    if all(result.curves[k].limit_pressure_pa is not None for k in keys):
        row("limit pressure (pressure control)", [result.curves[k].limit_pressure_pa for k in keys], "kPa", 1e-3)
    nominal = result.studies["nominal"]
    openings = [s for s in (0.8, 1.0) if s in nominal.openings] or list(nominal.openings)
    supplies = [p for p in (80e3,) if p in nominal.supplies_pa] or list(nominal.supplies_pa)
    for s in openings:
        for p in supplies:
            for metric in ("T63", "t97", "t_target"):
                vals = []
                for k in keys:
                    c = result.studies[k].case(s, p, "inflate")
                    vals.append(None if c.times is None else c.times.get(metric))
                row(f"{metric}, opening {s:g}, P1 = {p / 1e3:g} kPa", vals, "ms", 1e3)
    if result.closings:
        for name in DEFINITIONS:
            vals = [None if result.closings.get(k) is None else result.closings[k].value(name) for k in keys]
            if all(v is None for v in vals):
                continue  # not defined (a plane has touch only) or not reached at any E: see Valve closing
            row(f"closing pressure ({name}), ΔP = P2 − Pl", vals, "kPa", 1e-3)
    if result.valve_times:
        by_key = {k: {(r["opening"], r["supply_pa"]): r for r in result.valve_times.get(k, [])} for k in keys}
        for s in openings:
            for p in supplies:
                for metric in ("t_close", "t_open"):
                    vals = [by_key[k].get((s, p), {}).get(f"{metric}_s") for k in keys]
                    if any(v is not None for v in vals):  # else: not closed at any E (see Valve closing)
                        row(f"{metric}, opening {s:g}, P1 = {p / 1e3:g} kPa", vals, "ms", 1e3)
    return rows
