r"""Least-squares fit of a hyperelastic law to homogeneous stress–stretch data (incompressible).

Data are nominal (first Piola–Kirchhoff) stresses P against the stretch λ in the loaded
direction for three homogeneous tests of an incompressible solid (Treloar 1944; Holzapfel 2000,
§6.5; Ogden 1972):

============= ==================== =============================================================
mode           stretches            nominal stress
============= ==================== =============================================================
uniaxial       λ, λ^(-½), λ^(-½)     P = 2 (λ − λ⁻²) (ψ₁ + ψ₂/λ);  Ogden Σ 2μ_p/α_p (λ^(α_p−1) − λ^(−α_p/2−1))
equibiaxial    λ, λ, λ⁻²            P = 2 (λ − λ⁻⁵) (ψ₁ + λ² ψ₂); Ogden Σ 2μ_p/α_p (λ^(α_p−1) − λ^(−2α_p−1))
pure_shear     λ, 1, λ⁻¹            P = 2 (λ − λ⁻³) (ψ₁ + ψ₂);    Ogden Σ 2μ_p/α_p (λ^(α_p−1) − λ^(−α_p−1))
============= ==================== =============================================================

with ψ_n = ∂ψ/∂I_n of the laws of :mod:`fem.material_laws` (here Ī_n = I_n, J = 1). The fit is
:func:`scipy.optimize.least_squares` on the absolute stress residual; standard errors are the
square roots of the diagonal of s² (JᵀJ)⁻¹, s² = SSR/(n − k) (the linearised covariance of
nonlinear least squares, e.g. Seber & Wild 1989, §2.1). All quantities SI (Pa).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MODES", "FIT_LAWS", "nominal_stress_pa", "MaterialFit", "fit_material", "parameter_names"]

MODES = ("uniaxial", "equibiaxial", "pure_shear")
FIT_LAWS = ("neo_hookean", "mooney_rivlin", "yeoh", "gent", "ogden")


def _invariants(mode: str, lam: np.ndarray):
    if mode == "uniaxial":
        return lam**2 + 2.0 / lam, 2.0 * lam + lam**-2, 2.0 * (lam - lam**-2), 1.0 / lam
    if mode == "equibiaxial":
        return 2.0 * lam**2 + lam**-4, lam**4 + 2.0 * lam**-2, 2.0 * (lam - lam**-5), lam**2
    if mode == "pure_shear":
        i = lam**2 + 1.0 + lam**-2
        return i, i, 2.0 * (lam - lam**-3), np.ones_like(lam)
    raise ValueError(f"`mode` = {mode!r} is not one of {MODES}")


def parameter_names(law: str, terms: int = 2) -> tuple[str, ...]:
    """Names of the fitted parameters, in Pa unless dimensionless (``jm``, ``alpha_p``)."""
    if law == "neo_hookean":
        return ("mu_pa",)
    if law == "mooney_rivlin":
        return ("c10_pa", "c01_pa")
    if law == "yeoh":
        return ("c10_pa", "c20_pa", "c30_pa")
    if law == "gent":
        return ("mu_pa", "jm")
    if law == "ogden":
        return tuple(f"mu{p + 1}_pa" for p in range(terms)) + tuple(f"alpha{p + 1}" for p in range(terms))
    raise ValueError(f"`law` = {law!r} is not one of {FIT_LAWS}")


def nominal_stress_pa(law: str, params, mode: str, stretch) -> np.ndarray:
    """Incompressible nominal stress in Pa of ``law`` with parameters ``params`` (order of
    :func:`parameter_names`) in the homogeneous test ``mode`` at stretches ``stretch``."""
    lam = np.asarray(stretch, dtype=float)
    p = [float(v) for v in params]
    if law == "ogden":
        n = len(p) // 2
        m = {"uniaxial": 0.5, "equibiaxial": 2.0, "pure_shear": 1.0}.get(mode)
        if m is None:
            raise ValueError(f"`mode` = {mode!r} is not one of {MODES}")
        return sum(2.0 * mu / a * (lam ** (a - 1.0) - lam ** (-m * a - 1.0)) for mu, a in zip(p[:n], p[n:]))
    I1, I2, pre, w2 = _invariants(mode, lam)
    if law == "neo_hookean":
        psi1, psi2 = 0.5 * p[0], 0.0
    elif law == "mooney_rivlin":
        psi1, psi2 = p[0], p[1]
    elif law == "yeoh":
        x = I1 - 3.0
        psi1, psi2 = p[0] + 2.0 * p[1] * x + 3.0 * p[2] * x**2, 0.0
    elif law == "gent":
        with np.errstate(divide="ignore", invalid="ignore"):
            r = 1.0 - (I1 - 3.0) / p[1]
            psi1, psi2 = np.where(r > 0, 0.5 * p[0] / r, np.inf), 0.0
    else:
        raise ValueError(f"`law` = {law!r} is not one of {FIT_LAWS}")
    return pre * (psi1 + psi2 * w2)


@dataclass(frozen=True)
class MaterialFit:
    """Result of :func:`fit_material` (SI)."""

    law: str
    names: tuple[str, ...]
    values: np.ndarray  # fitted parameters (Pa or dimensionless)
    standard_errors: np.ndarray  # same units
    rms_residual_pa: float  # sqrt(SSR / n)
    residual_sd_pa: float  # s = sqrt(SSR / (n − k))
    n_points: int

    @property
    def params(self) -> dict[str, float]:
        return dict(zip(self.names, (float(v) for v in self.values)))

    @property
    def small_strain_shear_modulus_pa(self) -> float:
        """μ of the fitted law (2c10, 2(c10 + c01), μ or Σ μ_p)."""
        p = self.params
        if self.law in ("neo_hookean", "gent"):
            return p["mu_pa"]
        if self.law == "mooney_rivlin":
            return 2.0 * (p["c10_pa"] + p["c01_pa"])
        if self.law == "yeoh":
            return 2.0 * p["c10_pa"]
        return float(sum(v for k, v in p.items() if k.startswith("mu")))

    def material_coefficients(self) -> dict:
        """Keyword arguments of :func:`fem.material_laws.make_material` for the fitted law."""
        p = self.params
        if self.law == "ogden":
            n = len(self.names) // 2
            return {
                "mu_terms_pa": tuple(float(v) for v in self.values[:n]),
                "alpha": tuple(float(v) for v in self.values[n:]),
            }
        return p

    def predict_pa(self, mode: str, stretch) -> np.ndarray:
        return nominal_stress_pa(self.law, self.values, mode, stretch)


def _check_data(modes, stretch, stress_pa):
    modes = np.asarray(modes, dtype=str)
    lam = np.asarray(stretch, dtype=float)
    P = np.asarray(stress_pa, dtype=float)
    if not (modes.shape == lam.shape == P.shape and lam.ndim == 1):
        raise ValueError(
            f"`mode`, `stretch` and `stress` must be 1-D of one length, got {modes.shape}, {lam.shape}, {P.shape}"
        )
    bad = [m for m in np.unique(modes) if m not in MODES]
    if bad:
        raise ValueError(f"`mode` = {str(bad[0])!r} is not one of {MODES}")
    if not np.all(np.isfinite(lam) & (lam > 0)):
        raise ValueError("`stretch` must be finite and > 0 (0 < λ < ∞)")
    if not np.all(np.isfinite(P)):
        raise ValueError("`stress` must be finite")
    return modes, lam, P


def _initial_guess(law: str, terms: int, mu0: float) -> np.ndarray:
    if law == "neo_hookean":
        return np.array([mu0])
    if law == "mooney_rivlin":
        return np.array([0.4 * mu0, 0.1 * mu0])
    if law == "yeoh":
        return np.array([0.5 * mu0, 0.0, 0.0])
    if law == "gent":
        return np.array([mu0, 20.0])
    alphas = [2.0, 5.0, -2.0, 8.0, -4.0][:terms] if terms <= 5 else list(np.linspace(-4, 8, terms))
    mus = [mu0 / terms * (1 if a > 0 else -1) for a in alphas]
    return np.array(mus + alphas, dtype=float)


def fit_material(law: str, modes, stretch, stress_pa, *, terms: int = 2) -> MaterialFit:
    """Fit ``law`` (one of :data:`FIT_LAWS`; ``terms`` Ogden terms) to nominal stress data (Pa).

    Raises
    ------
    ValueError
        For an unknown law or mode, inconsistent arrays, fewer points than parameters, or an
        Ogden result that violates μ_p α_p > 0.
    """
    from scipy.optimize import least_squares

    if law not in FIT_LAWS:
        raise ValueError(f"`law` = {law!r} is not one of {FIT_LAWS}")
    if law == "ogden" and not (isinstance(terms, int) and 1 <= terms <= 6):
        raise ValueError(f"`terms` = {terms} is outside the allowed range 1 ≤ terms ≤ 6")
    modes, lam, P = _check_data(modes, stretch, stress_pa)
    names = parameter_names(law, terms)
    k = len(names)
    if lam.size <= k:
        raise ValueError(f"{lam.size} data points cannot fit {k} parameters of law {law!r}: need > {k}")
    groups = [(m, modes == m) for m in MODES if np.any(modes == m)]
    # small-strain μ for the start and the parameter scale: P ≈ μ (λ − λ⁻²) near λ = 1 (uniaxial)
    shape = np.concatenate([nominal_stress_pa("neo_hookean", [1.0], m, lam[sel]) for m, sel in groups])
    data = np.concatenate([P[sel] for _, sel in groups])
    mu0 = float(np.dot(shape, data) / np.dot(shape, shape))
    if not mu0 > 0:
        raise ValueError("the data do not describe a solid with a positive shear modulus (neo-Hookean μ ≤ 0)")
    scale = np.array([1.0 if n in ("jm",) or n.startswith("alpha") else mu0 for n in names])

    def residual(z):
        x = z * scale
        return np.concatenate([nominal_stress_pa(law, x, m, lam[sel]) for m, sel in groups]) - data

    lower = np.full(k, -np.inf)
    if law == "gent":
        lower = np.array([0.0, 1e-6])
    elif law in ("neo_hookean",):
        lower = np.array([0.0])
    sol = least_squares(
        residual,
        _initial_guess(law, terms, mu0) / scale,
        bounds=(lower, np.inf),
        x_scale="jac",
        method="trf",
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        max_nfev=20000,
    )
    x = sol.x * scale
    if law == "ogden":
        for p in range(terms):
            if not x[p] * x[terms + p] > 0:
                raise ValueError(
                    f"the Ogden fit gives term {p + 1} with μ·α = {x[p] * x[terms + p]:.3g} ≤ 0 "
                    "(unstable); try fewer terms"
                )
    r = sol.fun
    ssr = float(r @ r)
    n = r.size
    s2 = ssr / (n - k)
    Jz = sol.jac
    try:
        cov_z = s2 * np.linalg.inv(Jz.T @ Jz)
        se = np.sqrt(np.diag(cov_z)) * scale
    except np.linalg.LinAlgError:
        se = np.full(k, np.nan)
    return MaterialFit(law, names, x, se, float(np.sqrt(ssr / n)), float(np.sqrt(s2)), n)
