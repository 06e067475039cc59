"""Dense output and adaptive load steps (fem.dense, fem.load_path), the generic material path and
the extra-term hook of fem.forms.MembraneSystem."""

import numpy as np
import pytest
import scipy.sparse as sp
from _fem_testmesh import quarter_box

from fem import compiled_kernel
from fem.dense import dense_error_estimate, hermite, next_increment
from fem.forms import MembraneSystem
from fem.load_path import LoadPathOptions, solve_load_path
from fem.material import NeoHooke
from fem.newton import NewtonOptions, newton_solve
from fem.sweep import MembraneMeasures, pressure_targets

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)


@pytest.fixture(scope="module")
def system():
    return MembraneSystem(quarter_box(4, 3, 2), MAT)


def test_hermite_reproduces_cubics_and_has_fourth_order_error():
    """Exact for cubics; for exp the midpoint error is h⁴ f''''/384 to leading order, and the
    estimate from the extrapolation of the previous interval matches the true error."""
    f = lambda p: 1 - 2 * p + 3 * p**2 - 0.5 * p**3  # noqa: E731
    df = lambda p: -2 + 6 * p - 1.5 * p**2  # noqa: E731
    for p in (-0.5, 0.3, 0.9, 1.7):
        assert hermite(0.2, f(0.2), df(0.2), 1.1, f(1.1), df(1.1), p) == pytest.approx(f(p), rel=1e-13)
    for h in (0.2, 0.1):
        true = np.exp(0.5 * h) - hermite(0.0, 1.0, 1.0, h, np.exp(h), np.exp(h), 0.5 * h)
        assert true == pytest.approx(h**4 / 384, rel=0.2 * h / 0.1)
        pred = hermite(-h, np.exp(-h), np.exp(-h), 0.0, 1.0, 1.0, h)
        est = dense_error_estimate(np.array([pred]), np.array([np.exp(h)]), h, h)
        assert est == pytest.approx(true / np.exp(h), rel=0.3)
    assert next_increment(1.0, 1e-6, 1e-6) == pytest.approx(0.9)
    assert next_increment(1.0, 0.0, 1e-6) == 2.0 and next_increment(1.0, 1.0, 1e-6) == 0.5


def test_path_derivative_equals_difference_quotient(system):
    """dx/dΔp from the tangent solve = central difference of two nearby converged states."""
    dp, h = 40e3, 50.0
    path = solve_load_path(system, [0.0, dp], LoadPathOptions(max_step_pa=80e3))
    s = path.steps[-1]
    assert s.dp_pa == dp and s.dxdp is not None
    a = newton_solve(system, s.x, dp - h, NewtonOptions(rtol=1e-12)).x
    b = newton_solve(system, s.x, dp + h, NewtonOptions(rtol=1e-12)).x
    fd = (b - a) / (2 * h)
    u = slice(0, system.n_u)
    # the derivative is computed with the factor of the last tangent (at the predictor)
    assert np.abs(s.dxdp[u] - fd[u]).max() <= 2e-3 * np.abs(fd[u]).max()


def test_dense_table_matches_a_5kpa_step_solve(system):
    """The adaptive path with cubic Hermite dense output tabulates δmax and V every 5 kPa within
    0.05 % of the path converged at every 5 kPa, with fewer converged steps."""
    targets = pressure_targets(150e3, 5e3)
    fine = solve_load_path(system, targets)
    dense = solve_load_path(system, targets, LoadPathOptions(max_step_pa=40e3))
    m = MembraneMeasures(system)
    assert [p.dp_pa for p in dense.table] == [p.dp_pa for p in fine.table] == list(targets)
    assert sum(p.interpolated for p in dense.table) >= targets.size // 2
    assert len(dense.steps) < len(fine.steps) / 1.5
    for q in (m.delta_max_m, m.swept_volume_m3):
        ref = np.array([q(p.x) for p in fine.table[1:]])
        tab = np.array([q(p.x) for p in dense.table[1:]])
        assert np.abs(tab - ref).max() <= 5e-4 * np.abs(ref).max()
        assert np.all(np.abs(tab - ref) <= 5e-4 * np.abs(ref))


def test_snapped_steps_land_on_the_targets(system):
    """Where the current stiffness ratio is below ``snap_stiffness_ratio`` (here everywhere after
    the first step: 1.01) every target is a converged step, not an interpolant, and the table
    equals the fixed-step solve to the Newton tolerance there; below it (0: never) targets are
    interpolated."""
    targets = pressure_targets(60e3, 5e3)
    fine = solve_load_path(system, targets)
    snapped = solve_load_path(system, targets, LoadPathOptions(max_step_pa=40e3, snap_stiffness_ratio=1.01))
    free = solve_load_path(system, targets, LoadPathOptions(max_step_pa=40e3, snap_stiffness_ratio=0.0))
    assert [p.dp_pa for p in snapped.table] == list(targets)
    assert not any(p.interpolated for p in snapped.table[2:])
    assert sum(p.interpolated for p in free.table) >= 3
    m = MembraneMeasures(system)
    for p, q in zip(snapped.table[2:], fine.table[2:]):
        assert m.delta_max_m(p.x) == pytest.approx(m.delta_max_m(q.x), rel=1e-5)


