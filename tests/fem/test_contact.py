"""Contact of the top face with a rigid ceiling and the liquid pressure (fem.contact): the
consistent tangent against finite differences, the term on the membrane system, and the
contact area."""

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
    x[system.n_u :] = 2e4 * rng.standard_normal(system.n_p)
    return x


@pytest.mark.parametrize(
    "surface, pl",
    [
        (Plane(top_m=T, depth_m=8e-6), 0.0),
        (ChannelCeiling(top_m=T, depth_m=8e-6, width_m=160e-6, direction="x", profile="rounded"), 0.0),
        (ChannelCeiling(top_m=T, depth_m=8e-6, width_m=400e-6, direction="y", profile="rounded"), 7e3),
        (None, 12e3),
    ],
)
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


@pytest.mark.parametrize(
    "surface, pl",
    [
        (Plane(top_m=T, depth_m=8e-6), 0.0),
        (ChannelCeiling(top_m=T, depth_m=8e-6, width_m=160e-6, direction="x", profile="rounded"), 7e3),
    ],
)
def test_load_derivative_is_the_pressure_derivative_of_the_residual(surface, pl):
    """∂r/∂Δp at fixed x (the path derivative of the load stepper): the gas load and the
    load-dependent penalty of the contact term, against a central difference in Δp; with
    multipliers λ ≠ 0 so that the λ/ε shift is exercised."""
    S = ContactSystem(quarter_box(4, 3, 2), MAT, surface=surface, liquid_pressure_pa=pl)
    x = _state(S)
    S.update_multipliers(x, 25e3)
    assert np.any(S._lam > 0)
    dp, h = 30e3, 1.0
    fd = (S.residual_free(x, dp + h) - S.residual_free(x, dp - h)) / (2 * h)
    g = S.load_derivative_free(x, dp)
    free_only = -S.external_force(x, 1.0)[S.free_dofs]
    assert np.linalg.norm(g - free_only) > 1e-3 * np.linalg.norm(g)  # the contact part is not zero
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-6 * np.abs(fd).max())


def test_contact_is_a_term_of_the_membrane_system():
    """ContactSystem adds its physics through the terms= hook of MembraneSystem only: a plain
    MembraneSystem with the bound ContactTerm gives the same residual and tangent."""
    from fem.contact import ContactTerm
    from fem.forms import MembraneSystem

    m = quarter_box(4, 3, 2)
    surface = Plane(top_m=T, depth_m=8e-6)
    S = ContactSystem(m, MAT, surface=surface, liquid_pressure_pa=3e3)
    term = ContactTerm(surface=surface, liquid_pressure_pa=3e3)
    P = MembraneSystem(m, MAT, terms=[term])
    term.bind(P)
    x = _state(S)
    r1, K1 = S.residual_and_tangent(x, 30e3)
    r2, K2 = P.residual_and_tangent(x, 30e3)
    np.testing.assert_allclose(r1, r2, rtol=0, atol=1e-12 * np.abs(r1).max())
    assert abs(K1 - K2).max() <= 1e-12 * abs(K1).max()
    assert type(S).residual_and_tangent is MembraneSystem.residual_and_tangent


def test_contact_terms_are_not_zero():
    """The FD test above would pass for terms that vanish: the contact residual must push the
    penetrating face down and the liquid pressure must push the face down too."""
    m = quarter_box(4, 3, 2)
    base = ContactSystem(m, MAT)
    x = _state(base)
    r0 = base.residual_free(x, 30e3)
    for S in (
        ContactSystem(m, MAT, surface=Plane(top_m=T, depth_m=8e-6)),
        ContactSystem(m, MAT, liquid_pressure_pa=10e3),
    ):
        dr = S.residual_free(x, 30e3) - r0
        z = S.expand(dr).reshape(-1)[: S.n_u].reshape(-1, 3)[:, 2]
        assert z.sum() > 0  # r = f_int − f_ext: a downward external force raises the residual


MAT_PDMS = NeoHooke.from_young_poisson(0.75e6, 0.499)


