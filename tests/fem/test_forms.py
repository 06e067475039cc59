"""Element/patch level checks of fem.forms: consistent tangents by finite differences, the
kernels against each other and against an independent scikit-fem implementation, and the affine
patch test."""

import numpy as np
import pytest
import skfem

from fem import compiled_kernel
from fem.forms import MembraneSystem
from fem.material import NeoHooke
from tests.fem._oracle import skfem_follower_forms, skfem_internal_forms

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)
L, W, T = 500e-6, 200e-6, 40e-6


def _fd_directional(fun, x, v, h):
    return (fun(x + h * v) - fun(x - h * v)) / (2 * h)


@pytest.mark.parametrize(
    "formulation, order, load",
    [("mixed", 2, "follower"), ("mixed", 2, "dead"), ("displacement", 2, "follower"), ("displacement", 1, "follower")],
)
def test_tangent_is_derivative_of_residual(mesh, formulation, order, load, deformed_state):
    """K·v = d r(x + s v)/ds at s = 0 (central differences), on random free directions v."""
    S = MembraneSystem(mesh, MAT, formulation=formulation, u_order=order)
    x = deformed_state(S)
    dp = 30e3
    r, K = S.residual_and_tangent(x, dp, load)
    rng = np.random.default_rng(1)
    scale = S.dof_scale()
    for _ in range(3):
        v = S.expand(scale * rng.standard_normal(S.n_free) * 1e-2)
        fd = _fd_directional(lambda y: S.residual_free(y, dp, load), x, v, 1e-3)
        Kv = K @ v[S.free_dofs]
        err = np.linalg.norm((Kv - fd) * scale) / np.linalg.norm(fd * scale)
        assert err < 1e-6, err
    np.testing.assert_allclose(r, S.residual_free(x, dp, load), rtol=1e-12, atol=1e-12 * np.abs(r).max())


def test_structured_kernel_equals_generic_contraction(mesh, deformed_state):
    """The rank-structured neo-Hooke element matrices equal the contraction with the full 𝔸."""
    for formulation, order in (("mixed", 2), ("displacement", 2), ("displacement", 1)):
        fast = MembraneSystem(mesh, MAT, formulation=formulation, u_order=order)
        ref = MembraneSystem(mesh, MAT, formulation=formulation, u_order=order, kernel="generic")
        x = deformed_state(fast, seed=4)
        r1, K1 = fast.residual_and_tangent(x, 1e4)
        r2, K2 = ref.residual_and_tangent(x, 1e4)
        assert np.abs(r1 - r2).max() <= 1e-12 * np.abs(r2).max()
        assert abs(K1 - K2).max() <= 1e-12 * abs(K2).max()


@pytest.mark.skipif(not compiled_kernel.available(), reason="numba cannot be imported here")
def test_compiled_kernel_equals_the_numpy_kernels(mesh, deformed_state):
    """The compiled element loop (fem.compiled_kernel) gives the residual, the residual-only path
    and the tangent of both numpy kernels (the rank-structured one and the contraction with the
    full 𝔸), on a deformed state with a pressure field, with the follower load and an extra term
    on top; an inverted state gives a non-finite residual, as the numpy kernels do."""
    compiled = MembraneSystem(mesh, MAT)
    assert compiled.kernel == "compiled"
    structured = MembraneSystem(mesh, MAT, kernel="structured")
    generic = MembraneSystem(mesh, MAT, kernel="generic")
    for seed in (4, 8):
        x = deformed_state(compiled, seed=seed)
        r0, K0 = compiled.residual_and_tangent(x, 3e4)
        for ref in (structured, generic):
            r1, K1 = ref.residual_and_tangent(x, 3e4)
            assert np.abs(r0 - r1).max() <= 1e-12 * np.abs(r1).max()
            assert abs(K0 - K1).max() <= 1e-12 * abs(K1).max()
            np.testing.assert_array_equal(K0.indptr, K1.indptr)
            np.testing.assert_array_equal(K0.indices, K1.indices)
        rr = compiled.residual_free(x, 3e4)
        assert np.abs(rr - r0).max() <= 1e-12 * np.abs(r0).max()
    inverted = compiled.zero_state()
    inverted[2 : compiled.n_u : 3] = -compiled.node_locations()[2] * 3.0  # z → −2 z: det F < 0
    inverted[compiled.fixed] = 0.0
    assert not np.all(np.isfinite(compiled.residual_free(inverted, 1e4)))
    with np.errstate(invalid="ignore"):  # J^(-2/3) of a negative J: the NaN expected here
        assert not np.all(np.isfinite(structured.residual_free(inverted, 1e4)))
    with pytest.raises(ValueError, match="`kernel` = 'compiled'"):
        MembraneSystem(mesh, MAT, formulation="displacement", kernel="compiled")


