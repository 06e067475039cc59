"""Sparse direct solvers for the Newton tangent, behind one small interface.

The tangent is sparse, non-symmetric (follower load) and, for the mixed u–p formulation,
indefinite. :class:`LinearSolver` is the interface (``factorize``, ``solve``, optionally
``inertia``); :class:`PardisoSolver` (Intel MKL PARDISO through :mod:`pypardiso`, symbolic
analysis once per sparsity pattern, inertia when symmetric) and :class:`SuperLUSolver`
(:func:`scipy.sparse.linalg.splu`, always available) implement it; :func:`make_solver` builds one by
name (``"auto"``: PARDISO when it imports), :func:`available_solvers` lists them.

``docs/fem.md`` ("fem.linsolve") has the measurements behind the choice.
"""

from __future__ import annotations

import ctypes
import logging
import os
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from fem.cores import usable_cores
from pneumact_common.blas import single_thread_openblas

logger = logging.getLogger(__name__)

__all__ = [
    "LinearSolver",
    "SuperLUSolver",
    "PardisoSolver",
    "make_solver",
    "available_solvers",
    "is_symmetric",
    "SOLVERS",
    "PRECISIONS",
]

SOLVERS = ("auto", "pardiso", "superlu")
#: Arithmetic of :class:`PardisoSolver`'s factor (``precision``).
PRECISIONS = ("double", "single")


class LinearSolver(Protocol):
    """Factorise once, solve many right-hand sides."""

    name: str

    def factorize(self, K: sp.csr_matrix) -> None:
        """Factorise the square sparse matrix ``K`` (CSR), replacing any previous factor."""

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve K x = b with the current factor."""

    @property
    def inertia(self) -> tuple[int, int] | None:
        """(positive, negative) eigenvalue counts of the last factor if the solver provides them."""


def _point_pypardiso_at_mkl() -> None:
    """Tell pypardiso where MKL's runtime library is (``PYPARDISO_MKL_RT``, its documented
    setting) when it sits where the ``mkl`` wheel puts it, ``<prefix>/lib/libmkl_rt.so*``:
    otherwise every ``PyPardisoSolver()`` (one at import, one per solver) globs the whole
    ``<prefix>/lib`` tree for it, measured 0.4 s each. A value already set is kept."""
    if os.environ.get("PYPARDISO_MKL_RT"):
        return
    import glob
    import sys

    found = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")), key=len)
    if found:
        os.environ["PYPARDISO_MKL_RT"] = found[0]


def _pardiso_importable() -> bool:
    _point_pypardiso_at_mkl()
    try:
        import pypardiso  # noqa: F401
    except ImportError:
        return False
    return True


def available_solvers() -> tuple[str, ...]:
    """Names of the solvers that can be used here (``"superlu"`` always)."""
    return ("pardiso", "superlu") if _pardiso_importable() else ("superlu",)


class SuperLUSolver:
    """SciPy's SuperLU (``splu``), COLAMD column ordering."""

    name = "superlu"
    inertia = None  # LU gives no eigenvalue counts

    def __init__(self) -> None:
        self._lu = None

    def factorize(self, K: sp.csr_matrix) -> None:
        self._lu = spl.splu(sp.csc_matrix(K), permc_spec="COLAMD")

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self._lu is None:
            raise RuntimeError("SuperLUSolver.solve called before factorize")
        return self._lu.solve(np.asarray(b, dtype=float))


_MKL_DOMAIN_PARDISO = 4  # mkl_service.h


#: MKL's conditional numerical reproducibility (mkl_cbwr.h): MKL_CBWR_AUTO, and the thread count
#: PARDISO's CNR mode plans its factorisation for (iparm[33], 0-based): with both, a factor is
#: bit-for-bit the same on 1 or 2 threads (tests/fem/test_linsolve.py runs both in two processes).
_MKL_CBWR_AUTO = 2
CNR_THREADS = 2


