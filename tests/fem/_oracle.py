"""Test oracle: generic scikit-fem forms of the displacement formulation, an independent
implementation of the residual and tangent of :class:`fem.forms.MembraneSystem`, used to check its
batched kernels."""

import numpy as np
from skfem import BilinearForm, LinearForm
from skfem.helpers import ddot, dot, grad

from fem.material import NeoHooke


def _F(w):
    H = grad(w["u"])
    F = H.copy()
    for i in range(3):
        F[i, i] += 1.0
    return F


def skfem_internal_forms(material: NeoHooke):
    """``(internal_force, material_stiffness)`` as skfem forms (displacement formulation).

    ``internal_force(v) = ∫ P(F) : ∇v dV``, ``material_stiffness(du, v) = ∫ (𝔸 : ∇du) : ∇v dV``;
    pass the state as ``u=basis.interpolate(x)`` when assembling.
    """

    @LinearForm
    def internal_force(v, w):
        return ddot(material.stress(_F(w)), grad(v))

    @BilinearForm
    def material_stiffness(du, v, w):
        return np.einsum("ijkl...,kl...,ij...->...", material.tangent(_F(w)), grad(du), grad(v))

    return internal_force, material_stiffness


def skfem_follower_forms(dp_pa: float):
    """``(external_force, load_stiffness)`` of the follower pressure as skfem facet forms.

    Uses n da = J F⁻ᵀ N dA and d(J F⁻ᵀ)[δF] = J[(F⁻ᵀ : δF) F⁻ᵀ − F⁻ᵀ δFᵀ F⁻ᵀ] (Holzapfel 2000,
    eq. 2.54; Bonet & Wood 2008, eq. 8.41) — a different route from :class:`MembraneSystem`'s
    Levi-Civita form.
    """
    from skfem.helpers import det, inv, mul, transpose

    @LinearForm
    def external_force(v, w):
        F = _F(w)
        return -dp_pa * dot(mul(det(F) * transpose(inv(F)), w.n), v)

    @BilinearForm
    def load_stiffness(du, v, w):
        F, dF = _F(w), grad(du)
        J, iFT = det(F), transpose(inv(F))
        dcof = J * (ddot(iFT, dF) * iFT - mul(mul(iFT, transpose(dF)), iFT))
        return -dp_pa * dot(mul(dcof, w.n), v)

    return external_force, load_stiffness
