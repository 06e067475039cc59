"""Volume-controlled continuation through the membrane's pressure maximum (fem.volume_control) and
the sweep's ``limit_by_volume`` (the bonded membrane's limit point)."""

import dataclasses

import numpy as np
import pytest

from fem.forms import MembraneSystem, as_skfem_mesh
from fem.linsolve import make_solver
from fem.load_path import LoadPathOptions, solve_load_path
from fem.material import NeoHooke
from fem.mesh import MembraneGeometry, MeshSettings, build_mesh
from fem.newton import NewtonOptions, _ScaledFactor, newton_solve
from fem.sweep import SweepOptions, sweep_membrane
from fem.volume_control import (
    VolumeOptions,
    extrapolated_maximum,
    follow_volume,
    pressure_maximum,
    volume_gradient,
)

MAT = NeoHooke.from_young_poisson(0.75e6, 0.499)
#: A coarse bonded layer (5 × 3 × 2 elements, 1155 P2 DOFs): its pressure maximum is ≈ 148 kPa.
COARSE = MeshSettings(level=0, layers=2, centre_size_x_rel=2.4, centre_size_y_rel=1.9)


@pytest.fixture(scope="module")
def bonded():
    mm = build_mesh(MembraneGeometry(support="bonded", margin_m=40e-6), COARSE)
    system = MembraneSystem(as_skfem_mesh(mm), MAT)
    path = solve_load_path(system, np.arange(0.0, 200e3 + 1, 5e3), LoadPathOptions(max_step_pa=40e3))
    return mm, system, path


def test_volume_gradient_is_the_follower_load(bonded):
    """∂V/∂x = f_ext(x, 1 Pa) (the pressure's virtual work is Δp δV), against a central difference
    quotient of the swept volume along random directions at a strongly deformed state."""
    _, system, path = bonded
    x = path.steps[-1].x
    a = volume_gradient(system, x)
    rng = np.random.default_rng(1)
    for _ in range(3):
        dx = np.zeros_like(x)
        dx[system.free_dofs] = rng.standard_normal(system.free_dofs.size)
        dx[system.n_u :] = 0.0
        dx *= 1e-7 / np.abs(dx).max()
        fd = (system.swept_volume_quarter(x + dx) - system.swept_volume_quarter(x - dx)) / 2
        assert a @ dx[system.free_dofs] == pytest.approx(fd, rel=1e-6)


def test_volume_control_passes_the_pressure_maximum(bonded):
    """Pressure control stops at the limit point; volume control from its last steps passes it:
    the slope dΔp/dV changes sign, the pressure rises to a maximum and falls; the tangent of the
    pressure-controlled problem gains one negative eigenvalue (beyond the n_p of the pressure
    block) exactly where the slope turns negative; no equilibrium exists on the branch above the
    maximum, and below it pressure control finds the volume path's states again."""
    _, system, path = bonded
    assert path.stop_reason == "limit point"
    p_pc = path.steps[-1].dp_pa
    a, b = path.steps[-3], path.steps[-4]
    vp = follow_volume(system, a.x, a.dp_pa, 0.02 * system.swept_volume_quarter(a.x), x_prev=b.x, dp_prev_pa=b.dp_pa)
    assert vp.stop_reason == "past the maximum"
    assert vp.dp_dv[0] > 0 > vp.dp_dv[-1]
    v_star, p_star = pressure_maximum(vp.volume_m3, vp.dp_pa, vp.dp_dv)
    assert p_pc <= p_star * (1 + 1e-9) and p_star < 1.02 * p_pc
    assert vp.volume_m3[0] < v_star < vp.volume_m3[-1]
    # inertia of the factorised tangent K(x, Δp) on both sides of the maximum
    lin, scaled = make_solver("pardiso"), _ScaledFactor(system.dof_scale())
    for q in (vp.points[1], vp.points[-1]):
        scaled.factorize(lin, system.residual_and_tangent(q.x, q.dp_pa)[1])
        extra = lin.inertia[1] - system.n_p
        assert extra == (0 if q.dp_dv > 0 else 1)
    # above the maximum: pressure control from the top state does not converge
    top = vp.points[int(np.argmax(vp.dp_pa))]
    assert not newton_solve(system, top.x, 1.01 * p_star, NewtonOptions(max_iterations=20)).converged
    # below it: the same state as the volume path's
    q = vp.points[2]
    res = newton_solve(system, vp.points[1].x, q.dp_pa, NewtonOptions(max_iterations=20))
    assert res.converged
    assert system.swept_volume_quarter(res.x) == pytest.approx(q.volume_m3, rel=1e-5)


