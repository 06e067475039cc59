"""The closed forms of the paper's membrane (Liu, Li & Bao 2015, eqs 4-12), all SI in and out.

Plane-strain bulge of a long membrane (eq 4; Vlassak & Nix 1992), the parabolic volume (eq 5),
the swept volume and compliance (eqs 7-9), the bulge-test fit (eq 12) and the paper's FEM fit
(Fig 5). The membrane laws of :mod:`coupling.system.compliance` are built on them.
"""

from __future__ import annotations

import numpy as np

from coupling.reference import PAPER
from pneumact_common.checks import check_positive as _positive

#: The paper's FEM fit, δmax = 1.284 µm/kPa · ΔP (Liu, Li & Bao 2015, Fig 5), in m/Pa.
LINEAR_FIT_M_PER_PA: float = PAPER["linear_fit"].value

#: Eq 12 (bulge-test fit, ref. 13 of the paper) as printed: δmax[µm] = a3 ΔP³ + a2 ΔP² + a1 ΔP + a0,
#: ΔP in kPa. Highest power first (numpy.polyval order).
BULGE_FIT_COEFFS_UM_KPA: tuple[float, float, float, float] = (0.0001, -0.0148, 2.1505, 0.5352)

#: Table 1 membrane of the paper (SI): length lm = la, width wm, thickness tm.
PAPER_MEMBRANE_LENGTH_M = 500e-6
PAPER_MEMBRANE_WIDTH_M = 200e-6
PAPER_MEMBRANE_THICKNESS_M = 40e-6
#: Table 2 PDMS: E = 0.75 MPa; the paper's E' uses ν = 0.5 (Table 2 gives 0.499).
PAPER_YOUNG_PA = 0.75e6
PAPER_POISSON = 0.5


def _nonnegative_array(name: str, values) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be finite, got {values!r}")
    if np.any(arr < 0):
        bad = arr[arr < 0].flat[0]
        raise ValueError(f"`{name}` = {bad!r} is outside the allowed range {name} ≥ 0")
    return arr


# ---------------------------------------------------------------------------------------------
# closed forms (SI)


def plane_strain_modulus_pa(young_pa: float, poisson: float, convention: str = "correct") -> float:
    """Plane-strain modulus E' of the membrane.

    Parameters
    ----------
    young_pa
        Young's modulus E in Pa (> 0).
    poisson
        Poisson ratio ν, 0 ≤ ν ≤ 0.5 (0.5 is allowed: the paper uses it).
    convention
        ``"paper"``: E' = E/(1 − ν)², as Liu, Li & Bao 2015 define it below eq 4 (3.0 MPa for
        E = 0.75 MPa, ν = 0.5: 3× too stiff). ``"correct"``: the standard plane-strain modulus
        E' = E/(1 − ν²) (0.9987 MPa at ν = 0.499).
    """
    young_pa = _positive("young_pa", young_pa)
    nu = float(poisson)
    if not (0.0 <= nu <= 0.5):
        raise ValueError(f"`poisson` = {poisson!r} is outside the allowed range 0 ≤ ν ≤ 0.5")
    if convention == "paper":
        return young_pa / (1.0 - nu) ** 2
    if convention == "correct":
        return young_pa / (1.0 - nu * nu)
    raise ValueError(f"`convention` = {convention!r}; allowed: 'paper', 'correct'")


def analytic_delta_max_m(dp_pa, width_m: float, thickness_m: float, modulus_pa: float):
    """Centre deflection of a long membrane in plane strain, eq 4:
    δmax = (wm/4) · (3 ΔP wm / (E' tm))^(1/3)  (ΔP ≥ 0, Pa; returns m).

    Equivalent to the bulge law ΔP = (4/3) E' tm δ³ / a⁴ with half-width a = wm/2
    (Vlassak & Nix 1992); no bending stiffness, no residual stress.
    """
    dp = _nonnegative_array("dp_pa", dp_pa)
    w = _positive("width_m", width_m)
    t = _positive("thickness_m", thickness_m)
    e = _positive("modulus_pa", modulus_pa)
    out = 0.25 * w * np.cbrt(3.0 * dp * w / (e * t))
    return float(out) if out.ndim == 0 else out


def parabolic_volume_m3(delta_max_m, length_m: float, width_m: float):
    """Volume under a uniform parabolic cylinder, eq 5: V = (2/3) lm wm δmax (m³)."""
    d = np.asarray(delta_max_m, dtype=float)
    out = (2.0 / 3.0) * _positive("length_m", length_m) * _positive("width_m", width_m) * d
    return float(out) if out.ndim == 0 else out


