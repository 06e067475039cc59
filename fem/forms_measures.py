"""Kinematics and measures of a state of :class:`fem.forms.MembraneSystem`: deformation gradients,
det F, the smallest principal stretch, the swept volume of the chamber face, nodal displacements
and the pressure field."""

from __future__ import annotations

import numpy as np

from fem.material import cofactor, determinant

__all__ = ["StateMeasures"]


class StateMeasures:
    """Deformation gradient and measures of a state (a mixin of :class:`fem.forms.MembraneSystem`,
    which sets the volume and facet quadrature data, ``basis``, ``n_u`` and ``mixed``)."""

    def _gather_u(self, x: np.ndarray, dofs: np.ndarray) -> np.ndarray:
        return x[dofs].reshape(dofs.shape[0], -1, 3)  # (elements, nb, 3)

    def _F_volume(self, x: np.ndarray) -> np.ndarray:
        """F at the volume quadrature points, ``(3, 3, elements, points)`` (a view of :meth:`_F_eq`)."""
        return self._F_eq(x).transpose(2, 3, 0, 1)

    def _F_eq(self, x: np.ndarray) -> np.ndarray:
        """F = I + Σ_a u_a ⊗ ∇N_a as ``(elements, points, 3, 3)``: one (3 × nb)·(nb × 3 nq) matrix
        product per element (3× faster than nq products of 3 × nb by nb × 3, measured)."""
        ne, nq = self._dx.shape
        ue = self._gather_u(x, self._udofs).transpose(0, 2, 1)  # (e, 3, nb)
        F = np.matmul(ue, self._dNt).reshape(ne, 3, nq, 3).transpose(0, 2, 1, 3)
        F[..., 0, 0] += 1.0
        F[..., 1, 1] += 1.0
        F[..., 2, 2] += 1.0
        return F

    def _F_facet(self, x: np.ndarray) -> np.ndarray:
        ue = self._gather_u(x, self._fudofs)
        F = np.einsum("fai,fqaJ->iJfq", ue, self._fdN)
        F[0, 0] += 1.0
        F[1, 1] += 1.0
        F[2, 2] += 1.0
        return F

    def _p_volume(self, x: np.ndarray) -> np.ndarray:
        return np.einsum("eb,eqb->eq", x[self._pdofs], self._Np)

    def deformation_gradient(self, x: np.ndarray) -> np.ndarray:
        """F at the volume quadrature points, ``(3, 3, elements, points)``."""
        return self._F_volume(x)

    def jacobian_measures(self, x: np.ndarray) -> dict[str, float]:
        """``min_det_F`` over the quadrature points and the volume change ∫(J − 1) dV / V₀."""
        J = determinant(self._F_volume(x))
        return {"min_det_F": float(J.min()), "mean_J_minus_1": float(((J - 1.0) * self._dx).sum() / self._vol0)}

    def most_compressed(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """The smallest principal stretch over the volume quadrature points, √ of the least
        eigenvalue of C = FᵀF (Holzapfel 2000, §2.5), and the centroid (m) of its element."""
        F = self._F_eq(x)
        lam = np.sqrt(np.maximum(np.linalg.eigvalsh(np.swapaxes(F, -1, -2) @ F)[..., 0], 0.0))
        e = int(np.argmin(lam.min(axis=1)))
        m = self.basis.mesh
        return float(lam[e].min()), m.p[:, m.t[:, e]].mean(axis=1)

    def swept_volume_quarter(self, x: np.ndarray) -> float:
        """Volume between the plane z = 0 and the deformed pressure face, of this mesh, in m³.

        V = −∫_{Γ₀} u_z (cof F · N)_z dA (divergence theorem with the field (0, 0, z) on the
        region bounded by the deformed face and its flat reference; the closing faces on the
        symmetry planes carry no flux since their normal has no z part, and the clamped edge
        does not move). N is the outward normal of the membrane, so the region's normal on the
        deformed face is −n. Exact for the P2 surface with ``facet_intorder`` ≥ 4.
        """
        F = self._F_facet(x)
        cofN = np.einsum("iIfq,Ifq->ifq", cofactor(F), self._fnormal)
        ue = self._gather_u(x, self._fudofs)  # (f, nb, 3)
        uz = np.einsum("fa,fqa->fq", ue[:, :, 2], self._fN)
        return float(-(uz * cofN[2] * self._fdx).sum())

    @property
    def reference_volume_m3(self) -> float:
        """Volume of the mesh (quadrature of 1), m³."""
        return self._vol0

    def node_locations(self) -> np.ndarray:
        """Coordinates of the displacement nodes, ``(3, n_nodes)`` in m."""
        return self.basis.doflocs

    def displacement(self, x: np.ndarray) -> np.ndarray:
        """Displacement at the nodes, ``(3, n_nodes)`` in m."""
        return x[: self.n_u].reshape(-1, 3).T

    def pressure_field(self, x: np.ndarray) -> np.ndarray | None:
        """The mixed field p ≈ κ(J − 1) at the vertices (Pa; positive in tension), or ``None``."""
        return x[self.n_u :] if self.mixed else None
