"""DOF maps of :class:`fem.forms.MembraneSystem`: full and free vectors, the natural scale of each
DOF, and the fixed sparsity pattern of the free-DOF tangent that extra terms add into."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import scipy.sparse as sp

from pneumact_common.checks import check_integer

__all__ = ["DEFAULT_CONSTRAINTS", "DofMaps", "MembraneBoundaries", "PatternEntries"]

#: Boundary name → constrained displacement components (0 = x, 1 = y, 2 = z) for the quarter
#: membrane of :mod:`fem.mesh`.
DEFAULT_CONSTRAINTS: Mapping[str, tuple[int, ...]] = {
    "symmetry_x": (0,),
    "symmetry_y": (1,),
    "clamped": (0, 1, 2),
}


@dataclass(frozen=True)
class MembraneBoundaries:
    """The boundaries of :class:`fem.forms.MembraneSystem`.

    Attributes
    ----------
    constraints
        Boundary name → fixed displacement components (0 = x, 1 = y, 2 = z); default
        :data:`DEFAULT_CONSTRAINTS`.
    pressure_face
        Name of the loaded boundary (default ``"pressure_face"``).
    facet_intorder
        Quadrature order on the pressure face (an integer ≥ 1; default 4: exact for the follower
        load and for the swept volume of the P2 surface).
    """

    constraints: Mapping[str, tuple[int, ...]] = field(default_factory=lambda: dict(DEFAULT_CONSTRAINTS))
    pressure_face: str = "pressure_face"
    facet_intorder: int = 4

    def __post_init__(self) -> None:
        if not isinstance(self.constraints, Mapping) or not all(
            isinstance(name, str) and all(c in (0, 1, 2) and not isinstance(c, bool) for c in comps)
            for name, comps in self.constraints.items()
        ):
            raise ValueError(
                f"`constraints` = {self.constraints!r} is outside the allowed range: "
                "boundary names → components among 0, 1, 2"
            )
        if not (isinstance(self.pressure_face, str) and self.pressure_face):
            raise ValueError(f"`pressure_face` = {self.pressure_face!r} must be a boundary name")
        check_integer("facet_intorder", self.facet_intorder, 1)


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


class DofMaps:
    """Full ↔ free DOF vectors, DOF scales and the tangent's sparsity pattern (a mixin of
    :class:`fem.forms.MembraneSystem`, which sets ``n_dofs``, ``n_u``, ``free_dofs``, ``material``,
    ``mesh``, ``_unit_dead_load``, ``_pattern`` and ``_fpattern``)."""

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

    def _facet_matrix(self, Ke: np.ndarray) -> sp.csr_matrix:
        take, pos = self._fpattern
        pat = self._pattern
        data = np.bincount(pos, weights=Ke.ravel()[take], minlength=pat.indices.size)
        return sp.csr_matrix((data, pat.indices, pat.indptr), shape=(pat.n, pat.n))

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
