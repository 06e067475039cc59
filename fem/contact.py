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
g = s(x₁, x₂) − x₃ (> 0 open) and the penetration d = ⟨−g⟩. The contact pressure is
p_c = ε φ(d) with the C¹ ramp φ = d²/(2δ₀) below δ₀ = ζ h and d − δ₀/2 above (a smoothed
penalty: the tangent does not jump at first contact, which the Newton iterations need with a
penalty this stiff). Its energy ∫ ε Φ(d) dA₀ (Φ' = φ) adds to the residual and the tangent

.. math::

    r_{ai} \mathrel{+}= ε \int φ(d)\,(−∂_i g)\,N_a\,\mathrm dA_0, \qquad
    K_{ai,bk} \mathrel{+}= ε \int \big[φ'(d)\,∂_i g\,∂_k g − φ(d)\,∂_{ik} g\big] N_a N_b\,\mathrm dA_0,

∂g/∂x = (s,₁, s,₂, −1), the upward normal of the ceiling scaled by its slope: the force is normal
to the counter-surface (frictionless). The semi-smooth Newton of :mod:`fem.newton` handles the
active-set change; the tangent is exact off the set d = 0.

Penalty and penetration bound. The contact pressure p_c = ε φ(d) is per reference area. The
penalty follows the load, ε = max(|ΔP|, P_l, 1 kPa) / (ζ h) with ζ = ``penetration_target``
(default 1e-2), and the ramp width δ₀ = ``ramp_fraction`` · h (default 1e-3) is set apart from
it. Augmented Lagrangian (Uzawa; Simo & Laursen 1992): p_c = ε φ(d + λ/ε), and after each
converged load step λ ← p_c and the step is re-solved at the same load while its largest
penetration is above half the bound; the multipliers are carried to the next step. Where the
contact is fully active the iteration converges to a penetration δ₀/2 (0.05 % of h). Why a
soft penalty with re-solves rather than a stiff one: measured on the push-up example (level 0,
0–10 kPa), ζ = 1e-3 (δ₀ = ζ h) needs 6 cutbacks and 81 Newton iterations in 76 CPU s, its
first corrections after an active-set change contracting by only ~0.7; ζ = 1e-2 with
δ₀ = 1e-3 h needs 1 cutback, the re-solves start from the converged step's factor (modified
Newton, mostly back-substitutions) and the sweep takes 40 CPU s. A converged step
whose largest penetration exceeds ``penetration_bound`` · h (default 0.5 %) is a contact
failure (:class:`ContactFailure`, raised by :func:`check_penetration` from the sweep, reported like a
diverged step with the converged steps kept).

Liquid pressure. P_l acts on the whole top face inside the liquid footprint as a follower load
opposing the gas (traction −P_l n da on the deformed face, n da = cof F · N dA, Nanson; tangent as
in :mod:`fem.forms`, with the top face's outward normal). Where the membrane touches the ceiling
the liquid is squeezed out and the ceiling carries the load: the reported contact pressure is
p_c + P_l there (the same total traction on the membrane).

The terms are a :class:`ContactTerm` on the ``terms=`` hook of :class:`fem.forms.MembraneSystem`
(residual, tangent as :class:`fem.forms.PatternEntries` at positions computed once, and ∂r/∂Δp
of the load-dependent penalty); :class:`ContactSystem` is the membrane system with that term
and the measures of the top face, so :func:`fem.sweep.sweep_membrane` and
:func:`fem.newton.solve_load_path` use it unchanged.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import skfem

from fem.curve import MembraneCurve
from fem.forms import MembraneSystem, PatternEntries, as_skfem_mesh
from fem.linsolve import make_solver
from fem.material import cofactor, cofactor_derivative
from fem.newton import LoadStepDidNotConverge, newton_solve, solve_load_path
from fem.sweep import MembraneMeasures, SweepPoint, SweepResult, pressure_targets
from pneumact_common.checks import check_positive as _positive

__all__ = [
    "Plane",
    "ChannelCeiling",
    "ContactSystem",
    "ContactFailure",
    "ContactState",
    "ContactSweep",
    "Transition",
    "check_penetration",
    "locate_transition",
    "solve_contact_at",
    "sweep_contact",
    "touch_pressure",
]

_PROFILES = ("rectangular", "rounded")


@dataclass(frozen=True)
class Plane:
    """Rigid plane z = ``top_m`` + ``depth_m`` (``top_m``: the membrane's top face, tm)."""

    top_m: float
    depth_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_m", _positive("depth_m", self.depth_m, "m"))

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
        object.__setattr__(self, "depth_m", _positive("depth_m", self.depth_m, "m"))
        object.__setattr__(self, "width_m", _positive("width_m", self.width_m, "m"))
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

    ``contact_area_m2``: reference area of the top face in contact, g ≤ 0, with sub-facet
    resolution (:meth:`ContactTerm.contact_area`; × 4 quarters); ``contact_pressure_max_pa``: largest ε d + P_l over the
    contacting points (0 without contact); ``penetration_max_m``: largest d; ``contact_force_n``:
    total ∫ ε d dA₀ (full membrane).
    """

    contact_area_m2: float
    contact_pressure_max_pa: float
    penetration_max_m: float
    contact_force_n: float


def _facet_lattice(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (i/n, j/n), i + j ≤ n, of the reference triangle ``(2, m)`` and the vertex
    indices ``(n², 3)`` of its n² sub-triangles."""
    idx = {}
    pts = []
    for j in range(n + 1):
        for i in range(n + 1 - j):
            idx[i, j] = len(pts)
            pts.append((i / n, j / n))
    tris = []
    for j in range(n):
        for i in range(n - j):
            tris.append((idx[i, j], idx[i + 1, j], idx[i, j + 1]))
            if i + j < n - 1:
                tris.append((idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]))
    return np.array(pts, dtype=float).T.copy(), np.array(tris, dtype=np.int64)


def _negative_fraction(g: np.ndarray) -> np.ndarray:
    """Area fraction of each triangle where the linear interpolant of its vertex values
    ``g[..., 3]`` is ≤ 0 (exact: the zero line cuts off a similar triangle at one vertex)."""
    g = np.sort(g, axis=-1)
    a, b, c = g[..., 0], g[..., 1], g[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        one = np.where(a < 0.0, a * a / ((a - b) * (a - c)), 0.0)  # only the smallest ≤ 0
        two = np.where(c > 0.0, 1.0 - c * c / ((c - a) * (c - b)), 1.0)  # only the largest > 0
    return np.where(c <= 0.0, 1.0, np.where(a > 0.0, 0.0, np.where(b <= 0.0, two, one)))


class ContactFailure(LoadStepDidNotConverge):
    """A converged step penetrates the counter-surface by more than the stated bound."""


class ContactTerm:
    """Contact on ``top_face`` and the liquid pressure on it, as an extra term of
    :class:`fem.forms.MembraneSystem` (its ``terms=`` hook: residual, tangent as
    :class:`fem.forms.PatternEntries`, and ∂r/∂Δp through the load-dependent penalty).

    Built unbound with the parameters (validated here), then :meth:`bind` to the system whose
    DOFs it uses (:class:`ContactSystem` does both). Parameters as for :class:`ContactSystem`.
    """

    def __init__(
        self,
        *,
        surface=None,
        liquid_pressure_pa: float = 0.0,
        penetration_target: float = 1e-2,
        penetration_bound: float = 5e-3,
        ramp_fraction: float | None = 1e-3,
        symmetry_copies: int = 4,
        area_subdivisions: int = 4,
    ) -> None:
        pl = float(liquid_pressure_pa)
        if not (np.isfinite(pl) and pl >= 0.0):
            raise ValueError(f"`liquid_pressure_pa` = {liquid_pressure_pa!r} is outside the allowed range ≥ 0 Pa")
        zeta, bound = float(penetration_target), float(penetration_bound)
        if not (0.0 < zeta <= 0.05 and 0.0 < bound <= 0.05):
            raise ValueError(
                f"`penetration_target` = {zeta}, `penetration_bound` = {bound}: need "
                "0 < target ≤ 0.05 and 0 < bound ≤ 0.05"
            )
        ramp = zeta if ramp_fraction is None else float(ramp_fraction)
        if not (0.0 < ramp <= 2.0 * bound):
            raise ValueError(
                f"`ramp_fraction` = {ramp_fraction!r} is outside the allowed range "
                f"0 < ramp_fraction ≤ 2 × penetration_bound = {2 * bound:g}"
            )
        self.surface = surface
        self.liquid_pressure_pa = pl
        self.penetration_target = zeta
        self.penetration_bound = bound
        self.ramp_fraction = ramp
        self.copies = int(symmetry_copies)
        if isinstance(area_subdivisions, bool) or int(area_subdivisions) != area_subdivisions or area_subdivisions < 1:
            raise ValueError(f"`area_subdivisions` = {area_subdivisions!r} must be an integer ≥ 1")
        self.area_subdivisions = int(area_subdivisions)
        self._contact_on = True
        self.penalty_factor = 1.0
        self._bound = False

    def bind(self, system: MembraneSystem, top_face: str = "top_face", contact_intorder: int = 4) -> "ContactTerm":
        """Take the top-face quadrature data and DOF maps of ``system`` (once)."""
        m = as_skfem_mesh(system.mesh)
        if top_face not in (m.boundaries or {}):
            raise ValueError(f"boundary {top_face!r} is missing from the mesh (has {sorted(m.boundaries or {})})")
        elem = skfem.ElementTetP2() if system.u_order == 2 else skfem.ElementTetP1()
        tb = skfem.FacetBasis(m, elem, facets=m.boundaries[top_face], intorder=contact_intorder)
        nb = tb.Nbfun
        self._tN = np.stack([np.asarray(tb.basis[a][0]) for a in range(nb)], axis=-1)  # (f, q, nb)
        self._tdN = np.stack([tb.basis[a][0].grad for a in range(nb)], axis=-1).transpose(1, 2, 3, 0)
        self._tdx = tb.dx
        self._tnormal = tb.normals  # outward: +e_z on the top face
        self._tX = np.asarray(tb.global_coordinates())  # (3, f, q)
        ts = tb.element_dofs.T
        self._tnodes = ts  # (f, nb) P2 node indices of each top facet
        self.n_nodes = system.n_nodes
        self._tdofs = (3 * ts[:, :, None] + np.arange(3)).reshape(ts.shape[0], 3 * nb)
        g2f = np.full(system.n_dofs, -1, dtype=np.int64)
        g2f[system.free_dofs] = np.arange(system.n_free)
        self._tfree = g2f[self._tdofs]
        self.n_free = system.n_free
        rows, cols = np.broadcast_arrays(self._tfree[:, :, None], self._tfree[:, None, :])
        keep = (rows >= 0) & (cols >= 0)
        self._take = np.flatnonzero(keep.ravel())
        # the facet DOFs are tet DOFs: every pair is in the volume pattern
        self._positions = system.pattern_positions(rows.ravel()[self._take], cols.ravel()[self._take])
        self._lam = np.zeros(self._tdx.shape)  # augmented-Lagrangian contact pressures (Pa)
        # the contact area's sub-facet lattice: n² sub-triangles per facet (contact_area_m2)
        pts, self._sub_tris = _facet_lattice(self.area_subdivisions)
        sb = skfem.FacetBasis(
            m, elem, facets=m.boundaries[top_face], quadrature=(pts, np.full(pts.shape[1], 1.0 / pts.shape[1]))
        )
        self._sN = np.stack([np.asarray(sb.basis[a][0]) for a in range(nb)], axis=-1)
        self._sX = np.asarray(sb.global_coordinates())
        self._farea = self._tdx.sum(axis=1)  # reference area of each top facet
        self._bound = True
        return self

    def penalty(self, dp_pa: float) -> float:
        """ε(ΔP) = max(|ΔP|, P_l, 1 kPa) / (ζ h) [Pa/m]; 0 without a surface."""
        if self.surface is None:
            return 0.0
        load = max(abs(float(dp_pa)), self.liquid_pressure_pa, 1e3)
        return self.penalty_factor * load / (self.penetration_target * self.surface.depth_m)

    def _shifted_penetration(self, x: np.ndarray, dp_pa: float):
        """d̃ = −g + λ/ε (the augmented-Lagrangian argument), g, the slopes and ε."""
        g, ds, dds = self._gap(x)
        eps = self.penalty(dp_pa)
        return -g + self._lam / eps, g, ds, dds, eps

    def update_multipliers(self, x: np.ndarray, dp_pa: float) -> None:
        """λ ← ε φ(d̃) at every top-face point: one Uzawa update, done after each converged load
        step (the next step then penetrates only by its *increment* of contact pressure / ε)."""
        if self.surface is None:
            return
        dt, _, _, _, eps = self._shifted_penetration(x, dp_pa)
        phi, _ = self._ramp(np.maximum(dt, 0.0))
        self._lam = eps * phi

    def reset_multipliers(self) -> None:
        """λ ← 0 (the pure penalty)."""
        self._lam = np.zeros_like(self._lam)

    def _ramp(self, d: np.ndarray):
        """φ(d) and φ'(d) of the C¹ penalty ramp: d²/(2δ₀) below δ₀ = ζ h, d − δ₀/2 above."""
        d0 = self.ramp_fraction * self.surface.depth_m
        phi = np.where(d < d0, 0.5 * d * d / d0, d - 0.5 * d0)
        return phi, np.where(d < d0, d / d0, 1.0)

    def gap(self, x: np.ndarray) -> np.ndarray:
        """g = s(x₁, x₂) − x₃ at the top-face quadrature points (m; > 0 open), ``(facets, points)``."""
        return self._gap(x)[0]

    @contextmanager
    def contact_suspended(self):
        """Within the block the contact terms are off (the free problem; the liquid load stays)."""
        self._contact_on = False
        try:
            yield self
        finally:
            self._contact_on = True

    def _gap(self, x: np.ndarray, N: np.ndarray | None = None, X: np.ndarray | None = None):
        ue = x[self._tdofs].reshape(self._tdofs.shape[0], -1, 3)
        N = self._tN if N is None else N
        xq = (self._tX if X is None else X) + np.einsum("fai,fqa->ifq", ue, N)
        s, ds, dds = self.surface.evaluate(xq[0], xq[1])
        return s - xq[2], ds, dds

    def contact_area(self, x: np.ndarray) -> float:
        """Reference area of the top face where the gap is closed, g ≤ 0 (m², full membrane).

        Measured with sub-facet resolution, not by counting quadrature points (whose weights
        quantise the area: the count jumps by whole weights as the contact edge crosses a point,
        which made the area non-monotone under mesh refinement): the gap of the P2 field is
        evaluated on a lattice of ``area_subdivisions``² sub-triangles of every top facet and
        the part of each sub-triangle where its linear interpolant is ≤ 0 is integrated exactly
        (marching triangles). With the augmented Lagrangian every point that carries contact
        pressure has g < 0 (ε φ(d̃) = λ gives −g = d̃ − λ/ε > 0), so this is the contact zone.
        """
        if self.surface is None:
            return 0.0
        g = self._gap(x, self._sN, self._sX)[0][:, self._sub_tris]  # (f, n², 3)
        frac = _negative_fraction(g)
        n2 = self._sub_tris.shape[0]
        return float(self.copies * (frac.sum(axis=1) * self._farea / n2).sum())

    def _top_terms(self, x: np.ndarray, dp_pa: float, with_matrix: bool):
        nf, nq, nb = self._tN.shape
        fe = np.zeros((nf, nb, 3))
        Ke = np.zeros((nf, nb, 3, nb, 3)) if with_matrix else None
        if self.surface is not None and self._contact_on:
            dt, g, (sx, sy), (sxx, sxy, syy), eps = self._shifted_penetration(x, dp_pa)
            d = np.maximum(dt, 0.0)
            if np.any(d > 0.0):
                phi, dphi = self._ramp(d)
                z = np.zeros_like(sx)
                dg = np.stack([sx, sy, z - 1.0])  # ∂g/∂x (3, f, q)
                fe += np.einsum("fq,ifq,fqa->fai", eps * phi * self._tdx, -dg, self._tN)
                if with_matrix:
                    hess = np.stack([np.stack([sxx, sxy, z]), np.stack([sxy, syy, z]), np.stack([z, z, z])])
                    A = (eps * dphi * self._tdx) * np.einsum("ifq,kfq->ikfq", dg, dg) - (eps * phi * self._tdx) * hess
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

    def contact_pressure_nodes(self, x: np.ndarray | None = None, dp_pa: float | None = None) -> np.ndarray:
        """Contact pressure [Pa] at the P2 nodes (0 off the top face and where it is open).

        At each top-face quadrature point p = ε φ(d̃) + P_l where it touches (the load the ceiling
        carries, :class:`ContactState`); each facet's area mean of it is given to the facet's
        nodes, and a node takes the area-weighted mean over its facets (a nodal field for
        pictures and ParaView, not a projection). Without ``x`` the multipliers are used: after
        a step of :func:`sweep_contact` they are its contact pressures (λ ← ε φ(d̃)).
        """
        if self.surface is None:
            return np.zeros(self.n_nodes)
        if x is None:
            pc = np.asarray(self._lam, dtype=float)
        else:
            dt, _, _, _, eps = self._shifted_penetration(x, dp_pa)
            pc = eps * self._ramp(np.maximum(dt, 0.0))[0]
        pc = np.where(pc > 0.0, pc + self.liquid_pressure_pa, 0.0)
        area = self._tdx.sum(axis=1)
        mean = (pc * self._tdx).sum(axis=1) / area
        nb = self._tnodes.shape[1]
        w = np.repeat(area, nb)
        num = np.bincount(self._tnodes.ravel(), weights=np.repeat(mean, nb) * w, minlength=self.n_nodes)
        den = np.bincount(self._tnodes.ravel(), weights=w, minlength=self.n_nodes)
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)

    def _scatter_vector(self, fe: np.ndarray) -> np.ndarray:
        keep = self._tfree >= 0
        return np.bincount(self._tfree[keep], weights=fe[keep], minlength=self.n_free)

    # ------------------------------------------------------------------ the terms= interface
    def residual(self, x: np.ndarray, dp_pa: float) -> np.ndarray:
        """The term's residual on the free DOFs."""
        fe, _ = self._top_terms(x, dp_pa, False)
        return self._scatter_vector(fe)

    def residual_and_tangent(self, x: np.ndarray, dp_pa: float):
        """Residual on the free DOFs and the tangent as :class:`fem.forms.PatternEntries`."""
        fe, Ke = self._top_terms(x, dp_pa, True)
        return self._scatter_vector(fe), PatternEntries(self._positions, Ke.ravel()[self._take])

    def load_derivative(self, x: np.ndarray, dp_pa: float) -> np.ndarray:
        """∂r/∂Δp at fixed x and λ: the penalty ε grows with |ΔP| above max(P_l, 1 kPa), and
        ∂(ε φ(−g + λ/ε))/∂ε = φ − φ' λ/ε (the liquid load does not depend on Δp)."""
        if self.surface is None or not self._contact_on:
            return np.zeros(self.n_free)
        dp = abs(float(dp_pa))
        if dp <= max(self.liquid_pressure_pa, 1e3):
            return np.zeros(self.n_free)
        dt, g, (sx, sy), _, eps = self._shifted_penetration(x, dp_pa)
        d = np.maximum(dt, 0.0)
        phi, dphi = self._ramp(d)
        deps = eps / dp * np.sign(float(dp_pa))
        w = deps * (phi - dphi * self._lam / eps) * self._tdx
        dg = np.stack([sx, sy, np.zeros_like(sx) - 1.0])
        fe = np.einsum("fq,ifq,fqa->fai", w, -dg, self._tN).reshape(self._tdofs.shape)
        return self._scatter_vector(fe)

    def contact_state(self, x: np.ndarray, dp_pa: float) -> ContactState:
        """:class:`ContactState` of the full DOF vector ``x`` at load ``dp_pa``."""
        if self.surface is None:
            return ContactState(0.0, 0.0, 0.0, 0.0)
        dt, g, _, _, eps = self._shifted_penetration(x, dp_pa)
        phi, _ = self._ramp(np.maximum(dt, 0.0))
        pen = np.maximum(-g, 0.0)
        on = phi > 0.0
        area = self.contact_area(x)
        pmax = float(eps * phi.max() + self.liquid_pressure_pa) if np.any(on) else 0.0
        return ContactState(area, pmax, float(pen.max()), float(self.copies * (eps * phi * self._tdx).sum()))


class ContactSystem(MembraneSystem):
    """:class:`MembraneSystem` with a :class:`ContactTerm` on ``top_face`` (contact and the
    liquid pressure) through the ``terms=`` hook: the bulk kernels, the Newton solver and the
    load stepper are those of the free membrane.

    Parameters
    ----------
    mesh, material, **kwargs
        As for :class:`fem.forms.MembraneSystem` (further ``terms`` are kept).
    surface
        :class:`Plane` or :class:`ChannelCeiling` (its ``depth_m`` is h), or ``None`` (liquid
        pressure only).
    liquid_pressure_pa
        P_l ≥ 0 on the wetted top face (Pa).
    penetration_target
        ζ of the penalty ε = max(|ΔP|, P_l, 1 kPa)/(ζ h) (0 < ζ ≤ 0.05; default 1e-2: a penalty
        soft enough for Newton at active-set changes, the augmented-Lagrangian re-solves of
        :func:`sweep_contact` remove the penetration).
    penetration_bound
        Largest penetration allowed at a converged step, a fraction of h (≤ 0.05; 0.5 %).
    ramp_fraction
        Width δ₀ of the C¹ ramp as a fraction of h (default 1e-3; ``None``: = ζ). The
        augmented Lagrangian converges to a penetration δ₀/2 where the contact is fully active.
    top_face
        Name of the contact boundary (default ``"top_face"``).
    contact_intorder
        Quadrature order on the top face (default 4).
    symmetry_copies
        Quarter model → full membrane (4).
    """

    def __init__(
        self,
        mesh,
        material,
        *,
        surface=None,
        liquid_pressure_pa: float = 0.0,
        penetration_target: float = 1e-2,
        penetration_bound: float = 5e-3,
        ramp_fraction: float | None = 1e-3,
        top_face: str = "top_face",
        contact_intorder: int = 4,
        symmetry_copies: int = 4,
        terms=(),
        **kwargs,
    ) -> None:
        term = ContactTerm(
            surface=surface,
            liquid_pressure_pa=liquid_pressure_pa,
            penetration_target=penetration_target,
            penetration_bound=penetration_bound,
            ramp_fraction=ramp_fraction,
            symmetry_copies=symmetry_copies,
        )
        m = as_skfem_mesh(mesh)
        if top_face not in (m.boundaries or {}):
            raise ValueError(f"boundary {top_face!r} is missing from the mesh (has {sorted(m.boundaries or {})})")
        super().__init__(mesh, material, terms=(*terms, term), **kwargs)
        self.contact = term.bind(self, top_face, contact_intorder)

    # the term's parameters and state, read through the system (the sweeps and measures use them)
    surface = property(lambda self: self.contact.surface)
    liquid_pressure_pa = property(lambda self: self.contact.liquid_pressure_pa)
    penetration_target = property(lambda self: self.contact.penetration_target)
    penetration_bound = property(lambda self: self.contact.penetration_bound)
    ramp_fraction = property(lambda self: self.contact.ramp_fraction)
    copies = property(lambda self: self.contact.copies)

    @property
    def penalty_factor(self) -> float:
        return self.contact.penalty_factor

    @penalty_factor.setter
    def penalty_factor(self, value: float) -> None:
        self.contact.penalty_factor = float(value)

    @property
    def _lam(self) -> np.ndarray:
        return self.contact._lam

    @_lam.setter
    def _lam(self, value: np.ndarray) -> None:
        self.contact._lam = value

    def penalty(self, dp_pa: float) -> float:
        return self.contact.penalty(dp_pa)

    def update_multipliers(self, x: np.ndarray, dp_pa: float) -> None:
        self.contact.update_multipliers(x, dp_pa)

    def reset_multipliers(self) -> None:
        self.contact.reset_multipliers()

    def gap(self, x: np.ndarray) -> np.ndarray:
        return self.contact.gap(x)

    def contact_suspended(self):
        return self.contact.contact_suspended()

    def contact_state(self, x: np.ndarray, dp_pa: float) -> "ContactState":
        return self.contact.contact_state(x, dp_pa)

    def _top_terms(self, x: np.ndarray, dp_pa: float, with_matrix: bool):
        return self.contact._top_terms(x, dp_pa, with_matrix)

    def contact_pressure_nodes(self, x: np.ndarray | None = None, dp_pa: float | None = None) -> np.ndarray:
        return self.contact.contact_pressure_nodes(x, dp_pa)

    def extra_point_fields(self, state: np.ndarray) -> dict:
        """Point fields for :func:`fem.export.state_fields`: ``contact pressure [Pa]`` of the
        last converged step of the sweep (the multipliers; :meth:`ContactTerm.contact_pressure_nodes`)."""
        if self.surface is None:
            return {}
        return {"contact pressure [Pa]": self.contact_pressure_nodes()}

    def reference_force_norm(self, dp_pa: float, length_m: float | None = None) -> float:
        """The residual scale of the larger of ΔP and P_l (the liquid load alone at ΔP = 0)."""
        return super().reference_force_norm(max(abs(float(dp_pa)), self.liquid_pressure_pa), length_m)

    # ------------------------------------------------------------------ measures
    def top_profiles(
        self, x: np.ndarray, stations_m: np.ndarray, lateral_m: np.ndarray, direction: str = "x"
    ) -> tuple[np.ndarray, np.ndarray]:
        """The deformed top surface along lateral lines: for each reference station s along the
        channel axis (``direction``) and lateral coordinate η, the current lateral coordinate
        and height of the material point (s, η, tm). Returns two ``(n_stations, n_lateral)``
        arrays [m] (the cross-section profiles of :mod:`cfd_surrogate.liquid_section`).
        """
        if direction not in ("x", "y"):
            raise ValueError(f"`direction` = {direction!r} is not one of ('x', 'y')")
        st = np.asarray(stations_m, dtype=float)
        la = np.asarray(lateral_m, dtype=float)
        S, E = np.meshgrid(st, la, indexing="ij")
        top = float(self.mesh.p[2].max())
        pts = np.stack([S.ravel(), E.ravel()] if direction == "x" else [E.ravel(), S.ravel()])
        pts = np.vstack([pts, np.full(pts.shape[1], top * (1.0 - 1e-12))])
        P = self.basis.probes(pts)
        u = [P @ x[c : self.n_u : 3] for c in range(3)]
        lat = (E.ravel() + (u[1] if direction == "x" else u[0])).reshape(S.shape)
        z = (top + u[2]).reshape(S.shape)
        return lat, z


def check_penetration(system: ContactSystem, state: ContactState, dp_pa: float, path=None, last_converged=None) -> None:
    """Raise :class:`ContactFailure` if ``state`` penetrates more than the bound · h."""
    if system.surface is None:
        return
    limit = system.penetration_bound * system.surface.depth_m
    if state.penetration_max_m > limit:
        last_dp, last_x = last_converged if last_converged is not None else (0.0, system.zero_state())
        raise ContactFailure(
            dp_pa,
            last_dp,
            last_x,
            [],
            path,
            f"contact failure: penetration {state.penetration_max_m * 1e6:.4g} µm exceeds "
            f"{100 * system.penetration_bound:g} % of the depth "
            f"({limit * 1e6:.4g} µm; contact pressure {state.contact_pressure_max_pa / 1e3:.4g} kPa)",
        )


# ---------------------------------------------------------------------------------------------
# sweeps with contact


@dataclass(frozen=True, eq=False)
class ContactSweep:
    """A :class:`fem.sweep.SweepResult` with the :class:`ContactState` of every converged step."""

    sweep: object
    states: tuple[ContactState, ...]
    linear_solver: object = None  # the sweep's solver (holds a factor near the end state)
    multipliers: tuple = ()  # the augmented-Lagrangian multipliers λ after each converged step

    @property
    def dp_pa(self) -> np.ndarray:
        return self.sweep.curve.dp_pa


class _PenetrationExceeded(Exception):
    """Internal: stops the load path at the first step beyond the penetration bound."""

    def __init__(self, failure: "ContactFailure") -> None:
        super().__init__(str(failure))
        self.failure = failure


def _build(
    system: ContactSystem,
    points: list,
    states: list,
    stop_reason: str,
    limit_pressure_pa: float | None,
    provenance: dict,
    timings: dict,
    linear_solver=None,
    multipliers=(),
) -> ContactSweep | None:
    """A :class:`ContactSweep` of the converged ``points`` (``None`` if fewer than two)."""
    if len(points) < 2:
        return None
    keys = ("volume_check_m3", "newton_iterations", "residual_norm", "min_det_F", "mean_J_minus_1", "seconds")
    curve = MembraneCurve(
        dp_pa=[p.dp_pa for p in points],
        delta_max_m=[p.delta_max_m for p in points],
        swept_volume_m3=[max(p.swept_volume_m3, 0.0) for p in points],
        delta_max_top_m=[p.delta_max_top_m for p in points],
        provenance=provenance,
        diagnostics={k: [getattr(p, k) for p in points] for k in keys},
        limit_pressure_pa=limit_pressure_pa,
        stop_reason=stop_reason,
    )
    res = SweepResult(curve, tuple(points), system, points[-1].state, timings)
    return ContactSweep(res, tuple(states), linear_solver, tuple(multipliers[: len(points)]))


def _augment(
    system: ContactSystem,
    step,
    lin,
    counters: dict,
    *,
    rtol: float,
    max_iterations: int,
    reuse_factorization: bool,
    max_uzawa: int,
    uzawa_stiffening: float,
    uzawa_target: float | None = None,
) -> ContactState:
    """The augmented-Lagrangian iterations at the load of a converged ``step`` (updated in
    place): λ ← p_c and re-solve while the penetration is above ``uzawa_target`` × h (default
    half the bound), then λ ← p_c with the penalty it was solved with (the next step starts soft
    again). Returns the step's :class:`ContactState`."""
    st = system.contact_state(step.x, step.dp_pa)
    h = system.surface.depth_m if system.surface is not None else 0.0
    target = 0.5 * system.penetration_bound if uzawa_target is None else float(uzawa_target)
    for k in range(max_uzawa):
        if system.surface is None or st.penetration_max_m <= target * h:
            break
        system.update_multipliers(step.x, step.dp_pa)
        system.penalty_factor = min(uzawa_stiffening ** (k + 1), 100.0)
        res = newton_solve(
            system,
            step.x,
            step.dp_pa,
            rtol=rtol,
            max_iterations=max_iterations,
            solver=lin,
            reuse_factorization=reuse_factorization,
            solver_has_factor=step.iterations > 0,
        )
        counters["uzawa_solves"] = counters.get("uzawa_solves", 0) + 1
        counters["uzawa_iterations"] = counters.get("uzawa_iterations", 0) + res.iterations
        if not res.converged:
            break  # keep the last converged state; the bound check decides
        step.x[:] = res.x
        step.iterations += res.iterations
        st = system.contact_state(step.x, step.dp_pa)
    system.update_multipliers(step.x, step.dp_pa)
    system.penalty_factor = 1.0
    return st


def sweep_contact(
    system: ContactSystem,
    dp_max_pa: float,
    dp_step_pa: float,
    *,
    solver: str = "auto",
    rtol: float = 1e-6,
    max_iterations: int = 30,
    max_cutbacks: int = 6,
    reuse_factorization: bool = True,
    max_uzawa: int = 12,
    uzawa_stiffening: float = 1.0,
    predictor_order: int = 0,
    on_step=None,
    provenance: dict | None = None,
) -> ContactSweep:
    """Pressure sweep 0 → ``dp_max_pa`` of a :class:`ContactSystem` (the measures of
    :func:`fem.sweep.sweep_membrane` plus a :class:`ContactState` per converged step).

    After every converged step the contact pressures become the multipliers
    (:meth:`ContactSystem.update_multipliers`, augmented Lagrangian); while the penetration is
    above half the bound the step is re-solved at the same load with the updated multipliers (at
    most ``max_uzawa`` Uzawa iterations; ``uzawa_stiffening`` > 1 raises ε by that factor per
    re-solve, which diverged on the push-up example: default 1), then its penetration is checked
    (:func:`check_penetration`) and the multipliers carried to the next step. One linear solver
    serves the path, the re-solves and :func:`touch_pressure` (``ContactSweep.linear_solver``).
    The predictor is the last converged state (``predictor_order=0``): an extrapolation of the
    free bulge carries the face through the ceiling (measured on the push-up example, 0–10 kPa,
    ζ = 1e-3: order 2 starts the step after first contact at 190× the load's residual and
    takes 117 CPU s, order 0 85 CPU s).

    Raises
    ------
    ContactFailure
        At the first converged step beyond the penetration bound; ``partial_result`` is the
        :class:`ContactSweep` of the steps before it (``None`` if fewer than two), like a
        diverged step.
    fem.newton.LoadStepDidNotConverge
        A diverged step; ``partial_result`` as above.
    """
    t0 = time.perf_counter()
    targets = pressure_targets(dp_max_pa, dp_step_pa)
    system.reset_multipliers()
    # one linear solver for the path, the Uzawa re-solves and the touch search: one symbolic
    # analysis, and the re-solves start from the factor of the converged step (modified Newton)
    lin = make_solver(solver) if isinstance(solver, str) else solver
    measures = MembraneMeasures(system, system.copies)
    states: list[ContactState] = []
    points: list = []
    multipliers: list[np.ndarray] = []
    counters = {"uzawa_solves": 0, "uzawa_iterations": 0}
    prov = {
        "n_dofs": system.n_dofs,
        "n_free_dofs": system.n_free,
        "rtol": rtol,
        "contact": type(system.surface).__name__ if system.surface is not None else "none",
        "liquid_pressure_pa": system.liquid_pressure_pa,
        "penetration_target": system.penetration_target,
        "penetration_bound": system.penetration_bound,
        "ramp_fraction": system.ramp_fraction,
        **dict(provenance or {}),
    }

    def record(step) -> None:
        last = (points[-1].dp_pa, points[-1].state) if points else None
        st = _augment(
            system,
            step,
            lin,
            counters,
            rtol=rtol,
            max_iterations=max_iterations,
            reuse_factorization=reuse_factorization,
            max_uzawa=max_uzawa,
            uzawa_stiffening=uzawa_stiffening,
        )
        multipliers.append(system._lam.copy())
        try:
            check_penetration(system, st, step.dp_pa, None, last)
        except ContactFailure as failure:
            raise _PenetrationExceeded(failure) from None
        jac = system.jacobian_measures(step.x)
        point = SweepPoint(
            dp_pa=step.dp_pa,
            delta_max_m=measures.delta_max_m(step.x),
            delta_max_top_m=measures.delta_max_top_m(step.x),
            swept_volume_m3=measures.swept_volume_m3(step.x),
            volume_check_m3=measures.volume_check_m3(step.x),
            newton_iterations=step.iterations,
            residual_norm=step.relative_residual,
            min_det_F=jac["min_det_F"],
            mean_J_minus_1=jac["mean_J_minus_1"],
            seconds=step.seconds,
            state=step.x,
        )
        states.append(st)
        points.append(point)
        if on_step is not None:
            on_step(point)

    def timings():
        return {
            "total": time.perf_counter() - t0,
            "newton_iterations": float(sum(p.newton_iterations for p in points)),
            **{k: float(v) for k, v in counters.items()},
        }

    try:
        path = solve_load_path(
            system,
            targets,
            solver=lin,
            rtol=rtol,
            max_iterations=max_iterations,
            predictor_order=predictor_order,
            max_cutbacks=max_cutbacks,
            reuse_factorization=reuse_factorization,
            on_step=record,
        )
    except _PenetrationExceeded as stop:
        failure = stop.failure
        failure.partial_result = _build(
            system, points, states, "contact failure", None, prov, timings(), multipliers=multipliers
        )
        raise failure from None
    except LoadStepDidNotConverge as exc:
        exc.partial_result = _build(
            system, points, states, "did not converge", None, prov, timings(), multipliers=multipliers
        )
        raise
    out = _build(
        system,
        points,
        states,
        path.stop_reason,
        path.limit_pressure_pa,
        prov,
        {**timings(), "cutbacks": float(path.cutbacks)},
        lin,
        multipliers,
    )
    if out is None:
        raise LoadStepDidNotConverge(
            targets[-1], points[-1].dp_pa, points[-1].state, [], path, "the path stopped before the first load step"
        )
    return out


def touch_pressure(
    system: ContactSystem, result: ContactSweep, *, rtol: float = 1e-4, newton_rtol: float = 1e-8, solver=None
) -> float | None:
    """The pressure of first contact [Pa]; ``None`` if the sweep never touches.

    Before first contact the solution is the free one, so the touch pressure is the root of
    g_min(ΔP), the smallest gap of the *free* solution over the contact quadrature points
    (contact suspended, :meth:`ContactSystem.contact_suspended`), between the last step without
    and the first step with contact. Found by the Illinois variant of regula falsi (Dahlquist &
    Björck, *Numerical Methods*, §6.2.3) to ``rtol`` in ΔP; each trial is a modified-Newton solve
    with the sweep's solver from the interpolated free states of the bracket.
    """
    pts = result.sweep.points
    on = [s.penetration_max_m > 0.0 for s in result.states]
    if not any(on):
        return None
    i = on.index(True)
    if i == 0:
        return float(pts[0].dp_pa)
    lin = solver if solver is not None else (result.linear_solver or make_solver("auto"))
    saved = system._lam
    system.reset_multipliers()  # before first contact every multiplier is 0
    try:
        with system.contact_suspended():
            return _touch_root(
                system,
                lin,
                float(pts[i - 1].dp_pa),
                pts[i - 1].state,
                float(pts[i].dp_pa),
                pts[i].state,
                rtol,
                newton_rtol,
            )
    finally:
        system._lam = saved


def _free_solve(system, lin, guess, dp, newton_rtol, lo):
    res = newton_solve(
        system,
        guess,
        dp,
        rtol=newton_rtol,
        max_iterations=25,
        solver=lin,
        reuse_factorization=True,
        solver_has_factor=getattr(lin, "_K", None) is not None,
    )
    if not res.converged:
        raise ContactFailure(
            dp,
            lo[0],
            lo[1],
            res.residual_norms,
            None,
            f"contact failure: the touch-pressure search did not converge ({res.reason})",
        )
    return res.x


def _touch_root(system, lin, lo, x_lo, hi, x_hi, rtol, newton_rtol):
    a, xa = lo, x_lo
    fa = float(system.gap(xa).min())
    b = hi
    xb = _free_solve(system, lin, x_hi, b, newton_rtol, (lo, x_lo))
    fb = float(system.gap(xb).min())
    if not (fa > 0.0 and fb <= 0.0):
        return 0.5 * (a + b)  # no sign change of the free gap: the bracket's midpoint
    side = 0
    for _ in range(60):
        c = b - fb * (b - a) / (fb - fa)
        c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
        xc = _free_solve(system, lin, xa + (xb - xa) * (c - a) / (b - a), c, newton_rtol, (lo, x_lo))
        fc = float(system.gap(xc).min())
        slope = (fb - fa) / (b - a)
        if fc > 0.0:
            a, fa, xa = c, fc, xc
            if side < 0:
                fb *= 0.5
            side = -1
        else:
            b, fb, xb = c, fc, xc
            if side > 0:
                fa *= 0.5
            side = 1
        if b - a <= rtol * b or abs(fc / slope) <= 0.5 * rtol * c:
            return c
    return 0.5 * (a + b)


def solve_contact_at(
    system: ContactSystem,
    result: ContactSweep,
    index: int,
    dp_pa: float,
    *,
    x0: np.ndarray | None = None,
    lam0: np.ndarray | None = None,
    dp0_pa: float | None = None,
    solver=None,
    rtol: float = 1e-6,
    max_iterations: int = 30,
    max_cutbacks: int = 6,
    max_uzawa: int = 12,
    uzawa_target: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The contact state at ``dp_pa`` on the sweep's path, solved like a step of
    :func:`sweep_contact` (Newton with cutbacks, then the augmented-Lagrangian re-solves) from
    the converged step ``index`` (its state and multipliers) or from ``x0``/``lam0`` at
    ``dp0_pa``. Returns ``(x, λ)``; the system's multipliers are left at λ. Raises
    :class:`fem.newton.LoadStepDidNotConverge` if the step does not converge."""
    lin = solver if solver is not None else (result.linear_solver or make_solver("auto"))
    if x0 is None:
        x0, lam0, dp0_pa = result.sweep.points[index].state, result.multipliers[index], result.sweep.points[index].dp_pa
    system._lam = np.array(lam0, dtype=float, copy=True)
    counters: dict = {}

    def aug(step) -> None:
        _augment(
            system,
            step,
            lin,
            counters,
            rtol=rtol,
            max_iterations=max_iterations,
            reuse_factorization=True,
            max_uzawa=max_uzawa,
            uzawa_stiffening=1.0,
            uzawa_target=uzawa_target,
        )

    path = solve_load_path(
        system,
        [float(dp0_pa), float(dp_pa)],
        x0=np.array(x0, copy=True),
        solver=lin,
        rtol=rtol,
        max_iterations=max_iterations,
        predictor_order=0,
        max_cutbacks=max_cutbacks,
        reuse_factorization=True,
        on_step=aug,
    )
    last = path.steps[-1]
    if abs(last.dp_pa - dp_pa) > 1e-9 * max(abs(dp_pa), 1.0):
        raise LoadStepDidNotConverge(
            dp_pa, last.dp_pa, last.x, [], path, f"the path stopped at {last.dp_pa:.6g} Pa before {dp_pa:.6g} Pa"
        )
    return last.x, system._lam.copy()


@dataclass(frozen=True)
class Transition:
    """Where a measure of the contact state crosses its threshold on the path (Pa): ``dp_pa``
    with the bracket ``[low_pa, high_pa]`` that holds it (``high_pa − low_pa`` ≤ the tolerance
    asked for, or the regula-falsi estimate's own bound), and the number of trial solves."""

    dp_pa: float
    low_pa: float
    high_pa: float
    trials: int

    @property
    def half_width_pa(self) -> float:
        return 0.5 * (self.high_pa - self.low_pa)


def locate_transition(
    system: ContactSystem,
    result: ContactSweep,
    index: int,
    value,
    *,
    method: str = "bisection",
    tol_pa: float = 10.0,
    max_trials: int = 40,
    solver=None,
    uzawa_target: float | None = None,
    max_uzawa: int = 12,
) -> Transition:
    """The pressure in (p[index−1], p[index]] where ``value(x)`` first reaches 0 from below
    (``value`` < 0 at step index−1, ≥ 0 at step index; it may be +inf), each trial a contact
    solve of :func:`solve_contact_at` from the current lower end of the bracket (its state and
    multipliers: the path is followed upward).

    ``method = "bisection"``: halve the bracket until it is ≤ ``tol_pa`` (for a measure that
    stays at its threshold past the root, e.g. −open area: the first load with no open area);
    the estimate is the bracket's midpoint. ``"regula_falsi"``: Illinois regula falsi (Dahlquist
    & Björck §6.2.3) on a measure that passes through 0 smoothly (e.g. ln R/R_open − ln ratio),
    bisection while an end is infinite; stops when the bracket or the estimate's correction is
    ≤ ``tol_pa``. The system's multipliers are restored afterwards. ``uzawa_target``,
    ``max_uzawa``: the augmented-Lagrangian re-solves of each trial (:func:`solve_contact_at`).
    """
    if method not in ("bisection", "regula_falsi"):
        raise ValueError(f"`method` = {method!r} is not one of ('bisection', 'regula_falsi')")
    pts = result.sweep.points
    if not 0 < index < len(pts):
        raise ValueError(f"`index` = {index} is outside 1 … {len(pts) - 1}")
    lin = solver if solver is not None else (result.linear_solver or make_solver("auto"))
    saved = system._lam
    a, xa, la = float(pts[index - 1].dp_pa), pts[index - 1].state, result.multipliers[index - 1]
    b = float(pts[index].dp_pa)
    fa, fb = float(value(xa)), float(value(pts[index].state))
    if not (fa < 0.0 <= fb):
        raise ValueError(f"the measure does not cross 0 between steps {index - 1} and {index} ({fa:g}, {fb:g})")
    trials, side, c = 0, 0, 0.5 * (a + b)
    try:
        while trials < max_trials and b - a > tol_pa:
            if method == "regula_falsi" and np.isfinite(fb):
                c = b - fb * (b - a) / (fb - fa)
                c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
            else:
                c = 0.5 * (a + b)
            xc, lc = solve_contact_at(
                system,
                result,
                index,
                c,
                x0=xa,
                lam0=la,
                dp0_pa=a,
                solver=lin,
                uzawa_target=uzawa_target,
                max_uzawa=max_uzawa,
            )
            fc = float(value(xc))
            trials += 1
            slope = (fb - fa) / (b - a) if np.isfinite(fb) else None
            if fc < 0.0:
                a, fa, xa, la = c, fc, xc, lc
                if method == "regula_falsi" and side < 0:
                    fb *= 0.5
                side = -1
            else:
                b, fb = c, fc
                if method == "regula_falsi" and side > 0:
                    fa *= 0.5
                side = 1
            if (
                method == "regula_falsi"
                and slope is not None
                and np.isfinite(fc)
                and slope > 0
                and abs(fc / slope) <= 0.5 * tol_pa
            ):
                return Transition(c, a, b, trials)
    finally:
        system._lam = saved
    return Transition(0.5 * (a + b) if method == "bisection" else c, a, b, trials)
