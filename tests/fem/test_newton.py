"""One Newton solve at fixed pressure (fem.newton): quadratic convergence of full Newton, the
stress-free reference, and the options' validation."""

import dataclasses

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem.forms import MembraneSystem
from fem.material import NeoHooke
from fem.newton import NewtonOptions, newton_solve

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


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("rtol", 0.0, "`rtol` = 0.0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("rtol", 1.0, "`rtol` = 1.0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("rtol", float("nan"), "`rtol` = nan is outside the allowed range"),
        ("max_iterations", 0, "`max_iterations` = 0 is outside the allowed range: an integer ≥ 1"),
        ("max_iterations", 12.0, "`max_iterations` = 12.0 is outside the allowed range: an integer ≥ 1"),
        ("max_iterations", True, "`max_iterations` = True is outside the allowed range"),
        ("divergence_factor", 1.0, "`divergence_factor` = 1.0 is outside the allowed range: a finite number > 1"),
        ("divergence_factor", -5.0, "`divergence_factor` = -5.0 is outside the allowed range: a finite number > 0"),
        ("reuse_factorization", 1, "`reuse_factorization` = 1 must be True or False"),
        ("reuse_contraction", 1.5, "`reuse_contraction` = 1.5 is outside the allowed range: a number in \\(0, 1\\)"),
        ("max_factorizations", 0, "`max_factorizations` = 0 is outside the allowed range: an integer ≥ 1"),
        ("krylov_maxiter", -1, "`krylov_maxiter` = -1 is outside the allowed range: an integer ≥ 0"),
        ("krylov_rtol", 0.0, "`krylov_rtol` = 0.0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("krylov_first", "yes", "`krylov_first` = 'yes' must be True or False"),
    ],
)
def test_newton_options_refuse_a_bad_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        NewtonOptions(**{field: value})


def test_newton_options_are_frozen_and_default_to_full_newton():
    o = NewtonOptions()
    assert (o.rtol, o.max_iterations, o.divergence_factor, o.reuse_factorization) == (1e-6, 12, 1e3, False)
    assert (o.reuse_contraction, o.max_factorizations, o.krylov_maxiter, o.krylov_rtol) == (0.3, 4, 0, 1e-3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.rtol = 1e-3
    assert NewtonOptions(krylov_maxiter=None).krylov_maxiter is None  # the load path chooses


def test_no_options_is_the_default_options(system):
    """``newton_solve`` without options and with ``NewtonOptions()`` give the same state, bit for bit."""
    a = newton_solve(system, system.zero_state(), 20e3)
    b = newton_solve(system, system.zero_state(), 20e3, NewtonOptions())
    assert np.array_equal(a.x, b.x) and a.residual_norms == b.residual_norms
