"""Pressure sweeps with contact (fem.contact_sweep): a far plane reproducing the free curve, the
plane at depth h (touch at the free curve's δ_top = h, then held at h within the bound), a
contact failure, the contact pressure field, and the options' validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from fem.contact import ContactSettings, ContactSystem, Plane
from fem.contact_sweep import ContactOptions
from fem.material import NeoHooke

T = 40e-6

MAT_PDMS = NeoHooke.from_young_poisson(0.75e6, 0.499)


@pytest.fixture(scope="module")
def level0(tmp_path_factory):
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh

    return build_mesh(MembraneGeometry(), MeshSettings(level=0), cache_dir=tmp_path_factory.mktemp("m"))


@pytest.fixture(scope="module")
def free_curve(level0):
    from fem.load_path import LoadPathOptions
    from fem.sweep import SweepOptions, sweep_membrane

    # every target a converged step (no dense output), so that the comparisons are solver to solver
    return sweep_membrane(
        level0, MAT_PDMS, SweepOptions(dp_max_pa=14e3, dp_step_pa=1e3, path=LoadPathOptions(max_step_pa=None))
    ).curve


def test_far_plane_reproduces_the_free_curve(level0, free_curve):
    from fem.contact_sweep import sweep_contact

    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=1e-3))
    res = sweep_contact(S, 14e3, 1e3)
    c = res.sweep.curve
    # both converged at every target: equal to the Newton tolerance
    idx = [int(np.argmin(np.abs(free_curve.dp_pa - p))) for p in c.dp_pa]
    np.testing.assert_allclose(free_curve.dp_pa[idx], c.dp_pa, rtol=0, atol=1e-6)
    np.testing.assert_allclose(c.delta_max_m, free_curve.delta_max_m[idx], rtol=2e-6, atol=0)
    np.testing.assert_allclose(c.swept_volume_m3[1:], free_curve.swept_volume_m3[idx][1:], rtol=2e-6, atol=0)
    assert all(s.contact_area_m2 == 0.0 and s.penetration_max_m == 0.0 for s in res.states)


def test_plane_touches_at_the_free_inverse_then_holds(level0, free_curve):
    """Plane at h = 8 µm: first contact where the free curve has δ_top = h (within 0.5 %); then
    δ_top stays at h (the centre node sits between the contact quadrature points: at most 3 %
    below h on this coarse mesh, never above h by more than the penetration bound), every
    step's penetration is within 0.5 % of h, and V grows more slowly than the free V."""
    from scipy.interpolate import PchipInterpolator

    from fem.contact_location import touch_pressure
    from fem.contact_sweep import sweep_contact

    h = 8e-6
    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
    res = sweep_contact(S, 14e3, 2e3)
    c = res.sweep.curve
    p_touch = touch_pressure(S, res)
    p_free = float(PchipInterpolator(free_curve.delta_max_top_m, free_curve.dp_pa)(h))
    assert p_touch == pytest.approx(p_free, rel=5e-3)
    after = c.dp_pa > p_touch
    assert after.sum() >= 2
    assert np.all(c.delta_max_top_m[after] <= h * (1 + 5e-3))
    assert np.all(c.delta_max_top_m[after] >= h * (1 - 3e-2))
    assert max(s.penetration_max_m for s in res.states) <= 5e-3 * h
    assert all(s.contact_area_m2 > 0 for s, a in zip(res.states, after) if a)
    v_free = np.interp(c.dp_pa, free_curve.dp_pa, free_curve.swept_volume_m3)
    i0 = int(np.flatnonzero(after)[0])
    assert np.all(np.diff(c.swept_volume_m3[i0:]) < np.diff(v_free[i0:]))
    assert c.swept_volume_m3[-1] < 0.97 * v_free[-1]


