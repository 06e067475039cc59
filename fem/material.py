r"""Nearly incompressible hyperelastic solids: energy, first Piola–Kirchhoff stress, tangent.

Pure functions of the deformation gradient on batched arrays of shape ``(3, 3, *batch)``:
:class:`DecoupledMaterial` (the interface of a law with an isochoric energy of C̄ = J^(-2/3) C and
the volumetric U(J) = κ/2 (J − 1)², used by :mod:`fem.forms`), :class:`NeoHooke` (μ, κ; from E and
ν by :meth:`NeoHooke.from_young_poisson`, :func:`kappa_from_poisson`), and the kinematic helpers
:func:`determinant`, :func:`cofactor`, :func:`cofactor_derivative`.

``docs/fem.md`` ("fem.material") has the energy, the stress and tangent formulas and the
perturbed-Lagrangian mixed form, with their references (Holzapfel 2000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "DecoupledMaterial",
    "NeoHooke",
    "kappa_from_poisson",
    "determinant",
    "cofactor",
    "cofactor_derivative",
    "inverse_transpose",
]


def determinant(F: np.ndarray) -> np.ndarray:
    """det F of a ``(3, 3, *batch)`` array, by the rule of Sarrus (shape ``batch``)."""
    return (
        F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1])
        - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
        + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0])
    )


def cofactor(F: np.ndarray) -> np.ndarray:
    """Cofactor matrix cof F = J F⁻ᵀ = ∂J/∂F, polynomial in F (no division).

    ``cof[i, I] = ½ ε_ijk ε_IJK F_jJ F_kK``; it maps a reference area vector N dA to the deformed
    one, n da = cof F · N dA (Nanson's formula, Holzapfel 2000, eq. 2.54).
    """
    c = np.empty_like(F)
    c[0, 0] = F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1]
    c[0, 1] = F[1, 2] * F[2, 0] - F[1, 0] * F[2, 2]
    c[0, 2] = F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]
    c[1, 0] = F[0, 2] * F[2, 1] - F[0, 1] * F[2, 2]
    c[1, 1] = F[0, 0] * F[2, 2] - F[0, 2] * F[2, 0]
    c[1, 2] = F[0, 1] * F[2, 0] - F[0, 0] * F[2, 1]
    c[2, 0] = F[0, 1] * F[1, 2] - F[0, 2] * F[1, 1]
    c[2, 1] = F[0, 2] * F[1, 0] - F[0, 0] * F[1, 2]
    c[2, 2] = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
    return c


def inverse_transpose(F: np.ndarray) -> np.ndarray:
    """F⁻ᵀ = cof F / det F."""
    return cofactor(F) / determinant(F)


def _levi_civita() -> np.ndarray:
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k], eps[i, k, j] = 1.0, -1.0
    return eps


def cofactor_derivative(F: np.ndarray) -> np.ndarray:
    """∂(cof F)_iI / ∂F_kK = ε_ijk ε_IJK F_jJ = ∂²J/∂F_iI∂F_kK (linear in F).

    Equal to J (F⁻ᵀ_iI F⁻ᵀ_kK − F⁻ᵀ_iK F⁻ᵀ_kI) for invertible F; returned as ``(3, 3, 3, 3, *batch)``
    indexed ``[i, I, k, K]``. Only the 36 entries with i ≠ k and I ≠ K are non-zero.
    """
    eps = _levi_civita()
    D = np.zeros((3, 3, 3, 3) + F.shape[2:], dtype=F.dtype)
    for i in range(3):
        for k in range(3):
            if i == k:
                continue
            j = 3 - i - k
            for I in range(3):
                for K in range(3):
                    if I == K:
                        continue
                    J = 3 - I - K
                    D[i, I, k, K] = (eps[i, j, k] * eps[I, J, K]) * F[j, J]
    return D


def _dyad(A, B):
    return np.einsum("ij...,kl...->ijkl...", A, B)


class DecoupledMaterial:
    r"""Shared part of the nearly incompressible laws: ψ = ψ_iso(F) + κ/2 (J − 1)².

    A law supplies ``mu_pa`` (its small-strain shear modulus), ``kappa_pa`` and the isochoric
    trio :meth:`isochoric_energy`, :meth:`isochoric_stress`, :meth:`isochoric_tangent` on
    ``(3, 3, *batch)`` arrays; the volumetric part and the totals are the same for all laws
    (Holzapfel 2000, eq. 6.108), which is what the mixed form of :mod:`fem.forms` needs.
    """

    mu_pa: float
    kappa_pa: float

    @property
    def young_pa(self) -> float:
        """Small-strain Young's modulus E = 9κμ/(3κ + μ) in Pa."""
        return 9.0 * self.kappa_pa * self.mu_pa / (3.0 * self.kappa_pa + self.mu_pa)

    @property
    def poisson(self) -> float:
        """Small-strain Poisson's ratio ν = (3κ − 2μ)/(2(3κ + μ))."""
        return (3.0 * self.kappa_pa - 2.0 * self.mu_pa) / (2.0 * (3.0 * self.kappa_pa + self.mu_pa))

    # --- volumetric part U = κ/2 (J − 1)² -----------------------------------------------------
    def volumetric_energy(self, J: np.ndarray) -> np.ndarray:
        """U(J) = κ/2 (J − 1)², in Pa."""
        return 0.5 * self.kappa_pa * (J - 1.0) ** 2

    def pressure(self, J: np.ndarray) -> np.ndarray:
        """Hydrostatic (Kirchhoff-type) pressure p = U'(J) = κ (J − 1), in Pa."""
        return self.kappa_pa * (J - 1.0)

    # --- total --------------------------------------------------------------------------------
    def energy(self, F: np.ndarray) -> np.ndarray:
        """ψ(F) = ψ_iso + U(J), in Pa (J/m³); shape ``batch``."""
        return self.isochoric_energy(F) + self.volumetric_energy(determinant(F))

    def stress(self, F: np.ndarray) -> np.ndarray:
        """First Piola–Kirchhoff stress P = ∂ψ/∂F = P_iso + κ (J − 1) cof F, in Pa."""
        return self.isochoric_stress(F) + self.pressure(determinant(F)) * cofactor(F)

    def tangent(self, F: np.ndarray) -> np.ndarray:
        """𝔸 = ∂P/∂F = 𝔸_iso + κ cof F ⊗ cof F + κ (J − 1) ∂cof F/∂F, ``[i, J, k, L]``, in Pa."""
        cof = cofactor(F)
        return (
            self.isochoric_tangent(F)
            + self.kappa_pa * _dyad(cof, cof)
            + self.pressure(determinant(F)) * cofactor_derivative(F)
        )


def kappa_from_poisson(mu_pa: float, poisson: float) -> float:
    """Bulk modulus κ = 2μ(1 + ν)/(3(1 − 2ν)) of small-strain shear modulus μ and Poisson's ratio ν.

    Raises
    ------
    ValueError
        If μ ≤ 0 or ν outside 0 < ν < 0.5.
    """
    if not (np.isfinite(mu_pa) and mu_pa > 0):
        raise ValueError(f"`mu_pa` = {mu_pa} is outside the allowed range 0 < μ < ∞ Pa")
    if not (0.0 < poisson < 0.5):
        raise ValueError(f"`poisson` = {poisson} is outside the allowed range 0 < ν < 0.5")
    return 2.0 * mu_pa * (1.0 + poisson) / (3.0 * (1.0 - 2.0 * poisson))


@dataclass(frozen=True)
class NeoHooke(DecoupledMaterial):
    r"""Decoupled nearly incompressible neo-Hookean material.

    ψ = μ/2 (J^(-2/3) tr C − 3) + κ/2 (J − 1)² per unit reference volume (module docstring;
    Holzapfel 2000, eqs. 6.108, 6.138).

    Parameters
    ----------
    mu_pa
        Shear modulus μ in Pa (> 0).
    kappa_pa
        Bulk modulus κ in Pa (> 0).
    """

    mu_pa: float
    kappa_pa: float

    def __post_init__(self) -> None:
        for name in ("mu_pa", "kappa_pa"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"`{name}` = {value} is outside the allowed range 0 < {name} < ∞")

    @classmethod
    def from_young_poisson(cls, young_pa: float, poisson: float) -> "NeoHooke":
        """Material with the small-strain moduli of Young's modulus E and Poisson's ratio ν.

        μ = E / (2(1 + ν)), κ = E / (3(1 − 2ν)) (isotropic linear elasticity).

        Raises
        ------
        ValueError
            If E ≤ 0 or ν outside 0 < ν < 0.5 (ν ≥ 0.5 is incompressible: κ would be infinite;
            ν ≤ 0 is excluded as unphysical for an elastomer).
        """
        if not (np.isfinite(young_pa) and young_pa > 0):
            raise ValueError(f"`young_pa` = {young_pa} is outside the allowed range 0 < E < ∞ Pa")
        if not (0.0 < poisson < 0.5):
            raise ValueError(f"`poisson` = {poisson} is outside the allowed range 0 < ν < 0.5")
        return cls(young_pa / (2.0 * (1.0 + poisson)), young_pa / (3.0 * (1.0 - 2.0 * poisson)))

    # --- isochoric part ψ_iso = μ/2 (J^(-2/3) I1 − 3) -----------------------------------------
    def isochoric_energy(self, F: np.ndarray) -> np.ndarray:
        """ψ_iso = μ/2 (J^(-2/3) tr C − 3), in Pa (J/m³)."""
        J = determinant(F)
        return 0.5 * self.mu_pa * (J ** (-2.0 / 3.0) * np.einsum("ij...,ij...->...", F, F) - 3.0)

    def isochoric_stress(self, F: np.ndarray) -> np.ndarray:
        """P_iso = ∂ψ_iso/∂F = μ J^(-2/3) (F − (tr C / 3) F⁻ᵀ), in Pa."""
        J, iFT = determinant(F), inverse_transpose(F)
        trC = np.einsum("ij...,ij...->...", F, F)
        return self.mu_pa * J ** (-2.0 / 3.0) * (F - trC / 3.0 * iFT)

    def isochoric_tangent(self, F: np.ndarray) -> np.ndarray:
        """𝔸_iso = ∂P_iso/∂F, ``[i, J, k, L]``, in Pa.

        μ J^(-2/3) [ δ_ik δ_JL − 2/3 (F ⊗ F⁻ᵀ + F⁻ᵀ ⊗ F) + 2/9 tr C F⁻ᵀ ⊗ F⁻ᵀ
        + tr C / 3 · F⁻ᵀ_iL F⁻ᵀ_kJ ], using ∂F⁻ᵀ_iJ/∂F_kL = −F⁻ᵀ_iL F⁻ᵀ_kJ and
        ∂J^(-2/3)/∂F = −2/3 J^(-2/3) F⁻ᵀ.
        """
        J, iFT = determinant(F), inverse_transpose(F)
        trC = np.einsum("ij...,ij...->...", F, F)
        eye = np.eye(3)
        ik = np.einsum("ik,JL->iJkL", eye, eye).reshape((3, 3, 3, 3) + (1,) * (F.ndim - 2))
        A = (
            ik
            - 2.0 / 3.0 * (_dyad(F, iFT) + _dyad(iFT, F))
            + 2.0 / 9.0 * trC * _dyad(iFT, iFT)
            + trC / 3.0 * np.einsum("iL...,kJ...->iJkL...", iFT, iFT)
        )
        return self.mu_pa * J ** (-2.0 / 3.0) * A
