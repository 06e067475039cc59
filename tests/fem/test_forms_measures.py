"""Measures of a state (fem.forms_measures): the volume of the quarter mesh and the exact swept
volume of a P2 surface."""

import numpy as np
import pytest

from fem.forms import MembraneSystem
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)
L, W, T = 500e-6, 200e-6, 40e-6


def _fd_directional(fun, x, v, h):
    return (fun(x + h * v) - fun(x - h * v)) / (2 * h)


def test_quarter_mesh_volume(mesh):
    S = MembraneSystem(mesh, MAT)
    assert S.reference_volume_m3 == pytest.approx(L * W * T / 4, rel=1e-12)


@pytest.mark.parametrize("stretch", [0.0, 0.1])
def test_swept_volume_is_exact_for_a_p2_surface(mesh, stretch):
    """V = −∫ u_z (cof F N)_z dA integrates a P2 bulge exactly, including in-plane stretching."""
    S = MembraneSystem(mesh, MAT)
    X = S.node_locations()
    c = 1e-2
    u = np.zeros((X.shape[1], 3))
    # u_z quadratic in (x, y) jointly (a P2 field), zero on the clamped edges x = l/2 and y = w/2
    u[:, 2] = c * (L / 2 - X[0]) * (W / 2 - X[1]) / (L / 2)
    u[:, 0] = stretch * X[0]  # an in-plane stretch of the face changes the swept volume by (1 + s)
    x = S.zero_state()
    x[: S.n_u] = u.ravel()
    exact = (1 + stretch) * c / (L / 2) * (L / 2) ** 2 / 2 * (W / 2) ** 2 / 2
    assert S.swept_volume_quarter(x) == pytest.approx(exact, rel=1e-12)
