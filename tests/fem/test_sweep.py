"""Sweep-level verification: small-load linear limit (independent linear-elastic solves and
thick-plate theory), locking, near-incompressibility, the two volume computations, inputs."""

import numpy as np
import pytest
import skfem
from _fem_testmesh import quarter_box

from fem.forms import MembraneSystem
from fem.load_path import LoadPathOptions
from fem.material import NeoHooke
from fem.newton import NewtonOptions, newton_solve
from fem.sweep import MembraneMeasures, SweepOptions, pressure_targets, sweep_membrane
from tests.fem._oracle import linear_mixed_deflection

E, NU = 0.75e6, 0.499
L, W, T = 500e-6, 200e-6, 40e-6


def _linear_p2_deflection(mesh, young, poisson, dp_pa):
    """Same with displacement-only P2 and skfem.models.elasticity.linear_elasticity."""
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    vb = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()))
    fb = skfem.FacetBasis(mesh, skfem.ElementVector(skfem.ElementTetP2()), facets=mesh.boundaries["pressure_face"])
    K = linear_elasticity(*lame_parameters(young, poisson)).assemble(vb)
    rhs = skfem.LinearForm(lambda v, w: dp_pa * v[2]).assemble(fb)
    fixed = np.concatenate(
        [vb.get_dofs("symmetry_x").all("u^1"), vb.get_dofs("symmetry_y").all("u^2"), vb.get_dofs("clamped").all()]
    )
    x = skfem.solve(*skfem.condense(K, rhs, D=fixed))
    centre = np.flatnonzero(np.linalg.norm(vb.doflocs[:, ::3], axis=0) < 1e-12)[0]
    return x[3 * centre + 2]


def _small_load_deflection(mesh, material, dp_pa, formulation="mixed", load="follower"):
    S = MembraneSystem(mesh, material, formulation=formulation)
    res = newton_solve(S, S.zero_state(), dp_pa, load=load)
    assert res.converged
    return MembraneMeasures(S).delta_max_m(res.x)


@pytest.mark.parametrize("load", ["follower", "dead"])
def test_small_load_matches_linear_mixed_elasticity(load):
    """At ΔP = 10 Pa (strains ~1e-4) the nonlinear solution is the linear one (same mesh, same
    P2/P1 spaces): agreement to the O(strain) nonlinearity."""
    mesh = quarter_box(5, 3, 2)
    dp = 10.0
    nonlin = _small_load_deflection(mesh, NeoHooke.from_young_poisson(E, NU), dp, load=load)
    lin = linear_mixed_deflection(mesh, E, NU, dp)
    assert nonlin == pytest.approx(lin, rel=2e-4)


def test_small_load_displacement_formulation_matches_skfem_linear_elasticity():
    mesh = quarter_box(5, 3, 2)
    nonlin = _small_load_deflection(mesh, NeoHooke.from_young_poisson(E, 0.45), 10.0, formulation="displacement")
    assert nonlin == pytest.approx(_linear_p2_deflection(mesh, E, 0.45, 10.0), rel=2e-4)


def test_small_load_compliance_against_thick_plate_theory():
    """Clamped strip of width b = wm, thickness t (Timoshenko & Woinowsky-Krieger 1959, §§ 2, 9;
    shear term of the Timoshenko/Mindlin strip with κ_s = 5/6):
        w/q = b⁴/(384 D) + b²/(8 κ_s G t),  D = E t³ / (12 (1 − ν²)),  G = E / (2 (1 + ν))
          = 0.782 + 0.600 = 1.38 µm/kPa (physics.md §2.1).
    A finite plate (lm/wm = 2.5) is stiffer: its bending coefficient is 0.00254 against
    1/384 = 0.00260 already at a/b = 2 (Timoshenko & W.-K. 1959, table 35), and the 3-D clamp
    (u = 0 over the whole edge face) is stiffer than the plate-theory clamp, which lets the
    section shear at the wall. The FEM compliance must therefore lie below the strip value and
    within 20 % of it."""
    mesh = quarter_box(10, 6, 4)
    dp = 100.0
    mat = NeoHooke.from_young_poisson(E, NU)
    compliance = _small_load_deflection(mesh, mat, dp) / dp
    D = E * T**3 / (12 * (1 - NU**2))
    G = E / (2 * (1 + NU))
    strip = W**4 / (384 * D) + W**2 / (8 * (5 / 6) * G * T)
    assert strip == pytest.approx(1.38e-9, rel=0.01)  # the physics.md number, in m/Pa
    assert 0.80 * strip < compliance < 1.0 * strip, compliance / strip