def test_contact_failure_is_reported_with_the_converged_steps(level0):
    from fem.contact import ContactFailure
    from fem.contact_sweep import ContactOptions, sweep_contact

    h = 8e-6
    S = ContactSystem(
        level0,
        MAT_PDMS,
        surface=Plane(top_m=T, depth_m=h),
        settings=ContactSettings(penetration_target=2e-3, penetration_bound=2e-3),
    )
    with pytest.raises(ContactFailure, match="contact failure: penetration") as info:
        sweep_contact(S, 14e3, 2e3, ContactOptions(max_uzawa=0))  # the pure penalty: no re-solve at the same load
    exc = info.value
    assert "\n" not in str(exc)
    part = exc.partial_result
    assert part is not None and part.sweep.curve.dp_pa[-1] < exc.dp_pa
    assert all(s.penetration_max_m <= 2e-3 * h for s in part.states)


def test_contact_pressure_field_carries_the_contact_force(level0, tmp_path):
    """The nodal contact-pressure field of the VTU (fem.export via ContactSystem.extra_point_fields):
    zero off the top face, ≥ 0, and its integral over the top face is the contact force of
    the quadrature points (an averaging, so within 15 %); the VTU carries it."""
    import meshio

    from fem.contact_sweep import sweep_contact
    from fem.export import write_state_vtu

    h = 8e-6
    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
    res = sweep_contact(S, 14e3, 2e3)
    x, dp = res.sweep.final_state, float(res.dp_pa[-1])
    pn = S.extra_point_fields(x)["contact pressure [Pa]"]
    # the penalty's pressure of the last step's state at its load
    np.testing.assert_array_equal(pn, S.contact_pressure_nodes(x, dp))
    top = np.zeros(S.n_nodes, dtype=bool)
    top[S.contact._tnodes.ravel()] = True
    assert pn.min() >= 0 and np.all(pn[~top] == 0) and pn.max() > 0
    integral = float((np.einsum("fqa,fa->fq", S.contact._tN, pn[S.contact._tnodes]) * S.contact._tdx).sum())
    force = res.states[-1].contact_force_n / S.copies
    assert integral == pytest.approx(force, rel=0.15)
    path = write_state_vtu(tmp_path / "s.vtu", S, x, field_data={"dP [Pa]": dp})
    m = meshio.read(path)
    assert np.isclose(np.max(m.point_data["contact pressure [Pa]"]), pn.max())


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("max_uzawa", -1, "`max_uzawa` = -1 is outside the allowed range: an integer ≥ 0"),
        ("max_uzawa", 1.5, "`max_uzawa` = 1.5 is outside the allowed range: an integer ≥ 0"),
        ("uzawa_stiffening", 0.5, "`uzawa_stiffening` = 0.5 is outside the allowed range: a finite number ≥ 1"),
        ("uzawa_stiffening", float("nan"), "`uzawa_stiffening` = nan is outside the allowed range"),
        ("uzawa_target", -1e-3, "`uzawa_target` = -0.001 is outside the allowed range: None or a finite number ≥ 0"),
        ("path", {"predictor_order": 0}, "`path` = .* must be a LoadPathOptions"),
        ("solver", 3, "`solver` = 3 must be a solver name"),
        ("uzawa_stall", 1.0, "`uzawa_stall` = 1.0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("uzawa_stall", 0, "`uzawa_stall` = 0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("formulation", "nitsche", "`formulation` = 'nitsche' is not one of \\('penalty', 'augmented'\\)"),
        ("closed_step_pa", 0.0, "`closed_step_pa` = 0.0 Pa is outside the allowed range"),
        ("precision", "half", "`precision` = 'half' is not one of \\('double', 'single'\\)"),
        ("closed_step_pa", float("inf"), "`closed_step_pa` = inf Pa is outside the allowed range"),
        ("threads", 0, "`threads` = 0 is outside the allowed range: an integer ≥ 1"),
    ],
)
def test_contact_options_refuse_a_bad_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        ContactOptions(**{field: value})


