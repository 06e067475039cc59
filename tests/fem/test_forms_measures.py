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


def test_most_compressed_is_the_least_principal_stretch_of_a_rotated_homogeneous_stretch(mesh):
    """F = R·diag(0.6, 1.3, 1.1) (R a rotation about z): principal stretches 0.6, 1.1, 1.3 at every
    point, so the least is 0.6, in an element of the box; a local dent lowers it there."""
    S = MembraneSystem(mesh, MAT)
    X = S.node_locations()
    c, s = np.cos(0.4), np.sin(0.4)
    F = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([0.6, 1.3, 1.1])
    x = S.zero_state()
    x[: S.n_u] = ((F - np.eye(3)) @ X).T.ravel()
    stretch, at = S.most_compressed(x)
    assert stretch == pytest.approx(0.6, rel=1e-10)
    assert np.all(at >= 0) and at[0] <= L / 2 and at[1] <= W / 2 and at[2] <= T
    # compress the nodes near one corner further along x: the least stretch drops and sits there
    u = x[: S.n_u].reshape(-1, 3).copy()
    near = np.linalg.norm(X - np.array([[L / 2], [W / 2], [T]]), axis=0) < 0.5 * W
    u[near, 0] -= 0.2 * (X[0, near] - L / 4).clip(0)
    x[: S.n_u] = u.ravel()
    stretch2, at2 = S.most_compressed(x)
    assert stretch2 < 0.6
    assert np.linalg.norm(at2 - np.array([L / 2, W / 2, T])) < W
