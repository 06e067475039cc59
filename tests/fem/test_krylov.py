"""GMRES preconditioned with the factor of another matrix (fem.krylov), and the Newton
corrections and path derivatives that use it instead of a refresh (fem.newton, fem.load_path)."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from _fem_testmesh import quarter_box

from fem.forms import MembraneSystem
from fem.krylov import solve_preconditioned
from fem.linsolve import make_solver
from fem.load_path import KRYLOV_MIN_FREE_DOFS, LoadPathOptions, solve_load_path
from fem.load_path_state import KRYLOV_MAXITER, _PathStepper
from fem.material import NeoHooke
from fem.newton import NewtonOptions, _ScaledFactor, newton_solve
from fem.sweep import MembraneMeasures

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)


def _perturbed_pair(n=300, shift=0.3, seed=0):
    rng = np.random.default_rng(seed)
    A = (sp.random(n, n, density=0.03, random_state=seed) + 6.0 * sp.eye(n)).tocsr()
    A0 = A + sp.diags(rng.uniform(-shift, shift, n) * 6.0)
    return A, spl.splu(A0.tocsc()), rng.normal(size=n)


def test_preconditioned_gmres_solves_to_its_tolerance_and_reports_failure():
    """Against a direct solve of A: the returned y meets ‖M(b − A y)‖ ≤ rtol ‖M b‖ (measured
    here, not taken from GMRES), with more products for a tighter tolerance; a preconditioner
    of another matrix within a too small budget is reported as not converged."""
    A, lu0, b = _perturbed_pair()
    exact = spl.spsolve(A.tocsc(), b)
    loose = solve_preconditioned(A.dot, lu0.solve, b, rtol=1e-3, maxiter=30)
    tight = solve_preconditioned(A.dot, lu0.solve, b, rtol=1e-10, maxiter=30)
    for out, tol in ((loose, 1e-3), (tight, 1e-10)):
        assert out.converged
        measured = np.linalg.norm(lu0.solve(b - A @ out.y)) / np.linalg.norm(lu0.solve(b))
        assert measured <= 1.01 * tol
    assert tight.products > loose.products >= 2
    assert np.linalg.norm(tight.y - exact) <= 1e-8 * np.linalg.norm(exact)
    far = spl.splu((A + 50.0 * sp.eye(A.shape[0])).tocsc())  # a poor preconditioner
    out = solve_preconditioned(A.dot, far.solve, b, rtol=1e-10, maxiter=3)
    assert not out.converged and out.products == 4
    # the exact factor: M b is the answer already, one product measures it
    lu = spl.splu(A.tocsc())
    out = solve_preconditioned(A.dot, lu.solve, b, rtol=1e-8, maxiter=5)
    assert out.converged and out.products == 1


@pytest.fixture(scope="module")
def system():
    return MembraneSystem(quarter_box(4, 3, 2), MAT)


def test_newton_with_gmres_instead_of_refreshes_reaches_the_full_newton_state(system):
    """A factor of the stress-free tangent is held; Newton at 60 kPa from the zero state then
    contracts too slowly with it and refreshes: by GMRES with that factor (no factorisation),
    to the same state as full Newton, or by factorising when GMRES is switched off."""
    full = newton_solve(system, system.zero_state(), 60e3, NewtonOptions(reuse_factorization=False, rtol=1e-10))
    assert full.converged

    def held():
        lin = make_solver("auto")
        sc = _ScaledFactor(system.dof_scale())
        sc.factorize(lin, system.residual_and_tangent(system.zero_state(), 0.0)[1])
        return lin, sc

    outs = {}
    for maxiter in (0, 20):
        lin, sc = held()
        outs[maxiter] = newton_solve(
            system,
            system.zero_state(),
            60e3,
            NewtonOptions(
                rtol=1e-10, reuse_factorization=True, max_factorizations=6, max_iterations=25, krylov_maxiter=maxiter
            ),
            solver=lin,
            scaled=sc,
            solver_has_factor=True,
        )
    krylov, refresh = outs[20], outs[0]
    assert krylov.converged and refresh.converged
    assert krylov.factorizations == 0 and krylov.krylov_corrections >= 1 and krylov.tangent is not None
    assert refresh.factorizations >= 1 and refresh.krylov_corrections == 0 and refresh.tangent is None
    for out in (krylov, refresh):
        assert np.linalg.norm(out.x - full.x) <= 1e-8 * np.linalg.norm(full.x)


def test_load_path_with_gmres_corrections_gives_the_same_table():
    """Adaptive steps to the limit point with and without GMRES corrections (forced on for this
    small mesh, which by default has none): some refreshes are GMRES corrections, with fewer
    factorisations in all, the same δmax table (to the Newton and dense-output tolerances) and
    the same limit pressure within the limit resolution (5 kPa / 2⁴)."""
    system = MembraneSystem(quarter_box(6, 4, 2), MAT)
    assert system.n_free < KRYLOV_MIN_FREE_DOFS
    targets = np.arange(0.0, 200e3 + 1, 5e3)
    m = MembraneMeasures(system)
    newton = NewtonOptions(reuse_factorization=True, krylov_maxiter=KRYLOV_MAXITER)
    with_k = solve_load_path(system, targets, LoadPathOptions(newton=newton, max_step_pa=80e3))
    without = solve_load_path(system, targets, LoadPathOptions(max_step_pa=80e3))
    assert without.krylov_corrections == 0 < with_k.krylov_corrections
    assert with_k.stop_reason == without.stop_reason == "limit point"
    assert abs(with_k.limit_pressure_pa - without.limit_pressure_pa) <= 5e3 / 16
    table_k = {p.dp_pa: m.delta_max_m(p.x) for p in with_k.table}
    table = {p.dp_pa: m.delta_max_m(p.x) for p in without.table}
    common = sorted(set(table_k) & set(table) & set(targets))
    assert len(common) >= 30
    worst = max(abs(table_k[p] - table[p]) / abs(table[p]) for p in common if p > 0)
    assert worst <= 2e-4
    f_with = sum(s.factorizations for s in with_k.steps) + with_k.wasted_factorizations
    f_without = sum(s.factorizations for s in without.steps) + without.wasted_factorizations
    assert f_with < f_without


@pytest.mark.parametrize("single", [False, True])
def test_load_path_holding_the_factor_across_steps_gives_the_same_table(single):
    """Adaptive steps to the limit point with the factor held across steps (the solver in double
    or single precision) against the default and against every target converged: far fewer
    factorisations, a δmax table as close to the converged one as the default's (to the Newton
    and dense-output tolerances) and the same limit pressure within the limit resolution."""
    system = MembraneSystem(quarter_box(6, 4, 2), MAT)
    targets = np.arange(0.0, 200e3 + 1, 5e3)
    m = MembraneMeasures(system)
    lin = make_solver("auto", precision="single" if single else "double")
    held = solve_load_path(system, targets, LoadPathOptions(max_step_pa=40e3, factor_each_step=False), solver=lin)
    default = solve_load_path(system, targets, LoadPathOptions(max_step_pa=40e3))
    every = solve_load_path(system, targets, LoadPathOptions())
    assert default.krylov_corrections == 0 < held.krylov_corrections
    assert held.stop_reason == default.stop_reason == "limit point"
    assert abs(held.limit_pressure_pa - default.limit_pressure_pa) <= 5e3 / 16
    exact = {p.dp_pa: m.delta_max_m(p.x) for p in every.table}

    def worst(path):
        table = {p.dp_pa: m.delta_max_m(p.x) for p in path.table if p.dp_pa in exact and p.dp_pa > 0}
        assert len(table) >= 30
        return max(abs(v - exact[p]) / abs(exact[p]) for p, v in table.items())

    assert worst(held) <= max(2e-4, 1.5 * worst(default))
    f_held = sum(s.factorizations for s in held.steps) + held.wasted_factorizations
    f_default = sum(s.factorizations for s in default.steps) + default.wasted_factorizations
    assert 2 * f_held < f_default


def test_factor_each_step_false_needs_gmres_and_adaptive_steps():
    """``factor_each_step=False`` turns GMRES on (an explicit ``krylov_maxiter`` of 0 included)
    and factorises less; with fixed steps it changes nothing."""
    system = MembraneSystem(quarter_box(3, 2, 1), MAT)
    targets = np.arange(0.0, 40e3 + 1, 5e3)

    def run(max_step_pa, **kw):
        newton = NewtonOptions(reuse_factorization=True, krylov_maxiter=kw.pop("krylov_maxiter", None))
        path = solve_load_path(system, targets, LoadPathOptions(newton=newton, max_step_pa=max_step_pa, **kw))
        return [s.factorizations for s in path.steps], path.krylov_corrections

    every, held = run(40e3), run(40e3, factor_each_step=False)
    assert held[1] > 0 == every[1] and sum(held[0]) < sum(every[0])
    assert run(40e3, factor_each_step=False, krylov_maxiter=0)[1] > 0
    assert run(None, factor_each_step=False) == run(None)
    with pytest.raises(ValueError, match="factor_each_step"):
        LoadPathOptions(factor_each_step=1)


def test_path_derivative_with_the_factor_of_another_state(system):
    """The path derivative at 60 kPa with only the stress-free factor held and the scaled tangent
    of the Newton solve's last GMRES correction (here: the tangent at the state): by GMRES, no
    factorisation, equal to the derivative of a factorisation at the state within the GMRES
    tolerance; the factor alone (the derivative without GMRES) is far off."""
    x = newton_solve(system, system.zero_state(), 60e3, NewtonOptions(rtol=1e-11)).x
    lin = make_solver("auto")
    run = _PathStepper(system, "follower", lin, NewtonOptions(krylov_maxiter=KRYLOV_MAXITER), LoadPathOptions())
    run.scaled.factorize(lin, system.residual_and_tangent(system.zero_state(), 0.0)[1])
    run.has_factor = True
    tangent = run.scaled.scale(system.residual_and_tangent(x, 60e3)[1])
    dxdp, inertia, _, _, n_fact = run.derivative(x, 60e3, False, tangent)
    exact = _PathStepper(system, "follower", make_solver("auto"), NewtonOptions(), LoadPathOptions())
    exact = exact.derivative(x, 60e3, True)[0]
    assert n_fact == 0 and inertia is None
    assert np.linalg.norm(dxdp - exact) <= 1e-3 * np.linalg.norm(exact)
    stale = run.derivative(x, 60e3, False)[0]  # no tangent: the factor held alone
    assert np.linalg.norm(stale - exact) > 1e-2 * np.linalg.norm(exact)


def test_bad_krylov_budget_is_rejected(system):
    with pytest.raises(ValueError, match="`krylov_maxiter` = -1 is outside the allowed range"):
        solve_load_path(system, [0.0, 10e3], LoadPathOptions(newton=NewtonOptions(krylov_maxiter=-1)))
