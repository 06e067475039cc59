"""The band that the PDMS modulus puts on the main job's headline numbers.

``[material] young_mpa = {low = 1.3, high = 3.0}`` or ``{mean = 1.8, sd = 0.3}`` (small-strain
E; :class:`coupling.design.MaterialSpec`). The FEM is solved once, at the nominal E (the middle
of the range, or the mean); the curves at the band's ends follow from it exactly by the modulus
scaling of :func:`fem.bulge_fit.scale_curve`, δ_E(ΔP) = δ_E0(ΔP·E0/E) and V likewise, which
holds for every law of :mod:`fem.material_laws` when all its moduli scale together at fixed ν
(and fixed Jm, α): no extra FEM solve. (A band on a *shape* coefficient, e.g. c20 alone, would
need one FEM solve per evaluated value; that is not offered.) The system model is then run on
each curve: two extra response studies.

Band ends. For {low, high}: E = low and E = high. For {mean, sd}: the 2.5 % and 97.5 % quantiles
of a normal E, mean ∓ 1.96 sd. Every headline number is evaluated at the nominal E and at both
ends and its band is the min–max of the three; δmax and ΔP(target) are monotone in E by the
scaling, so for them — and for every response time that is monotone in E, which the three
values let one check — the band is the exact image of the E interval (for {mean, sd} the exact
2.5–97.5 % percentile band, since a monotone map carries quantiles to quantiles: no sampling).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from fem.bulge_fit import scale_curve

__all__ = ["BAND_METRICS", "Z975", "ModulusBand", "modulus_band", "band_curves", "envelope", "band_columns"]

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
