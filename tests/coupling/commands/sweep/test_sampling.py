"""The design points of a study (coupling.commands.sweep.sampling): the point key is a hash of the design only;
the Latin hypercube is reproducible and stratified."""

from __future__ import annotations

import numpy as np

from coupling.commands.sweep.sampling import generate_points, latin_hypercube_unit
from coupling.commands.sweep.spec import load_study
from tests.coupling.commands.sweep._helpers import write_study


def test_point_key_is_a_hash_of_the_design_only(tmp_path):
    """Equal designs share a key (whatever the study's name or the way the value was written);
    a different design gets another key."""
    a = generate_points(
        load_study(
            write_study(
                tmp_path,
                """
        sampling = "list"
        [axes]
        "membrane.thickness_um" = [40, 40.0, 41]
    """,
                name="a",
            )
        )
    )
    b = generate_points(
        load_study(
            write_study(
                tmp_path,
                """
        [axes]
        "membrane.thickness_um" = [40]
    """,
                name="b",
            )
        )
    )
    assert a[0].key == a[1].key == b[0].key
    assert a[2].key != a[0].key


def test_latin_hypercube_reproducible_and_stratified(tmp_path):
    n = 16
    u = latin_hypercube_unit(n, 3, seed=7)
    for j in range(3):  # exactly one sample in each stratum [k/n, (k+1)/n) of every coordinate
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    body = """
        sampling = "lhs"
        n = 16
        seed = {seed}
        [axes]
        "membrane.thickness_um" = {{start = 20, stop = 60}}
        "material.young_mpa" = {{start = 0.1, stop = 10, spacing = "log"}}
        "operation.opening" = [0.25, 0.5, 0.75, 1.0]
    """
    pts = [generate_points(load_study(write_study(tmp_path, body.format(seed=s), name=f"s{s}"))) for s in (3, 3, 4)]
    first, again, other = ([tuple(p.inputs.values()) for p in ps] for ps in pts)
    assert first == again  # same seed -> the same points
    assert first != other  # another seed -> other points
    t = np.array([p.inputs["membrane.thickness_um"] for p in pts[0]])
    e = np.array([p.inputs["material.young_mpa"] for p in pts[0]])
    s = [p.inputs["operation.opening"] for p in pts[0]]
    assert sorted(np.floor((t - 20) / 40 * n).astype(int)) == list(range(n))  # linear strata
    assert sorted(np.floor(np.log(e / 0.1) / np.log(100) * n).astype(int)) == list(range(n))  # log strata
    assert all(s.count(v) == n // 4 for v in (0.25, 0.5, 0.75, 1.0))  # discrete: balanced
    assert all(p.design.operation.openings == (p.inputs["operation.opening"],) for p in pts[0])


def test_a_plan_key_does_not_change_a_point_key():
    """``fem.study_levels`` says how a convergence study is carried out, not what a point
    computes: the point keys stay (the records a sweep rebuilds from are found), while a key
    that changes a result moves them."""
    from coupling.commands.sweep.spec import study_from_mapping

    def keys(base_fem):
        base = {"preset": "paper", "fem": base_fem}
        spec = study_from_mapping(
            {"name": "s", "sampling": "grid", "base": base, "axes": {"membrane.thickness_um": [30, 40]}}
        )
        return [p.key for p in generate_points(spec)]

    assert keys({"study_levels": [0, 1, 2]}) == keys({})
    assert keys({"dp_step_kpa": 2.5}) != keys({})


def test_a_solver_version_changes_a_point_key(monkeypatch):
    """A record made by an earlier FEM solver is not reused: the point key moves with
    FEM_CACHE_VERSION, and for a design with a liquid side with CONTACT_SOLVER_VERSION too (which
    leaves the free membrane's keys alone)."""
    import coupling.build as build
    from coupling.commands.sweep.spec import study_from_mapping

    def key(base):
        spec = study_from_mapping(
            {"name": "s", "sampling": "list", "base": base, "axes": {"membrane.thickness_um": [30]}}
        )
        return generate_points(spec)[0].key

    free = {"preset": "paper"}
    wet = {"membrane": {"support": "bonded"}, "liquid": {"kind": "channel", "width_um": 100}}
    before = key(free), key(wet)
    monkeypatch.setattr(build, "CONTACT_SOLVER_VERSION", build.CONTACT_SOLVER_VERSION + "-next")
    assert key(free) == before[0] and key(wet) != before[1]
    monkeypatch.setattr(build, "FEM_CACHE_VERSION", build.FEM_CACHE_VERSION + "-next")
    assert key(free) != before[0]
