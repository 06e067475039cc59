"""Linear solvers on the actual (scaled) membrane tangent: same solution, symmetry detection,
inertia against a dense eigenvalue count, name validation."""

import numpy as np
import pytest
import scipy.sparse as sp
from _fem_testmesh import quarter_box

from fem.forms import MembraneBoundaries, MembraneSystem
from fem.linsolve import PardisoSolver, SuperLUSolver, available_solvers, is_symmetric, make_solver
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)


def _scaled_tangent(system, dp=40e3):
    d = system.dof_scale()
    r, K = system.residual_and_tangent(system.zero_state(), dp)
    rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
    K.data *= d[rows] * d[K.indices]
    return K, -d * r


@pytest.fixture(scope="module")
def tangent():
    S = MembraneSystem(quarter_box(3, 2, 1), MAT)
    return S, *_scaled_tangent(S)


def test_superlu_solves(tangent):
    S, K, b = tangent
    s = SuperLUSolver()
    s.factorize(K)
    assert np.linalg.norm(K @ s.solve(b) - b) < 1e-10 * np.linalg.norm(b)


@pytest.mark.skipif("pardiso" not in available_solvers(), reason="pypardiso not importable")
@pytest.mark.parametrize("symmetric", [None, True, False])
def test_pardiso_matches_superlu_and_reuses_its_analysis(tangent, symmetric):
    S, K, b = tangent
    ref = SuperLUSolver()
    ref.factorize(K)
    p = PardisoSolver(symmetric=symmetric)
    for scale in (1.0, 2.0):  # a second factorisation with the same pattern, other values
        p.factorize(K * scale)
        np.testing.assert_allclose(p.solve(b), ref.solve(b) / scale, rtol=1e-8, atol=1e-12 * np.abs(ref.solve(b)).max())
    assert p.symmetric is (True if symmetric is None else symmetric)  # the quarter tangent is symmetric


@pytest.mark.skipif("pardiso" not in available_solvers(), reason="pypardiso not importable")
@pytest.mark.parametrize("symmetric", [True, False])
def test_single_precision_pardiso_is_an_approximate_inverse_with_the_same_inertia(tangent, symmetric):
    """A single-precision factor of the symmetric tangent: float64 in and out, a relative
    residual far below 1 (an approximate inverse for corrections and preconditioning) but not at
    double's round-off, the double factor's inertia, and a refactorisation of the same pattern
    with other values; a matrix factorised as non-symmetric stays double."""
    S, K, b = tangent
    double = PardisoSolver(symmetric=symmetric)
    double.factorize(K)
    p = PardisoSolver(symmetric=symmetric, precision="single")
    for scale in (1.0, 2.0):
        p.factorize(K * scale)
        y = p.solve(b)
        assert y.dtype == np.float64
        rel = np.linalg.norm(scale * (K @ y) - b) / np.linalg.norm(b)
        assert (1e-12 < rel < 1e-2) if symmetric else rel < 1e-10
    assert p.inertia == double.inertia
    assert p.symmetric is symmetric
    with pytest.raises(ValueError, match="precision"):
        PardisoSolver(precision="half")
    with pytest.raises(ValueError, match="precision"):
        make_solver("superlu", precision="half")


@pytest.mark.skipif("pardiso" not in available_solvers(), reason="pypardiso not importable")
def test_pardiso_inertia_equals_dense_eigenvalue_count(tangent):
    """Stable mixed tangent: exactly n_p negative eigenvalues (the pressure block −M/κ)."""
    S, K, b = tangent
    p = PardisoSolver()
    p.factorize(K)
    eig = np.linalg.eigvalsh(K.toarray())
    assert p.inertia == (int(np.sum(eig > 0)), int(np.sum(eig < 0)))
    assert p.inertia[1] == S.n_p