def test_mixed_formulation_does_not_lock():
    """ν = 0.499 → 0.4999 on a coarse mesh: the mixed P2/P1 compliance is unchanged and close to a
    refined mixed solution, while displacement-only P1 locks (far too stiff, and stiffening as
    ν → 0.5) and P2 is visibly stiffer."""
    coarse, fine = quarter_box(4, 3, 2), quarter_box(8, 6, 4)
    dp = 100.0

    def delta(mesh, nu, formulation="mixed", order=2):
        S = MembraneSystem(mesh, NeoHooke.from_young_poisson(E, nu), formulation=formulation, u_order=order)
        res = newton_solve(S, S.zero_state(), dp)
        return MembraneMeasures(S).delta_max_m(res.x)

    mixed = {nu: delta(coarse, nu) for nu in (0.499, 0.4999)}
    p1 = {nu: delta(coarse, nu, "displacement", 1) for nu in (0.499, 0.4999)}
    p2 = delta(coarse, 0.499, "displacement", 2)
    reference = delta(fine, 0.499)
    assert mixed[0.4999] == pytest.approx(mixed[0.499], rel=5e-3)
    assert mixed[0.499] == pytest.approx(reference, rel=0.05)
    assert p1[0.499] < 0.6 * mixed[0.499]
    assert p1[0.4999] < 0.97 * p1[0.499]
    assert p2 < 0.97 * mixed[0.499]


@pytest.fixture(scope="module")
def sweep60():
    newton = NewtonOptions(rtol=1e-8, reuse_factorization=True, krylov_maxiter=None)
    options = SweepOptions(dp_max_pa=60e3, dp_step_pa=10e3, path=LoadPathOptions(newton=newton, max_step_pa=40e3))
    return sweep_membrane(quarter_box(5, 3, 2), NeoHooke.from_young_poisson(E, NU), options)


def test_sweep_curve_structure_and_reference_state(sweep60):
    c = sweep60.curve
    # every 10 kPa, the first interval also at its quarters (adaptive default, fem.sweep)
    np.testing.assert_allclose(c.dp_pa, [0.0, 2.5e3, 5e3, 7.5e3, *np.arange(10e3, 60e3 + 1, 10e3)])
    assert c.stop_reason == "reached dp_max" and c.limit_pressure_pa is None
    assert c.delta_max_m[0] == 0.0 and c.swept_volume_m3[0] == 0.0
    assert np.all(sweep60.points[0].state == 0.0)
    assert np.all(np.diff(c.delta_max_m) > 0) and np.all(np.diff(c.swept_volume_m3) > 0)
    # stiffening: the secant compliance falls with load (membrane action)
    assert c.delta_max_m[-1] / c.dp_pa[-1] < c.delta_max_m[1] / c.dp_pa[1]
    assert np.all(c.diagnostics["residual_norm"] <= 1e-5)
    assert c.provenance["n_dofs"] == sweep60.system.n_dofs


def test_near_incompressibility_and_the_mixed_constraint(sweep60):
    """∫(J − 1) dV / V₀ is small at full load and equals ∫ p dV / (κ V₀) (the q = 1 test function of
    the pressure equation, satisfied to the Newton tolerance)."""
    S = sweep60.system
    x = sweep60.final_state
    mean_J1 = S.jacobian_measures(x)["mean_J_minus_1"]
    assert abs(mean_J1) < 3e-3
    pb = S.pressure_basis
    mean_p = float(np.sum(np.asarray(pb.interpolate(S.pressure_field(x))) * pb.dx)) / S.reference_volume_m3
    assert mean_J1 == pytest.approx(mean_p / S.material.kappa_pa, rel=1e-5)
    assert sweep60.curve.diagnostics["min_det_F"][-1] > 0


