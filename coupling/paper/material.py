"""The ``## Material`` section of summary.md: the law and its small-strain moduli, the inverse
fit of the FEM to the paper's bulge-test fit (eq 12, :mod:`coupling.paper.eq12_fit`), and the
material band of the headline numbers (:mod:`coupling.stages.band`)."""

from __future__ import annotations

from coupling.design import LAW_KEYS, Design
from coupling.paper.eq12_fit import eq12_finding
from coupling.stages.band import BandResult, band_cost_text, headline_band_rows, modulus_band

__all__ = ["material_section"]


def _law_line(design: Design) -> str:
    m = design.material
    if m.law == "neo_hookean":
        coeffs = f"E = {m.young_pa / 1e6:.4g} MPa"
    else:
        d = design.to_dict()["material"]
        coeffs = ", ".join(f"{k} = {d[k]}" for k in LAW_KEYS[m.law])
    return (
        f"Law: **{m.law}** ({coeffs}, ν = {m.poisson:g}); small-strain shear modulus μ = "
        f"{m.shear_modulus_pa / 1e6:.4g} MPa, E = 2μ(1 + ν) = {m.young_pa / 1e6:.4g} MPa (what makes designs "
        f"with different laws comparable)."
    )


def _law_cost(design: Design) -> str:
    """What a band costs for the design's law (docs/commands.md, "The material band")."""
    law = design.material.law
    if law == "neo_hookean":
        return (
            "For neo-Hookean the curve depends on ΔP/E alone (dimensionless scaling): no extra FEM solve "
            "for a free membrane."
        )
    scaled = {
        "mooney_rivlin": "c10 and c01",
        "yeoh": "c10, c20 and c30",
        "gent": "μ (Jm fixed)",
        "ogden": "every μ_p (the α_p fixed)",
    }[law]
    return (
        f"For {law} the band scales all moduli together ({scaled}, κ from μ and ν): the energy is then "
        f"homogeneous in them, so the scaling is exact and the band needs no extra FEM solve for a free "
        f"membrane; a band on one coefficient alone (a change of shape of the law) would need one FEM solve "
        f"per value and is not offered."
    )


def material_section(design: Design, curve, band: BandResult | None) -> list[str]:
    """Markdown lines of the section (without a trailing blank line)."""
    lines = ["## Material", "", _law_line(design)]
    if curve is not None:
        lines += [
            "",
            eq12_finding(
                curve, design.material.young_pa, thickness_m=design.membrane.thickness_m, law=design.material.law
            ),
        ]
    wanted = modulus_band(design.material)
    if band is not None:
        b = band.band
        how = (
            "the ends by the exact modulus scaling δ_E(ΔP) = δ_E0(ΔP·E0/E)"
            if band.exact
            else "each end by its own FEM solve"
        )
        lines += [
            "",
            f"**Material band**, {b.description} (nominal {b.nominal_pa / 1e6:.4g} MPa): the FEM curve "
            f"at the nominal E (one solve, or the cache; the sweep ran to "
            f"{band.curves['nominal'].dp_max_pa / 1e3:.4g} kPa"
            + (" so that the softest end covers `fem.dp_max_kpa`" if band.exact else "")
            + f"), {how}, then one response study per end "
            f"({band.seconds:.1f} s). {band_cost_text(band)} {_law_cost(design)} The band is the min–max "
            f"over the three moduli: exact for quantities monotone in E (flagged where the three values "
            f"are not), and for {{mean, sd}} the 2.5–97.5 % percentile band. response.csv has the band "
            f"columns (`<metric>_band_low/high`"
            + (", with t_close / t_open and their bands" if band.valve_times else "")
            + "); membrane_band.png and response_band.png show it, and the shaded band is drawn in "
            "membrane_deflection.png and response_vs_supply.png.",
            "",
            f"| quantity | E = {b.nominal_pa / 1e6:.4g} MPa (nominal) | E = {b.low_pa / 1e6:.4g} MPa | "
            f"E = {b.high_pa / 1e6:.4g} MPa | band |",
            "|---|---|---|---|---|",
        ]
        lines += ["| " + " | ".join(r) + " |" for r in headline_band_rows(band, design)]
    elif wanted is not None:
        lines += [
            "",
            f"A material band ({wanted.description}) needs the FEM membrane curve "
            f'(`system.membrane_law = "fem"`); this run has none, so no band is reported.',
        ]
    return lines
