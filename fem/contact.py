r"""Frictionless contact of the membrane's top face with a rigid counter-surface, and the liquid
pressure on that face: the terms the membrane system assembles.

The counter-surface is the ceiling of the liquid side, a height function z = s(x, y) of the
in-plane coordinates (reference frame of :mod:`fem.mesh`, top face at z = tm):

- :class:`Plane`: s = tm + h over the whole membrane (a liquid chamber, the doormat seat);
- :class:`ChannelCeiling`: a channel of width w centred on the membrane, axis along x or y, of
  depth h, ``"rectangular"`` (s = tm + h) or ``"rounded"`` (s = tm + h (1 − (2η/w)²), η the
  lateral coordinate); outside it the top face is bonded (:mod:`fem.support`).

The contact is a smoothed penalty (optionally with augmented-Lagrangian multipliers,
:class:`fem.contact_sweep.ContactOptions`), the liquid pressure a follower load on the top face
(``docs/fem.md``, "Contact", has the formulation, the choice of penalty and its references).
The terms are a :class:`ContactTerm` on the ``terms=`` hook of :class:`fem.forms.MembraneSystem`;
:class:`ContactSystem` is the membrane system with that term and the measures of the top face,
so :func:`fem.load_path.solve_load_path` uses it unchanged. Sweeps: :mod:`fem.contact_sweep`;
closing pressures between steps: :mod:`fem.contact_location`.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import skfem

from fem.contact_area import facet_lattice, negative_fraction, square_lattice
from fem.contact_step import STEP_PRESSURE_RATIO, check_step_pressure_ratio, step_fraction
from fem.contact_surfaces import ChannelCeiling, Plane
from fem.forms import MembraneSystem, PatternEntries, as_skfem_mesh, elements_of
from fem.load_path import LoadStepDidNotConverge
from fem.material import cofactor, cofactor_derivative
from pneumact_common.checks import check_integer

__all__ = [
    "PENETRATION_TARGET",
    "RAMP_FRACTION",
    "Plane",
    "ChannelCeiling",
    "ContactSettings",
    "ContactSystem",
    "ContactFailure",
    "ContactState",
    "ContactTerm",
    "check_penetration",
]

#: Defaults of the penalty ε = max(|ΔP|, P_l, 1 kPa)/(ζ h) and of the width δ₀ of its C¹ ramp
#: (:class:`ContactSettings`): ζ = 3e-5, δ₀ = 1e-6 h; where the contact pressure equals the load
#: the penetration is ζ h + δ₀/2 = 0.003 % of h (the ramp only rounds the penalty's kink at first
#: contact). ``docs/fem.md``, "Contact", has the measurements that chose them.
PENETRATION_TARGET = 3e-5
RAMP_FRACTION = 1e-6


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
        penetration_target: float = PENETRATION_TARGET,
        penetration_bound: float = 5e-3,
        ramp_fraction: float | None = RAMP_FRACTION,
        symmetry_copies: int = 4,
        area_subdivisions: int = 4,
        step_pressure_ratio: float | None = STEP_PRESSURE_RATIO,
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
        self.step_pressure_ratio = check_step_pressure_ratio(step_pressure_ratio)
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
        self.load_pa: float | None = None  # the load of the last converged step of a sweep (its contact field)
        self._bound = False

    def bind(self, system: MembraneSystem, top_face: str = "top_face", contact_intorder: int = 4) -> "ContactTerm":
        """Take the top-face quadrature data and DOF maps of ``system`` (once)."""
        m = as_skfem_mesh(system.mesh)
        if top_face not in (m.boundaries or {}):
            raise ValueError(f"boundary {top_face!r} is missing from the mesh (has {sorted(m.boundaries or {})})")
        quadratic, linear, _ = elements_of(m)
        elem = quadratic if system.u_order == 2 else linear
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
        lattice = square_lattice if isinstance(m, skfem.MeshHex) else facet_lattice
        pts, self._sub_tris = lattice(self.area_subdivisions)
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

    def step_fraction(self, x: np.ndarray, x_trial: np.ndarray) -> float:
        """The fraction of the correction ``x_trial − x`` to take (:func:`fem.contact_step.step_fraction`)
        with b = ``step_pressure_ratio`` · ζ h / (penalty factor), the depth at which the penalty's
        pressure ε b is that multiple of the load max(|ΔP|, P_l, 1 kPa); 1 without a limit, a
        surface or contact."""
        if self.step_pressure_ratio is None or self.surface is None or not self._contact_on:
            return 1.0
        b = self.step_pressure_ratio * self.penetration_target * self.surface.depth_m / self.penalty_factor
        return step_fraction(self.gap(x), self.gap(x_trial), b)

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
        (marching triangles; a quadrilateral facet of a hexahedral mesh is split into
        2 × ``area_subdivisions``² sub-triangles). With the augmented Lagrangian every point that carries contact
        pressure has g < 0 (ε φ(d̃) = λ gives −g = d̃ − λ/ε > 0), so this is the contact zone.
        """
        if self.surface is None:
            return 0.0
        g = self._gap(x, self._sN, self._sX)[0][:, self._sub_tris]  # (f, n², 3)
        frac = negative_fraction(g)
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
        a step of :func:`fem.contact_sweep.sweep_contact` they are its contact pressures (λ ← ε φ(d̃)).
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


