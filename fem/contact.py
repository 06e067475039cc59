r"""Frictionless contact of the membrane's top face with a rigid counter-surface, and the liquid
pressure on that face.

The counter-surface is the ceiling of the liquid side, a height function z = s(x, y) of the
in-plane coordinates (reference frame of :mod:`fem.mesh`, top face at z = tm):

- :class:`Plane`: s = tm + h over the whole membrane (a liquid chamber, the doormat seat);
- :class:`ChannelCeiling`: a channel of width w centred on the membrane, axis along x or y, of
  depth h, ``"rectangular"`` (s = tm + h) or ``"rounded"`` (the reflowed-resist profile taken
  parabolic, s = tm + h (1 − (2η/w)²), η the lateral coordinate); outside it the top face is
  bonded (:mod:`fem.support`).

Contact (penalty, Gauss-point, frictionless; Wriggers 2006, *Computational Contact Mechanics*,
§§ 4.1, 6.3). With the current position x = X + u of a top-face quadrature point the gap is
g = s(x₁, x₂) − x₃ (> 0 open) and the penetration d = ⟨−g⟩. The penalty energy
Π_c = ½ ε ∫_{Γ_top} d² dA₀ adds to the residual and the tangent

.. math::

    r_{ai} \mathrel{+}= ε \int d\,(−∂_i g)\,N_a\,\mathrm dA_0, \qquad
    K_{ai,bk} \mathrel{+}= ε \int \big[H(d)\,∂_i g\,∂_k g − d\,∂_{ik} g\big] N_a N_b\,\mathrm dA_0,

∂g/∂x = (s,₁, s,₂, −1), the upward normal of the ceiling scaled by its slope: the force is normal
to the counter-surface (frictionless). The semi-smooth Newton of :mod:`fem.newton` handles the
active-set change; the tangent is exact off the set d = 0.

Penalty and penetration bound. The contact pressure is p_c = ε d (per reference area). The
penalty follows the load, ε = max(|ΔP|, P_l, 1 kPa) / (ζ h) with ζ = ``penetration_target``
(default 1e-3): a contact pressure of q times the load then penetrates q ζ h. A converged step
whose largest penetration exceeds ``penetration_bound`` · h (default 0.5 %) is a contact
failure (:class:`ContactFailure`, raised by :func:`check_penetration` from the sweep, reported like a
diverged step with the converged steps kept).

Liquid pressure. P_l acts on the whole top face inside the liquid footprint as a follower load
opposing the gas (traction −P_l n da on the deformed face, n da = cof F · N dA, Nanson; tangent as
in :mod:`fem.forms`, with the top face's outward normal). Where the membrane touches the ceiling
the liquid is squeezed out and the ceiling carries the load: the reported contact pressure is
p_c + P_l there (the same total traction on the membrane).

The class :class:`ContactSystem` is a :class:`fem.forms.MembraneSystem` with these terms added to
``residual_and_tangent`` and ``residual_free``, so :func:`fem.sweep.sweep_membrane` and
:func:`fem.newton.solve_load_path` use it unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import skfem

from fem.forms import MembraneSystem, as_skfem_mesh
from fem.material import cofactor, cofactor_derivative
from fem.newton import LoadStepDidNotConverge

__all__ = ["Plane", "ChannelCeiling", "ContactSystem", "ContactFailure", "ContactState",
           "check_penetration"]

_PROFILES = ("rectangular", "rounded")


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0.0):
        raise ValueError(f"`{name}` = {value!r} is outside the allowed range {name} > 0")
    return v


@dataclass(frozen=True)
class Plane:
    """Rigid plane z = ``top_m`` + ``depth_m`` (``top_m``: the membrane's top face, tm)."""

    top_m: float
    depth_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_m", _positive("depth_m", self.depth_m))

    def evaluate(self, x: np.ndarray, y: np.ndarray):
        """s, (s,x, s,y), (s,xx, s,xy, s,yy) at the points (arrays of one shape)."""
        z = np.zeros_like(x)
        return z + self.top_m + self.depth_m, (z, z), (z, z, z)


@dataclass(frozen=True)
class ChannelCeiling:
    """Ceiling of a channel of ``width_m`` centred at 0 with its axis along ``direction``.

    ``profile = "rounded"`` is parabolic: s = top + h (1 − (2η/w)²) for |η| ≤ w/2 (reflowed
    resist), ``"rectangular"``: s = top + h. Outside |η| ≤ w/2 the ceiling is at ``top_m``.
    """

    top_m: float
    depth_m: float
    width_m: float
    direction: str = "x"
    profile: str = "rounded"

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_m", _positive("depth_m", self.depth_m))
        object.__setattr__(self, "width_m", _positive("width_m", self.width_m))
        if self.direction not in ("x", "y"):
            raise ValueError(f"`direction` = {self.direction!r} is not one of ('x', 'y')")
        if self.profile not in _PROFILES:
            raise ValueError(f"`profile` = {self.profile!r} is not one of {_PROFILES}")

    def evaluate(self, x: np.ndarray, y: np.ndarray):
        eta = y if self.direction == "x" else x
        z = np.zeros_like(eta)
        if self.profile == "rectangular":
            return z + self.top_m + self.depth_m, (z, z), (z, z, z)
        w2 = (0.5 * self.width_m) ** 2
        inside = np.abs(eta) < 0.5 * self.width_m
        s = self.top_m + self.depth_m * np.where(inside, 1.0 - eta**2 / w2, 0.0)
        ds = np.where(inside, -2.0 * self.depth_m * eta / w2, 0.0)
        dds = np.where(inside, -2.0 * self.depth_m / w2, 0.0)
        if self.direction == "x":
            return s, (z, ds), (z, z, dds)
        return s, (ds, z), (dds, z, z)


@dataclass(frozen=True)
class ContactState:
    """Contact measures of one state (full membrane; SI).

    ``contact_area_m2``: reference area of the top face in contact (quadrature weights of the
    penetrating points × 4 quarters); ``contact_pressure_max_pa``: largest ε d + P_l over the
    contacting points (0 without contact); ``penetration_max_m``: largest d; ``contact_force_n``:
    total ∫ ε d dA₀ (full membrane).
    """

    contact_area_m2: float
    contact_pressure_max_pa: float
    penetration_max_m: float
    contact_force_n: float


class ContactFailure(LoadStepDidNotConverge):
    """A converged step penetrates the counter-surface by more than the stated bound."""


class ContactSystem(MembraneSystem):
    """:class:`MembraneSystem` with contact on ``top_face`` and the liquid pressure on it.

    Parameters
    ----------
    mesh, material, **kwargs
        As for :class:`fem.forms.MembraneSystem`.
    surface
        :class:`Plane` or :class:`ChannelCeiling` (its ``depth_m`` is h), or ``None`` (liquid
        pressure only).
    liquid_pressure_pa
        P_l ≥ 0 on the wetted top face (Pa).
    penetration_target, penetration_bound
        ζ of the penalty and the largest penetration allowed at a converged step, both as
        fractions of h (0 < ζ ≤ bound ≤ 0.05).
    top_face
        Name of the contact boundary (default ``"top_face"``).
    contact_intorder
        Quadrature order on the top face (default 4).
    symmetry_copies
        Quarter model → full membrane (4).
    """

    def __init__(self, mesh, material, *, surface=None, liquid_pressure_pa: float = 0.0,
                 penetration_target: float = 1e-3, penetration_bound: float = 5e-3,
                 top_face: str = "top_face", contact_intorder: int = 4, symmetry_copies: int = 4,
                 **kwargs) -> None:
        super().__init__(mesh, material, **kwargs)
        pl = float(liquid_pressure_pa)
        if not (np.isfinite(pl) and pl >= 0.0):
            raise ValueError(f"`liquid_pressure_pa` = {liquid_pressure_pa!r} is outside the allowed range ≥ 0 Pa")
        zeta, bound = float(penetration_target), float(penetration_bound)
        if not (0.0 < zeta <= bound <= 0.05):
            raise ValueError(f"`penetration_target` = {zeta}, `penetration_bound` = {bound}: need "
                             "0 < target ≤ bound ≤ 0.05")
        m = as_skfem_mesh(mesh)
        if top_face not in (m.boundaries or {}):
            raise ValueError(f"boundary {top_face!r} is missing from the mesh (has {sorted(m.boundaries or {})})")
        self.surface = surface
        self.liquid_pressure_pa = pl
        self.penetration_target = zeta
        self.penetration_bound = bound
        self.copies = int(symmetry_copies)
        elem = skfem.ElementTetP2() if self.u_order == 2 else skfem.ElementTetP1()
        tb = skfem.FacetBasis(m, elem, facets=m.boundaries[top_face], intorder=contact_intorder)
        nb = tb.Nbfun
        self._tN = np.stack([np.asarray(tb.basis[a][0]) for a in range(nb)], axis=-1)  # (f, q, nb)
        self._tdN = np.stack([tb.basis[a][0].grad for a in range(nb)], axis=-1).transpose(1, 2, 3, 0)
        self._tdx = tb.dx
        self._tnormal = tb.normals  # outward: +e_z on the top face
        self._tX = np.asarray(tb.global_coordinates().value)  # (3, f, q)
        ts = tb.element_dofs.T
        self._tdofs = (3 * ts[:, :, None] + np.arange(3)).reshape(ts.shape[0], 3 * nb)
        g2f = np.full(self.n_dofs, -1, dtype=np.int64)
        g2f[self.free_dofs] = np.arange(self.n_free)
        self._tfree = g2f[self._tdofs]
        self._positions = None  # (K pattern signature, take, pos), built on first use

    # ------------------------------------------------------------------ the added terms
    def penalty(self, dp_pa: float) -> float:
        """ε(ΔP) = max(|ΔP|, P_l, 1 kPa) / (ζ h) [Pa/m]; 0 without a surface."""
        if self.surface is None:
            return 0.0
        load = max(abs(float(dp_pa)), self.liquid_pressure_pa, 1e3)
        return load / (self.penetration_target * self.surface.depth_m)

    def _gap(self, x: np.ndarray):
        ue = x[self._tdofs].reshape(self._tdofs.shape[0], -1, 3)
        xq = self._tX + np.einsum("fai,fqa->ifq", ue, self._tN)
        s, ds, dds = self.surface.evaluate(xq[0], xq[1])
        return s - xq[2], ds, dds

    def _top_terms(self, x: np.ndarray, dp_pa: float, with_matrix: bool):
        nf, nq, nb = self._tN.shape
        fe = np.zeros((nf, nb, 3))
        Ke = np.zeros((nf, nb, 3, nb, 3)) if with_matrix else None
        if self.surface is not None:
            g, (sx, sy), (sxx, sxy, syy) = self._gap(x)
            d = np.maximum(-g, 0.0)
            if np.any(d > 0.0):
                eps = self.penalty(dp_pa)
                z = np.zeros_like(sx)
                dg = np.stack([sx, sy, z - 1.0])  # ∂g/∂x (3, f, q)
                fe += np.einsum("fq,ifq,fqa->fai", eps * d * self._tdx, -dg, self._tN)
                if with_matrix:
                    act = (d > 0.0) * eps * self._tdx
                    hess = np.stack([np.stack([sxx, sxy, z]), np.stack([sxy, syy, z]), np.stack([z, z, z])])
                    A = act * np.einsum("ifq,kfq->ikfq", dg, dg) - (eps * d * self._tdx) * hess
                    Ke += np.einsum("ikfq,fqa,fqb->faibk", A, self._tN, self._tN)
        pl = self.liquid_pressure_pa
        if pl > 0.0:
            ue = x[self._tdofs].reshape(nf, nb, 3)
            F = np.einsum("fai,fqaJ->iJfq", ue, self._tdN)
            for i in range(3):
                F[i, i] += 1.0
            N = self._tnormal
            cofN = np.einsum("iIfq,Ifq->ifq", cofactor(F), N)
            # r = f_int − f_ext with f_ext = −P_l ∫ v·cof F N dA
            fe += pl * np.einsum("fq,fqa,ifq->fai", self._tdx, self._tN, cofN)
            if with_matrix:
                W = np.einsum("iImMfq,Ifq->fqimM", cofactor_derivative(F), N)
                Ke += pl * np.einsum("fq,fqa,fqimM,fqbM->faibm", self._tdx, self._tN, W, self._tdN)
        return fe.reshape(nf, 3 * nb), (Ke.reshape(nf, 3 * nb, 3 * nb) if with_matrix else None)

    def _scatter_vector(self, fe: np.ndarray) -> np.ndarray:
        keep = self._tfree >= 0
        return np.bincount(self._tfree[keep], weights=fe[keep], minlength=self.n_free)

    def _add_matrix(self, K, Ke: np.ndarray) -> None:
        """K.data += the facet matrices, in K's own pattern (the facet DOFs are tet DOFs)."""
        if not K.has_sorted_indices:
            K.sort_indices()
        sig = (K.shape, K.nnz, K.indptr[-1])
        if self._positions is None or self._positions[0] != sig:
            n = self.n_free
            rows, cols = np.broadcast_arrays(self._tfree[:, :, None], self._tfree[:, None, :])
            keep = (rows >= 0) & (cols >= 0)
            take = np.flatnonzero(keep.ravel())
            key = rows.ravel()[take] * n + cols.ravel()[take]
            kkey = np.repeat(np.arange(n, dtype=np.int64), np.diff(K.indptr)) * n + K.indices
            pos = np.searchsorted(kkey, key)
            if not np.array_equal(kkey[np.clip(pos, 0, kkey.size - 1)], key):
                raise RuntimeError("top-face DOF couplings outside the tangent's sparsity pattern")
            self._positions = (sig, take, pos)
        _, take, pos = self._positions
        K.data += np.bincount(pos, weights=Ke.ravel()[take], minlength=K.data.size)

    # ------------------------------------------------------------------ the system interface
    def residual_free(self, x: np.ndarray, dp_pa: float, load: str = "follower") -> np.ndarray:
        r = super().residual_free(x, dp_pa, load)
        fe, _ = self._top_terms(x, dp_pa, False)
        return r + self._scatter_vector(fe)

    def residual_and_tangent(self, x: np.ndarray, dp_pa: float, load: str = "follower"):
        r, K = super().residual_and_tangent(x, dp_pa, load)
        fe, Ke = self._top_terms(x, dp_pa, True)
        r = r + self._scatter_vector(fe)
        self._add_matrix(K, Ke)
        return r, K

    def reference_force_norm(self, dp_pa: float, length_m: float | None = None) -> float:
        """The residual scale of the larger of ΔP and P_l (the liquid load alone at ΔP = 0)."""
        return super().reference_force_norm(max(abs(float(dp_pa)), self.liquid_pressure_pa), length_m)

    # ------------------------------------------------------------------ measures
    def contact_state(self, x: np.ndarray, dp_pa: float) -> ContactState:
        """:class:`ContactState` of the full DOF vector ``x`` at load ``dp_pa``."""
        if self.surface is None:
            return ContactState(0.0, 0.0, 0.0, 0.0)
        g, _, _ = self._gap(x)
        d = np.maximum(-g, 0.0)
        on = d > 0.0
        eps = self.penalty(dp_pa)
        area = float(self.copies * self._tdx[on].sum())
        pmax = float(eps * d.max() + self.liquid_pressure_pa) if np.any(on) else 0.0
        return ContactState(area, pmax, float(d.max()), float(self.copies * (eps * d * self._tdx).sum()))


def check_penetration(system: ContactSystem, state: ContactState, dp_pa: float, path=None,
                      last_converged=None) -> None:
    """Raise :class:`ContactFailure` if ``state`` penetrates more than the bound · h."""
    if system.surface is None:
        return
    limit = system.penetration_bound * system.surface.depth_m
    if state.penetration_max_m > limit:
        last_dp, last_x = last_converged if last_converged is not None else (0.0, system.zero_state())
        raise ContactFailure(dp_pa, last_dp, last_x, [], path,
                             f"contact failure: penetration {state.penetration_max_m * 1e6:.4g} µm exceeds "
                             f"{100 * system.penetration_bound:g} % of the depth "
                             f"({limit * 1e6:.4g} µm; contact pressure {state.contact_pressure_max_pa / 1e3:.4g} kPa)")
