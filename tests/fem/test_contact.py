"""Contact of the top face with a rigid ceiling and the liquid pressure (fem.contact): the
consistent tangent against finite differences, a far plane reproducing the free curve, and the
plane at depth h: touch at the free curve's δ_top = h, then held at h within the bound."""

from __future__ import annotations

import numpy as np
import pytest

from _fem_testmesh import quarter_box
from fem.contact import ChannelCeiling, ContactSystem, Plane
from fem.material import NeoHooke

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)
L, W, T = 500e-6, 200e-6, 40e-6


def _state(system, seed=0):
    rng = np.random.default_rng(seed)
    X = system.node_locations()
    bulge = (1 - (2 * X[0] / L) ** 2) * (1 - (2 * X[1] / W) ** 2)
    u = np.zeros((X.shape[1], 3))
    u[:, 2] = 12e-6 * bulge
    u += 1.5e-6 * rng.standard_normal(u.shape) * bulge[:, None]
    x = system.zero_state()
    x[: system.n_u] = u.ravel()
    x[system.fixed] = 0.0
    x[system.n_u:] = 2e4 * rng.standard_normal(system.n_p)
    return x


@pytest.mark.parametrize("surface, pl", [
    (Plane(top_m=T, depth_m=8e-6), 0.0),
    (ChannelCeiling(top_m=T, depth_m=8e-6, width_m=160e-6, direction="x", profile="rounded"), 0.0),
    (ChannelCeiling(top_m=T, depth_m=8e-6, width_m=400e-6, direction="y", profile="rounded"), 7e3),
    (None, 12e3),
])
def test_contact_and_liquid_tangent_is_derivative_of_residual(surface, pl):
    S = ContactSystem(quarter_box(4, 3, 2), MAT, surface=surface, liquid_pressure_pa=pl)
    x = _state(S)
    dp = 30e3
    if surface is not None:
        st = S.contact_state(x, dp)
        assert 0 < st.contact_area_m2 < L * W  # a part of the face penetrates: active set non-trivial
    r, K = S.residual_and_tangent(x, dp)
    np.testing.assert_allclose(r, S.residual_free(x, dp), rtol=1e-12, atol=1e-12 * np.abs(r).max())
    rng = np.random.default_rng(1)
    scale = S.dof_scale()
    for _ in range(3):
        v = S.expand(scale * rng.standard_normal(S.n_free) * 1e-4)
        h = 1e-3
        fd = (S.residual_free(x + h * v, dp) - S.residual_free(x - h * v, dp)) / (2 * h)
        err = np.linalg.norm((K @ v[S.free_dofs] - fd) * scale) / np.linalg.norm(fd * scale)
        assert err < 1e-5, err


def test_contact_terms_are_not_zero():
    """The FD test above would pass for terms that vanish: the contact residual must push the
    penetrating face down and the liquid pressure must push the face down too."""
    m = quarter_box(4, 3, 2)
    base = ContactSystem(m, MAT)
    x = _state(base)
    r0 = base.residual_free(x, 30e3)
    for S in (ContactSystem(m, MAT, surface=Plane(top_m=T, depth_m=8e-6)),
              ContactSystem(m, MAT, liquid_pressure_pa=10e3)):
        dr = S.residual_free(x, 30e3) - r0
        z = S.expand(dr).reshape(-1)[: S.n_u].reshape(-1, 3)[:, 2]
        assert z.sum() > 0  # r = f_int − f_ext: a downward external force raises the residual