def pardiso_threads(requested: int | None = None) -> int:
    """Threads for PARDISO (and the compiled element loop, :mod:`fem.compiled_kernel`):
    ``requested``, else ``MKL_NUM_THREADS`` if set (Dask's worker processes set it to 1), else
    min(:data:`CNR_THREADS`, the usable cores).

    The answer does not depend on the count: PARDISO runs in MKL's conditional numerical
    reproducibility mode (:func:`_set_pardiso_threads`), planned for :data:`CNR_THREADS` threads. (Before
    it did, a thread count chosen from the load average made two processes of one sweep differ by
    1e-7 in T63, so one thread was the default.)
    """
    if requested is not None:
        if requested < 1:
            raise ValueError(f"`threads` = {requested} must be ≥ 1")
        return int(requested)
    env = os.environ.get("MKL_NUM_THREADS", "").strip()
    if env.isdigit() and int(env) >= 1:
        return int(env)
    return max(1, min(CNR_THREADS, usable_cores()))


def _set_pardiso_threads(libmkl, threads: int) -> int:
    """Configure MKL once per process (changing the thread count while a PARDISO handle holds a
    factor crashes MKL): conditional numerical reproducibility (MKL_CBWR_AUTO, unless the
    ``MKL_CBWR`` environment variable chose a branch; it must precede every other MKL call),
    then the PARDISO domain's thread count. Returns the count in effect."""
    global _PARDISO_THREADS, _CNR
    if _PARDISO_THREADS is None:
        # Intel OpenMP threads spin for KMP_BLOCKTIME (default 200 ms) after each PARDISO phase,
        # holding both cores: numpy's OpenBLAS, which threads its level-1 calls on vectors of this
        # size, then waited for them (measured: np.linalg.norm of 11 401 values 5–8 ms right after a
        # factorisation instead of 4 µs; 224 such calls were 1.7 s of a 23 s level-1 sweep). 0 makes
        # them sleep at once; the environment is read when MKL loads its OpenMP runtime, at the
        # first PARDISO call below (a value the user set is kept).
        os.environ.setdefault("KMP_BLOCKTIME", "0")
        try:
            if not os.environ.get("MKL_CBWR"):
                libmkl.MKL_CBWR_Set.argtypes = [ctypes.c_int]
                libmkl.MKL_CBWR_Set.restype = ctypes.c_int
                _CNR = libmkl.MKL_CBWR_Set(_MKL_CBWR_AUTO) == 0  # MKL_CBWR_SUCCESS
            else:
                _CNR = True
        except AttributeError:
            _CNR = False
        if not _CNR:
            threads = 1  # no reproducibility mode: one thread, so that the answer is the machine's own
        try:
            libmkl.MKL_Domain_Set_Num_Threads.argtypes = [ctypes.c_int, ctypes.c_int]
            libmkl.MKL_Domain_Set_Num_Threads(int(threads), _MKL_DOMAIN_PARDISO)
            _PARDISO_THREADS = int(libmkl.MKL_Domain_Get_Max_Threads(_MKL_DOMAIN_PARDISO))
        except AttributeError:  # an MKL without the service functions: leave its default
            _PARDISO_THREADS = int(threads)
    return _PARDISO_THREADS


_CNR = False  # process-wide: MKL's reproducibility mode is on (set with the thread count)
_PARDISO_THREADS: int | None = None  # process-wide MKL setting, fixed at the first PARDISO use


