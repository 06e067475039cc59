"""The hexahedral variant (fem.mesh_hex, Q2/Q1 elements): its mesh, its kernels against scikit-fem's
generic forms, its small-load limit against linear mixed elasticity and plate theory, its
convergence, the analytic contact case, its VTU, and the design key."""

from __future__ import annotations

import meshio
import numpy as np
import pytest
import skfem
from _fem_testmesh import quarter_box
from scipy.optimize import brentq

from fem.contact import ContactSettings, ContactSystem, Plane
from fem.export import write_state_vtu
from fem.forms import MembraneSystem
from fem.material import NeoHooke
from fem.mesh import MembraneGeometry, MeshSettings, build_mesh, cache_key, estimate_dofs, mesh_layout
from fem.mesh_hex import hex_mesh
from fem.newton import NewtonOptions, newton_solve
from fem.sweep import MembraneMeasures
from tests.fem._oracle import linear_mixed_deflection

E, NU = 0.75e6, 0.499
L, W, T = 500e-6, 200e-6, 40e-6
MAT = NeoHooke.from_young_poisson(E, NU)


def _box(nx, ny, nz, *, clamped=True):
    """A uniform quarter box of hexahedra with the mesh contract's boundaries."""
    return quarter_box(nx, ny, nz, grade=1.0, cells="hex", clamped=clamped)


def _small_load(mesh, dp_pa, **kw):
    S = MembraneSystem(mesh, MAT, **kw)
    res = newton_solve(S, S.zero_state(), dp_pa)
    assert res.converged
    return S, MembraneMeasures(S).delta_max_m(res.x)


def test_hex_mesh_has_the_named_faces_and_the_unknowns_of_the_tetrahedra():
    """Same lattice: the Q2/Q1 unknowns equal the P2/P1 ones (``estimate_dofs``), and the faces
    cover the box."""
    geometry = MembraneGeometry()
    settings = MeshSettings(level=0, element="hex")
    mm = build_mesh(geometry, settings)
    m = mm.mesh
    assert isinstance(m, skfem.MeshHex) and mm.path is None
    nx, ny, nz = mesh_layout(geometry, settings)["divisions"]
    assert mm.stats["n_hex"] == nx * ny * nz and mm.stats["divisions"] == (nx, ny, nz)
    assert mm.stats["volume_m3"] == pytest.approx(geometry.quarter_volume_m3, rel=1e-12)
    S = MembraneSystem(mm, MAT)
    assert S.n_dofs == estimate_dofs(geometry, settings) == estimate_dofs(geometry, MeshSettings(level=0))
    area = {name: float(np.ptp(m.p[:2, m.facets[:, f]], axis=1).prod(axis=0).sum()) for name, f in m.boundaries.items()}
    assert area["pressure_face"] == pytest.approx(L * W / 4) and area["top_face"] == pytest.approx(L * W / 4)
    assert len(np.unique(np.concatenate(list(m.boundaries.values())))) == m.boundary_facets().size


def test_hex_mesh_key_differs_and_the_tetrahedral_key_is_unchanged():
    geometry = MembraneGeometry()
    tet, hexa = MeshSettings(level=1), MeshSettings(level=1, element="hex")
    assert cache_key(geometry, tet) != cache_key(geometry, hexa)
    assert cache_key(geometry, tet) == cache_key(geometry, MeshSettings(level=1, element="tet"))
    with pytest.raises(ValueError, match="`element` = 'prism' is outside the allowed values tet, hex"):
        MeshSettings(element="prism")


def test_bonded_footprints_split_the_hexahedral_faces():
    """A bonded layer under a channel: the bottom face loaded over the chamber, the top face wet
    over the channel, the rest bonded (fem.support.split_faces on quadrilateral facets)."""
    geometry = MembraneGeometry(
        length_m=300e-6,
        width_m=100e-6,
        thickness_m=10e-6,
        support="bonded",
        margin_m=20e-6,
        liquid="channel",
        liquid_width_m=100e-6,
        liquid_direction="y",
    )
    layout = mesh_layout(geometry, MeshSettings(level=0))
    m = hex_mesh(geometry, layout)
    c = {k: m.p[:, m.facets[:, f]].mean(axis=1) for k, f in m.boundaries.items()}
    assert np.all(c["pressure_face"][0] < 150e-6 + 1e-12) and np.all(c["pressure_face"][1] < 50e-6 + 1e-12)
    assert np.all(c["top_face"][0] < 50e-6 + 1e-12)  # the channel's half width along x
    assert np.any(np.abs(c["clamped"][2]) < 1e-12) and np.any(np.abs(c["clamped"][2] - 10e-6) < 1e-12)


def test_compiled_and_numpy_kernels_agree_on_hexahedra():
    """The compiled element loop with 27 displacement and 8 pressure functions equals the numpy
    kernel (residual and tangent) at a deformed state."""
    mesh = _box(3, 2, 2)
    a = MembraneSystem(mesh, MAT, kernel="compiled")
    b = MembraneSystem(mesh, MAT, kernel="structured")
    rng = np.random.default_rng(4)
    x = a.zero_state()
    x[a.free_dofs] = 1e-7 * rng.standard_normal(a.n_free)
    ra, Ka = a.residual_and_tangent(x, 3e3, "follower")
    rb, Kb = b.residual_and_tangent(x, 3e3, "follower")
    np.testing.assert_allclose(ra, rb, rtol=1e-10, atol=1e-12 * np.abs(rb).max())
    assert abs(Ka - Kb).max() <= 1e-10 * abs(Kb).max()


