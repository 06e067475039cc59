"""Newton solver and load stepping: quadratic convergence, cutback, limit point, failure report."""

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem.forms import MembraneSystem
from fem.load_path import LoadPathOptions, LoadStepDidNotConverge, solve_load_path
from fem.material import NeoHooke
from fem.newton import NewtonOptions, newton_solve
from fem.sweep import MembraneMeasures

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)


@pytest.fixture(scope="module")
def system():
    return MembraneSystem(quarter_box(4, 3, 2), MAT)


@pytest.mark.parametrize("load", ["follower", "dead"])
def test_full_newton_converges_quadratically(system, load):
    """e_{k+1} / e_k² stays bounded (consistent tangent) for e_k = ‖D r_k‖ / ‖D f‖ above round-off."""
    res = newton_solve(system, system.zero_state(), 20e3, NewtonOptions(rtol=1e-12), load=load)
    assert res.converged, res.residual_norms
    e = np.array(res.residual_norms) / res.reference_norm
    assert res.iterations <= 6, e
    ratios = [e[k + 1] / e[k] ** 2 for k in range(len(e) - 1) if e[k] < 0.05 and e[k + 1] > 1e-13]
    assert ratios, e
    assert max(ratios) < 50.0, f"not quadratic: e = {e}, e_(k+1)/e_k^2 = {ratios}"
    # and a clearly super-linear last contraction
    assert e[-1] < 1e-3 * e[-3]


def test_stress_free_reference(system):
    """ΔP = 0: the zero state is the solution, with zero residual and no iteration."""
    res = newton_solve(system, system.zero_state(), 0.0)
    assert res.converged and res.iterations == 0
    assert res.residual_norms[0] == 0.0
    assert np.all(res.x == 0.0)


def test_modified_newton_reaches_the_same_state(system):
    targets = np.arange(0.0, 40e3 + 1, 10e3)
    a = solve_load_path(system, targets, LoadPathOptions(newton=NewtonOptions(reuse_factorization=True)))
    b = solve_load_path(system, targets, LoadPathOptions(newton=NewtonOptions(reuse_factorization=False)))
    ua, ub = a.steps[-1].x, b.steps[-1].x
    assert np.linalg.norm(ua - ub) <= 1e-7 * np.linalg.norm(ub)


def test_cutback_recovers_a_too_large_step(system):
    """One 150 kPa increment from zero fails; halving reaches the same state as small steps."""
    big = solve_load_path(system, [0.0, 150e3], LoadPathOptions(max_cutbacks=8))
    assert big.cutbacks >= 1
    assert big.steps[-1].dp_pa == 150e3 and big.stop_reason == "reached dp_max"
    fine = solve_load_path(system, np.arange(0.0, 150e3 + 1, 5e3))
    m = MembraneMeasures(system)
    assert m.delta_max_m(big.steps[-1].x) == pytest.approx(m.delta_max_m(fine.steps[-1].x), rel=1e-7)


def test_limit_point_is_reported_and_scales_with_the_modulus():
    """Pressure control stops at the maximum pressure with stop_reason 'limit point'; by
    dimensional analysis (κ/μ fixed) the limit pressure is proportional to E."""
    mesh = quarter_box(4, 3, 2)
    limits = []
    for young in (0.75e6, 0.375e6):
        mat = NeoHooke.from_young_poisson(young, 0.499)
        S = MembraneSystem(mesh, mat)
        path = solve_load_path(S, np.arange(0.0, 400e3 + 1, 5e3))
        assert path.stop_reason == "limit point"
        assert path.limit_pressure_pa == path.steps[-1].dp_pa < 400e3
        dp = path.dp_pa
        assert np.all(np.diff(dp) > 0)
        # the secant compliance grows towards the limit (softening branch)
        m = MembraneMeasures(S)
        d = np.array([m.delta_max_m(s.x) for s in path.steps])
        slope = np.diff(d) / np.diff(dp)
        assert slope[-1] > 3 * slope[len(slope) // 2]
        limits.append(path.limit_pressure_pa)
    min_step = 5e3 / 2**4  # limit_cutbacks near the limit
    assert limits[1] == pytest.approx(limits[0] / 2, abs=2 * min_step)


def test_non_convergence_raises_with_the_converged_state(system):
    """A step that cannot converge (2 iterations allowed, no cutback) raises and keeps the path."""
    steps = []
    with pytest.raises(
        LoadStepDidNotConverge, match=r"ΔP = 20 kPa did not converge \(last converged 0.001 kPa; \|r\| = \["
    ) as info:
        solve_load_path(
            system,
            [0.0, 1.0, 20e3],
            LoadPathOptions(
                newton=NewtonOptions(max_iterations=2, reuse_factorization=False), max_cutbacks=0, predictor_order=0
            ),
            on_step=steps.append,
        )
    exc = info.value
    assert isinstance(exc, RuntimeError)
    assert exc.dp_pa == 20e3 and exc.last_converged_dp_pa == 1.0
    assert len(exc.residual_norms) >= 1
    assert [s.dp_pa for s in exc.path.steps] == [0.0, 1.0] == [s.dp_pa for s in steps]
    assert exc.u_last_converged is exc.path.steps[-1].x


def test_bad_targets_rejected(system):
    with pytest.raises(ValueError, match="strictly ascending"):
        solve_load_path(system, [0.0, 10e3, 5e3])
    with pytest.raises(ValueError, match="`load`"):
        solve_load_path(system, [0.0, 10e3], load="gravity")


def test_extrapolated_limit_pressure_of_a_known_curve():
    """p(V) = 2V − V² (maximum p = 1 at V = 1): the estimate from points before the peak is close."""
    from fem.load_path import extrapolated_limit_pressure

    V = np.linspace(0.0, 0.9, 10)
    p = 2 * V - V**2
    est = extrapolated_limit_pressure(p, V)
    assert est == pytest.approx(1.0, abs=0.01)
    assert extrapolated_limit_pressure(V, V) is None  # linear: no limit in sight


def test_fold_pressure_of_a_quadratic_turning_point():
    """V(p) = V* − √(c (p* − p)) has dV/dp = √c / (2 √(p* − p)): the fold extrapolated from two
    rates is p* exactly; a stiffening path (rates falling) has no fold."""
    from fem.load_path import fold_pressure

    p_star, c = 169.4e3, 3e-12

    def rate(p):
        return np.sqrt(c) / (2.0 * np.sqrt(p_star - p))

    assert fold_pressure(150e3, rate(150e3), 160e3, rate(160e3)) == pytest.approx(p_star, rel=1e-12)
    assert fold_pressure(100e3, rate(100e3), 168e3, rate(168e3)) == pytest.approx(p_star, rel=1e-12)
    assert fold_pressure(10e3, 2.0, 20e3, 1.0) is None  # stiffening: no limit in sight
    assert fold_pressure(10e3, 1.0, 10e3, 2.0) is None  # no pressure increment