def analytic_volume_m3(dp_pa, length_m: float, width_m: float, thickness_m: float, modulus_pa: float):
    """Swept volume of the plane-strain membrane, eq 7 (eqs 4 and 5 combined):
    V = (1/6) lm wm² (3 wm ΔP / (E' tm))^(1/3)  (m³). The paper writes la for lm; equal here."""
    return parabolic_volume_m3(analytic_delta_max_m(dp_pa, width_m, thickness_m, modulus_pa), length_m, width_m)


def analytic_c0_m3_pa13(length_m: float, width_m: float, thickness_m: float, modulus_pa: float) -> float:
    """Compliance coefficient, eq 9: C0 = la wm² (3 wm / (E' tm))^(1/3) / 18 in m³·Pa^(−1/3).

    1.900e-14 for the paper's membrane with E' = 3 MPa (the paper's 0.19e-13), 2.741e-14 with
    E' = 1 MPa (physics.md §6).
    """
    l = _positive("length_m", length_m)
    w = _positive("width_m", width_m)
    t = _positive("thickness_m", thickness_m)
    e = _positive("modulus_pa", modulus_pa)
    return l * w * w * (3.0 * w / (e * t)) ** (1.0 / 3.0) / 18.0


def analytic_compliance_m3_per_pa(dp_pa, length_m: float, width_m: float, thickness_m: float, modulus_pa: float):
    """Compliance of the plane-strain membrane, eq 8: C = dV/dΔP = C0 ΔP^(−2/3) (m³/Pa).

    Singular at ΔP = 0 (returns ``inf`` there): the membrane has no bending stiffness.
    """
    dp = _nonnegative_array("dp_pa", dp_pa)
    c0 = analytic_c0_m3_pa13(length_m, width_m, thickness_m, modulus_pa)
    with np.errstate(divide="ignore"):
        out = c0 * dp ** (-2.0 / 3.0)
    return float(out) if out.ndim == 0 else out


def analytic_dp_for_delta_max_pa(delta_max_m: float, width_m: float, thickness_m: float, modulus_pa: float) -> float:
    """Inverse of eq 4: ΔP = (4/3) E' tm δ³ / (wm/2)⁴ = 64 E' tm δ³ / (3 wm⁴) (Pa).

    For δ = wm/2 this is 8 E' tm / (3 wm): 1.60 MPa for the paper's membrane with E' = 3 MPa.
    """
    d = float(_nonnegative_array("delta_max_m", delta_max_m))
    w = _positive("width_m", width_m)
    t = _positive("thickness_m", thickness_m)
    e = _positive("modulus_pa", modulus_pa)
    return 64.0 * e * t * d**3 / (3.0 * w**4)


def bulge_fit_delta_max_m(dp_pa):
    """Bulge-test fit, eq 12 as printed (ref. 13 of the paper):
    δmax[µm] = 0.0001 ΔP³ − 0.0148 ΔP² + 2.1505 ΔP + 0.5352 with ΔP in kPa; SI in and out.

    Note the 0.5352 µm offset at ΔP = 0 (a fitting artefact, kept as printed). The cubic is
    strictly increasing for all ΔP (its derivative has no real root).
    """
    dp = _nonnegative_array("dp_pa", dp_pa)
    out = np.polyval(BULGE_FIT_COEFFS_UM_KPA, dp / 1e3) * 1e-6
    return float(out) if out.ndim == 0 else out


def bulge_fit_slope_m_per_pa(dp_pa):
    """dδmax/dΔP of eq 12 in m/Pa (1.70 µm/kPa = 1.70e-9 m/Pa at 80 kPa)."""
    dp = _nonnegative_array("dp_pa", dp_pa)
    a3, a2, a1, _ = BULGE_FIT_COEFFS_UM_KPA
    x = dp / 1e3
    out = (3 * a3 * x * x + 2 * a2 * x + a1) * 1e-6 / 1e3
    return float(out) if out.ndim == 0 else out


def linear_fit_delta_max_m(dp_pa):
    """The paper's FEM fit, δmax = 1.284 µm/kPa · ΔP (m)."""
    dp = _nonnegative_array("dp_pa", dp_pa)
    out = LINEAR_FIT_M_PER_PA * dp
    return float(out) if out.ndim == 0 else out
