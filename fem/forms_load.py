"""Pressure-load terms of :class:`fem.forms.MembraneSystem`: the dead and follower gas pressure on
the chamber face and the follower load's tangent (``docs/fem.md``, "fem.forms")."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from fem.material import cofactor, cofactor_derivative

__all__ = ["PressureLoad", "check_load"]

_LOADS = ("follower", "dead")


def check_load(load: str) -> str:
    """Validate the load model name (``"follower"`` or ``"dead"``)."""
    if load not in _LOADS:
        raise ValueError(f"`load` = {load!r} is not one of {_LOADS}")
    return load


class PressureLoad:
    """The pressure load on the chamber face (a mixin of :class:`fem.forms.MembraneSystem`, which
    sets the facet quadrature data ``_fdx``, ``_fN``, ``_fdN``, ``_fnormal``, ``_fudofs`` and
    ``_unit_dead_load``)."""

    def _dead_load_vector(self, dp_pa: float) -> np.ndarray:
        fe = -dp_pa * np.einsum("fq,fqa,ifq->fai", self._fdx, self._fN, self._fnormal)
        return np.bincount(self._fudofs.ravel(), weights=fe.ravel(), minlength=self.n_dofs)

    def _follower(self, x: np.ndarray, dp_pa: float, with_matrix: bool):
        F = self._F_facet(x)
        N = self._fnormal
        cofN = np.einsum("iIfq,Ifq->ifq", cofactor(F), N)
        fe = -dp_pa * np.einsum("fq,fqa,ifq->fai", self._fdx, self._fN, cofN)
        nf, _, nb = self._fN.shape
        fe = fe.reshape(nf, 3 * nb)
        if not with_matrix:
            return fe, None
        # W[i, m, M] = ∂(cof F · N)_i / ∂F_mM = ε_imk ε_IMK F_kK N_I
        W = np.einsum("iImMfq,Ifq->fqimM", cofactor_derivative(F), N)
        # V[f, q, i, m, b] = W[i, m, M] ∂_M N_b ; Ke[a i, b m] = −Δp Σ_q w N_a V
        V = np.matmul(W.reshape(nf, -1, 9, 3), np.swapaxes(self._fdN, -1, -2))  # (f, q, 9, nb)
        V = V.reshape(nf, -1, 3, 3, nb).transpose(0, 1, 2, 4, 3).reshape(nf, -1, 9 * nb)  # (f, q, i b m)
        Nw = self._fN * (-dp_pa * self._fdx)[:, :, None]  # (f, q, a)
        Ke = np.matmul(np.swapaxes(Nw, 1, 2), V).reshape(nf, nb, 3, nb, 3)
        return fe, Ke.reshape(nf, 3 * nb, 3 * nb)

    def external_force(self, x: np.ndarray, dp_pa: float, load: str = "follower") -> np.ndarray:
        """Full external-force vector of pressure ``dp_pa`` (Pa) at state ``x``, in N."""
        check_load(load)
        if load == "dead":
            return dp_pa * self._unit_dead_load
        fe, _ = self._follower(x, dp_pa, False)
        return np.bincount(self._fudofs.ravel(), weights=fe.ravel(), minlength=self.n_dofs)

    def load_stiffness(self, x: np.ndarray, dp_pa: float) -> sp.csr_matrix:
        """∂f_ext/∂x of the follower load on the free DOFs (non-symmetric), in N/m."""
        _, Ke = self._follower(x, dp_pa, True)
        return self._facet_matrix(Ke)
