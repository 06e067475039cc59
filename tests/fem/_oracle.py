"""Test oracle: generic scikit-fem forms of the displacement formulation, an independent
implementation of the residual and tangent of :class:`fem.forms.MembraneSystem`, used to check its
batched kernels; and the linear mixed u–p solve of the small-load limit."""

import numpy as np
import skfem
from skfem import BilinearForm, LinearForm
from skfem.helpers import ddot, div, dot, grad, sym_grad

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


def linear_mixed_deflection(mesh, young, poisson, dp_pa, cells="tet"):
    """Centre deflection of *linear* elasticity, u–p mixed P2/P1 (``cells="tet"``) or Q2/Q1
    (``"hex"``), assembled with scikit-fem's generic forms (sym_grad, div; Brezzi & Fortin 1991):
    2μ dev ε(u):ε(v) + p div v = dp v_z on the chamber face, (div u − p/κ) q = 0 — independent of
    fem.forms' kernels."""
    mu, kappa = young / (2 * (1 + poisson)), young / (3 * (1 - 2 * poisson))
    quadratic, linear = {
        "tet": (skfem.ElementTetP2, skfem.ElementTetP1),
        "hex": (skfem.ElementHex2, skfem.ElementHex1),
    }[cells]
    vb = skfem.Basis(mesh, skfem.ElementVector(quadratic()), intorder=4)
    pb = skfem.Basis(mesh, linear(), intorder=4)
    fb = skfem.FacetBasis(mesh, skfem.ElementVector(quadratic()), facets=mesh.boundaries["pressure_face"])

    @skfem.BilinearForm
    def a(u, v, w):
        return 2 * mu * (ddot(sym_grad(u), sym_grad(v)) - div(u) * div(v) / 3)

    @skfem.BilinearForm
    def b(u, q, w):
        return div(u) * q

    @skfem.BilinearForm
    def c(p, q, w):
        return -p * q / kappa

    @skfem.LinearForm
    def f(v, w):
        return dp_pa * v[2]

    A, B, C = a.assemble(vb), b.assemble(vb, pb), c.assemble(pb)
    K = skfem.bmat([[A, B.T], [B, C]], "csr")
    rhs = np.concatenate([f.assemble(fb), np.zeros(pb.N)])
    fixed = np.concatenate(
        [vb.get_dofs("symmetry_x").all("u^1"), vb.get_dofs("symmetry_y").all("u^2"), vb.get_dofs("clamped").all()]
    )
    x = skfem.solve(*skfem.condense(K, rhs, D=fixed))
    centre = np.flatnonzero(np.linalg.norm(vb.doflocs[:, ::3], axis=0) < 1e-12)[0]
    return x[3 * centre + 2]
