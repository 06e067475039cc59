"""``fem.refinement_ratio``: the mesh refinement ratio r between levels, a design key (so that
``pneumact converge`` and a later ``pneumact run`` of one level use the same mesh family)."""

from __future__ import annotations

import dataclasses

import pytest

from coupling.build import fem_cache_key, fem_inputs, gci_key
from coupling.design import DesignError, load_design, preset, with_changes
from fem.mesh import mesh_layout


def _load(tmp_path, fem_text):
    p = tmp_path / "d.toml"
    p.write_text('preset = "physical"\n[fem]\n' + fem_text, encoding="utf-8")
    return load_design(p)


def test_ratio_reaches_the_mesh_and_refines_each_level_by_r(tmp_path):
    d = _load(tmp_path, "level = 2\nrefinement_ratio = 1.2\n")
    assert d.fem.ratio == 1.2
    geometry, settings, _ = fem_inputs(d)
    assert settings.ratio == 1.2 and settings.level == 2
    base = mesh_layout(geometry, settings.with_level(0))["divisions"]
    fine = mesh_layout(geometry, settings)["divisions"]
    assert base == (8, 4, 4)  # the plain box's level-0 counts, whatever the ratio
    # every count of level 2 is the level-0 count × 1.2² = 1.44, rounded to whole elements
    assert fine == (12, 6, 6)
    assert preset().fem.ratio == 1.5  # the default family


def test_another_ratio_changes_the_keys():
    d = with_changes(preset(), "fem", level=1)
    r12 = with_changes(d, "fem", ratio=1.2)
    assert dataclasses.replace(d, fem=dataclasses.replace(d.fem, ratio=1.5)).fem_key() == d.fem_key()
    assert r12.fem_key() != d.fem_key()
    assert fem_cache_key(r12) != fem_cache_key(d)
    assert gci_key(r12) != gci_key(d)  # a study of one family is not the band of another
    assert gci_key(r12) == gci_key(with_changes(r12, "fem", level=2))  # one table for all its levels


def test_level_0_is_one_mesh_and_one_cached_curve_at_every_ratio(tmp_path):
    """Level 0 multiplies every count by ratio**0: the same mesh at every ratio (built twice here),
    so a convergence study at another ratio reads its level-0 curve from the cache instead of
    solving it again; level 1 differs (and keeps its own key)."""
    import numpy as np

    from fem.mesh import build_mesh

    d0 = with_changes(preset(), "fem", level=0)
    meshes = {}
    for r in (1.5, 1.2):
        geometry, settings, _ = fem_inputs(with_changes(d0, "fem", ratio=r))
        meshes[r] = build_mesh(geometry, settings, cache_dir=tmp_path / f"r{r}")
    np.testing.assert_array_equal(meshes[1.2].mesh.p, meshes[1.5].mesh.p)
    np.testing.assert_array_equal(meshes[1.2].mesh.t, meshes[1.5].mesh.t)
    assert fem_cache_key(with_changes(d0, "fem", ratio=1.2)) == fem_cache_key(d0)
    d1 = with_changes(preset(), "fem", level=1)
    assert fem_cache_key(with_changes(d1, "fem", ratio=1.2)) != fem_cache_key(d1)
    assert gci_key(with_changes(d0, "fem", ratio=1.2)) != gci_key(d0)  # the study's band stays its own


def test_level_limit_counts_the_ratio(tmp_path):
    # level 6 of the default membrane: far over 1.5 million unknowns at r = 2, within it at r = 1.2
    assert _load(tmp_path, "level = 6\nrefinement_ratio = 1.2\n").fem.level == 6
    with pytest.raises(DesignError, match=r"`fem.level` = 6 \(refinement_ratio 2\)"):
        _load(tmp_path, "level = 6\nrefinement_ratio = 2\n")
