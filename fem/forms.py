r"""Discrete residual and consistent tangent of the pressurised neo-Hookean membrane.

Weak form (reference configuration Ω₀, Holzapfel 2000, §8.4). Unknowns: displacement u (P2,
vector) and, for the mixed formulation, the pressure field p (P1, continuous: Taylor–Hood P2/P1,
inf-sup stable, Brezzi & Fortin 1991). With the perturbed-Lagrangian energy of
:mod:`fem.material`, the residuals are

.. math::

    r_u(\mathbf v) &= \int_{\Omega_0} \big(\mathbf P_\mathrm{iso}(\mathbf F) + p\,\mathrm{cof}\,\mathbf F\big)
                      : \nabla_0\mathbf v\,\mathrm dV - f_\mathrm{ext}(\mathbf v), \\
    r_p(q)        &= \int_{\Omega_0} \Big(J - 1 - \frac{p}{\kappa}\Big)\,q\,\mathrm dV,

and the tangent blocks

.. math::

    K_{uu} &= \int \nabla_0\mathbf v : \big(\mathbb A_\mathrm{iso} + p\,\partial_{\mathbf F}\mathrm{cof}\,\mathbf F\big)
              : \nabla_0\delta\mathbf u\,\mathrm dV - K_\mathrm{ext}, \qquad
    K_{up} = \int q\,\mathrm{cof}\,\mathbf F : \nabla_0\mathbf v\,\mathrm dV = K_{pu}^\mathsf T, \\
    K_{pp} &= -\frac{1}{\kappa}\int q\,\delta p\,\mathrm dV .

The displacement-only formulation (``formulation="displacement"``, P1 or P2) uses the full
stress P = ∂ψ/∂F and tangent 𝔸 instead; it locks at ν → 0.5 and is kept for the locking test.

Pressure load on the chamber face Γ₀ (reference outward normal N, here −e_z): the gas pressure
Δp pushes on the face, traction −Δp n da. *Follower* load (default) acts on the deformed face,
n da = cof F · N dA (Nanson, Holzapfel 2000, eq. 2.54):

.. math::

    f_\mathrm{ext}(\mathbf v) = -\Delta p \int_{\Gamma_0} \mathbf v\cdot\mathrm{cof}\,\mathbf F\,\mathbf N\,\mathrm dA,
    \qquad
    K_\mathrm{ext}[\mathbf v, \delta\mathbf u] = -\Delta p \int_{\Gamma_0} v_i\,
        \varepsilon_{imk}\varepsilon_{IMK} F_{kK} N_I\,\partial_M\delta u_m\,\mathrm dA,

a non-symmetric tangent (the load depends on the in-plane derivatives of u only). *Dead* load
uses the reference face: f_ext = −Δp ∫ v·N dA, K_ext = 0.

Implementation. :class:`MembraneSystem` keeps scikit-fem for what it does well (P2/P1 bases,
quadrature, DOF maps, boundary DOFs) and evaluates the element residuals and matrices itself:
basis gradients at the quadrature points are taken once from :class:`skfem.CellBasis` and
:class:`skfem.FacetBasis`, element matrices are batched ``numpy.matmul``/``einsum`` over all
elements, and the sparse matrix of the *free* DOFs is filled by one ``bincount`` into a CSR
structure computed once. This is the per-Newton-iteration path. The generic scikit-fem forms
:func:`skfem_internal_forms` and :func:`skfem_follower_forms` are an independent implementation
of the same tangent, used by the tests to check the fast kernels.

Material laws. The element kernel calls the material's vectorised ``isochoric_stress`` and
``isochoric_tangent`` (arrays ``(3, 3, *batch)``), ``pressure(J)`` and ``kappa_pa``
(:mod:`fem.material`), so any law with that interface plugs in (``kernel="auto"``: the generic
contraction of 𝔸_iso). Only an exact :class:`fem.material.NeoHooke` uses the faster structured
kernel, which is tested to give the same residual and tangent as the generic one.

Extra terms (contact, liquid pressure, springs). ``MembraneSystem(..., terms=[t1, t2, ...])``
adds, at every assembly, for each term ``t``:

- ``r_t, K_t = t.residual_and_tangent(x, dp_pa)`` (required): its residual contribution on the
  *free* DOFs (shape ``(n_free,)``, same sign convention as r = f_int − f_ext: a force pushing
  the membrane in +z enters with a minus sign) and its tangent ∂r_t/∂x_free as a scipy sparse
  ``(n_free, n_free)`` matrix, or ``None``. ``x`` is the full DOF vector (see the class notes;
  :meth:`MembraneSystem.expand` and ``free_dofs`` map between full and free vectors). K_t is
  added into the fixed sparsity pattern of the volume DOFs (:meth:`MembraneSystem.add_to_pattern`;
  or a :class:`PatternEntries` of values at positions computed once with
  :meth:`MembraneSystem.pattern_positions`, which skips the pattern search per assembly),
  so the linear solver's symbolic analysis is reused; every pair of DOFs sharing a tetrahedron
  is in it (facet terms are), others raise ``ValueError``.
- ``t.residual(x, dp_pa)`` (optional): residual only, used by the modified-Newton corrections
  instead of ``residual_and_tangent(...)[0]`` when the tangent is not needed.
- ``t.load_derivative(x, dp_pa)`` (optional): ∂r_t/∂Δp at fixed x on the free DOFs (e.g. a
  liquid load proportional to Δp), used for the path derivative dx/dΔp of the predictor and the
  dense output (:mod:`fem.load_path`); omitted means zero.

The Newton solver and the load stepper then see the terms through ``residual_and_tangent``,
``residual_free`` and ``load_derivative_free``, with no change. Facet quadrature data for such
terms are on the system: ``facet_basis`` (the pressure face), ``_fN``/``_fdN``/``_fdx``/
``_fnormal``/``_fudofs`` (shape values, gradients, weights, reference normals, DOFs per facet)
and ``deformation_gradient``/``_F_facet``.

Homogeneous Dirichlet conditions (symmetry planes, clamped faces) are imposed by removing the
constrained DOFs; all vectors and matrices returned by the ``*_free`` methods live on the free
DOFs.

References
----------
.. [1] G. A. Holzapfel, *Nonlinear Solid Mechanics*, Wiley 2000, §§ 2.2, 8.4.
.. [2] F. Brezzi, M. Fortin, *Mixed and Hybrid Finite Element Methods*, Springer 1991.
.. [3] J. Bonet, R. D. Wood, *Nonlinear Continuum Mechanics for Finite Element Analysis*,
   2nd ed., CUP 2008, §8.6 (follower pressure and its tangent).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import scipy.sparse as sp
import skfem
from skfem import BilinearForm, LinearForm
from skfem.helpers import ddot, dot, grad

from fem import compiled_kernel
from fem.linsolve import pardiso_threads
from fem.material import NeoHooke, cofactor, cofactor_derivative, determinant

__all__ = [
    "DEFAULT_CONSTRAINTS",
    "MembraneSystem",
    "PatternEntries",
    "skfem_internal_forms",
    "skfem_follower_forms",
]

#: Boundary name → constrained displacement components (0 = x, 1 = y, 2 = z) for the quarter
#: membrane of :mod:`fem.mesh`.
DEFAULT_CONSTRAINTS: Mapping[str, tuple[int, ...]] = {
    "symmetry_x": (0,),
    "symmetry_y": (1,),
    "clamped": (0, 1, 2),
}

_FORMULATIONS = ("mixed", "displacement")
_KERNELS = ("auto", "compiled", "structured", "generic")
_LOADS = ("follower", "dead")
_EPS = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPS[_i, _j, _k], _EPS[_i, _k, _j] = 1.0, -1.0
del _i, _j, _k


def as_skfem_mesh(mesh) -> skfem.MeshTet:
    """Accept a :class:`fem.mesh.MembraneMesh` (attribute ``.mesh``) or a bare ``skfem.MeshTet``."""
    m = getattr(mesh, "mesh", mesh)
    if not isinstance(m, skfem.MeshTet):
        raise TypeError(f"`mesh` must be a skfem.MeshTet or have one as `.mesh`, got {type(mesh).__name__}")
    return m


def check_load(load: str) -> str:
    """Validate the load model name (``"follower"`` or ``"dead"``)."""
    if load not in _LOADS:
        raise ValueError(f"`load` = {load!r} is not one of {_LOADS}")
    return load


@dataclass(frozen=True)
class PatternEntries:
    """A term's tangent as values at fixed positions of the system matrix's CSR data.

    ``positions`` come from :meth:`MembraneSystem.pattern_positions` (computed once by the
    term), ``values`` are added there (duplicates summed): the scatter of an extra facet or
    element term without a sparse matrix and a pattern search at every assembly.
    """

    positions: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class _Pattern:
    """CSR structure of the free-DOF matrix and the scatter map of the element entries.

    ``positions[e, r, c]`` is the position in the CSR data of entry (r, c) of element e's matrix
    (element DOF order), −1 where its row or column is constrained: int32, 12 MB at level 1.
    Built by SciPy's COO → CSR conversion (duplicates summed) and a blockwise binary search of
    each element entry in it (the earlier ``np.unique(..., return_inverse=True)`` of all 64-bit
    keys peaked at 148 MB at level 1).
    """

    indptr: np.ndarray
    indices: np.ndarray
    positions: np.ndarray  # (elements, nd, nd) int32
    n: int

    @classmethod
    def build(cls, edofs_free: np.ndarray, n: int, chunk: int = 256) -> "_Pattern":
        fe = np.asarray(edofs_free, dtype=np.int64)
        ne, nd = fe.shape
        # the structure: SciPy's COO → CSR conversion sums the duplicate (row, col) pairs in place
        valid = (fe[:, :, None] >= 0) & (fe[:, None, :] >= 0)
        rows = np.broadcast_to(fe[:, :, None], valid.shape)[valid].astype(np.int32)
        cols = np.broadcast_to(fe[:, None, :], valid.shape)[valid].astype(np.int32)
        S = sp.coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n, n)).tocsr()
        del rows, cols, valid
        S.sort_indices()
        keys = np.repeat(np.arange(n, dtype=np.int64), np.diff(S.indptr)) * n + S.indices
        # the position of every element entry, a block of elements at a time
        positions = np.full((ne, nd, nd), -1, dtype=np.int32)
        for start in range(0, ne, chunk):
            f = fe[start : start + chunk]
            ok = (f[:, :, None] >= 0) & (f[:, None, :] >= 0)
            k = f[:, :, None] * n + f[:, None, :]
            positions[start : start + chunk][ok] = np.searchsorted(keys, k[ok])
        return cls(S.indptr.astype(np.int32), S.indices.astype(np.int32), positions, n)

    @functools.cached_property
    def scatter(self) -> tuple[np.ndarray, np.ndarray]:
        """(flat indices of the kept element entries, their CSR positions) for ``np.bincount``
        (the numpy kernels' scatter; built on first use)."""
        flat = self.positions.ravel()
        take = np.flatnonzero(flat >= 0)
        return take, flat[take]

    def matrix(self, values: np.ndarray) -> sp.csr_matrix:
        take, position = self.scatter
        data = np.bincount(position, weights=values.ravel()[take], minlength=self.indices.size)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))


