"""Which modulus makes our FEM reproduce the paper's bulge-test fit (eq 12)?

Eq 12 (ref. 13 of Liu, Li & Bao 2015; physics.md) is δmax(ΔP) of a bulge test, which the paper
compares with its FEM on 0–110 kPa. Here the design's FEM curve (at its modulus E₀) is fitted to
eq 12 sampled every kPa on 0–110 kPa (and, for comparison, on 0–80 kPa) through the exact
modulus scaling of :func:`fem.bulge_fit.fit_modulus`: the E whose curve is δ_E0(ΔP·E₀/E). No
extra FEM solve. The limit point of a pressure-controlled membrane scales with E while its
deflection does not, so eq 12 cannot be followed beyond the FEM's δ at its last point by any E;
that bound is reported (``at_bound``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupling.system.closed_forms import PAPER_YOUNG_PA
from coupling.system.compliance import bulge_fit_delta_max_m
from fem.bulge_fit import ModulusFit, fit_modulus

__all__ = ["EQ12_FIT_RANGE_PA", "SYLGARD_184_YOUNG_PA", "Eq12Fit", "fit_eq12", "eq12_finding"]

#: The range on which the paper compares its FEM with eq 12.
EQ12_FIT_RANGE_PA = 110e3
#: Young's modulus of Sylgard 184 over its cure temperatures (Johnston et al. 2014, J. Micromech.
#: Microeng. 24 035017): about 1.3–3 MPa.
SYLGARD_184_YOUNG_PA = (1.3e6, 3.0e6)


@dataclass(frozen=True)
class Eq12Fit:
    """E that best reproduces eq 12 on 0–``range_pa`` (Pa), with the fit's residuals (m)."""

    range_pa: float
    young_pa: float
    young_se_pa: float
    fit: ModulusFit
    young_ref_pa: float


def fit_eq12(curve, young_pa: float, range_pa: float = EQ12_FIT_RANGE_PA, step_pa: float = 1e3) -> Eq12Fit:
    """Fit the modulus of ``curve`` (computed at ``young_pa``) to eq 12 on 0–``range_pa``."""
    dp = np.arange(0.0, range_pa + 0.5 * step_pa, step_pa)
    fit = fit_modulus(curve, dp, bulge_fit_delta_max_m(dp))
    return Eq12Fit(range_pa, fit.scale * young_pa, fit.scale_se * young_pa, fit, young_pa)


def eq12_finding(curve, young_pa: float, *, thickness_m: float, law: str = "neo_hookean") -> str:
    """One paragraph for summary.md: the eq-12 inverse fit and what it says about E = 0.75 MPa."""
    full, low = fit_eq12(curve, young_pa), fit_eq12(curve, young_pa, 80e3)
    name = "E" if law == "neo_hookean" else f"the small-strain E of the {law} law (all its moduli scaled)"
    d_end = float(curve.delta_max_m[-1])
    d110 = float(bulge_fit_delta_max_m(EQ12_FIT_RANGE_PA))
    limit = curve.limit_pressure_pa is not None

    def fit_text(f: Eq12Fit) -> str:
        se = "" if f.fit.at_bound else f" ± {f.young_se_pa / 1e6:.2g} (formal standard error)"
        return (
            f"E = {f.young_pa / 1e6:.3g}{se} MPa, RMS residual "
            f"{f.fit.rms_residual_m * 1e6:.3g} µm (max {f.fit.max_abs_residual_m * 1e6:.3g} µm)"
        )

    text = (
        f"**Inverse fit of our FEM to the bulge-test fit (eq 12)**, by the exact modulus scaling of "
        f"{name} (no extra FEM solve): on 0–110 kPa {fit_text(full)}"
    )
    if full.fit.at_bound and limit:
        text += (
            f", pinned at the bound where the membrane's limit point reaches 110 kPa: our curve ends at its "
            f"limit point with δmax = {d_end * 1e6:.4g} µm, a deflection no modulus changes"
        )
        if d_end < d110:
            text += (
                f", while eq 12 reaches {d110 * 1e6:.4g} µm at 110 kPa: no modulus of this law makes the "
                f"membrane follow eq 12 to 110 kPa"
            )
    elif full.fit.at_bound:
        need = EQ12_FIT_RANGE_PA * young_pa / low.young_pa if not low.fit.at_bound else float("nan")
        text += (
            f", pinned at the end of the FEM sweep ({curve.dp_max_pa / 1e3:.4g} kPa at E = "
            f"{young_pa / 1e6:.4g} MPa, {curve.stop_reason}): softer moduli need the curve to higher pressures"
            + (f" (≈ {need / 1e3:.0f} kPa; raise `fem.dp_max_kpa`)" if need == need else " (raise `fem.dp_max_kpa`)")
        )
    text += f". On 0–80 kPa: {fit_text(low)}"
    if low.fit.at_bound:
        text += (
            " at the same bound, so the fit does not locate E; a design whose curve reaches its limit "
            "point (the default, E = 0.75 MPa) gives the full answer."
        )
        return text
    e = low.young_pa
    lo, hi = SYLGARD_184_YOUNG_PA
    inside = lo <= e <= hi
    text += (
        f": {e / PAPER_YOUNG_PA:.2g}× the paper's E = {PAPER_YOUNG_PA / 1e6:g} MPa, and "
        + ("inside" if inside else f"{lo / e:.2g}–{hi / e:.2g}× " + ("below" if e < lo else "above"))
        + f" Sylgard 184's {lo / 1e6:g}–{hi / 1e6:g} MPa (Johnston et al. 2014)."
    )
    if abs(e / PAPER_YOUNG_PA - 1.0) > 0.1:
        text += (
            f" Eq 12 is therefore not the bulge curve of this {thickness_m * 1e6:.4g} µm membrane at "
            f"E = {PAPER_YOUNG_PA / 1e6:g} MPa"
            + ("" if inside else ", nor at any usual PDMS modulus")
            + "; it presumably belongs to ref. 13's own membrane, and agreeing or disagreeing with it does not "
            "test the paper's E."
        )
    return text