def test_two_volume_computations_agree(sweep60):
    c = sweep60.curve
    check = c.diagnostics["volume_check_m3"]
    np.testing.assert_allclose(check[1:], c.swept_volume_m3[1:], rtol=0.02)


def test_volume_check_equals_trimesh_on_the_closed_full_surface(sweep60):
    """The linear-triangulation volume equals trimesh's volume of the watertight surface formed
    by the mirrored deformed chamber face and its flat reference copy."""
    trimesh = pytest.importorskip("trimesh")
    S = sweep60.system
    m = MembraneMeasures(S)
    x = sweep60.final_state
    Xd, tris = m.deformed_face_triangles(x)
    X0 = S.node_locations()
    verts, faces = [], []
    n = Xd.shape[1]
    k = 0
    for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
        s = np.array([sx, sy, 1.0])[:, None]
        flip = sx * sy < 0
        for pts, reverse in ((Xd * s, flip), (X0 * s, not flip)):
            verts.append(pts.T)
            f = tris.T + k * n
            faces.append(f[:, ::-1] if reverse else f)
            k += 1
    mesh = trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=True)
    mesh.merge_vertices(digits_vertex=12)
    mesh.remove_unreferenced_vertices()
    assert mesh.is_watertight
    assert abs(mesh.volume) == pytest.approx(m.volume_check_m3(x), rel=1e-9)


def test_volume_check_converges_to_the_exact_p2_volume():
    """The linear-triangulation volume differs from the exact P2 facet integral by O(h²)."""
    mat = NeoHooke.from_young_poisson(E, NU)
    gaps = []
    for n in (1, 2):
        S = MembraneSystem(quarter_box(4 * n, 3 * n, 2), mat)
        res = newton_solve(S, S.zero_state(), 10e3)
        m = MembraneMeasures(S)
        v = m.swept_volume_m3(res.x)
        gaps.append(abs(m.volume_check_m3(res.x) - v) / v)
    assert gaps[1] < gaps[0] / 2.5, gaps


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dp_max_pa": 0.0}, "`dp_max_pa`"),
        ({"dp_max_pa": -1e3}, "`dp_max_pa`"),
        ({"dp_step_pa": 0.0}, "`dp_step_pa`"),
        ({"dp_step_pa": 300e3}, "`dp_step_pa`"),
        ({"load": "gravity"}, "`load`"),
        ({"formulation": "hybrid"}, "`formulation`"),
    ],
)
def test_bad_inputs_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        sweep_membrane(quarter_box(2, 2, 1), NeoHooke.from_young_poisson(E, NU), SweepOptions(**kwargs))


def test_pressure_targets():
    np.testing.assert_allclose(pressure_targets(200e3, 5e3), np.arange(0, 200e3 + 1, 5e3))
    t = pressure_targets(100.0, 30.0)
    assert t.size == 5 and np.all(np.diff(t) <= 30.0) and t[-1] == 100.0


def test_limit_point_sweep_returns_the_curve_up_to_it():
    """A soft membrane (E/4) reaches its limit point inside 0–200 kPa: the curve ends there."""
    c = sweep_membrane(quarter_box(4, 3, 2), NeoHooke.from_young_poisson(E / 4, NU), SweepOptions()).curve
    assert c.stop_reason == "limit point"
    assert c.limit_pressure_pa == c.dp_max_pa < 200e3


