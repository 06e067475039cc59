"""The pressure load on the chamber face (fem.forms_load): the follower tangent against finite
differences, with and without the quarter-model constraints, and f_ext = Δp ∂V/∂u."""

import numpy as np
import pytest

from fem.forms import MembraneBoundaries, MembraneSystem
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)
L, W, T = 500e-6, 200e-6, 40e-6


def _fd_directional(fun, x, v, h):
    return (fun(x + h * v) - fun(x - h * v)) / (2 * h)


@pytest.mark.parametrize("constraints", [None, {"clamped": (0, 1, 2)}])
def test_follower_load_tangent_by_finite_differences(mesh, constraints, deformed_state):
    """∂f_ext/∂u of the follower pressure equals the FD of the load vector.

    With only the clamp (the symmetry edges of the face free to slide) the load is not
    conservative and the tangent is non-symmetric; with the quarter-model constraints the
    face's edge is held on the symmetry planes and it is symmetric (next test).
    """
    kw = {} if constraints is None else {"boundaries": MembraneBoundaries(constraints=constraints)}
    S = MembraneSystem(mesh, MAT, **kw)
    x = deformed_state(S, seed=2, amplitude=3e-6)
    dp = 50e3
    K = S.load_stiffness(x, dp)
    rng = np.random.default_rng(3)
    for _ in range(3):
        v = S.expand(1e-6 * rng.standard_normal(S.n_free))
        v[S.n_u :] = 0.0
        fd = _fd_directional(lambda y: S.external_force(y, dp)[S.free_dofs], x, v, 1e-3)
        Kv = K @ v[S.free_dofs]
        assert np.linalg.norm(Kv - fd) < 1e-7 * np.linalg.norm(fd)
    asym = abs(K - K.T).max() / abs(K).max()
    if constraints is not None:
        assert asym > 1e-3, f"follower tangent unexpectedly symmetric without symmetry constraints ({asym})"


def test_follower_load_is_pressure_times_volume_gradient(mesh, deformed_state):
    """Quarter-model constraints: f_ext = Δp ∂V/∂u (the load is conservative, potential Δp V),
    hence a symmetric load stiffness — V from the independent facet integral, by FD."""
    S = MembraneSystem(mesh, MAT)
    x = deformed_state(S, seed=6, amplitude=3e-6)
    dp = 50e3
    f = S.external_force(x, dp)[S.free_dofs]
    rng = np.random.default_rng(7)
    for _ in range(3):
        v = S.expand(1e-6 * rng.standard_normal(S.n_free))
        v[S.n_u :] = 0.0
        dV = _fd_directional(S.swept_volume_quarter, x, v, 1e-3)
        assert f @ v[S.free_dofs] == pytest.approx(dp * dV, rel=1e-7)
    K = S.load_stiffness(x, dp)
    assert abs(K - K.T).max() < 1e-10 * abs(K).max()
