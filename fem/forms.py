r"""Discrete residual and consistent tangent of the pressurised hyperelastic membrane.

:class:`MembraneSystem` is the discrete system: displacement u (P2) and, for the mixed
formulation, pressure p (P1, Taylor–Hood), the follower or dead gas pressure on the chamber face,
homogeneous Dirichlet conditions by removing the constrained DOFs, and extra terms (contact,
liquid pressure, springs) added through ``terms=[...]`` at every assembly (each term gives
``residual_and_tangent(x, dp_pa)`` on the free DOFs, optionally ``residual`` and
``load_derivative``; :class:`PatternEntries` places its tangent in the fixed sparsity pattern).
The assembly is split by job: :mod:`fem.forms_dofs` (DOF maps, constraints, sparsity pattern),
:mod:`fem.forms_load` (pressure-load terms), :mod:`fem.forms_measures` (measures of a state).

``docs/fem.md`` ("fem.forms") has the weak form, the tangent blocks, the follower-load tangent,
the implementation notes and the extra-term contract, with their references (Holzapfel 2000;
Brezzi & Fortin 1991; Bonet & Wood 2008).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.sparse as sp
import skfem

from fem import compiled_kernel
from fem.forms_dofs import DEFAULT_CONSTRAINTS, DofMaps, MembraneBoundaries, PatternEntries, _Pattern
from fem.forms_load import PressureLoad, check_load
from fem.forms_measures import StateMeasures
from fem.linsolve import pardiso_threads
from fem.material import NeoHooke, cofactor, cofactor_derivative, determinant

__all__ = [
    "DEFAULT_CONSTRAINTS",
    "MembraneBoundaries",
    "MembraneSystem",
    "PatternEntries",
    "as_skfem_mesh",
    "check_load",
]


_FORMULATIONS = ("mixed", "displacement")
_KERNELS = ("auto", "compiled", "structured", "generic")
_EPS = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPS[_i, _j, _k], _EPS[_i, _k, _j] = 1.0, -1.0
del _i, _j, _k


def as_skfem_mesh(mesh) -> skfem.MeshTet | skfem.MeshHex:
    """Accept a :class:`fem.mesh.MembraneMesh` (attribute ``.mesh``) or a bare ``skfem.MeshTet``
    or ``skfem.MeshHex``."""
    m = getattr(mesh, "mesh", mesh)
    if not isinstance(m, (skfem.MeshTet, skfem.MeshHex)):
        raise TypeError(
            f"`mesh` must be a skfem.MeshTet or skfem.MeshHex or have one as `.mesh`, got {type(mesh).__name__}"
        )
    return m


def elements_of(m) -> tuple[skfem.Element, skfem.Element, skfem.Element]:
    """(quadratic, linear displacement, linear pressure) elements of the mesh's cell type:
    P2 / P1 / P1 on tetrahedra, Q2 / Q1 / Q1 on hexahedra (both Taylor–Hood pairs)."""
    if isinstance(m, skfem.MeshHex):
        return skfem.ElementHex2(), skfem.ElementHex1(), skfem.ElementHex1()
    return skfem.ElementTetP2(), skfem.ElementTetP1(), skfem.ElementTetP1()


class MembraneSystem(DofMaps, PressureLoad, StateMeasures):
    """Residual, tangent and measures of the pressurised membrane on one mesh.

    Parameters
    ----------
    mesh
        :class:`fem.mesh.MembraneMesh`, :class:`skfem.MeshTet` (P2/P1 elements) or
        :class:`skfem.MeshHex` (Q2/Q1, :mod:`fem.mesh_hex`), coordinates in m, with the named
        boundaries of ``boundaries``.
    material
        :class:`fem.material.NeoHooke` or any law with its interface (module docstring).
    formulation
        ``"mixed"`` (P2/P1 Taylor–Hood u–p, default, locking-free) or ``"displacement"``
        (displacement only, order ``u_order``; locks as ν → 0.5).
    u_order
        Polynomial order of the displacement (2, or 1 with ``formulation="displacement"``).
    intorder
        Volume quadrature order (default 4, the 11-point rule; why not 2: ``docs/fem.md``,
        "fem.forms").
    kernel
        ``"auto"`` (default: ``"structured"`` for :class:`fem.material.NeoHooke`, ``"generic"``
        for any other law), ``"structured"`` or ``"generic"``.
    terms
        Extra residual/tangent terms (contact, liquid load, ...): see the module docstring.
    boundaries
        :class:`fem.forms_dofs.MembraneBoundaries`: the constrained boundaries, the loaded face
        and its quadrature order (default ``MembraneBoundaries()``).

    Notes
    -----
    DOF layout of the full vector ``x``: ``x[3 s + c]`` is component ``c`` of the displacement
    at P2 node ``s`` (m); then, for the mixed formulation, ``x[n_u + v]`` is the pressure at
    vertex ``v`` (Pa).
    """

    def __init__(
        self,
        mesh,
        material: NeoHooke,
        *,
        formulation: str = "mixed",
        u_order: int = 2,
        intorder: int | None = None,
        kernel: str = "auto",
        terms: Sequence[object] = (),
        boundaries: MembraneBoundaries | None = None,
    ) -> None:
        faces = MembraneBoundaries() if boundaries is None else boundaries
        constraints, pressure_face, facet_intorder = faces.constraints, faces.pressure_face, faces.facet_intorder
        if kernel not in _KERNELS:
            raise ValueError(f"`kernel` = {kernel!r} is not one of {_KERNELS}")
        if kernel == "auto":
            if type(material) is not NeoHooke:
                kernel = "generic"
            elif formulation == "mixed" and compiled_kernel.available():
                kernel = "compiled"
            else:
                kernel = "structured"
        elif kernel in ("structured", "compiled") and type(material) is not NeoHooke:
            raise ValueError(
                f"`kernel` = {kernel!r} is the neo-Hookean kernel; {type(material).__name__} "
                "needs 'generic' (or 'auto')"
            )
        if kernel == "compiled":
            if formulation != "mixed":
                raise ValueError(
                    "`kernel` = 'compiled' is the mixed (P2/P1) kernel; the displacement "
                    "formulation needs 'structured' or 'generic'"
                )
            if not compiled_kernel.available():
                raise ValueError("`kernel` = 'compiled' needs numba, which cannot be imported here")
        self.kernel = kernel
        #: threads of the compiled element loop (:func:`fem.compiled_kernel.assemble`; the result
        #: does not depend on it): PARDISO's count (``MKL_NUM_THREADS``, else up to 2 usable cores)
        self.assembly_threads = pardiso_threads()
        for term in terms:
            if not callable(getattr(term, "residual_and_tangent", None)):
                raise TypeError(f"extra term {term!r} has no residual_and_tangent(x, dp_pa) method")
        self.terms = tuple(terms)
        if formulation not in _FORMULATIONS:
            raise ValueError(f"`formulation` = {formulation!r} is not one of {_FORMULATIONS}")
        if u_order not in (1, 2):
            raise ValueError(f"`u_order` = {u_order} is outside the allowed values 1, 2")
        if formulation == "mixed" and u_order != 2:
            raise ValueError("`u_order` must be 2 for the mixed (Taylor–Hood P2/P1) formulation")
        m = as_skfem_mesh(mesh)
        boundaries = m.boundaries or {}
        for name in list(constraints) + [pressure_face]:
            if name not in boundaries:
                raise ValueError(f"boundary {name!r} is missing from the mesh (has {sorted(boundaries)})")
        self.mesh = m
        self.material = material
        self.formulation = formulation
        self.u_order = u_order
        self.mixed = formulation == "mixed"
        self.intorder = 4 if intorder is None else int(intorder)
        quadratic, linear, pressure_element = elements_of(m)
        elem = quadratic if u_order == 2 else linear
        self.basis = skfem.CellBasis(m, elem, intorder=self.intorder)
        self.pressure_basis = skfem.CellBasis(m, pressure_element, intorder=self.intorder) if self.mixed else None
        self.facet_basis = skfem.FacetBasis(m, elem, facets=boundaries[pressure_face], intorder=facet_intorder)

        nb = self.basis.Nbfun
        self.n_nodes = self.basis.N
        self.n_u = 3 * self.n_nodes
        self.n_p = m.nvertices if self.mixed else 0
        self.n_dofs = self.n_u + self.n_p

        # basis data at quadrature points, (elements, points, functions, 3)
        # one array, two views: (elements, functions, points × 3) and (elements, points, functions, 3)
        ne_, nq_ = self.basis.dx.shape
        self._dNt = np.empty((ne_, nb, nq_ * 3))
        dN = self._dNt.reshape(ne_, nb, nq_, 3)
        for a in range(nb):
            dN[:, a] = np.moveaxis(self.basis.basis[a][0].grad, 0, -1)  # (3, e, q) → (e, q, 3)
        self._dN = dN.transpose(0, 2, 1, 3)
        self._dx = self.basis.dx  # (elements, points): weight × |det J|
        self._vol0 = float(self._dx.sum())
        sdofs = self.basis.element_dofs.T  # (elements, nb)
        self._udofs = (3 * sdofs[:, :, None] + np.arange(3)).reshape(sdofs.shape[0], 3 * nb)
        if self.mixed:
            pb = self.pressure_basis
            self._Np = np.stack([np.asarray(pb.basis[b][0]) for b in range(pb.Nbfun)], axis=-1)  # (e, q, np)
            self._pdofs = pb.element_dofs.T + self.n_u
            edofs = np.hstack([self._udofs, self._pdofs])
        else:
            edofs = self._udofs
        fb = self.facet_basis
        self._fN = np.stack([np.asarray(fb.basis[a][0]) for a in range(nb)], axis=-1)  # (f, q, nb)
        self._fdN = np.stack([fb.basis[a][0].grad for a in range(nb)], axis=-1).transpose(1, 2, 3, 0)
        self._fdx = fb.dx
        self._fnormal = fb.normals  # (3, f, q), outward reference normal
        fs = fb.element_dofs.T
        self._fudofs = (3 * fs[:, :, None] + np.arange(3)).reshape(fs.shape[0], 3 * nb)

        # constraints → free DOFs
        fixed = np.zeros(self.n_dofs, dtype=bool)
        sbasis_dofs = {name: self.basis.get_dofs(boundaries[name]).all() for name in constraints}
        for name, comps in constraints.items():
            for c in comps:
                if c not in (0, 1, 2):
                    raise ValueError(f"constraint component {c} for {name!r} is outside 0, 1, 2")
                fixed[3 * sbasis_dofs[name] + c] = True
        self.fixed = fixed
        self.free_dofs = np.flatnonzero(~fixed)
        self.n_free = self.free_dofs.size
        g2f = np.full(self.n_dofs, -1, dtype=np.int64)
        g2f[self.free_dofs] = np.arange(self.n_free)
        self._g2f = g2f
        fe = g2f[edofs]
        self._edofs_free = fe
        self._pattern = _Pattern.build(fe, self.n_free)
        # facet entries scattered into the same structure (a facet's DOFs are its tet's DOFs)
        ff = g2f[self._fudofs]
        rows, cols = np.broadcast_arrays(ff[:, :, None], ff[:, None, :])
        keep = (rows >= 0) & (cols >= 0)
        take = np.flatnonzero(keep.ravel())
        key = rows.ravel()[take] * self.n_free + cols.ravel()[take]
        pat = self._pattern
        ukey = np.repeat(np.arange(self.n_free, dtype=np.int64), np.diff(pat.indptr)) * self.n_free + pat.indices
        pos = np.searchsorted(ukey, key)
        assert np.array_equal(ukey[pos], key), "facet DOFs outside the volume sparsity pattern"
        self._fpattern = (take, pos)
        self._pattern_keys: np.ndarray | None = None  # row·n + col of the pattern, built when a term needs it
        self._scatter: tuple[np.ndarray, np.ndarray] | None = None  # compiled kernel's scatter map
        self._unit_dead_load = self._dead_load_vector(1.0)

    # ------------------------------------------------------------------ vectors and scaling

    def _contract_dN(self, T: np.ndarray) -> np.ndarray:
        """Σ_q Σ_J ∂_J N_a T_iJ for T ``(3, 3, e, q)`` (already weighted): ``(e, nb, 3)``."""
        ne, nq, nb, _ = self._dN.shape
        Tt = np.ascontiguousarray(T.transpose(2, 3, 1, 0)).reshape(ne, nq * 3, 3)  # (e, q J, i)
        return np.matmul(self._dNt, Tt)

    # ------------------------------------------------------------------ internal forces
    def _internal(self, x: np.ndarray, with_matrix: bool, kernel: str | None = None):
        """Element residuals (and matrices) of the internal forces.

        ``kernel="structured"`` (default) uses the structure of the neo-Hookean tangent: with
        m = μ J^(-2/3), I₁ = tr C, H = F⁻ᵀ and the per-node vectors g_a = F ∇N_a, h_a = H ∇N_a,

            ∇N_a·𝔸·∇N_b [i, k] = m δ_ik ∇N_a·∇N_b − (2m/3)(g_ai h_bk + h_ai g_bk)
                                 + (2m I₁/9 + p J + κ' J²) h_ai h_bk + (m I₁/3 − p J) h_ak h_bi,

        (p the mixed pressure and κ' = 0, or p = κ(J − 1) and κ' = κ for the displacement
        formulation), so the element matrix is a few batched matrix products of rank-3nq
        factors instead of a contraction with the 81-component 𝔸. ``kernel="generic"``
        contracts :meth:`NeoHooke.tangent` directly (reference for the tests).
        """
        kernel = self.kernel if kernel is None else kernel
        mat = self.material
        F = self._F_volume(x)
        dx = self._dx
        dN = self._dN
        ne, nq, nb, _ = dN.shape
        J = determinant(F)
        cof = cofactor(F)
        if self.mixed:
            p = self._p_volume(x)
            kap = 0.0
        else:
            p = mat.pressure(J)
            kap = mat.kappa_pa
        if kernel == "generic" or not with_matrix:
            # P = m (F − I₁/3 H) + p J H, contracted once with ∇N (the residual-only path)
            P = mat.isochoric_stress(F) + p * cof
            ru = self._contract_dN(P * dx).reshape(ne, 3 * nb)
        else:
            I1 = np.einsum("iJeq,iJeq->eq", F, F)
            m = mat.mu_pa * J ** (-2.0 / 3.0)
            H = cof / J
            g = np.matmul(dN, F.transpose(2, 3, 1, 0))  # (e, q, a, i) = Σ_J ∂_J N_a F_iJ
            h = np.matmul(dN, H.transpose(2, 3, 1, 0))
            # P:∇N_a = m (g_a − I₁/3 h_a) + p J h_a
            ru = np.einsum("eq,eqai->eai", dx * m, g) + np.einsum("eq,eqai->eai", dx * (p * J - m * I1 / 3.0), h)
            ru = ru.reshape(ne, 3 * nb)
        if self.mixed:
            rp = np.einsum("eq,eqb->eb", (J - 1.0 - p / mat.kappa_pa) * dx, self._Np)
            re = np.hstack([ru, rp])
        else:
            re = ru
        if not with_matrix:
            return re, None
        if kernel == "generic":
            A = mat.isochoric_tangent(F) + p * cofactor_derivative(F)
            if not self.mixed:
                A = A + kap * np.einsum("ij...,kl...->ijkl...", cof, cof)
            Aw = (A * dx).transpose(4, 5, 0, 2, 1, 3)  # (e, q, i, k, J, L)
            dN4 = dN[:, :, None, None]
            Kuu = np.matmul(np.matmul(dN4, Aw), np.swapaxes(dN4, -1, -2)).sum(axis=1)  # (e, i, k, a, b)
            Kuu = Kuu.transpose(0, 3, 1, 4, 2).reshape(ne, 3 * nb, 3 * nb)
        else:
            w_m = dx * m
            c1 = -2.0 / 3.0 * w_m
            c3 = dx * (2.0 / 9.0 * m * I1 + p * J + kap * J * J)
            c4 = dx * (m * I1 / 3.0 - p * J)
            g2 = g.reshape(ne, nq, 3 * nb)
            h2 = h.reshape(ne, nq, 3 * nb)
            # Σ_q c1 (g hᵀ + h gᵀ) + c3 h hᵀ as one product of stacked rank-one factors
            left = np.concatenate([c1[:, :, None] * g2, c1[:, :, None] * h2, c3[:, :, None] * h2], axis=1)
            right = np.concatenate([h2, g2, h2], axis=1)
            Kuu = np.matmul(np.swapaxes(left, 1, 2), right)
            # c4 h_ak h_bi: (a, k) × (b, i) outer products, then swap i ↔ k
            T4 = np.matmul(np.swapaxes(c4[:, :, None] * h2, 1, 2), h2).reshape(ne, nb, 3, nb, 3)
            K5 = Kuu.reshape(ne, nb, 3, nb, 3)
            K5 += T4.transpose(0, 1, 4, 3, 2)  # in place: avoids a strided copy
            # m δ_ik ∇N_a·∇N_b
            dNw = (dN * w_m[:, :, None, None]).transpose(0, 2, 1, 3).reshape(ne, nb, 3 * nq)
            lap = np.matmul(dNw, dN.transpose(0, 2, 1, 3).reshape(ne, nb, 3 * nq).transpose(0, 2, 1))
            for i in range(3):
                K5[:, :, i, :, i] += lap
        if not self.mixed:
            return re, Kuu
        # K_up[a i, b] = Σ_q w J h_ai N_b ; cof_iJ ∂_J N_a = J h_ai
        hJ = np.matmul(dN, (cof * dx).transpose(2, 3, 1, 0)).reshape(ne, nq, 3 * nb)
        Kup = np.matmul(np.swapaxes(hJ, 1, 2), self._Np)
        Kpp = -np.matmul(np.swapaxes(self._Np * (dx / mat.kappa_pa)[:, :, None], 1, 2), self._Np)
        npb = self._Np.shape[2]
        Ke = np.empty((ne, 3 * nb + npb, 3 * nb + npb))
        Ke[:, : 3 * nb, : 3 * nb] = Kuu
        Ke[:, : 3 * nb, 3 * nb :] = Kup
        Ke[:, 3 * nb :, : 3 * nb] = np.swapaxes(Kup, 1, 2)
        Ke[:, 3 * nb :, 3 * nb :] = Kpp
        return re, Ke

    # ------------------------------------------------------------------ public assembly
    def internal_force(self, x: np.ndarray) -> np.ndarray:
        """Full internal-force vector [r_u (N); r_p (m³)] at state ``x`` (full vector)."""
        re, _ = self._internal(x, False)
        edofs = np.hstack([self._udofs, self._pdofs]) if self.mixed else self._udofs
        return np.bincount(edofs.ravel(), weights=re.ravel(), minlength=self.n_dofs)

    def residual_free(self, x: np.ndarray, dp_pa: float, load: str = "follower") -> np.ndarray:
        """r = f_int − f_ext (+ the extra terms) on the free DOFs."""
        if self.kernel == "compiled":
            r, _ = self._compiled(x, False)
            r -= self.external_force(x, dp_pa, load)[self.free_dofs]
        else:
            r = (self.internal_force(x) - self.external_force(x, dp_pa, load))[self.free_dofs]
        for term in self.terms:
            residual = getattr(term, "residual", None)
            r += residual(x, dp_pa) if residual is not None else term.residual_and_tangent(x, dp_pa)[0]
        return r

    def load_derivative_free(self, x: np.ndarray, dp_pa: float, load: str = "follower") -> np.ndarray:
        """∂r/∂Δp at fixed x on the free DOFs: −f_ext(x, 1 Pa) plus the extra terms' ``load_derivative``.

        The path derivative is then dx/dΔp = −K⁻¹ ∂r/∂Δp (:mod:`fem.load_path`, :mod:`fem.dense`).
        """
        g = -self.external_force(x, 1.0, load)[self.free_dofs]
        for term in self.terms:
            derivative = getattr(term, "load_derivative", None)
            if derivative is not None:
                g += derivative(x, dp_pa)
        return g

    def residual_and_tangent(
        self, x: np.ndarray, dp_pa: float, load: str = "follower"
    ) -> tuple[np.ndarray, sp.csr_matrix]:
        """Residual r = f_int − f_ext and tangent K = ∂r/∂x, both on the free DOFs.

        Parameters
        ----------
        x
            Full DOF vector (see class notes).
        dp_pa
            Pressure load Δp in Pa.
        load
            ``"follower"`` or ``"dead"``.
        """
        check_load(load)
        if self.kernel == "compiled":
            r, K = self._compiled(x, True)
        else:
            re, Ke = self._internal(x, True)
            fe_dofs = self._edofs_free
            keep = fe_dofs >= 0
            r = np.bincount(fe_dofs[keep], weights=re[keep], minlength=self.n_free)
            K = self._pattern.matrix(Ke)
        if load == "dead":
            r -= dp_pa * self._unit_dead_load[self.free_dofs]
        else:
            fe, Kf = self._follower(x, dp_pa, True)
            ff = self._g2f[self._fudofs]
            keep = ff >= 0
            r -= np.bincount(ff[keep], weights=fe[keep], minlength=self.n_free)
            take, pos = self._fpattern
            K.data -= np.bincount(pos, weights=Kf.ravel()[take], minlength=K.data.size)
        for term in self.terms:
            rt, Kt = term.residual_and_tangent(x, dp_pa)
            r += rt
            if Kt is not None:
                self.add_to_pattern(K, Kt)
        return r, K

    def _compiled(self, x: np.ndarray, with_matrix: bool) -> tuple[np.ndarray, sp.csr_matrix | None]:
        """Internal-force residual on the free DOFs (and the tangent) by the compiled element loop
        (:mod:`fem.compiled_kernel`), filled straight into the fixed CSR structure. A state with
        det F ≤ 0 somewhere gives a non-finite residual (as the numpy kernels do)."""
        pat = self._pattern
        if self._scatter is None:
            self._scatter = compiled_kernel.scatter_map(self._edofs_free, pat.positions, self.basis.Nbfun)
        efree, positions = self._scatter
        elements = compiled_kernel.ElementArrays(
            self._udofs,
            self._pdofs,
            self._dN,
            self._Np,
            self._dx,
            float(self.material.mu_pa),
            float(self.material.kappa_pa),
            efree,
            positions,
            self.n_free,
            pat.indices.size,
        )
        r, data, jmin = compiled_kernel.assemble(
            np.ascontiguousarray(x, dtype=float), elements, bool(with_matrix), self.assembly_threads
        )
        if not jmin > 0.0:
            r[:] = np.nan
        K = sp.csr_matrix((data, pat.indices, pat.indptr), shape=(pat.n, pat.n)) if with_matrix else None
        return r, K