class MembraneSystem:
    """Residual, tangent and measures of the pressurised membrane on one mesh.

    Parameters
    ----------
    mesh
        :class:`fem.mesh.MembraneMesh` or :class:`skfem.MeshTet` (coordinates in m) with the
        named boundaries of ``constraints`` and ``pressure_face``.
    material
        :class:`fem.material.NeoHooke` or any law with its interface (module docstring).
    formulation
        ``"mixed"`` (P2/P1 Taylor–Hood u–p, default, locking-free) or ``"displacement"``
        (displacement only, order ``u_order``; locks as ν → 0.5).
    u_order
        Polynomial order of the displacement (2, or 1 with ``formulation="displacement"``).
    intorder
        Volume quadrature order (default 4, the 11-point rule). Order 2 (4 points) is exact for
        the linearised P2/P1 stiffness on affine tetrahedra and 2–3× cheaper, but at finite
        strain it lets the thin, strongly compressed elements at the clamped corner develop a
        spurious near-zero-energy mode: measured on the fem.mesh levels, the sweep stops with a
        local loss of stability at 161 kPa (level 1) and 110 kPa (level 2) with 4 points, and
        reaches the limit point (168 kPa, level 1) or 134 kPa (level 2) with 11 points, while
        δmax(80 kPa) changes by < 0.05 %.
    facet_intorder
        Quadrature order on the pressure face (default 4: exact for the follower load and for
        the swept volume of the P2 surface).
    constraints
        Boundary name → fixed displacement components (default :data:`DEFAULT_CONSTRAINTS`).
    pressure_face
        Name of the loaded boundary (default ``"pressure_face"``).
    kernel
        ``"auto"`` (default: ``"structured"`` for :class:`fem.material.NeoHooke`, ``"generic"``
        for any other law), ``"structured"`` or ``"generic"``.
    terms
        Extra residual/tangent terms (contact, liquid load, ...): see the module docstring.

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
        facet_intorder: int = 4,
        constraints: Mapping[str, tuple[int, ...]] = DEFAULT_CONSTRAINTS,
        pressure_face: str = "pressure_face",
        kernel: str = "auto",
        terms: Sequence[object] = (),
    ) -> None:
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
        elem = skfem.ElementTetP2() if u_order == 2 else skfem.ElementTetP1()
        self.basis = skfem.CellBasis(m, elem, intorder=self.intorder)
        self.pressure_basis = skfem.CellBasis(m, skfem.ElementTetP1(), intorder=self.intorder) if self.mixed else None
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
            self._Np = np.stack([np.asarray(pb.basis[b][0]) for b in range(4)], axis=-1)  # (e, q, 4)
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
    def zero_state(self) -> np.ndarray:
        """The stress-free reference state (all DOFs zero), full vector."""
        return np.zeros(self.n_dofs)

    def expand(self, x_free: np.ndarray) -> np.ndarray:
        """Full DOF vector from the free DOFs (constrained ones are zero)."""
        x = np.zeros(self.n_dofs)
        x[self.free_dofs] = x_free
        return x

    def dof_scale(self, length_m: float | None = None) -> np.ndarray:
        """Natural scale of each free DOF: a length for u (m), the shear modulus for p (Pa).

        Used by the Newton solver to make the mixed system dimensionless before the linear
        solve and the norms (u and p differ by ~10¹¹ in SI). Default length: the mesh height.
        """
        if length_m is None:
            length_m = float(np.ptp(self.mesh.p[2]))
        s = np.full(self.n_dofs, length_m)
        s[self.n_u :] = self.material.mu_pa
        return s[self.free_dofs]

    def reference_force_norm(self, dp_pa: float, length_m: float | None = None) -> float:
        """‖scaled dead-load vector‖ at ``max(|dp_pa|, 1e-6 μ)``: the residual norm scale."""
        s = self.dof_scale(length_m)
        scale = max(abs(dp_pa), 1e-6 * self.material.mu_pa)
        v = s * self._unit_dead_load[self.free_dofs]
        return float(np.sqrt(np.einsum("i,i->", v, v)) * scale)  # no BLAS: see fem.newton._norm

    # ------------------------------------------------------------------ kinematics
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

    def _contract_dN(self, T: np.ndarray) -> np.ndarray:
        """Σ_q Σ_J ∂_J N_a T_iJ for T ``(3, 3, e, q)`` (already weighted): ``(e, nb, 3)``."""
        ne, nq, nb, _ = self._dN.shape
        Tt = np.ascontiguousarray(T.transpose(2, 3, 1, 0)).reshape(ne, nq * 3, 3)  # (e, q J, i)
        return np.matmul(self._dNt, Tt)

    def _F_facet(self, x: np.ndarray) -> np.ndarray:
        ue = self._gather_u(x, self._fudofs)
        F = np.einsum("fai,fqaJ->iJfq", ue, self._fdN)
        F[0, 0] += 1.0
        F[1, 1] += 1.0
        F[2, 2] += 1.0
        return F

    def _p_volume(self, x: np.ndarray) -> np.ndarray:
        return np.einsum("eb,eqb->eq", x[self._pdofs], self._Np)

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
        Ke = np.empty((ne, 3 * nb + 4, 3 * nb + 4))
        Ke[:, : 3 * nb, : 3 * nb] = Kuu
        Ke[:, : 3 * nb, 3 * nb :] = Kup
        Ke[:, 3 * nb :, : 3 * nb] = np.swapaxes(Kup, 1, 2)
        Ke[:, 3 * nb :, 3 * nb :] = Kpp
        return re, Ke

    # ------------------------------------------------------------------ loads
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

    # ------------------------------------------------------------------ public assembly
    def internal_force(self, x: np.ndarray) -> np.ndarray:
        """Full internal-force vector [r_u (N); r_p (m³)] at state ``x`` (full vector)."""
        re, _ = self._internal(x, False)
        edofs = np.hstack([self._udofs, self._pdofs]) if self.mixed else self._udofs
        return np.bincount(edofs.ravel(), weights=re.ravel(), minlength=self.n_dofs)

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

    def _facet_matrix(self, Ke: np.ndarray) -> sp.csr_matrix:
        take, pos = self._fpattern
        pat = self._pattern
        data = np.bincount(pos, weights=Ke.ravel()[take], minlength=pat.indices.size)
        return sp.csr_matrix((data, pat.indices, pat.indptr), shape=(pat.n, pat.n))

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
            self._scatter = compiled_kernel.scatter_map(self._edofs_free, pat.positions)
        efree, positions = self._scatter
        r, data, jmin = compiled_kernel.assemble(
            np.ascontiguousarray(x, dtype=float),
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
            bool(with_matrix),
            self.assembly_threads,
        )
        if not jmin > 0.0:
            r[:] = np.nan
        K = sp.csr_matrix((data, pat.indices, pat.indptr), shape=(pat.n, pat.n)) if with_matrix else None
        return r, K

    def add_to_pattern(self, K: sp.csr_matrix, extra) -> None:
        """Add the sparse free-DOF matrix ``extra`` to ``K`` (a matrix of this system) in place.

        The sparsity pattern of ``K`` is fixed (so that the linear solver's symbolic analysis is
        reused); entries of ``extra`` outside it raise ``ValueError``. Every entry of a facet or
        element term whose DOFs share a tetrahedron is inside it.
        """
        if isinstance(extra, PatternEntries):
            K.data += np.bincount(extra.positions, weights=extra.values, minlength=K.data.size)
            return
        c = sp.coo_matrix(extra)
        if c.shape != K.shape:
            raise ValueError(f"extra tangent has shape {c.shape}, expected {K.shape}")
        if c.nnz == 0:
            return
        pos = self.pattern_positions(c.row, c.col)
        K.data += np.bincount(pos, weights=c.data, minlength=K.data.size)

    def pattern_positions(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Positions in the CSR data of this system's matrices of the free-DOF entries
        (``rows``, ``cols``) (for :class:`PatternEntries`); ``ValueError`` for an entry outside
        the fixed sparsity pattern."""
        if self._pattern_keys is None:
            pat = self._pattern
            self._pattern_keys = (
                np.repeat(np.arange(self.n_free, dtype=np.int64), np.diff(pat.indptr)) * self.n_free + pat.indices
            )
        key = np.asarray(rows, dtype=np.int64) * self.n_free + np.asarray(cols, dtype=np.int64)
        pos = np.searchsorted(self._pattern_keys, key)
        pos = np.minimum(pos, self._pattern_keys.size - 1)
        if not np.array_equal(self._pattern_keys[pos], key):
            raise ValueError("extra tangent has entries outside the sparsity pattern of the volume DOFs")
        return pos

    # ------------------------------------------------------------------ measures
    def deformation_gradient(self, x: np.ndarray) -> np.ndarray:
        """F at the volume quadrature points, ``(3, 3, elements, points)``."""
        return self._F_volume(x)

    def jacobian_measures(self, x: np.ndarray) -> dict[str, float]:
        """``min_det_F`` over the quadrature points and the volume change ∫(J − 1) dV / V₀."""
        J = determinant(self._F_volume(x))
        return {"min_det_F": float(J.min()), "mean_J_minus_1": float(((J - 1.0) * self._dx).sum() / self._vol0)}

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


# ---------------------------------------------------------------------------------------------
# Generic scikit-fem forms of the displacement formulation: an independent implementation of
# the same residual and tangent, used by the tests to check MembraneSystem's batched kernels.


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
