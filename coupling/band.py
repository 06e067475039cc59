"""The band that the PDMS modulus puts on the main job's headline numbers.

``[material] young_mpa = {low = 1.3, high = 3.0}`` or ``{mean = 1.8, sd = 0.3}`` (small-strain
E; :class:`coupling.design.MaterialSpec`). The FEM is solved once, at the nominal E (the middle
of the range, or the mean); the curves at the band's ends follow from it exactly by the modulus
scaling of :func:`fem.bulge_fit.scale_curve`, δ_E(ΔP) = δ_E0(ΔP·E0/E) and V likewise, which
holds for every law of :mod:`fem.material_laws` when all its moduli scale together at fixed ν
(and fixed Jm, α): no extra FEM solve. (A band on a *shape* coefficient, e.g. c20 alone, would
need one FEM solve per evaluated value; that is not offered.) The system model is then run on
each curve: two extra response studies. So that the softest end still covers the design's
``fem.dp_max``, the one FEM sweep runs to ``dp_max`` × E_nominal/E_low (:func:`fem_design_for_band`).

Band ends. For {low, high}: E = low and E = high. For {mean, sd}: the 2.5 % and 97.5 % quantiles
of a normal E, mean ∓ 1.96 sd. Every headline number is evaluated at the nominal E and at both
ends and its band is the min–max of the three; δmax and ΔP(target) are monotone in E by the
scaling, so for them — and for every response time that is monotone in E, which the three
values let one check — the band is the exact image of the E interval (for {mean, sd} the exact
2.5–97.5 % percentile band, since a monotone map carries quantiles to quantiles: no sampling).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Mapping

from coupling.build import system_inputs
from coupling.design import with_changes
from coupling.system.compliance import FemCurveLaw, dp_for_delta_max_pa
from coupling.system.response import run_response_study
from fem.bulge_fit import scale_curve

__all__ = ["BAND_METRICS", "Z975", "ModulusBand", "modulus_band", "fem_design_for_band", "band_curves", "envelope", "band_columns",
           "BandResult", "band_studies", "headline_band_rows"]

#: Response-time metrics that get a band in response.csv.
BAND_METRICS = ("T63", "t90", "t97", "t_target")
#: The 97.5 % quantile of the standard normal distribution.
Z975 = 1.959963984540054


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
    return ModulusBand(nominal, lo, hi, f"E = {a / 1e6:.4g} ± {b / 1e6:.4g} MPa (normal; 2.5–97.5 % band "
                                        f"{lo / 1e6:.4g}–{hi / 1e6:.4g} MPa)")


def fem_design_for_band(design):
    """The design whose FEM sweep serves the band: ``fem.dp_max`` × E_nominal/E_low, so that the
    softest end's scaled curve still covers the design's ``fem.dp_max`` (unchanged without a
    band or when the low end is the nominal E, e.g. a zero-width band)."""
    band = modulus_band(design.material)
    if band is None or band.low_pa >= band.nominal_pa:
        return design
    # a hair above, so that the scaled end is not below dp_max by rounding
    dp_max = float(f"{design.fem.dp_max_pa * band.nominal_pa / band.low_pa * (1 + 1e-9):.12g}")
    return with_changes(design, "fem", dp_max_pa=dp_max)


def band_curves(curve, band: ModulusBand) -> dict:
    """``{"low": curve at E_low, "high": curve at E_high}`` by exact scaling of the nominal ``curve``."""
    return {end: scale_curve(curve, f) for end, f in band.factors.items()}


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
    :class:`coupling.response.ResponseStudy` objects of the same cases."""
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


@dataclass
class BandResult:
    """The band evaluated: curves and response studies at the nominal E and both ends."""

    band: ModulusBand
    curves: dict       # "nominal" / "low" / "high" -> fem.curve.MembraneCurve
    studies: dict      # "nominal" / "low" / "high" -> coupling.system.response.ResponseStudy
    seconds: float
    fem_solves: int = 0  # always 0: exact scaling
    paths: dict = field(default_factory=dict)


def band_studies(design, curve, valve, nominal_study, band: ModulusBand, *,
                 progress: Callable[..., None] | None = None) -> BandResult:
    """Run the design's response study on the scaled curves of both band ends (no FEM solve)."""
    t0 = time.perf_counter()
    op = design.operation
    directions = tuple(sorted({c.direction for c in nominal_study.cases}, key=("inflate", "deflate").index))
    curves = {"nominal": curve, **band_curves(curve, band)}
    studies = {"nominal": nominal_study}
    for end in ("low", "high"):
        law, family, model = system_inputs(design, curves[end], valve)
        studies[end] = run_response_study(law, family, model, nominal_study.openings, nominal_study.supplies_pa,
                                          directions=directions, target_deflection_m=op.target_deflection_m,
                                          release_deflection_m=op.release_deflection_m, progress=progress)
    return BandResult(band, curves, studies, time.perf_counter() - t0)


def _fmt(v, unit: str, scale: float, digits: str = ".4g") -> str:
    return "not reached" if v is None else f"{v * scale:{digits}} {unit}"


def headline_band_rows(result: BandResult, design) -> list[tuple[str, str, str, str, str]]:
    """Rows (quantity, nominal E, E_low, E_high, band) of the headline numbers."""
    b = result.band
    laws = {k: FemCurveLaw(c) for k, c in result.curves.items()}
    keys = ("nominal", "low", "high")
    rows = []

    def row(name, vals, unit, scale):
        lo, hi = envelope(vals)
        band_txt = "open (not reached at some E)" if lo is None else f"{lo * scale:.4g}–{hi * scale:.4g} {unit}"
        if lo is not None and vals[0] != sorted(vals)[1]:  # monotone in E ⇔ the nominal is the middle value
            band_txt += " (not monotone in E over the three values)"
        rows.append((name, *(_fmt(v, unit, scale) for v in vals), band_txt))

    for p in design.operation.supplies_pa:
        # (1e-9: the scaled end of a curve extended by fem_design_for_band lands on dp_max up to rounding)
        vals = [float(laws[k].delta_max_m(min(p, laws[k].dp_max_pa))) if p <= laws[k].dp_max_pa * (1 + 1e-9)
                else None for k in keys]
        row(f"δmax at the supply P1 = {p / 1e3:g} kPa", vals, "µm", 1e6)
    target = design.operation.target_deflection_m
    row(f"ΔP for δmax = {target * 1e6:g} µm", [dp_for_delta_max_pa(laws[k], target) for k in keys], "kPa", 1e-3)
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
    return rows
