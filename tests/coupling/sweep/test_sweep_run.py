"""Design sweeps (coupling.commands.sweep.run): study files, points, LHS, failures, Dask vs one by one,
resuming after an interruption and after a kill.

Only one test starts a Dask cluster (2 worker processes); the others run the same engine
serially. FEM points use mesh level 0 and a 40 kPa sweep (about 2 s); most points use the
analytic membrane law (eq 4), so their outputs can be checked against the closed forms.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from _paths import ROOT

from coupling.commands.sweep.run import read_point_records, run_sweep
from coupling.commands.sweep.sampling import generate_points, latin_hypercube_unit
from coupling.commands.sweep.spec import StudyError, load_study, study_from_mapping, study_template
from coupling.design import design_toml, preset
from coupling.files.tables import column_si, read_csv
from coupling.options import RunOptions
from coupling.system import compliance

ANALYTIC_BASE = """
[base]
preset = "physical"
[base.system]
membrane_law = "analytic"
[base.operation]
target_deflection_um = 30
"""


def _study(tmp_path: Path, body: str, *, name: str = "study", base: str = ANALYTIC_BASE) -> Path:
    path = tmp_path / f"{name}.toml"
    # the body first: its top-level keys (sampling, n, seed) must precede any [table]
    path.write_text(textwrap.dedent(body) + textwrap.dedent(base), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------
# study files and points


def test_grid_order_ranges_and_operating_point(tmp_path):
    spec = load_study(
        _study(
            tmp_path,
            """
        [axes]
        "membrane.thickness_um" = [30, 40]
        "operation.opening" = [0.4, 1.0]
        "operation.supply_kpa" = {start = 20, stop = 60, num = 3}
        "material.young_mpa" = {start = 0.1, stop = 10, num = 3, spacing = "log"}
    """,
        )
    )
    assert spec.name == "study"
    supply_axis, young_axis = spec.axes[2], spec.axes[3]
    assert supply_axis.values == (20.0, 40.0, 60.0)  # linspace
    np.testing.assert_allclose(young_axis.values, [0.1, 1.0, 10.0], rtol=1e-12)  # geomspace
    points = generate_points(spec)
    assert len(points) == 2 * 2 * 3 * 3
    # full factorial, the last axis fastest (itertools.product order)
    p = points[1 * 18 + 0 * 9 + 2 * 3 + 1]
    assert p.inputs == {
        "membrane.thickness_um": 40,
        "operation.opening": 0.4,
        "operation.supply_kpa": 60.0,
        "material.young_mpa": 1.0,
    }
    d = p.design
    assert d.membrane.thickness_m == pytest.approx(40e-6, rel=1e-15)
    assert d.material.young_pa == pytest.approx(1e6, rel=1e-12)
    assert d.operation.openings == (0.4,) and d.operation.supplies_pa == (60e3,)  # single-entry lists
    assert d.membrane.width_m == preset("physical").membrane.width_m  # the rest is the base
    assert len({q.key for q in points}) == len(points)  # a key per design


def test_nested_axis_tables_and_preset_axis(tmp_path):
    """``[axes.membrane] thickness_um = ...`` is the same as ``"membrane.thickness_um" = ...``;
    the preset itself can be swept, the base's inline overrides applying on top of it."""
    spec = load_study(
        _study(
            tmp_path,
            """
        [axes]
        preset = ["physical", "paper"]
        [axes.membrane]
        thickness_um = {start = 30, stop = 50, num = 2}
    """,
        )
    )
    assert [a.key for a in spec.axes] == ["preset", "membrane.thickness_um"]
    points = generate_points(spec)
    assert [(p.design.preset, p.design.membrane.thickness_m) for p in points] == [
        ("physical", 30e-6),
        ("physical", 50e-6),
        ("paper", 30e-6),
        ("paper", 50e-6),
    ]
    assert {p.design.channel.resistance for p in points if p.design.preset == "paper"} == {"paper"}
    assert all(p.design.system.membrane_law == "analytic" for p in points)  # [base.system] override