def test_contact_options_defaults_are_those_of_the_sweep():
    """The penalty formulation; modified Newton with 40 iterations and 10 factorisations, each
    step's first correction by GMRES on the tangent at its start, the last state as predictor,
    6 cutbacks; for the augmented Lagrangian 12 Uzawa re-solves at a fixed penalty, to half the
    penetration bound."""
    o = ContactOptions()
    assert o.formulation == "penalty"
    assert (o.path.newton.max_iterations, o.path.newton.rtol, o.path.newton.reuse_factorization) == (40, 1e-6, True)
    assert o.path.newton.max_factorizations == 10 and o.path.newton.krylov_first
    assert (o.path.predictor_order, o.path.max_cutbacks, o.path.max_step_pa) == (0, 6, None)
    assert (o.max_uzawa, o.uzawa_stiffening, o.uzawa_target, o.solver, o.uzawa_stall) == (12, 1.0, None, "auto", None)
    assert o.closed_step_pa is None and o.precision == "single"


@pytest.mark.parametrize("ratio, ramp", [(None, None), (100.0, None), (100.0, 2e-4)])
def test_a_free_block_compressed_against_a_plane_is_uniaxial_compression(ratio, ramp):
    """Analytic case: the quarter block with free lateral faces (no clamp) whose top face starts
    against the plane, loaded by ΔP below. The exact solution is homogeneous uniaxial compression
    (Ogden, *Non-linear Elastic Deformations*, §5.3): stretch λ through the thickness, λ^(−1/2)
    across, Cauchy stress σ_zz = μ (λ² − 1/λ) = −ΔP (incompressible neo-Hookean). The contact
    then carries ΔP on the deformed face, ΔP/λ per reference area, at every point, and the penalty
    penetration solves ε φ(d) = ΔP/λ, ε = ΔP/(ζ h): d = ζ h/λ + δ₀/2 past the ramp (the default
    δ₀), √(2 δ₀ ζ h/λ) in its quadratic part (δ₀ = 2e-4 h). The plane starts δ₀ inside the face
    (a contact stiffness at the first iterate: the block has no other support along z). With and
    without the shortened corrections (``step_pressure_ratio``; the first correction lifts the top
    face through the plane)."""
    import skfem
    from _fem_testmesh import graded

    from fem.newton import NewtonOptions, newton_solve

    lx, ly = 250e-6, 100e-6
    m = skfem.MeshTet.init_tensor(graded(3, lx), graded(2, ly), np.linspace(0.0, T, 3))
    tol = 1e-9 * lx
    mesh = m.with_boundaries(
        {
            "symmetry_x": lambda x: np.abs(x[0]) < tol,
            "symmetry_y": lambda x: np.abs(x[1]) < tol,
            "clamped": lambda x: np.zeros(x.shape[1], dtype=bool),
            "pressure_face": lambda x: np.abs(x[2]) < tol,
            "top_face": lambda x: np.abs(x[2] - T) < tol,
        }
    )
    h = 8e-6
    settings = ContactSettings(step_pressure_ratio=ratio, **({} if ramp is None else {"ramp_fraction": ramp}))
    d0 = settings.ramp_fraction * h
    S = ContactSystem(mesh, MAT_PDMS, surface=Plane(top_m=T - h - d0, depth_m=h), settings=settings)  # s = T − δ₀
    dp = 10e3
    res = newton_solve(S, S.zero_state(), dp, NewtonOptions(max_iterations=40))
    assert res.converged
    x = res.x
    mu = MAT_PDMS.mu_pa
    lam = brentq(lambda v: mu * (v * v - 1.0 / v) + dp, 0.5, 1.0)
    zeta = S.penetration_target
    quadratic = np.sqrt(2.0 * d0 * zeta * h / lam)
    d_exact = quadratic if quadratic < d0 else zeta * h / lam + 0.5 * d0
    assert (quadratic < d0) == (ramp is not None)  # which part of the ramp each case tests
    pen = -S.gap(x)
    np.testing.assert_allclose(pen, d_exact, rtol=2e-2)
    pc = S.penalty(dp) * S.contact._ramp(pen)[0]
    np.testing.assert_allclose(pc, dp / lam, rtol=5e-3)
    # the bottom face moves by the compression t (1 − λ) and the top face's −δ₀ + d
    uz = S.displacement(x)[2]
    bottom = S.node_locations()[2] < 1e-9 * T
    np.testing.assert_allclose(uz[bottom], T * (1 - lam) - d0 + d_exact, rtol=2e-3)