class _DelegatingLaw:
    """A material 'law' that is not NeoHooke (so MembraneSystem uses the generic kernel) with the
    same isochoric interface: the generic path must reproduce the structured neo-Hooke kernel."""

    def __init__(self, law):
        self._law = law
        self.mu_pa, self.kappa_pa = law.mu_pa, law.kappa_pa

    def __getattr__(self, name):
        return getattr(self._law, name)


@pytest.mark.parametrize("formulation", ["mixed", "displacement"])
def test_generic_path_for_any_law_equals_the_neo_hooke_kernel(formulation):
    mesh = quarter_box(3, 2, 2)
    fast = MembraneSystem(mesh, MAT, formulation=formulation)
    other = MembraneSystem(mesh, _DelegatingLaw(MAT), formulation=formulation)
    expected = "compiled" if formulation == "mixed" and compiled_kernel.available() else "structured"
    assert fast.kernel == expected and other.kernel == "generic"
    x = fast.zero_state()
    rng = np.random.default_rng(3)
    x[: fast.n_u] = 2e-7 * rng.standard_normal(fast.n_u)
    x[fast.fixed] = 0.0
    r1, K1 = fast.residual_and_tangent(x, 2e4)
    r2, K2 = other.residual_and_tangent(x, 2e4)
    assert np.abs(r1 - r2).max() <= 1e-12 * np.abs(r1).max()
    assert abs(K1 - K2).max() <= 1e-12 * abs(K1).max()
    with pytest.raises(ValueError, match="`kernel`"):
        MembraneSystem(mesh, _DelegatingLaw(MAT), kernel="structured")


class _CentreSpring:
    """Extra term: a linear spring k on u_z of one free DOF (residual k u_z, tangent k)."""

    def __init__(self, system, node, k):
        self.i = int(np.flatnonzero(system.free_dofs == 3 * node + 2)[0])
        self.n, self.k, self.g = system.n_free, k, system.free_dofs[self.i]

    def residual_and_tangent(self, x, dp_pa):
        r = np.zeros(self.n)
        r[self.i] = self.k * x[self.g]
        return r, sp.csr_matrix(([self.k], ([self.i], [self.i])), shape=(self.n, self.n))


class _ExtraDeadLoad:
    """Extra term: a second dead pressure load of the same Δp (residual −Δp f_1, no tangent)."""

    def __init__(self, system):
        self.f1 = system.external_force(system.zero_state(), 1.0, "dead")[system.free_dofs]

    def residual_and_tangent(self, x, dp_pa):
        return -dp_pa * self.f1, None

    def load_derivative(self, x, dp_pa):
        return -self.f1


def test_extra_terms_enter_residual_tangent_and_load_derivative():
    mesh = quarter_box(4, 3, 2)
    base = MembraneSystem(mesh, MAT)
    node = MembraneMeasures(base).centre_node
    k = 50.0  # N/m
    spring = MembraneSystem(mesh, MAT, terms=[_CentreSpring(base, node, k)])
    x = base.zero_state()
    x[3 * node + 2] = 3e-6
    r0, K0 = base.residual_and_tangent(x, 1e4)
    r1, K1 = spring.residual_and_tangent(x, 1e4)
    i = int(np.flatnonzero(base.free_dofs == 3 * node + 2)[0])
    dr = r1 - r0
    assert dr[i] == pytest.approx(k * 3e-6) and np.count_nonzero(dr) == 1
    assert (K1 - K0)[i, i] == pytest.approx(k) and abs(K1 - K0).max() == pytest.approx(k)
    np.testing.assert_allclose(spring.residual_free(x, 1e4), r1, rtol=0, atol=1e-15 * np.abs(r1).max())
    # a second dead load of Δp (through residual and load_derivative) = one dead load of 2 Δp
    double = MembraneSystem(mesh, MAT, terms=[_ExtraDeadLoad(base)])
    a = solve_load_path(double, [0.0, 30e3, 60e3], LoadPathOptions(max_step_pa=60e3), load="dead")
    b = solve_load_path(base, [0.0, 60e3, 120e3], LoadPathOptions(max_step_pa=120e3), load="dead")
    m = MembraneMeasures(base)
    for pa, pb in zip(a.table, b.table):
        assert 2 * pa.dp_pa == pb.dp_pa
        assert m.delta_max_m(pa.x) == pytest.approx(m.delta_max_m(pb.x), rel=5e-5)
    np.testing.assert_allclose(
        double.load_derivative_free(x, 1e4, "dead"), 2 * base.load_derivative_free(x, 1e4, "dead")
    )
    with pytest.raises(ValueError, match="outside the sparsity pattern"):
        far = sp.csr_matrix(([1.0], ([0], [base.n_free - 1])), shape=(base.n_free, base.n_free))
        base.add_to_pattern(K0, far)
    with pytest.raises(TypeError, match="residual_and_tangent"):
        MembraneSystem(mesh, MAT, terms=[object()])