@pytest.fixture(scope="module")
def level0(tmp_path_factory):
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh

    return build_mesh(MembraneGeometry(), MeshSettings(level=0), cache_dir=tmp_path_factory.mktemp("m"))


def test_closing_figures_and_contact_picture(level0, tmp_path):
    """The closing figures (areas, R_liquid on a log axis with a sealed step) and the picture of
    the top face coloured by contact pressure are written as PNGs."""
    from types import SimpleNamespace

    from coupling.plots.closing import closing_figures
    from coupling.plots.picture import render_contact_pressure
    from coupling.system.closing import ClosingPressures

    curve = SimpleNamespace(
        dp_pa=np.array([0.0, 5e3, 10e3, 15e3]),
        provenance={"R_open_pa_s_per_m3": 2e13},
        diagnostics={
            "contact_area_m2": np.array([0, 1e-10, 3e-10, 5e-10]),
            "open_area_m2": np.array([6e-10, 2e-10, 1e-11, 0.0]),
            "R_liquid_pa_s_per_m3": np.array([2e13, 1e15, 1e17, np.inf]),
        },
    )
    closing = ClosingPressures(touch_pa=3e3, seal_pa=15e3, hydraulic_pa=8e3, leak_area_m2=None, notes={})
    paths = closing_figures(curve, closing, tmp_path, liquid_pressure_pa=0.0, closed_ratio=1000)
    assert set(paths) == {"closing_areas_png", "closing_r_liquid_png"}
    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=8e-6))
    X = S.node_locations().T
    pc = np.where(np.isclose(X[:, 2], X[:, 2].max()), 1e4 * (1 + X[:, 0] / X[:, 0].max()), 0.0)
    used = render_contact_pressure(X, S.mesh.t.T, np.zeros_like(X), pc, tmp_path / "c.png", title="test")
    assert used in ("pyvista", "matplotlib")
    for p in [*paths.values(), tmp_path / "c.png"]:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_contact_area_is_the_measure_of_the_closed_gap():
    """The contact area integrates the set g ≤ 0 with sub-facet resolution: for a P2-exact
    paraboloid bulge u_z = A (1 − ξ² − η²) (ξ = 2x/L, η = 2y/W) under a plane at h the set is
    the ellipse ξ² + η² ≤ 1 − h/A, of area π L W (1 − h/A)/4 (full membrane). The error falls
    with the mesh at second order (the gap is interpolated linearly on the sub-triangles:
    0.74, 0.19, 0.050 %), where counting the quadrature weights of the closed points is not
    even monotone (0.60, 2.75, 0.11 %)."""
    A, h = 10e-6, 6e-6
    exact = np.pi * L * W * (1 - h / A) / 4
    errors = []
    for n in ((4, 2, 1), (8, 4, 1), (16, 8, 1)):
        S = ContactSystem(quarter_box(*n, grade=1.0), MAT, surface=Plane(top_m=T, depth_m=h))
        X = S.node_locations()
        x = S.zero_state()
        x[2 : S.n_u : 3] = A * (1 - (2 * X[0] / L) ** 2 - (2 * X[1] / W) ** 2)
        errors.append(abs(S.contact_state(x, 10e3).contact_area_m2 / exact - 1))
    assert errors[0] < 0.02 and errors[2] < 2e-3
    assert errors[1] < 0.3 * errors[0] and errors[2] < 0.3 * errors[1]  # order ≥ 1.7