def test_point_key_is_a_hash_of_the_design_only(tmp_path):
    """Equal designs share a key (whatever the study's name or the way the value was written);
    a different design gets another key."""
    a = generate_points(
        load_study(
            _study(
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
            _study(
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


def test_base_design_file_with_inline_overrides(tmp_path):
    base = preset("physical")
    import dataclasses

    base = dataclasses.replace(base, membrane=dataclasses.replace(base.membrane, thickness_m=35e-6))
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "valve.toml").write_text(design_toml(base), encoding="utf-8")
    spec = load_study(
        _study(
            tmp_path / "sub",
            """
        [axes]
        "material.young_mpa" = [1.5]
    """,
            base="""
        [base]
        design = "valve.toml"
        [base.membrane]
        width_um = 150
    """,
        )
    )
    (p,) = generate_points(spec)
    assert p.design.membrane.thickness_m == pytest.approx(35e-6)  # from the file
    assert p.design.membrane.width_m == pytest.approx(150e-6)  # inline override
    assert p.design.material.young_pa == pytest.approx(1.5e6)  # the axis


@pytest.mark.parametrize(
    "body, match",
    [
        ('[axes]\n"membrane.thicknes_um" = [30]\n', r"axis `membrane.thicknes_um` is not a design key"),
        (
            'sampling = "lhs"\nn = 4\n[axes]\n"membrane.thickness_um" = {start = 1, stop = 2, num = 3}\n',
            r"`num` does not apply",
        ),
        (
            'sampling = "list"\n[axes]\n"membrane.thickness_um" = [30, 40]\n"material.young_mpa" = [1]\n',
            r"equal length",
        ),
        ('sampling = "lhs"\n[axes]\n"membrane.thickness_um" = {start = 1, stop = 2}\n', r"needs an integer `n`"),
        ('smapling = "grid"\n[axes]\n"membrane.thickness_um" = [30]\n', r"unknown key\(s\) \['smapling'\]"),
        ('[axes]\n"membrane.thickness_um" = {start = 30, stop = 40}\n', r"integer `num`, 1 ≤ num ≤ 100000"),
        ("[axes]\n", r"\[axes\] is missing or empty"),
    ],
)
def test_study_file_errors_name_the_key(tmp_path, body, match):
    with pytest.raises(StudyError, match=match):
        load_study(_study(tmp_path, body))


def test_invalid_base_is_a_study_error():
    with pytest.raises(StudyError, match=r"`membrane.thickness_um` = -1 is outside the allowed range: 1 … 2000"):
        study_from_mapping({"base": {"membrane": {"thickness_um": -1}}, "axes": {"material.young_mpa": [1]}})


def test_template_parses_and_shares_membranes(capsys):
    from coupling.commands import main

    assert main(["sweep", "--template"]) == 0
    text = capsys.readouterr().out
    assert text == study_template()
    import tomllib

    spec = study_from_mapping(tomllib.loads(text))
    points = generate_points(spec)
    assert len(points) == 24 and all(p.design is not None for p in points)
    # 3 thicknesses × 4 moduli = 12 membranes; the 2 openings of each share its FEM
    assert len({p.design.fem_key() for p in points}) == 12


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
    pts = [generate_points(load_study(_study(tmp_path, body.format(seed=s), name=f"s{s}"))) for s in (3, 3, 4)]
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


# ---------------------------------------------------------------------------------------------
# evaluation and failures (serial engine)


def test_bad_parameters_give_failed_rows_and_analytic_rows_match_eq4(tmp_path):
    spec = load_study(
        _study(
            tmp_path,
            """
        [axes]
        "membrane.thickness_um" = [40, -5]
        "system.plane_strain_poisson" = [0.45, 0.6]
        "operation.supply_kpa" = [40]
    """,
        )
    )
    out = tmp_path / "out"
    res = run_sweep(spec, out, RunOptions(cache_dir=None), serial=True)
    rows = {tuple(r["inputs"].values()): r for r in res.records.values()}
    assert len(rows) == 4 and res.n_ok == 1 and res.n_failed == 3
    bad_t = rows[(-5, 0.45, 40)]
    assert bad_t["status"] == "failed"
    assert "`membrane.thickness_um` = -5 is outside the allowed range: 1 … 2000" in bad_t["error"]
    assert (
        "`system.plane_strain_poisson` = 0.6 is outside the allowed range: 0 < ν ≤ 0.5" in rows[(40, 0.6, 40)]["error"]
    )
    ok = rows[(40, 0.45, 40)]
    assert ok["status"] == "ok" and ok["error"] == ""
    # independent closed forms (Liu, Li & Bao 2015 eqs 4, 7, 8 with E' = E/(1 − ν²))
    d = preset("physical")
    ep = compliance.plane_strain_modulus_pa(d.material.young_pa, 0.45, "correct")
    w, l, t = d.membrane.width_m, d.membrane.length_m, 40e-6
    o = ok["outputs"]
    assert o["delta_max_at_supply_m"] == pytest.approx((w / 4) * (3 * 40e3 * w / (ep * t)) ** (1 / 3), rel=1e-10)
    h = 1.0
    fd = (
        compliance.analytic_volume_m3(40e3 + h, l, w, t, ep) - compliance.analytic_volume_m3(40e3 - h, l, w, t, ep)
    ) / (2 * h)
    assert o["compliance_at_supply_m3_per_pa"] == pytest.approx(fd, rel=1e-6)
    # eq 4 inverted: ΔP = (4δ/w)³ E' t / (3 w)
    assert o["dp_for_target_pa"] == pytest.approx((4 * 30e-6 / w) ** 3 * ep * t / (3 * w), rel=1e-8)
    for f in ("t63_inflate_s", "t97_inflate_s", "t63_deflate_s", "t97_deflate_s"):
        assert o[f] is not None and o[f] > 0
    assert o["t97_inflate_s"] > o["t63_inflate_s"] and o["t97_deflate_s"] > o["t63_deflate_s"]
    # the CSV: units in the header parse back to the records' SI values; one figure per axis
    table = read_csv(out / "sweep.csv")
    assert table["status"][1].count("ok") == 1 and table["status"][1].count("failed") == 3
    assert table["delta_max_at_supply"][0] == "µm" and table["T63_inflate"][0] == "ms"
    i = table["status"][1].index("ok")
    assert column_si({"x": ("ms", [table["T63_inflate"][1][i]])}, "x")[0] == pytest.approx(o["t63_inflate_s"], rel=1e-9)
    assert table["membrane.thickness"][0] == "µm"
    assert sorted(p.name for p in out.glob("*.png")) == [
        "sweep_membrane_thickness_um.png",
        "sweep_operation_supply_kpa.png",
        "sweep_system_plane_strain_poisson.png",
    ]


# ---------------------------------------------------------------------------------------------
# Dask: the same rows as one by one; resume computes only the missing points


@pytest.fixture(scope="module")
def dask_client2():
    from coupling.commands.sweep.run import dask_client

    with dask_client(n_workers=2) as client:
        yield client


def _one_by_one(design, cache_dir: Path) -> dict:
    """The point computed directly from the pipeline's own functions (no sweep engine)."""
    from coupling.build import flow_family_of, membrane_law_of, system_model_of, valve_of
    from coupling.stages.membrane import membrane_stage
    from coupling.system.compliance import dp_for_delta_max_pa
    from coupling.system.response import response_times

    curve = None
    if design.system.membrane_law == "fem":
        curve = membrane_stage(design, None, RunOptions(cache_dir=cache_dir, figures=False)).curve
    law = membrane_law_of(design, curve)
    op = design.operation
    p1, s = op.supplies_pa[0], op.openings[0]
    out = {"dp_for_target_pa": dp_for_delta_max_pa(law, op.target_deflection_m)}
    if p1 > law.dp_max_pa:
        return out
    out["delta_max_at_supply_m"] = law.delta_max_m(p1)
    out["compliance_at_supply_m3_per_pa"] = law.compliance_m3_per_pa(p1)
    flow = flow_family_of(design, valve_of(design))(s)
    for direction in ("inflate", "deflate"):
        _, rt = response_times(
            law,
            flow,
            system_model_of(design),
            supply_pa=p1,
            direction=direction,
            target_deflection_m=op.target_deflection_m,
            release_deflection_m=op.release_deflection_m,
        )
        out[f"t63_{direction}_s"], out[f"t97_{direction}_s"] = rt.t63_s, rt.t97_s
    return out


def test_dask_rows_equal_one_by_one_and_resume_computes_only_missing(tmp_path, dask_client2):
    spec = load_study(
        _study(
            tmp_path,
            """
        sampling = "list"
        [base.fem]
        level = 0
        dp_max_kpa = 40
        [axes]
        "system.membrane_law" = ["fem", "fem", "analytic", "analytic", "fem", "analytic", "fem"]
        "operation.opening" = [0.4, 1.0, 0.4, 1.0, 1.0, 0.7, 1.0]
        "operation.supply_kpa" = [30, 30, 30, 30, 60, 30, 30]
        "material.poisson" = [0.49, 0.49, 0.49, 0.49, 0.49, 0.5, 0.49]
        "material.young_mpa" = [0.75, 0.75, 0.75, 0.75, 0.75, 0.75, 1.5]
    """,
            base=ANALYTIC_BASE.replace('membrane_law = "analytic"', ""),
        )
    )
    out, cache = tmp_path / "out", tmp_path / "cache"
    from distributed import get_task_stream

    with get_task_stream(dask_client2) as stream:
        res = run_sweep(spec, out, RunOptions(cache_dir=cache, figures=False), client=dask_client2)
    ran = [str(t["key"]) for t in stream.data]
    pts = res.points
    rec = {p.index: res.records[p.key] for p in pts}
    assert [rec[i]["status"] for i in range(7)] == ["ok", "ok", "ok", "ok", "failed", "failed", "ok"]
    # three FEM points, one membrane, and a fourth of twice the modulus (the same dimensionless
    # problem): two membrane tasks ran on the cluster (the scheduler's task stream), before their
    # points, but one FEM solve: one cached curve, the second membrane read from it mapped to
    # its E; the invalid point never reached the cluster
    assert sum("membrane" in k for k in ran) == 2 and sum("point" in k for k in ran) == 6
    assert len(list(cache.glob("curve-*.npz"))) == 1
    assert len({rec[i]["info"]["fem_key"] for i in (0, 1, 4)}) == 1
    assert rec[6]["info"]["fem_key"] != rec[1]["info"]["fem_key"] and rec[6]["info"]["fem_cached"] is True
    # the mapped curve (neo-Hookean scaling ΔP ∝ E) against a direct FEM solve at 2E: equal to
    # the Newton and dense-output tolerances; stiffer, so less deflection than at E
    direct = _one_by_one(pts[6].design, tmp_path / "cache_direct_2E")
    for f in ("delta_max_at_supply_m", "compliance_at_supply_m3_per_pa", "t63_inflate_s"):
        assert rec[6]["outputs"][f] == pytest.approx(direct[f], rel=1e-4), f
    assert rec[6]["outputs"]["delta_max_at_supply_m"] < 0.8 * rec[1]["outputs"]["delta_max_at_supply_m"]
    # a supply beyond the FEM curve fails with the reason, keeping ΔP for the target
    assert "beyond the membrane curve, which ends at 40 kPa" in rec[4]["error"]
    assert rec[4]["outputs"]["dp_for_target_pa"] is not None
    assert "`material.poisson` = 0.5 is outside the allowed range" in rec[5]["error"]
    # the same numbers as computing each point directly (FEM solved again, in this process)
    fields = (
        "dp_for_target_pa",
        "delta_max_at_supply_m",
        "compliance_at_supply_m3_per_pa",
        "t63_inflate_s",
        "t97_inflate_s",
        "t63_deflate_s",
        "t97_deflate_s",
    )
    for p in pts[:5]:
        ref = _one_by_one(p.design, tmp_path / "cache_direct")
        for f in fields:
            if f in ref:
                assert rec[p.index]["outputs"][f] == pytest.approx(ref[f], rel=1e-7), (p.index, f)
            else:
                assert rec[p.index]["outputs"][f] is None
    # physics: same membrane, same supply -> same δ and C whatever the opening; a wider
    # opening fills faster
    o0, o1 = rec[0]["outputs"], rec[1]["outputs"]
    assert o0["delta_max_at_supply_m"] == o1["delta_max_at_supply_m"]
    assert o1["t63_inflate_s"] < o0["t63_inflate_s"]

    # --- interruption: lose two finished points (one FEM, one analytic), run again
    lost = [pts[1].key, pts[2].key]
    for k in lost:
        (out / "points" / f"{k}.json").unlink()
    kept = {p.key: (out / "points" / f"{p.key}.json").stat().st_mtime_ns for p in pts if p.key not in lost}
    # through the scheduler's address this time: the `--scheduler ADDRESS` path (a cluster used
    # as it is, by a new client)
    again = run_sweep(
        spec, out, RunOptions(cache_dir=cache, figures=False), scheduler_address=dask_client2.scheduler.address
    )
    assert sorted(again.computed) == sorted(lost)
    assert sorted(again.skipped) == sorted(kept)
    for k, mtime in kept.items():  # untouched on disk, still from the first run
        assert (out / "points" / f"{k}.json").stat().st_mtime_ns == mtime
        assert again.records[k]["run_id"] == res.run_id
    for k in lost:
        assert again.records[k]["run_id"] == again.run_id
        for f in fields:
            assert again.records[k]["outputs"][f] == res.records[k]["outputs"][f]
    assert again.records[pts[1].key]["info"]["fem_cached"] is True  # the membrane came from the cache
    table = read_csv(out / "sweep.csv")
    assert table["status"][1] == ["ok", "ok", "ok", "ok", "failed", "failed", "ok"]


# ---------------------------------------------------------------------------------------------
# a killed study resumes where it stopped


def test_killed_study_resumes_where_it_stopped(tmp_path):
    n = 24
    study = _study(
        tmp_path,
        f"""
        [axes]
        "membrane.thickness_um" = {{start = 30, stop = 50, num = {n}}}
        "operation.supply_kpa" = [40]
    """,
    )
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "coupling.commands",
            "sweep",
            str(study),
            "--serial",
            "-q",
            "--no-figures",
            "--out",
            str(out),
        ],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    try:
        while len(list((out / "points").glob("*.json"))) < 3:
            if proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"the study ended or stalled before it could be killed: {proc.stderr.read()!r}")
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    first = read_point_records(out)
    n_first = len(first)
    assert 3 <= n_first < n, "the kill came too late to test resuming"
    table = read_csv(out / "sweep.csv")  # written atomically: complete although killed
    assert len(table["status"][1]) == n and table["status"][1].count("pending") >= n - n_first
    res = run_sweep(load_study(study), out, RunOptions(cache_dir=None, figures=False), serial=True)
    assert len(res.computed) == n - n_first and set(res.skipped) == set(first)
    runs = [r["run_id"] for r in res.records.values()]
    assert len(res.records) == n
    assert runs.count(res.run_id) == n - n_first and len(set(runs)) == 2  # every point computed once
    assert read_csv(out / "sweep.csv")["status"][1] == ["ok"] * n
    # deflection decreases with thickness (eq 4: δ ∝ t^(-1/3)) along the resumed rows
    t = np.array([p.inputs["membrane.thickness_um"] for p in res.points])
    d = np.array([res.records[p.key]["outputs"]["delta_max_at_supply_m"] for p in res.points])
    np.testing.assert_allclose(d * t ** (1 / 3), d[0] * t[0] ** (1 / 3), rtol=1e-10)
