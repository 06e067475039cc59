"""Fixtures of the tests of fem.forms and its modules (test_forms*.py): the small quarter mesh and
a deformed state on it."""

import numpy as np
import pytest
from _fem_testmesh import quarter_box

# the membrane's length and width in quarter_box (m); the bulge of a deformed state vanishes at its clamped edges
L, W = 500e-6, 200e-6


@pytest.fixture(scope="module")
def mesh():
    """A 4 × 3 × 2 quarter box."""
    return quarter_box(4, 3, 2)


def _deformed_state(system, seed=0, amplitude=1.5e-6):
    """A smooth admissible displacement (a bulge plus a random perturbation) and a pressure field."""
    rng = np.random.default_rng(seed)
    X = system.node_locations()
    bulge = (1 - (2 * X[0] / L) ** 2) * (1 - (2 * X[1] / W) ** 2)
    u = np.zeros((X.shape[1], 3))
    u[:, 2] = 10e-6 * bulge
    u += amplitude * rng.standard_normal(u.shape) * bulge[:, None]
    x = system.zero_state()
    x[: system.n_u] = u.ravel()
    x[system.fixed] = 0.0
    if system.mixed:
        x[system.n_u :] = 2e4 * rng.standard_normal(system.n_p)
    return x


@pytest.fixture
def deformed_state():
    """``deformed_state(system, seed=0, amplitude=1.5e-6)``: a state of `system` with a smooth admissible
    displacement (a bulge plus a random perturbation of that amplitude) and a random pressure field."""
    return _deformed_state
