r"""Hyperelastic laws beyond neo-Hookean: Mooney–Rivlin, Yeoh, Gent and N-term Ogden.

Each law is a :class:`fem.material.DecoupledMaterial` (the isochoric energy of C̄ plus the
neo-Hookean volumetric U(J)), so it plugs into the mixed (u–p) form of :mod:`fem.forms` unchanged;
``mu_pa`` is the law's small-strain shear modulus. :data:`LAWS` names them,
:func:`make_material` builds one from its name and coefficients, :func:`scaled_material` scales
its moduli.

``docs/fem.md`` ("fem.material_laws") has the energies, their small-strain moduli, the spectral
tangent of Ogden's law and the references.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fem.material import DecoupledMaterial, NeoHooke, determinant, inverse_transpose, kappa_from_poisson
from pneumact_common.checks import check_nonnegative as _non_negative
from pneumact_common.checks import check_positive as _positive

__all__ = ["MooneyRivlin", "Yeoh", "Gent", "Ogden", "LAWS", "make_material", "scaled_material"]

_EYE = np.eye(3)


def _bcast(a: np.ndarray, nbatch: int) -> np.ndarray:
    return a.reshape(a.shape + (1,) * nbatch)


class _Kinematics:
    """s = J^(-2/3), H = F⁻ᵀ, C, C̄ and D = ∂C̄/∂F of a batch of F (see module docstring)."""

    def __init__(self, F: np.ndarray) -> None:
        self.F = F
        self.nb = F.ndim - 2
        J = determinant(F)
        self.s = J ** (-2.0 / 3.0)
        self.H = inverse_transpose(F)
        self.C = np.einsum("kB...,kD...->BD...", F, F)
        self.Cbar = self.s * self.C

    def D(self) -> np.ndarray:
        e = _bcast(_EYE, self.nb)
        D = (
            np.einsum("BL...,kD...->BDkL...", e, self.F)
            + np.einsum("kB...,DL...->BDkL...", self.F, e)
            - 2.0 / 3.0 * np.einsum("BD...,kL...->BDkL...", self.C, self.H)
        )
        return self.s * D

    def stress(self, T: np.ndarray) -> np.ndarray:
        FT = np.einsum("iA...,AJ...->iJ...", self.F, T)
        TC = np.einsum("AB...,AB...->...", T, self.C)
        return self.s * (2.0 * FT - 2.0 / 3.0 * TC * self.H)

    def frozen_tangent(self, T: np.ndarray) -> np.ndarray:
        """∂P_iso/∂F at fixed T (the T : ∂²C̄/∂F∂F term)."""
        H, e = self.H, _bcast(_EYE, self.nb)
        FT = np.einsum("iA...,AJ...->iJ...", self.F, T)
        TC = np.einsum("AB...,AB...->...", T, self.C)
        A = (
            2.0 * np.einsum("ik...,JL...->iJkL...", e, T)
            - 4.0 / 3.0 * (np.einsum("iJ...,kL...->iJkL...", H, FT) + np.einsum("iJ...,kL...->iJkL...", FT, H))
            + 4.0 / 9.0 * TC * np.einsum("iJ...,kL...->iJkL...", H, H)
            + 2.0 / 3.0 * TC * np.einsum("iL...,kJ...->iJkL...", H, H)
        )
        return self.s * A


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("iJ...,kL...->iJkL...", a, b)


class _InvariantLaw(DecoupledMaterial):
    """ψ_iso(Ī₁, Ī₂): subclasses give ``_psi(I1, I2)`` → (ψ, ψ₁, ψ₂, ψ₁₁, ψ₁₂, ψ₂₂)."""

    def _invariants(self, k: _Kinematics):
        I1 = np.einsum("AA...->...", k.Cbar)
        I2 = 0.5 * (I1**2 - np.einsum("AB...,AB...->...", k.Cbar, k.Cbar))
        return I1, I2

    def isochoric_energy(self, F: np.ndarray) -> np.ndarray:
        """ψ_iso(Ī₁, Ī₂) in Pa (J/m³)."""
        return self._psi(*self._invariants(_Kinematics(F)))[0]

    def _T(self, k, I1, d):
        e = _bcast(_EYE, k.nb)
        Y = I1 * e - k.Cbar  # ∂Ī₂/∂C̄
        return d[1] * e + d[2] * Y, Y

    def isochoric_stress(self, F: np.ndarray) -> np.ndarray:
        """P_iso = s (2 F T − ⅔ (T:C) F⁻ᵀ), T = ψ₁ I + ψ₂ (Ī₁ I − C̄), in Pa."""
        k = _Kinematics(F)
        I1, I2 = self._invariants(k)
        T, _ = self._T(k, I1, self._psi(I1, I2))
        return k.stress(T)

    def isochoric_tangent(self, F: np.ndarray) -> np.ndarray:
        """𝔸_iso = ∂P_iso/∂F, ``[i, J, k, L]``, in Pa (module docstring)."""
        k = _Kinematics(F)
        I1, I2 = self._invariants(k)
        d = self._psi(I1, I2)
        T, Y = self._T(k, I1, d)
        D = k.D()
        g1 = np.einsum("BBkL...->kL...", D)
        A = k.frozen_tangent(T) + d[3] * _outer(g1, g1)
        if np.any(d[2] != 0) or np.any(d[4] != 0) or np.any(d[5] != 0):
            g2 = np.einsum("BD...,BDkL...->kL...", Y, D)
            A = (
                A
                + d[4] * (_outer(g1, g2) + _outer(g2, g1))
                + d[5] * _outer(g2, g2)
                + d[2] * (_outer(g1, g1) - np.einsum("BDiJ...,BDkL...->iJkL...", D, D))
            )
        return A


@dataclass(frozen=True)
class MooneyRivlin(_InvariantLaw):
    """ψ_iso = c10 (Ī₁ − 3) + c01 (Ī₂ − 3); μ = 2 (c10 + c01). Coefficients in Pa."""

    c10_pa: float
    c01_pa: float
    kappa_pa: float

    def __post_init__(self) -> None:
        _non_negative("c10_pa", self.c10_pa)
        _non_negative("c01_pa", self.c01_pa)
        _positive("c10_pa + c01_pa", self.c10_pa + self.c01_pa)
        _positive("kappa_pa", self.kappa_pa)

    @property
    def mu_pa(self) -> float:
        """Small-strain shear modulus 2 (c10 + c01) in Pa."""
        return 2.0 * (self.c10_pa + self.c01_pa)

    def _psi(self, I1, I2):
        z = np.zeros_like(I1)
        return (self.c10_pa * (I1 - 3.0) + self.c01_pa * (I2 - 3.0), self.c10_pa + z, self.c01_pa + z, z, z, z)


@dataclass(frozen=True)
class Yeoh(_InvariantLaw):
    """ψ_iso = c10 (Ī₁ − 3) + c20 (Ī₁ − 3)² + c30 (Ī₁ − 3)³; μ = 2 c10. Coefficients in Pa.

    c10 > 0; c20 and c30 may have either sign (PDMS fits often give c20 < 0).
    """

    c10_pa: float
    c20_pa: float
    c30_pa: float
    kappa_pa: float

    def __post_init__(self) -> None:
        _positive("c10_pa", self.c10_pa)
        for name in ("c20_pa", "c30_pa"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"`{name}` = {getattr(self, name)} must be finite")
        _positive("kappa_pa", self.kappa_pa)

    @property
    def mu_pa(self) -> float:
        """Small-strain shear modulus 2 c10 in Pa."""
        return 2.0 * self.c10_pa

    def _psi(self, I1, I2):
        x, z = I1 - 3.0, np.zeros_like(I1)
        c1, c2, c3 = self.c10_pa, self.c20_pa, self.c30_pa
        return (c1 * x + c2 * x**2 + c3 * x**3, c1 + 2 * c2 * x + 3 * c3 * x**2, z, 2 * c2 + 6 * c3 * x, z, z)


@dataclass(frozen=True)
class Gent(_InvariantLaw):
    """ψ_iso = −μ Jm/2 ln(1 − (Ī₁ − 3)/Jm) (Gent 1996); μ in Pa, Jm > 0 the limit of Ī₁ − 3.

    Beyond the limit (Ī₁ − 3 ≥ Jm) the energy is NaN, which the Newton solver treats as a
    failed step (cutback).
    """

    mu_pa: float
    jm: float
    kappa_pa: float

    def __post_init__(self) -> None:
        _positive("mu_pa", self.mu_pa)
        _positive("jm", self.jm)
        _positive("kappa_pa", self.kappa_pa)

    def _psi(self, I1, I2):
        mu, jm, z = self.mu_pa, self.jm, np.zeros_like(I1)
        r = 1.0 - (I1 - 3.0) / jm
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where(r > 0, r, np.nan)
            return (-0.5 * mu * jm * np.log(r), 0.5 * mu / r, z, 0.5 * mu / (jm * r * r), z, z)


@dataclass(frozen=True)
class Ogden(DecoupledMaterial):
    """ψ_iso = Σ_p 2μ_p/α_p² (λ̄₁^α_p + λ̄₂^α_p + λ̄₃^α_p − 3); μ = Σ μ_p (Abaqus convention).

    ``mu_terms_pa`` and ``alpha`` are tuples of equal length N ≥ 1; α_p ≠ 0 and μ_p α_p > 0 for
    every term (each term then is stable: Ogden 1972's condition).
    """

    mu_terms_pa: tuple
    alpha: tuple
    kappa_pa: float

    def __post_init__(self) -> None:
        mus, als = tuple(float(m) for m in self.mu_terms_pa), tuple(float(a) for a in self.alpha)
        object.__setattr__(self, "mu_terms_pa", mus)
        object.__setattr__(self, "alpha", als)
        if len(mus) == 0 or len(mus) != len(als):
            raise ValueError(
                f"`mu_terms_pa` ({len(mus)} values) and `alpha` ({len(als)} values) must have the same length ≥ 1"
            )
        for i, (m, a) in enumerate(zip(mus, als)):
            if not (np.isfinite(m) and np.isfinite(a) and a != 0 and m * a > 0):
                raise ValueError(f"Ogden term {i}: `mu_terms_pa` = {m}, `alpha` = {a}: need α ≠ 0 and μ·α > 0")
        _positive("sum of mu_terms_pa", sum(mus))
        _positive("kappa_pa", self.kappa_pa)

    @property
    def mu_pa(self) -> float:
        """Small-strain shear modulus Σ μ_p in Pa."""
        return float(sum(self.mu_terms_pa))

    def _f(self, c, order):
        out = np.zeros_like(c)
        for m, a in zip(self.mu_terms_pa, self.alpha):
            h = a / 2.0
            if order == 0:
                out += 2.0 * m / a**2 * c**h
            elif order == 1:
                out += m / a * c ** (h - 1.0)
            else:
                out += m / a * (h - 1.0) * c ** (h - 2.0)
        return out

    def _spectral(self, k: _Kinematics):
        Cb = np.moveaxis(k.Cbar, (0, 1), (-2, -1))
        c, Q = np.linalg.eigh(Cb)  # (*batch, 3), (*batch, 3, 3) columns = eigenvectors
        return c, Q

    def isochoric_energy(self, F: np.ndarray) -> np.ndarray:
        """ψ_iso = Σ_a f(λ̄_a²) − Σ_p 6μ_p/α_p², in Pa."""
        c, _ = self._spectral(_Kinematics(F))
        const = sum(6.0 * m / a**2 for m, a in zip(self.mu_terms_pa, self.alpha))
        return self._f(c, 0).sum(axis=-1) - const

    def _T(self, c, Q):
        T = np.einsum("...Aa,...a,...Ba->...AB", Q, self._f(c, 1), Q)
        return np.moveaxis(T, (-2, -1), (0, 1))

    def isochoric_stress(self, F: np.ndarray) -> np.ndarray:
        """P_iso = s (2 F T − ⅔ (T:C) F⁻ᵀ), T = f′(C̄) = Q diag f′(λ̄²) Qᵀ, in Pa."""
        k = _Kinematics(F)
        return k.stress(self._T(*self._spectral(k)))

    def isochoric_tangent(self, F: np.ndarray) -> np.ndarray:
        """𝔸_iso = Dᵀ 𝕃 D + frozen part, 𝕃 by Daleckii–Krein (module docstring), in Pa."""
        k = _Kinematics(F)
        c, Q = self._spectral(k)
        ca, cb = c[..., :, None], c[..., None, :]
        f1a, f1b = self._f(ca, 1), self._f(cb, 1)
        close = np.abs(ca - cb) <= 1e-5 * np.maximum(np.abs(ca), np.abs(cb))
        with np.errstate(invalid="ignore", divide="ignore"):
            gamma = np.where(close, self._f(0.5 * (ca + cb), 2), (f1a - f1b) / np.where(close, 1.0, ca - cb))
        M = np.einsum("...Ba,...Db,BDiJ...->...abiJ", Q, Q, k.D())  # (*batch, a, b, i, J)
        A = np.einsum("...abiJ,...ab,...abkL->iJkL...", M, gamma, M)
        return k.frozen_tangent(self._T(c, Q)) + A


#: law name → (class, coefficient keys in Pa in the constructor's order, other keys)
LAWS = {
    "neo_hookean": (NeoHooke, ("mu_pa",), ()),
    "mooney_rivlin": (MooneyRivlin, ("c10_pa", "c01_pa"), ()),
    "yeoh": (Yeoh, ("c10_pa", "c20_pa", "c30_pa"), ()),
    "gent": (Gent, ("mu_pa",), ("jm",)),
    "ogden": (Ogden, ("mu_terms_pa",), ("alpha",)),
}


def make_material(law: str, poisson: float, **coefficients) -> DecoupledMaterial:
    """The law ``law`` with the given coefficients (Pa) and κ from its small-strain μ and ν.

    κ = 2μ(1 + ν)/(3(1 − 2ν)) (:func:`fem.material.kappa_from_poisson`), so that a law and the
    neo-Hookean material of the same μ and ν have the same small-strain moduli. Keys as in
    :data:`LAWS`; a missing or unknown key is an error naming it.
    """
    if law not in LAWS:
        raise ValueError(f"`law` = {law!r} is not one of {tuple(LAWS)}")
    cls, pa_keys, other = LAWS[law]
    allowed = pa_keys + other
    for key in coefficients:
        if key not in allowed:
            raise ValueError(f"`{key}` is not a coefficient of law {law!r} (allowed: {', '.join(allowed)})")
    for key in allowed:
        if key not in coefficients:
            raise ValueError(f"law {law!r} needs the coefficient `{key}`")
    if law == "neo_hookean":
        mu = float(coefficients["mu_pa"])
        return NeoHooke(mu, kappa_from_poisson(mu, poisson))
    probe = cls(**coefficients, kappa_pa=1.0)
    return dataclasses.replace(probe, kappa_pa=kappa_from_poisson(probe.mu_pa, poisson))


def scaled_material(material: DecoupledMaterial, factor: float) -> DecoupledMaterial:
    """The same law with every modulus (coefficients in Pa and κ) multiplied by ``factor`` > 0.

    ψ scales by the factor, so the equilibrium under pressure Δp is the original one under
    Δp/factor (the exact modulus scaling of :mod:`fem.modulus_scaling`); Jm and α are kept.
    """
    _positive("factor", factor)
    if isinstance(material, NeoHooke):
        return NeoHooke(material.mu_pa * factor, material.kappa_pa * factor)
    changes = {}
    for f in dataclasses.fields(material):
        v = getattr(material, f.name)
        if f.name.endswith("_pa"):
            changes[f.name] = tuple(x * factor for x in v) if isinstance(v, tuple) else v * factor
    return dataclasses.replace(material, **changes)
