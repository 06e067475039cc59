"""The membrane stage (coupling.stages.membrane.membrane_stage).

- Never solve the same shape twice: the FEM curve cache is keyed by the dimensionless problem
  (coupling.build.fem_cache_key) and a cached curve is mapped to another E and size on read, with
  the solved state mapped to its size and modulus.
- A bonded membrane without a liquid side: the sweep goes on by volume control where pressure
  control ends and reports the membrane's pressure maximum as its limit point (it does not fail);
  the clamped box keeps its pressure-controlled sweep and cache key.
- A cached contact curve read for another liquid viscosity: the viscosity is not in the FEM's
  cache key (the membrane does not depend on it), so the curve is reused, and its Stokes
  resistances must follow the design's viscosity (checked against an independent fresh solve at
  that viscosity)."""

import numpy as np
import pytest
from _paths import DATA, ROOT

from coupling.build import limit_by_volume
from coupling.design import load_design, with_changes
from coupling.options import RunOptions
from coupling.stages import membrane
from coupling.stages.membrane import membrane_stage

TINY = DATA / "tiny.toml"


def _scaled(d, k: float, s: float):
    """``d`` with E × k, every length × s and dp_max × k (the same dimensionless range)."""
    m = d.membrane
    return with_changes(
        with_changes(
            with_changes(d, "material", young_pa=k * d.material.young_pa),
            "membrane",
            length_m=s * m.length_m,
            width_m=s * m.width_m,
            thickness_m=s * m.thickness_m,
        ),
        "fem",
        dp_max_pa=k * d.fem.dp_max_pa,
    )


def test_a_scaled_design_reuses_the_solve_and_matches_a_direct_solve(tmp_path, monkeypatch):
    """E × 1.6 and every length × 1.25 (dp_max × 1.6 so the dimensionless range is the same):
    the second design is a cache hit with no FEM solve, and its curve equals the direct solve of
    that design within the dense-output accuracy; a longer range than cached is solved again."""
    d = load_design(TINY)
    k = 1.6
    big = _scaled(d, k, 1.25)
    cache = tmp_path / "cache"
    first = membrane.membrane_stage(d, None, RunOptions(cache_dir=cache))
    assert not first.cached
    solves = []
    real = membrane._solve_membrane
    monkeypatch.setattr(membrane, "_solve_membrane", lambda *a, **kw: solves.append(1) or real(*a, **kw))
    mapped = membrane.membrane_stage(big, None, RunOptions(cache_dir=cache))
    assert mapped.cached and not solves
    assert len(list(cache.glob("curve-*.npz"))) == 1
    direct = membrane.membrane_stage(big, None, RunOptions(cache_dir=None))
    np.testing.assert_allclose(mapped.curve.dp_pa, direct.curve.dp_pa, rtol=1e-12)
    for name in ("delta_max_m", "swept_volume_m3"):
        a, b = getattr(mapped.curve, name)[1:], getattr(direct.curve, name)[1:]
        assert np.all(np.abs(a - b) <= 5e-4 * np.abs(b)), name
    assert mapped.curve.provenance["young_pa"] == pytest.approx(k * d.material.young_pa)
    # a range beyond the cached one needs a solve (the dimensionless curve stops at its own dp_max)
    longer = with_changes(d, "fem", dp_max_pa=2 * d.fem.dp_max_pa)
    assert membrane.membrane_stage(longer, None, RunOptions(cache_dir=cache)).cached is False and solves