def test_shortened_corrections_reach_the_same_states_in_fewer_iterations(level0):
    """The contact Newton with its corrections shortened at the step depth
    (``ContactSettings.step_pressure_ratio``, default) against full corrections, on the plane at
    h: the penalty state depends on the pressure only, so at every pressure both sweeps
    converge to, δmax, δ_top and V agree to the Newton tolerance; the shortened sweep does not
    take more Newton iterations (full corrections overshoot into the plane, and their penalty
    forces are hundreds of times the load's)."""
    from fem.contact_sweep import sweep_contact

    h = 8e-6
    runs = {}
    for ratio in (None, 100.0):
        S = ContactSystem(
            level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h), settings=ContactSettings(step_pressure_ratio=ratio)
        )
        runs[ratio] = sweep_contact(S, 14e3, 2e3).sweep.curve
    full, short = runs[None], runs[100.0]
    common = [float(p) for p in short.dp_pa if np.min(np.abs(full.dp_pa - p)) < 1e-6]
    assert len(common) >= 6 and common[-1] == pytest.approx(14e3)
    for name in ("delta_max_m", "delta_max_top_m", "swept_volume_m3"):
        a = np.interp(common, short.dp_pa, getattr(short, name))
        b = np.interp(common, full.dp_pa, getattr(full, name))
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=0)
    n = {k: c.diagnostics["newton_iterations"].sum() for k, c in runs.items()}
    assert n[100.0] <= n[None]


def test_a_first_correction_on_the_tangent_reaches_the_same_states_in_fewer_iterations(level0):
    """``NewtonOptions.krylov_first`` (the contact sweep's default) against a first correction
    with the factor held alone, on the plane at h: every step converges to the same δmax, δ_top
    and V to the Newton tolerance, and the sweep takes fewer Newton iterations (the held factor's
    correction of a step in contact is undone)."""
    import dataclasses

    from fem.contact_sweep import sweep_contact

    h = 8e-6
    runs = {}
    for first in (False, True):
        S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
        o = ContactOptions()
        o = dataclasses.replace(
            o, path=dataclasses.replace(o.path, newton=dataclasses.replace(o.path.newton, krylov_first=first))
        )
        runs[first] = sweep_contact(S, 14e3, 2e3, o).sweep.curve
    held, first = runs[False], runs[True]
    np.testing.assert_allclose(first.dp_pa, held.dp_pa, rtol=0, atol=1e-9)
    for name in ("delta_max_m", "delta_max_top_m", "swept_volume_m3"):
        np.testing.assert_allclose(getattr(first, name), getattr(held, name), rtol=1e-5, atol=0)
    n = {k: c.diagnostics["newton_iterations"].sum() for k, c in runs.items()}
    assert n[True] < n[False]


def test_penalty_states_do_not_depend_on_the_path(level0):
    """With the penalty a converged state depends on the pressure only: solved at one pressure
    from the sweep's step just below it and from the step two below, the two states agree to the
    Newton tolerance (the closing location relies on it: a trial does not depend on its bracket)."""
    from fem.contact_sweep import ContactStart, solve_contact_at, sweep_contact

    h = 8e-6
    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
    res = sweep_contact(S, 14e3, 2e3)
    i = next(k for k, s in enumerate(res.states) if s.contact_area_m2 > 0) + 1
    p = 0.5 * float(res.dp_pa[i] + res.dp_pa[i + 1])
    pts = res.sweep.points
    zero = np.zeros_like(res.multipliers[i])
    xa, _ = solve_contact_at(S, res, i, p, start=ContactStart(pts[i].state, zero, float(pts[i].dp_pa)))
    xb, _ = solve_contact_at(S, res, i - 1, p, start=ContactStart(pts[i - 1].state, zero, float(pts[i - 1].dp_pa)))
    u = slice(0, S.n_u)
    scale = np.abs(xa[u]).max()
    assert np.abs(xa[u] - xb[u]).max() <= 1e-5 * scale
    assert S.contact_state(xa, p).contact_area_m2 == pytest.approx(S.contact_state(xb, p).contact_area_m2, rel=1e-3)


