"""Never solve the same shape twice: the FEM curve cache is keyed by the dimensionless problem
(coupling.build.fem_cache_key) and a cached curve is mapped to another E and size on read."""

import numpy as np
import pytest
from _paths import DATA

from coupling.build import fem_cache_key
from coupling.design import load_design, with_changes
from coupling.options import RunOptions
from coupling.stages import membrane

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


def test_key_is_dimensionless_and_carries_the_other_ratios():
    d = load_design(TINY)
    k = fem_cache_key(d)
    assert fem_cache_key(with_changes(d, "material", young_pa=2.0e6)) == k
    m = d.membrane
    assert (
        fem_cache_key(
            with_changes(
                d, "membrane", length_m=1.5 * m.length_m, width_m=1.5 * m.width_m, thickness_m=1.5 * m.thickness_m
            )
        )
        == k
    )
    assert fem_cache_key(with_changes(d, "fem", dp_max_pa=30e3, dp_step_pa=2.5e3)) == k
    for section, change in (
        ("membrane", {"thickness_m": 1.1 * m.thickness_m}),
        ("material", {"poisson": 0.49}),
        ("fem", {"level": 1}),
        ("fem", {"load": "dead"}),
    ):
        assert fem_cache_key(with_changes(d, section, **change)) != k, (section, change)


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