def test_vtu_export_round_trip(sweep60, tmp_path):
    """The mirrored tetra10 VTU reads back with positive cells, exact edge midpoints, the full
    membrane's volume, the centre deflection of the curve and J ≈ 1."""
    import meshio

    from fem.export import StepWriter, write_state_vtu, write_vtu

    path = write_vtu(tmp_path / "membrane.vtu", sweep60)
    m = meshio.read(path)
    c = m.cells_dict["tetra10"]
    assert c.shape[0] == 4 * sweep60.system.mesh.nelements
    P = m.points
    a, b, cc, d = (P[c[:, i]] for i in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, cc - a), d - a) / 6
    assert np.all(vol > 0)
    assert vol.sum() == pytest.approx(L * W * T, rel=1e-12)
    for k, (i, j) in enumerate(((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))):
        np.testing.assert_allclose(P[c[:, 4 + k]], 0.5 * (P[c[:, i]] + P[c[:, j]]), atol=1e-15)
    u = m.point_data["displacement [m]"]
    centre = np.flatnonzero(np.linalg.norm(P, axis=1) < 1e-12)
    np.testing.assert_allclose(u[centre, 2], sweep60.curve.delta_max_m[-1], rtol=1e-12)
    # mirror symmetry: u_x is odd in x
    assert np.abs(u[:, 0].sum()) < 1e-9 * np.abs(u[:, 0]).sum()
    J = m.cell_data_dict["J [-]"]["tetra10"]
    assert np.all(np.abs(J - 1) < 0.5) and abs(np.average(J, weights=vol) - 1) < 3e-3
    with pytest.raises(ValueError, match="`path`"):
        write_state_vtu(tmp_path / "x.vtk", sweep60.system, sweep60.final_state)
    writer = StepWriter(tmp_path, sweep60.system, every=3)
    for point in sweep60.points:
        writer(point)
    assert [p.name for p in writer.written] == [f"membrane_step_{i:04d}.vtu" for i in range(0, len(sweep60.points), 3)]


@pytest.mark.parametrize("max_step_pa", [None, 40e3])
def test_progress_and_on_step_stream_every_converged_step(max_step_pa):
    """progress sees every converged pressure (ascending, to the end); on_step every tabulated point."""
    seen, points = [], []
    res = sweep_membrane(
        quarter_box(2, 2, 1),
        NeoHooke.from_young_poisson(E, NU),
        SweepOptions(dp_max_pa=20e3, dp_step_pa=10e3, path=LoadPathOptions(max_step_pa=max_step_pa)),
        progress=seen.append,
        on_step=points.append,
    )
    assert seen == sorted(seen) and seen[-1] == res.curve.dp_pa[-1] == 20e3
    expected = [0.0, 10e3, 20e3] if max_step_pa is None else [0.0, 2.5e3, 5e3, 7.5e3, 10e3, 20e3]
    assert list(res.curve.dp_pa) == [p.dp_pa for p in points] == expected
    if max_step_pa is None:
        assert seen == list(res.curve.dp_pa)
    assert [p.delta_max_m for p in points] == list(res.curve.delta_max_m)
    assert points[-1].state is res.final_state


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("dp_max_pa", float("nan"), "`dp_max_pa` = nan Pa is outside the allowed range: a finite number > 0"),
        ("dp_step_pa", -5e3, "`dp_step_pa` = -5000.0 Pa is outside the allowed range: a finite number > 0"),
        ("dp_step_pa", 300e3, "`dp_step_pa` = 300000.0 Pa is outside the allowed range: 0 < dp_step_pa ≤ dp_max_pa"),
        ("load", "gravity", "`load` = 'gravity' is not one of"),
        ("formulation", "hybrid", "`formulation` = 'hybrid' is not one of \\('mixed', 'displacement'\\)"),
        ("intorder", 0, "`intorder` = 0 is outside the allowed range: None or an integer ≥ 1"),
        ("limit_by_volume", "yes", "`limit_by_volume` = 'yes' must be True or False"),
        ("path", None, "`path` = None must be a LoadPathOptions"),
    ],
)
def test_sweep_options_refuse_a_bad_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        SweepOptions(**{field: value})


def test_sweep_options_defaults():
    """0–200 kPa every 5 kPa, follower load, mixed P2/P1, adaptive steps up to 40 kPa with the
    dense-output tolerance 1e-4, the load path's Newton options otherwise."""
    o = SweepOptions()
    assert (o.dp_max_pa, o.dp_step_pa, o.load, o.formulation, o.solver) == (200e3, 5e3, "follower", "mixed", "auto")
    assert (o.intorder, o.limit_by_volume) == (None, False)
    assert o.path == LoadPathOptions(max_step_pa=40e3, dense_tol=1e-4) and o.newton == LoadPathOptions().newton