def test_a_guess_between_two_states_gives_the_state_of_the_path(level0):
    """``ContactStart.guess`` (the closing location's trial start: the state interpolated between
    the bracket's ends) gives the state a load step from the start gives, to the Newton
    tolerance; a guess Newton cannot converge from (the state far through the plane) falls back
    to that load step."""
    from fem.contact_sweep import ContactStart, solve_contact_at, sweep_contact

    h = 8e-6
    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
    res = sweep_contact(S, 14e3, 2e3)
    i = next(k for k, s in enumerate(res.states) if s.contact_area_m2 > 0) + 1
    a, b = float(res.dp_pa[i]), float(res.dp_pa[i + 1])
    p = a + 0.3 * (b - a)
    xa, xb = res.sweep.points[i].state, res.sweep.points[i + 1].state
    zero = np.zeros_like(res.multipliers[i])
    ref, _ = solve_contact_at(S, res, i, p, start=ContactStart(xa, zero, a))
    u = slice(0, S.n_u)
    scale = np.abs(ref[u]).max()
    for guess in (xa + 0.3 * (xb - xa), 40.0 * xb):
        x, _ = solve_contact_at(S, res, i, p, start=ContactStart(xa, zero, a, guess=guess))
        assert np.abs(x[u] - ref[u]).max() <= 1e-5 * scale


def test_steps_grow_once_closed_and_the_states_stay_those_of_every_step(level0):
    """With ``closed_step_pa`` and a ``closed`` predicate (here: in contact) the steps double
    from the first step in contact up to the largest step, on the coarse grid; the penalty state
    depends on the pressure only, so at the pressures both sweeps reach their δmax, δ_top and V
    agree to the Newton tolerance, with fewer steps."""
    from fem.contact_sweep import sweep_contact
    from fem.curve import grown_targets

    h = 8e-6

    def sweep(options, closed=None):
        S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
        return S, sweep_contact(S, 14e3, 1e3, options, closed=closed)

    _, every = sweep(ContactOptions())
    seen = []

    def in_contact(point):
        seen.append(point.dp_pa)
        return S.contact_state(point.state, point.dp_pa).penetration_max_m > 0

    S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=h))
    grown = sweep_contact(S, 14e3, 1e3, ContactOptions(closed_step_pa=4e3), closed=in_contact)
    c, e = grown.sweep.curve, every.sweep.curve
    first = next(float(p) for p, s in zip(e.dp_pa, every.states) if s.penetration_max_m > 0)
    assert c.provenance["closed_from_pa"] == pytest.approx(first)
    assert seen[-1] == pytest.approx(first)  # the predicate is not asked again once it held
    after = c.dp_pa[c.dp_pa > first + 1e-6]
    wanted = grown_targets(first, 14e3, 1e3, 4e3)
    assert all(np.min(np.abs(after - p)) < 1e-6 for p in wanted)  # each a step; cutback steps between
    assert c.dp_pa.size < e.dp_pa.size and c.dp_pa[-1] == pytest.approx(14e3)
    common = [float(p) for p in c.dp_pa if np.min(np.abs(e.dp_pa - p)) < 1e-6]
    assert len(common) >= 4
    for name in ("delta_max_m", "delta_max_top_m", "swept_volume_m3"):
        a = np.interp(common, c.dp_pa, getattr(c, name))
        b = np.interp(common, e.dp_pa, getattr(e, name))
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=0)


def test_without_a_predicate_or_a_largest_step_every_step_is_an_output_step(level0):
    from fem.contact_sweep import sweep_contact

    for options, closed in ((ContactOptions(closed_step_pa=4e3), None), (ContactOptions(), lambda point: True)):
        S = ContactSystem(level0, MAT_PDMS, surface=Plane(top_m=T, depth_m=8e-6))
        c = sweep_contact(S, 6e3, 2e3, options, closed=closed).sweep.curve
        np.testing.assert_allclose(c.dp_pa, [0, 2e3, 4e3, 6e3], atol=1e-6)
        assert "closed_from_pa" not in c.provenance