class PardisoSolver:
    """MKL PARDISO via :mod:`pypardiso`.

    Symmetric matrices (the quarter-membrane tangent is symmetric: the follower pressure is
    conservative there, see tests/fem/test_forms_load.py) are factorised as *real symmetric
    indefinite* (mtype −2, upper triangle, Bunch–Kaufman pivoting with symmetric weighted
    matching and scaling, iparm 11 = 13 = 1, as MKL recommends for saddle-point matrices), which
    halves the factor and gives the matrix inertia (:attr:`inertia`). Other matrices use real
    non-symmetric LU (mtype 11, MKL defaults). Symmetry is detected once per sparsity pattern
    (‖K − Kᵀ‖_max ≤ 1e-12 ‖K‖_max) unless ``symmetric`` forces it.

    The symbolic analysis (phase 11) is redone only when the sparsity pattern changes; each
    :meth:`factorize` is then a numerical factorisation (phase 22) and each :meth:`solve` a
    substitution (phase 33), following the PARDISO phase protocol (MKL Developer Reference,
    "pardiso"). pypardiso's public ``factorize`` would redo the analysis every time, hence the
    direct phase calls through its ``_call_pardiso``.

    Threads: :func:`pardiso_threads` (up to 2; the factor is the same for any count, MKL's
    conditional numerical reproducibility mode), set once per process (:attr:`threads`).

    ``precision="single"`` factorises symmetric matrices (others stay double, MKL defaults) and
    substitutes in single precision (iparm 28 = 1, the
    matrix and vectors passed as float32; ``solve`` takes and returns float64): an approximate
    inverse, relative residual about 1e-5 on the membrane tangent, for modified Newton
    corrections and as the GMRES preconditioner of :mod:`fem.krylov`, at about 0.6 times the
    factorisation time and half the substitution time (``docs/fem.md``, "fem.linsolve").
    """

    name = "pardiso"

    def __init__(self, symmetric: bool | None = None, threads: int | None = None, precision: str = "double") -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"`precision` = {precision!r} is not one of {PRECISIONS}")
        _point_pypardiso_at_mkl()
        import pypardiso

        single_thread_openblas()
        self._pypardiso = pypardiso
        self.threads = _set_pardiso_threads(pypardiso.ps.libmkl, pardiso_threads(threads))
        self.precision = precision
        self._single: tuple[np.ndarray, np.ndarray] | None = None  # 1-based (ia, ja) of the single-precision calls
        self._single_on = False  # this handle's factor is single precision (symmetric matrices only)
        self._force = symmetric
        self._ps = None
        self._pattern: tuple[np.ndarray, np.ndarray] | None = None
        self._upper: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._K: sp.csr_matrix | None = None
        self.symmetric: bool | None = None

    def _new_handle(self, symmetric: bool):
        ps = self._pypardiso.PyPardisoSolver(mtype=-2 if symmetric else 11)
        if symmetric:
            for i, v in ((1, 1), (2, 2), (10, 8), (11, 1), (13, 1), (21, 1)):
                ps.set_iparm(i, v)  # custom iparm; METIS; pivot ε 1e-8; scaling; matching; BK pivots
        if _CNR:
            ps.iparm[33] = CNR_THREADS  # CNR mode planned for CNR_THREADS (pypardiso's set_iparm warns)
        self._single_on = self.precision == "single" and symmetric
        if self._single_on:
            ps.iparm[27] = 1
        return ps

    def _phase(self, phase: int, K: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        if self._single_on:
            return _call_single(self._ps, phase, K.data, *self._single, b)
        self._ps.set_phase(phase)
        return self._ps._call_pardiso(K, b)

    def factorize(self, K: sp.csr_matrix) -> None:
        K = sp.csr_matrix(K)
        if not K.has_sorted_indices:
            K.sort_indices()
        same = (
            self._pattern is not None
            and self._pattern[0].shape == K.indptr.shape
            and self._pattern[1].shape == K.indices.shape
            and np.array_equal(self._pattern[0], K.indptr)
            and np.array_equal(self._pattern[1], K.indices)
        )
        if not same:
            if self._force is None:
                symmetric = is_symmetric(K)
            else:
                symmetric = bool(self._force)
            if self._ps is not None:
                self._ps.free_memory(everything=True)
            self.symmetric = symmetric
            self._ps = self._new_handle(symmetric)
            if symmetric:
                rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
                keep = K.indices >= rows
                indptr = np.zeros(K.shape[0] + 1, dtype=K.indptr.dtype)
                np.cumsum(np.bincount(rows[keep], minlength=K.shape[0]), out=indptr[1:])
                self._upper = (keep, K.indices[keep].copy(), indptr)
        A = K
        if self.symmetric:
            keep, indices, indptr = self._upper
            A = sp.csr_matrix((K.data[keep], indices, indptr), shape=K.shape)
        if self._single_on:
            A = sp.csr_matrix((A.data.astype(np.float32), A.indices, A.indptr), shape=K.shape)
            if not same:
                self._single = ((A.indptr + 1).astype(np.int32), (A.indices + 1).astype(np.int32))
        else:
            self._ps._check_A(A)
        dummy = np.zeros((K.shape[0], 1), order="F")
        if not same:
            self._phase(11, A, dummy)
            self._pattern = (K.indptr.copy(), K.indices.copy())
        self._phase(22, A, dummy)
        self._K = A

    @property
    def inertia(self) -> tuple[int, int] | None:
        """(positive, negative) eigenvalue counts of the last symmetric factorisation, else None."""
        if not self.symmetric or self._ps is None:
            return None
        return int(self._ps.get_iparm(22)), int(self._ps.get_iparm(23))

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self._K is None:
            raise RuntimeError("PardisoSolver.solve called before factorize")
        b = np.asfortranarray(np.asarray(b, dtype=float))
        if self._single_on:
            return self._phase(33, self._K, b.astype(np.float32)).astype(float)
        return self._phase(33, self._K, b)


def _call_single(ps, phase: int, data: np.ndarray, ia: np.ndarray, ja: np.ndarray, b: np.ndarray) -> np.ndarray:
    """One PARDISO phase on the handle ``ps`` (iparm 28 = 1) with float32 ``data`` and ``b`` and
    the 1-based CSR index arrays ``ia``, ``ja`` (pypardiso's own call passes float64 only)."""
    b = np.asfortranarray(b, dtype=np.float32)
    x = np.zeros_like(b)
    error = ctypes.c_int32(0)
    i32 = ctypes.POINTER(ctypes.c_int32)
    ps._mkl_pardiso(
        ps.pt.ctypes.data_as(ctypes.POINTER(ps._pt_type[0])),
        ctypes.byref(ctypes.c_int32(1)),  # maxfct
        ctypes.byref(ctypes.c_int32(1)),  # mnum
        ctypes.byref(ctypes.c_int32(ps.mtype)),
        ctypes.byref(ctypes.c_int32(phase)),
        ctypes.byref(ctypes.c_int32(ia.size - 1)),
        data.ctypes.data_as(ctypes.c_void_p),
        ia.ctypes.data_as(i32),
        ja.ctypes.data_as(i32),
        ps.perm.ctypes.data_as(i32),
        ctypes.byref(ctypes.c_int32(1 if b.ndim == 1 else b.shape[1])),  # nrhs
        ps.iparm.ctypes.data_as(i32),
        ctypes.byref(ctypes.c_int32(0)),  # msglvl
        b.ctypes.data_as(ctypes.c_void_p),
        x.ctypes.data_as(ctypes.c_void_p),
        ctypes.byref(error),
    )
    if error.value != 0:
        raise RuntimeError(f"PARDISO (single precision) phase {phase} failed with error {error.value}")
    return x


def is_symmetric(K: sp.csr_matrix, rtol: float = 1e-12) -> bool:
    """‖K − Kᵀ‖_max ≤ ``rtol`` ‖K‖_max for a CSR matrix with sorted indices, with one transposed
    copy as the only large temporary (``abs(K − K.T)`` formed three: about 60 MB at level 1).
    A pattern that is not structurally symmetric counts as non-symmetric."""
    T = K.T.tocsr()
    T.sort_indices()
    if not (np.array_equal(T.indptr, K.indptr) and np.array_equal(T.indices, K.indices)):
        return False
    scale = float(np.max(np.abs(K.data))) if K.nnz else 0.0
    T.data -= K.data
    return bool(np.max(np.abs(T.data), initial=0.0) <= rtol * scale)


def make_solver(name: str = "auto", precision: str = "double", threads: int | None = None) -> LinearSolver:
    """A new solver: ``"auto"`` (PARDISO if importable, else SuperLU), ``"pardiso"`` or ``"superlu"``;
    ``precision`` (:data:`PRECISIONS`) of a PARDISO factor (SuperLU is always double); ``threads``
    of PARDISO (:func:`pardiso_threads`; fixed per process at the first PARDISO solver).

    Raises
    ------
    ValueError
        For an unknown name, or ``"pardiso"`` when :mod:`pypardiso` cannot be imported.
    """
    if name not in SOLVERS:
        raise ValueError(f"`solver` = {name!r} is not one of {SOLVERS}")
    single_thread_openblas()
    if name == "auto":
        name = "pardiso" if _pardiso_importable() else "superlu"
    if name == "pardiso":
        if not _pardiso_importable():
            raise ValueError("`solver` = 'pardiso' needs the pypardiso package, which cannot be imported here")
        return PardisoSolver(precision=precision, threads=threads)
    if precision not in PRECISIONS:
        raise ValueError(f"`precision` = {precision!r} is not one of {PRECISIONS}")
    return SuperLUSolver()