def test_a_mapped_curve_has_the_solved_state_mapped_to_its_size_and_modulus(tmp_path):
    """The deformed state (VTU) of a scaled design comes from the solved one: coordinates and
    displacements × s, stresses × k, J unchanged; it equals the direct solve's state to the
    Newton tolerance. A design whose curve ends elsewhere gets no state (curve only)."""
    import meshio

    d = load_design(TINY)
    k = 2.0
    big = _scaled(d, k, 1.25)
    cache = tmp_path / "cache"
    membrane.membrane_stage(d, None, RunOptions(cache_dir=cache))
    mapped = membrane.membrane_stage(big, None, RunOptions(cache_dir=cache))
    assert mapped.cached and mapped.vtu is not None and mapped.vtu.is_file()
    direct = membrane.membrane_stage(big, tmp_path / "direct", RunOptions(cache_dir=None))
    a, b = meshio.read(mapped.vtu), meshio.read(direct.vtu)
    np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-12 * np.abs(b.points).max())
    u_a, u_b = a.point_data["displacement [m]"], b.point_data["displacement [m]"]
    assert np.abs(u_a - u_b).max() <= 1e-5 * np.abs(u_b).max()
    for name in ("von Mises stress [Pa]", "J [-]"):
        assert np.abs(a.cell_data[name][0] - b.cell_data[name][0]).max() <= 1e-4 * np.abs(b.cell_data[name][0]).max()
    p_a, p_b = a.point_data["hydrostatic stress p [Pa]"], b.point_data["hydrostatic stress p [Pa]"]
    assert np.abs(p_a - p_b).max() <= 1e-4 * np.abs(p_b).max()
    # the curve ends below the solved state's (mapped) load: no state is made up for it
    short = with_changes(big, "fem", dp_max_pa=0.5 * big.fem.dp_max_pa)
    assert membrane.membrane_stage(short, None, RunOptions(cache_dir=cache)).vtu is None


def test_bonded_sweep_ends_at_its_pressure_maximum(tmp_path):
    clamped = with_changes(load_design(TINY), "fem", dp_max_pa=200e3)
    bonded = with_changes(clamped, "membrane", support="bonded")
    assert limit_by_volume(bonded) and not limit_by_volume(clamped)
    stage = membrane.membrane_stage(bonded, None, RunOptions(cache_dir=tmp_path / "cache"))
    c = stage.curve
    assert c.stop_reason == "limit point"
    assert c.limit_pressure_pa == c.dp_max_pa < 200e3
    assert 1.0 <= c.provenance["limit_pressure_located_over_end"] < 1.001
    assert "past the maximum" in c.provenance["limit_search"]
    # at the maximum the path is vertical: dV/dΔP far above its value on the stiff path
    assert c.dswept_volume_ddp[-1] > 30 * c.dswept_volume_ddp[np.argmin(np.abs(c.dp_pa - 80e3))]


PUSHUP = ROOT / "examples" / "pushup_valve.toml"


def test_a_cached_channel_curve_follows_the_liquid_viscosity(tmp_path):
    water = with_changes(load_design(PUSHUP), "fem", level=0, dp_max_pa=4e3, dp_step_pa=2e3)
    thick = with_changes(water, "liquid", viscosity_pa_s=2.5 * water.liquid.viscosity_pa_s)
    shared = RunOptions(cache_dir=tmp_path / "cache", figures=False)
    a = membrane_stage(water, None, shared)
    b = membrane_stage(thick, None, shared)
    fresh = membrane_stage(thick, None, RunOptions(cache_dir=tmp_path / "fresh", figures=False))
    assert not a.cached and b.cached and not fresh.cached  # one FEM problem, reused
    r_a, r_b, r_fresh = (np.asarray(s.curve.diagnostics["R_liquid_pa_s_per_m3"]) for s in (a, b, fresh))
    fin = np.isfinite(r_fresh)
    assert fin.sum() >= 2
    np.testing.assert_allclose(r_b[fin], r_fresh[fin], rtol=1e-9)
    np.testing.assert_allclose(r_b[fin], 2.5 * r_a[fin], rtol=1e-9)
    assert np.isclose(
        b.curve.provenance["R_open_pa_s_per_m3"], fresh.curve.provenance["R_open_pa_s_per_m3"], rtol=1e-12
    )
    assert b.curve.provenance["liquid"]["viscosity_pa_s"] == thick.liquid.viscosity_pa_s