@pytest.mark.skipif(not compiled_kernel.available(), reason="numba cannot be imported here")
def test_compiled_assembly_is_the_same_on_one_and_two_threads(mesh, deformed_state):
    """fem.compiled_kernel.assemble splits the elements into fixed chunks: on one thread or two,
    the residual and the tangent are the same bit for bit, they equal one pass of the element
    loop over all elements to round-off, and an element inverted in the second chunk only still
    makes the residual non-finite."""
    one, two = MembraneSystem(mesh, MAT), MembraneSystem(mesh, MAT)
    one.assembly_threads, two.assembly_threads = 1, 2
    x = deformed_state(one, seed=6)
    r1, K1 = one.residual_and_tangent(x, 3e4)
    r2, K2 = two.residual_and_tangent(x, 3e4)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(K1.data, K2.data)
    np.testing.assert_array_equal(one.residual_free(x, 3e4), two.residual_free(x, 3e4))
    # the internal forces of one pass over all elements (no chunks)
    efree, positions = one._scatter
    r_all, data_all = np.zeros(one.n_free), np.zeros(K1.data.size)
    compiled_kernel.element_loop()(
        x,
        one._udofs,
        one._pdofs,
        one._dN,
        one._Np,
        one._dx,
        MAT.mu_pa,
        MAT.kappa_pa,
        efree,
        positions,
        r_all,
        data_all,
        True,
    )
    r_int, K_int = one._compiled(x, True)
    assert np.abs(r_int - r_all).max() <= 1e-13 * np.abs(r_all).max()
    assert np.abs(K_int.data - data_all).max() <= 1e-13 * np.abs(data_all).max()
    # move one node that only elements of the second chunk have far across them (they invert)
    h = one._udofs.shape[0] // compiled_kernel.CHUNKS
    own = np.setdiff1d(one._udofs[h:, 2::3], one._udofs[:h, 2::3])
    own = own[np.isin(own, one.free_dofs)]
    assert own.size
    bad = one.zero_state()
    bad[own[0]] = -5.0 * float(np.ptp(one.node_locations()[2]))
    j_first = compiled_kernel.element_loop()(
        bad,
        one._udofs[:h],
        one._pdofs[:h],
        one._dN[:h],
        one._Np[:h],
        one._dx[:h],
        MAT.mu_pa,
        MAT.kappa_pa,
        efree[:h],
        positions[:h],
        np.zeros(one.n_free),
        np.zeros(1),
        False,
    )
    assert j_first > 0
    assert not np.all(np.isfinite(two.residual_free(bad, 1e4)))
    assert not np.all(np.isfinite(one.residual_free(bad, 1e4)))


def test_an_error_in_the_helper_threads_chunk_reaches_the_caller(monkeypatch):
    """fem.compiled_kernel.assemble on two threads: an exception raised by the element loop in
    the helper thread (its chunk) is raised in the caller, not lost with the thread (which would
    leave that chunk's forces out of the sum)."""
    import threading

    def loop(x, udofs, *args):
        if threading.current_thread() is not threading.main_thread():
            raise ValueError("the second chunk failed")
        return 1.0

    monkeypatch.setattr(compiled_kernel, "element_loop", lambda: loop)
    ne, nd = 4, 34
    elements = compiled_kernel.ElementArrays(
        np.zeros((ne, 30), int),
        np.zeros((ne, 4), int),
        np.zeros((ne, 1, 10, 3)),
        np.zeros((ne, 1, 4)),
        np.zeros((ne, 1)),
        1.0,
        1.0,
        np.zeros((ne, nd), int),
        np.zeros((ne, nd, nd), np.int32),
        3,
        5,
    )
    args = (np.zeros(3), elements, True)
    assert compiled_kernel.assemble(*args, threads=1)[2] == 1.0  # one thread: no helper, no error
    with pytest.raises(ValueError, match="the second chunk failed"):
        compiled_kernel.assemble(*args, threads=2)


def test_against_independent_skfem_forms(mesh, deformed_state):
    """Displacement formulation: batched kernels = scikit-fem's generic forms (other formulas)."""
    S = MembraneSystem(mesh, MAT, formulation="displacement", u_order=2)
    x = deformed_state(S, seed=5, amplitude=0.5e-6)
    dp = 40e3
    vb = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()), intorder=S.intorder)
    fb = skfem.FacetBasis(
        mesh, skfem.ElementVector(skfem.ElementTetP2()), facets=mesh.boundaries["pressure_face"], intorder=4
    )
    f_int, k_mat = skfem_internal_forms(MAT)
    f_ext, k_load = skfem_follower_forms(dp)
    r_ref = f_int.assemble(vb, u=x) - f_ext.assemble(fb, u=x)
    K_ref = k_mat.assemble(vb, u=x) - k_load.assemble(fb, u=x)
    free = S.free_dofs
    r, K = S.residual_and_tangent(x, dp)
    np.testing.assert_allclose(r, r_ref[free], atol=1e-10 * np.abs(r_ref).max())
    K_ref = K_ref.tocsr()[free][:, free]
    assert abs(K - K_ref).max() <= 1e-10 * abs(K_ref).max()


@pytest.mark.parametrize("formulation", ["mixed", "displacement"])
def test_affine_patch_residual_vanishes_inside(mesh, formulation):
    """Homogeneous F: the internal force at interior nodes is zero (exactness for affine fields)."""
    S = MembraneSystem(mesh, MAT, formulation=formulation)
    H = np.array([[0.05, 0.02, -0.01], [0.0, -0.03, 0.04], [0.01, 0.02, 0.06]])
    X = S.node_locations()
    x = S.zero_state()
    x[: S.n_u] = (H @ X).T.ravel()
    if S.mixed:
        x[S.n_u :] = MAT.pressure(np.linalg.det(np.eye(3) + H))
    f = S.internal_force(x)
    on_boundary = np.zeros(X.shape[1], dtype=bool)
    on_boundary[S.basis.get_dofs(mesh.boundary_facets()).all()] = True
    interior = np.flatnonzero(~on_boundary)
    assert interior.size > 0
    fu = f[: S.n_u].reshape(-1, 3)
    assert np.abs(fu[interior]).max() < 1e-10 * np.abs(fu).max()
    if S.mixed:
        assert np.abs(f[S.n_u :]).max() < 1e-10 * S.reference_volume_m3
