"""The ``## Material`` section of summary.md: the law and its small-strain moduli, the inverse
fit of the FEM to the paper's bulge-test fit (eq 12, :mod:`coupling.paper.eq12_fit`), and the
material band of the headline numbers (:mod:`coupling.band`)."""

from __future__ import annotations

from coupling.band import BandResult, headline_band_rows, modulus_band
from coupling.design import LAW_KEYS, Design
from coupling.paper.eq12_fit import eq12_finding

__all__ = ["material_section"]


def _law_line(design: Design) -> str:
    m = design.material
    if m.law == "neo_hookean":
        coeffs = f"E = {m.young_pa / 1e6:.4g} MPa"
    else:
        d = design.to_dict()["material"]
        coeffs = ", ".join(f"{k} = {d[k]}" for k in LAW_KEYS[m.law])
    return (f"Law: **{m.law}** ({coeffs}, ν = {m.poisson:g}); small-strain shear modulus μ = "
            f"{m.shear_modulus_pa / 1e6:.4g} MPa, E = 2μ(1 + ν) = {m.young_pa / 1e6:.4g} MPa (what makes designs "
            f"with different laws comparable).")


def material_section(design: Design, curve, band: BandResult | None) -> list[str]:
    """Markdown lines of the section (without a trailing blank line)."""
    lines = ["## Material", "", _law_line(design)]
    if curve is not None:
        lines += ["", eq12_finding(curve, design.material.young_pa, thickness_m=design.membrane.thickness_m,
                                  law=design.material.law)]
    wanted = modulus_band(design.material)
    if band is not None:
        b = band.band
        lines += ["", f"**Material band**, {b.description} (nominal {b.nominal_pa / 1e6:.4g} MPa): the FEM curve "
                      f"at the nominal E (one solve, or the dimensionless cache), the ends by the exact modulus scaling δ_E(ΔP) = δ_E0(ΔP·E0/E) "
                      f"({band.fem_solves} extra FEM solves; the one sweep ran to "
                      f"{band.curves['nominal'].dp_max_pa / 1e3:.4g} kPa so that the softest end covers "
                      f"`fem.dp_max_kpa`), then one response study per end "
                      f"({band.seconds:.1f} s). The band is the min–max over the three moduli (exact for these "
                      f"monotone quantities). response.csv has the band columns, membrane_band.png and "
                      f"response_band.png show it.", "",
                  f"| quantity | E = {b.nominal_pa / 1e6:.4g} MPa (nominal) | E = {b.low_pa / 1e6:.4g} MPa | "
                  f"E = {b.high_pa / 1e6:.4g} MPa | band |",
                  "|---|---|---|---|---|"]
        lines += ["| " + " | ".join(r) + " |" for r in headline_band_rows(band, design)]
    elif wanted is not None:
        lines += ["", f"A material band ({wanted.description}) needs the FEM membrane curve "
                      f"(`system.membrane_law = \"fem\"`); this run has none, so no band is reported."]
    return lines
