"""Hydraulic resistance of a straight rectangular microchannel (Liu, Li & Bao 2015, eq 2).

For fully developed laminar (Poiseuille) flow in a rectangle of sides h ≤ w and length L,
the Fourier-series solution gives (Bruus 2008, *Theoretical Microfluidics*, ch. 3)

    R = 12 μ L / (w h³) · [ 1 − (192 h / (π⁵ w)) Σ_{n = 1,3,5,…} tanh(n π w / (2 h)) / n⁵ ]⁻¹

in Pa·s/m³ (pressure drop per volumetric flow). The series is exact for any aspect ratio as
long as the *smaller* side plays h; this module orders the sides itself. For a square duct
the bracket is 0.421731 and R = 28.454 μ L / h⁴ (White, *Viscous Fluid Flow*, the square-duct
Poiseuille number f·Re = 56.91); for w ≫ h, R → 12 μ L /(w h³) (1 − 0.630 h/w)⁻¹.

For the paper's channel (100 × 100 × 3000 µm, N2 with μ = 17.544 µPa·s) eq 2 gives
1.4976e10 Pa·s/m³. The paper prints 1.57e12, about 105 × larger (physics.md §2); that value
is kept only as the paper-compatibility constant :data:`RI_PAPER_PA_S_PER_M3`.
"""

from __future__ import annotations

import math

from pneumact_common.checks import check_positive as _check_positive

#: The channel resistance printed by Liu, Li & Bao 2015 [Pa·s/m³]. Eq 2 with the paper's own
#: dimensions gives 1.4976e10 (physics.md §2): use this only to reproduce the paper.
RI_PAPER_PA_S_PER_M3 = 1.57e12

#: Number of odd terms summed at most when ``terms`` is None (the tail is then < 1e-20).
_MAX_TERMS = 10_000


def series_bracket(aspect_h_over_w: float, *, terms: int | None = None, tol: float = 1e-15) -> float:
    """The bracket 1 − (192 h/(π⁵ w)) Σ_odd tanh(nπw/(2h))/n⁵ of eq 2, for h/w in (0, 1].

    Parameters
    ----------
    aspect_h_over_w
        Ratio of the smaller to the larger side, 0 < h/w ≤ 1.
    terms
        Number of odd terms (n = 1, 3, …, 2·terms − 1) to sum; ``None`` sums until the next
        term is below ``tol`` relative to the sum.
    tol
        Relative size of the first omitted term when ``terms`` is None (> 0).

    Returns
    -------
    float
        The bracket (0.421731 for a square, → 1 − 0.630 h/w for h ≪ w).
    """
    r = float(aspect_h_over_w)
    if not (math.isfinite(r) and 0.0 < r <= 1.0):
        raise ValueError(f"`aspect_h_over_w` = {r} is outside the allowed range 0 < h/w ≤ 1")
    if terms is not None:
        if int(terms) != terms or terms < 1:
            raise ValueError(f"`terms` = {terms} is outside the allowed range: an integer ≥ 1")
        n_terms = int(terms)
    else:
        if not (math.isfinite(tol) and tol > 0.0):
            raise ValueError(f"`tol` = {tol} is outside the allowed range: a finite number > 0")
        n_terms = _MAX_TERMS
    total = 0.0
    for k in range(n_terms):
        n = 2 * k + 1
        term = math.tanh(n * math.pi / (2.0 * r)) / n**5
        total += term
        if terms is None and term < tol * total:
            break
    return 1.0 - 192.0 * r / math.pi**5 * total


def channel_resistance(
    length_m: float,
    width_m: float,
    height_m: float,
    viscosity_pa_s: float,
    *,
    terms: int | None = None,
    tol: float = 1e-15,
) -> float:
    """Laminar resistance of a rectangular channel, eq 2 with the full series [Pa·s/m³].

    Parameters
    ----------
    length_m, width_m, height_m
        Channel length L and the two cross-section sides [m], all > 0. The smaller side is
        used as h, so ``width_m`` and ``height_m`` may be given in either order.
    viscosity_pa_s
        Dynamic viscosity μ [Pa·s], > 0.
    terms, tol
        Series truncation, see :func:`series_bracket` (default: summed to convergence).

    Returns
    -------
    float
        R = Δp/Q for incompressible fully developed flow [Pa·s/m³].

    Raises
    ------
    ValueError
        A size or the viscosity is not a finite positive number (the message names it).

    Notes
    -----
    Liu, Li & Bao 2015, eq 2; Bruus 2008, ch. 3. For the paper's 100 × 100 × 3000 µm N2
    channel this gives 1.4976e10 Pa·s/m³ (the paper prints 1.57e12, see
    :data:`RI_PAPER_PA_S_PER_M3`).
    """
    length = _check_positive("length_m", length_m)
    width = _check_positive("width_m", width_m)
    height = _check_positive("height_m", height_m)
    mu = _check_positive("viscosity_pa_s", viscosity_pa_s)
    h, w = min(width, height), max(width, height)
    bracket = series_bracket(h / w, terms=terms, tol=tol)
    return 12.0 * mu * length / (w * h**3) / bracket