def test_small_load_matches_linear_mixed_q2q1_elasticity():
    """At 10 Pa the nonlinear Q2/Q1 solution is the linear one (same spaces, skfem's generic
    forms): agreement to the O(strain) nonlinearity."""
    mesh = _box(4, 3, 2)
    _, nonlin = _small_load(mesh, 10.0)
    assert nonlin == pytest.approx(linear_mixed_deflection(mesh, E, NU, 10.0, cells="hex"), rel=2e-4)


def test_small_load_compliance_against_thick_plate_theory():
    """As for the tetrahedra (test_sweep.py): below the clamped-strip compliance of thick-plate
    theory, 1.38 µm/kPa, and within 20 % of it."""
    D = E * T**3 / (12 * (1 - NU**2))
    G = E / (2 * (1 + NU))
    strip = W**4 / (384 * D) + W**2 / (8 * (5 / 6) * G * T)
    _, delta = _small_load(_box(6, 4, 3), 100.0)
    assert 0.80 * strip < delta / 100.0 < strip


def test_hexahedra_converge_to_the_tetrahedra_limit():
    """Uniform refinement 3 × 3 × 2 → 6 × 6 × 4 → 12 × 12 × 8 of the hexahedra at 100 Pa: the
    deflection converges monotonically with a positive observed order, and its Richardson
    limit agrees with that of P2/P1 tetrahedra on the same boxes (two independent
    discretisations of one continuum problem) to 0.3 %."""
    from fem.convergence import three_grid_estimate

    counts = [(3, 3, 2), (6, 6, 4), (12, 12, 8)]
    hexa = [_small_load(_box(*n), 100.0)[1] for n in counts]
    tets = [_small_load(quarter_box(*n, grade=1.0), 100.0)[1] for n in counts]
    assert hexa[0] < hexa[1] < hexa[2]
    eh = three_grid_estimate(hexa[2], hexa[1], hexa[0], 2.0)
    et = three_grid_estimate(tets[2], tets[1], tets[0], 2.0)
    assert float(eh.order) > 0.5 and float(et.order) > 0.5
    assert float(eh.extrapolated) == pytest.approx(float(et.extrapolated), rel=3e-3)
    # on the same boxes (the same unknowns) Q2 is the closer to the limit
    assert abs(hexa[2] / float(eh.extrapolated) - 1) < abs(tets[2] / float(et.extrapolated) - 1)


def test_a_free_hex_block_compressed_against_a_plane_is_uniaxial_compression():
    """The analytic contact case of test_contact_sweep.py on hexahedra (quadrilateral top facets):
    homogeneous uniaxial compression, the contact carrying ΔP/λ per reference area."""
    mesh = _box(3, 2, 2, clamped=False)
    h = 8e-6
    settings = ContactSettings()
    d0 = settings.ramp_fraction * h
    S = ContactSystem(mesh, MAT, surface=Plane(top_m=T - h - d0, depth_m=h), settings=settings)
    dp = 10e3
    res = newton_solve(S, S.zero_state(), dp, NewtonOptions(max_iterations=40))
    assert res.converged
    lam = brentq(lambda v: MAT.mu_pa * (v * v - 1.0 / v) + dp, 0.5, 1.0)
    d_exact = S.penetration_target * h / lam + 0.5 * d0
    pen = -S.gap(res.x)
    np.testing.assert_allclose(pen, d_exact, rtol=2e-2)
    assert S.contact.contact_area(res.x) == pytest.approx(L * W, rel=1e-9)  # the whole face, four quarters
    uz = S.displacement(res.x)[2]
    bottom = S.node_locations()[2] < 1e-9 * T
    np.testing.assert_allclose(uz[bottom], T * (1 - lam) - d0 + d_exact, rtol=2e-3)


def test_hex_vtu_has_positive_triquadratic_cells_and_the_displacement(tmp_path):
    mesh = _box(3, 2, 2)
    S, _ = _small_load(mesh, 1e3)
    res = newton_solve(S, S.zero_state(), 1e3)
    path = write_state_vtu(tmp_path / "s.vtu", S, res.x)
    m = meshio.read(path)
    cells = m.cells_dict["hexahedron27"]
    assert cells.shape == (4 * 12, 27)  # mirrored into the full membrane
    P = m.points
    for c in cells[::7]:
        a = P[c[[1, 3, 4]]] - P[c[0]]  # the edges from vertex 0 along x, y, z
        assert np.linalg.det(a) > 0
        np.testing.assert_allclose(P[c[8]], 0.5 * (P[c[0]] + P[c[1]]), atol=1e-15)  # edge node (0, 1)
        np.testing.assert_allclose(P[c[26]], P[c[:8]].mean(axis=0), atol=1e-15)  # body node
    u = m.point_data["displacement [m]"]
    centre = np.flatnonzero(np.linalg.norm(P, axis=1) < 1e-12)[0]
    assert u[centre, 2] == pytest.approx(MembraneMeasures(S).delta_max_m(res.x), rel=1e-12)
    assert np.all(np.isfinite(m.point_data["hydrostatic stress p [Pa]"]))