def test_a_correction_into_the_plane_is_shortened_to_the_step_depth():
    """The ratio test of ContactTerm.step_fraction on a plane, where the gap is linear in the
    displacement: a lift of the top face by 2h (u_z = 2h at every free node; the P2 field then
    reaches a little more between the clamped nodes) is cut to α ≈ (h + b)/(2h) with
    b = ratio · ζ h, and the deepest point then sits exactly b deep; a lift that stays above the
    plane and ``step_pressure_ratio = None`` keep the whole correction (the rule itself:
    tests/fem/test_contact_step.py)."""
    from fem.contact import ContactSettings

    h = 8e-6
    S = ContactSystem(quarter_box(4, 2, 1), MAT, surface=Plane(top_m=T, depth_m=h))
    b = S.contact.step_pressure_ratio * S.penetration_target * h
    assert b == pytest.approx(3e-3 * h)
    x0 = S.zero_state()
    lift = np.zeros(S.n_dofs)
    lift[2 : S.n_u : 3] = 1.0  # u_z everywhere (the clamped DOFs are not free and stay 0)
    dx = (2 * h * lift)[S.free_dofs]
    alpha = S.step_limit(x0, dx)
    assert 0.8 * (h + b) / (2 * h) < alpha <= (h + b) / (2 * h)
    x = x0.copy()
    x[S.free_dofs] += alpha * dx
    assert -S.gap(x).min() == pytest.approx(b, rel=1e-9)
    assert S.step_limit(x0, 0.25 * dx) == 1.0  # lifted by h/2: no contact
    off = ContactSystem(
        quarter_box(4, 2, 1), MAT, surface=Plane(top_m=T, depth_m=h), settings=ContactSettings(step_pressure_ratio=None)
    )
    assert off.step_limit(x0, dx) == 1.0


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("step_pressure_ratio", 0.5, "`step_pressure_ratio` = 0.5 is outside the allowed range 1 ≤ ratio ≤ 1e6"),
        ("penetration_target", 0.1, "`penetration_target` = 0.1, `penetration_bound` = 0.005: need 0 < target ≤ 0.05"),
        ("penetration_bound", 0.0, "`penetration_target` = 3e-05, `penetration_bound` = 0.0: need"),
        ("ramp_fraction", 0.5, "`ramp_fraction` = 0.5 is outside the allowed range 0 < ramp_fraction ≤ 2 × "),
        ("top_face", "", "`top_face` = '' must be a boundary name"),
        ("contact_intorder", 0, "`contact_intorder` = 0 is outside the allowed range: an integer ≥ 1"),
        ("symmetry_copies", 2.0, "`symmetry_copies` = 2.0 is outside the allowed range: an integer ≥ 1"),
    ],
)
def test_contact_settings_refuse_a_bad_value(field, value, match):
    from fem.contact import ContactSettings

    with pytest.raises(ValueError, match=match):
        ContactSettings(**{field: value})


def test_a_contact_system_without_its_top_face_is_refused():
    from fem.contact import ContactSettings

    with pytest.raises(ValueError, match="boundary 'lid' is missing from the mesh"):
        ContactSystem(
            quarter_box(2, 2, 1), MAT, surface=Plane(top_m=T, depth_m=8e-6), settings=ContactSettings(top_face="lid")
        )


def test_top_profiles_interpolate_the_state_and_reuse_their_probes():
    """The deformed top along lateral lines: at a mesh vertex of the top face the profile is that
    vertex's displaced position exactly (P2 interpolation at a node), for any state; the probes
    of a set of reference points are made once and serve every later state."""
    m = quarter_box(4, 3, 2)
    S = ContactSystem(m, MAT, surface=Plane(top_m=T, depth_m=8e-6))
    X = S.node_locations()
    top = np.flatnonzero(np.isclose(X[2], T))
    v = next(i for i in top if 0 < X[0, i] < L / 2 and 0 < X[1, i] < W / 2)  # off the symmetry planes
    st, la = np.array([X[1, v]]), np.array([X[0, v]])  # channel along y: stations in y, lateral x
    for seed in (0, 1):
        x = _state(S, seed)
        lat, z = S.top_profiles(x, st, la, direction="y")
        u = x[: S.n_u].reshape(-1, 3)[v]
        assert lat[0, 0] == pytest.approx(X[0, v] + u[0], rel=1e-9, abs=1e-15)
        assert z[0, 0] == pytest.approx(T + u[2], rel=1e-9, abs=1e-15)
    assert len(S._probes) == 1