@pytest.mark.skipif("pardiso" not in available_solvers(), reason="pypardiso not importable")
def test_non_symmetric_tangent_is_detected():
    """Without the symmetry-plane constraints the follower tangent is non-symmetric → LU."""
    S = MembraneSystem(quarter_box(3, 2, 1), MAT, boundaries=MembraneBoundaries(constraints={"clamped": (0, 1, 2)}))
    K, b = _scaled_tangent(S)
    p = PardisoSolver()
    p.factorize(K)
    assert p.symmetric is False and p.inertia is None
    assert np.linalg.norm(K @ p.solve(b) - b) < 1e-10 * np.linalg.norm(b)


def test_is_symmetric():
    """Symmetric to round-off, numerically non-symmetric, structurally non-symmetric."""
    rng = np.random.default_rng(1)
    A = sp.random(40, 40, density=0.2, random_state=2, format="csr")
    S = (A + A.T).tocsr()
    S.sort_indices()
    assert is_symmetric(S)
    N = S.copy()
    N.data[rng.integers(N.nnz)] *= 1.0 + 1e-9
    assert not is_symmetric(N)
    U = sp.triu(S, k=1).tocsr() + sp.eye(40, format="csr")
    U.sort_indices()
    assert not is_symmetric(U)
    assert is_symmetric(sp.eye(5, format="csr"))


def test_make_solver_names():
    assert make_solver("superlu").name == "superlu"
    assert make_solver("auto").name == available_solvers()[0]
    with pytest.raises(ValueError, match="`solver`"):
        make_solver("umfpack")


_SOLVE_SCRIPT = """
import sys, numpy as np
sys.path.insert(0, sys.argv[2])
from _fem_testmesh import quarter_box
from fem.forms import MembraneSystem
from fem.linsolve import PardisoSolver
from fem.material import NeoHooke
S = MembraneSystem(quarter_box(8, 4, 3), NeoHooke.from_young_poisson(0.75e6, 0.499))
d = S.dof_scale()
x = S.zero_state()
x[S.free_dofs] = 1e-8 * np.random.default_rng(5).standard_normal(S.n_free)
r, K = S.residual_and_tangent(x, 40e3)
rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
K.data *= d[rows] * d[K.indices]
s = PardisoSolver()
s.factorize(K)
np.save(sys.argv[1], s.solve(-d * r))
print(s.threads)
"""


@pytest.mark.skipif("pardiso" not in available_solvers(), reason="pypardiso not installed")
def test_pardiso_gives_the_same_bits_on_one_and_two_threads(tmp_path):
    """MKL's thread count is fixed per process: two processes, MKL_NUM_THREADS = 1 and 2, factorise
    the same tangent; with conditional numerical reproducibility the solutions are identical
    (without it they differ in the last bits, and a sweep's Dask rows differed by 1e-7)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parents[1])
    out = {}
    for n in (1, 2):
        env = {**os.environ, "MKL_NUM_THREADS": str(n)}
        env.pop("MKL_CBWR", None)
        path = tmp_path / f"x{n}.npy"
        done = subprocess.run(
            [sys.executable, "-c", _SOLVE_SCRIPT, str(path), here], env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr
        assert int(done.stdout.split()[-1]) == n  # the thread count in effect
        out[n] = np.load(path)
    assert np.all(np.isfinite(out[1])) and np.array_equal(out[1], out[2])


_BLAS_SCRIPT = """
import sys
sys.path.insert(0, sys.argv[1])
from threadpoolctl import threadpool_info
import fem.linsolve as ls
ls.make_solver("superlu")
print(sorted({i["num_threads"] for i in threadpool_info() if i["internal_api"] == "openblas"}))
"""


def test_a_solver_holds_openblas_to_one_thread():
    """In a fresh process with OpenBLAS free to use every core (no thread variables), making a
    solver leaves numpy's and scipy's OpenBLAS on one thread (MKL's threads are PARDISO's own)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])  # this checkout's fem
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    done = subprocess.run(
        [sys.executable, "-c", _BLAS_SCRIPT, root], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[-2] == "[1]", done.stdout