@dataclass(frozen=True)
class ContactSettings:
    """The contact parameters of a :class:`ContactSystem` (checked by :class:`ContactTerm`).

    Attributes
    ----------
    penetration_target
        ζ of the penalty ε = max(|ΔP|, P_l, 1 kPa)/(ζ h) (0 < ζ ≤ 0.05; default
        :data:`PENETRATION_TARGET` = 3e-5: stiff enough that the pure penalty keeps the
        penetration a fraction of the bound and moves the closing pressures by less than their
        mesh error, soft enough for Newton with factor reuse; ``docs/fem.md``, "Contact").
    penetration_bound
        Largest penetration allowed at a converged step, a fraction of h (0 < bound ≤ 0.05;
        default 0.5 %).
    ramp_fraction
        Width δ₀ of the C¹ ramp as a fraction of h (0 < δ₀/h ≤ 2 × ``penetration_bound``;
        default :data:`RAMP_FRACTION` = 1e-6; ``None``: = ζ). A contact pressure p has the penetration d with
        ε φ(d) = p: √(2 δ₀ p/ε) below p = ε δ₀/2, p/ε + δ₀/2 above; the augmented Lagrangian
        converges to d = δ₀/2 where the contact is fully active.
    top_face
        Name of the contact boundary (default ``"top_face"``).
    contact_intorder
        Quadrature order on the top face (an integer ≥ 1; default 4).
    symmetry_copies
        Meshed part → full membrane (an integer ≥ 1; 4 for the quarter model).
    step_pressure_ratio
        A Newton correction is shortened so that it takes no point of the top face deeper than
        where the penalty's pressure would be this multiple of the load, ratio · ζ h
        (:meth:`ContactTerm.step_fraction`; 1 ≤ ratio ≤ 1e6, default
        :data:`STEP_PRESSURE_RATIO` = 100, i.e. 0.3 % of h with the default ζ; ``None``: full
        corrections). Only the iterates change: a converged state meets the same tolerance.
    """

    penetration_target: float = PENETRATION_TARGET
    penetration_bound: float = 5e-3
    ramp_fraction: float | None = RAMP_FRACTION
    top_face: str = "top_face"
    contact_intorder: int = 4
    symmetry_copies: int = 4
    step_pressure_ratio: float | None = STEP_PRESSURE_RATIO

    def __post_init__(self) -> None:
        ContactTerm(
            penetration_target=self.penetration_target,
            penetration_bound=self.penetration_bound,
            ramp_fraction=self.ramp_fraction,
            symmetry_copies=self.symmetry_copies,
            step_pressure_ratio=self.step_pressure_ratio,
        )  # the ranges of the penalty parameters, with their messages
        if not (isinstance(self.top_face, str) and self.top_face):
            raise ValueError(f"`top_face` = {self.top_face!r} must be a boundary name")
        for name in ("contact_intorder", "symmetry_copies"):
            check_integer(name, getattr(self, name), 1)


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
    settings
        :class:`ContactSettings` (penalty, penetration bound, ramp width, contact boundary and
        its quadrature); default ``ContactSettings()``.
    """

    def __init__(
        self,
        mesh,
        material,
        *,
        surface=None,
        liquid_pressure_pa: float = 0.0,
        settings: ContactSettings | None = None,
        terms=(),
        **kwargs,
    ) -> None:
        settings = ContactSettings() if settings is None else settings
        top_face, contact_intorder = settings.top_face, settings.contact_intorder
        term = ContactTerm(
            surface=surface,
            liquid_pressure_pa=liquid_pressure_pa,
            penetration_target=settings.penetration_target,
            penetration_bound=settings.penetration_bound,
            ramp_fraction=settings.ramp_fraction,
            symmetry_copies=settings.symmetry_copies,
            step_pressure_ratio=settings.step_pressure_ratio,
        )
        m = as_skfem_mesh(mesh)
        if top_face not in (m.boundaries or {}):
            raise ValueError(f"boundary {top_face!r} is missing from the mesh (has {sorted(m.boundaries or {})})")
        super().__init__(mesh, material, terms=(*terms, term), **kwargs)
        self.contact = term.bind(self, top_face, contact_intorder)
        self._probes: dict = {}  # (stations, lateral, direction) -> probe matrix of top_profiles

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
        """Point fields for :func:`fem.export.state_fields`: ``contact pressure [Pa]`` of
        ``state``, the last converged step of the sweep (:meth:`ContactTerm.contact_pressure_nodes`:
        the multipliers of the augmented Lagrangian, else the penalty's pressure at that step's load)."""
        if self.surface is None:
            return {}
        c = self.contact
        if np.any(c._lam > 0.0) or c.load_pa is None:
            return {"contact pressure [Pa]": self.contact_pressure_nodes()}
        return {"contact pressure [Pa]": self.contact_pressure_nodes(state, c.load_pa)}

    def step_limit(self, x: np.ndarray, dx_free: np.ndarray) -> float:
        """The fraction of the Newton correction ``dx_free`` (free DOFs) from ``x`` to take
        (:func:`fem.newton.newton_solve`'s hook; :meth:`ContactTerm.step_fraction`)."""
        trial = np.array(x, dtype=float, copy=True)
        trial[self.free_dofs] += dx_free
        return self.contact.step_fraction(x, trial)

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
        # the reference points are fixed: their element search and basis values are made once
        key = (st.tobytes(), la.tobytes(), direction)
        P = self._probes.get(key)
        if P is None:
            pts = np.stack([S.ravel(), E.ravel()] if direction == "x" else [E.ravel(), S.ravel()])
            pts = np.vstack([pts, np.full(pts.shape[1], top * (1.0 - 1e-12))])
            if len(self._probes) >= 8:
                self._probes.clear()
            P = self._probes[key] = self.basis.probes(pts)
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