def test_sweep_limit_by_volume_reaches_the_maximum(bonded):
    """``limit_by_volume``: the curve goes on from the pressure-controlled end to the maximum
    (converged states), ends with stop_reason "limit point", and its path slope dV/dΔP there is
    far larger than at the pressure-controlled end (the fold: dV/dΔP → ∞)."""
    mm, _, path = bonded
    plain = sweep_membrane(mm, MAT, SweepOptions())
    cont = sweep_membrane(mm, MAT, SweepOptions(limit_by_volume=True))
    assert plain.curve.stop_reason == "limit point"
    c = cont.curve
    assert c.stop_reason == "limit point"
    assert c.dp_max_pa > plain.curve.dp_max_pa
    assert np.all(np.diff(c.dp_pa) > 0)
    assert c.limit_pressure_pa == pytest.approx(c.dp_max_pa)
    assert 1.0 <= c.provenance["limit_pressure_located_over_end"] < 1.0 + 1e-3
    assert c.dswept_volume_ddp[-1] > 10 * plain.curve.dswept_volume_ddp[-1]
    # the part below the pressure-controlled end is the same curve
    n = plain.curve.dp_pa.size
    assert np.allclose(c.delta_max_m[:n], plain.curve.delta_max_m, rtol=1e-12)


def test_maximum_of_a_parabola_located_and_extrapolated():
    """p = p* − a (V − V*)²: the located maximum is exact (Hermite with the exact slopes, or the
    parabola through three points); the extrapolation from rising points alone too ((dp/dV)² is
    linear in p); a path whose slope does not fall gives none."""
    v = np.linspace(0.0, 2.0, 11)
    p, s = 3.0 - 0.7 * (v - 1.3) ** 2, -1.4 * (v - 1.3)
    assert pressure_maximum(v, p, s) == pytest.approx((1.3, 3.0), rel=1e-6)
    assert pressure_maximum(v, p) == pytest.approx((1.3, 3.0), rel=1e-12)
    # from the rising part alone (the squared slope is linear in p for the parabola)
    assert extrapolated_maximum(v[:6], p[:6], s[:6]) == pytest.approx((1.3, 3.0), rel=1e-10)
    assert extrapolated_maximum(v[:3], p[:3], s[:3], n=3) == pytest.approx((1.3, 3.0), rel=1e-10)
    assert pressure_maximum(v, v) is None
    assert extrapolated_maximum(v, 2 * v, np.full_like(v, 2.0)) is None


def test_volume_control_refuses_extra_terms(bonded):
    _, system, path = bonded

    class Term:
        def residual_and_tangent(self, x, dp):
            return np.zeros(system.n_free), None

    other = MembraneSystem(system.mesh, MAT, terms=[Term()])
    with pytest.raises(ValueError, match="extra terms"):
        follow_volume(other, path.steps[-1].x, path.steps[-1].dp_pa, 1e-15)
    with pytest.raises(ValueError, match="dv"):
        follow_volume(system, path.steps[-1].x, path.steps[-1].dp_pa, 0.0)


def test_sweep_extrapolates_the_maximum_when_the_volume_path_stops_short(bonded, monkeypatch):
    """A volume path that stops before the maximum (here: after one step) ends the curve with the
    maximum extrapolated from (dΔp/dV)² (scale-free, in the stop reason and the provenance); the
    estimate agrees with the maximum the full volume path locates."""
    import fem.volume_control as vc

    mm = bonded[0]
    full = sweep_membrane(mm, MAT, SweepOptions(limit_by_volume=True)).curve
    p_located = full.dp_max_pa * full.provenance["limit_pressure_located_over_end"]
    real = vc.follow_volume
    monkeypatch.setattr(
        vc, "follow_volume", lambda *a, **kw: real(*a[:4], dataclasses.replace(a[4], max_steps=1), **kw)
    )
    short = sweep_membrane(mm, MAT, SweepOptions(limit_by_volume=True)).curve
    assert short.stop_reason.startswith("limit point ≈") and "extrapolated" in short.stop_reason
    assert short.dp_max_pa < full.dp_max_pa
    p_est = short.dp_max_pa * short.provenance["limit_pressure_estimate_over_end"]
    assert p_est == pytest.approx(p_located, rel=3e-3)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("max_steps", 0, "`max_steps` = 0 is outside the allowed range: an integer ≥ 1"),
        ("past_maximum_steps", 0, "`past_maximum_steps` = 0 is outside the allowed range: an integer ≥ 1"),
        ("drop_fraction", 1.0, "`drop_fraction` = 1.0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("max_cutbacks", -2, "`max_cutbacks` = -2 is outside the allowed range: an integer ≥ 0"),
        ("rtol", 2.0, "`rtol` = 2.0 is outside the allowed range: a number in \\(0, 1\\)"),
        ("max_iterations", 1.5, "`max_iterations` = 1.5 is outside the allowed range: an integer ≥ 1"),
        ("solver", None, "`solver` = None must be a solver name"),
    ],
)
def test_volume_options_refuse_a_bad_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        VolumeOptions(**{field: value})


def test_volume_options_defaults():
    o = VolumeOptions()
    assert (o.max_steps, o.past_maximum_steps, o.drop_fraction, o.max_cutbacks) == (40, 3, 0.002, 4)
    assert (o.rtol, o.max_iterations, o.solver) == (1e-6, 12, "auto")
