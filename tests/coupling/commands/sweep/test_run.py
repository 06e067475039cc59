"""Design sweeps (coupling.commands.sweep.run): failed rows for bad parameters and analytic rows that match
eq 4, Dask rows equal to the points computed one by one and a resume that computes only the missing
ones, closing pressures of independent solves that scale with the modulus, and the FEM of the
membranes noted on the terminal (serially and from Dask workers, so a study whose points take
minutes each does not sit still at 0/n).

FEM points use mesh level 0 and a 40 kPa sweep (about 2 s); most points use the analytic membrane
law (eq 4), so their outputs can be checked against the closed forms."""

from __future__ import annotations

import textwrap
from contextlib import contextmanager
from pathlib import Path

import pytest
from _paths import DATA

from coupling.commands.sweep.run import run_sweep
from coupling.commands.sweep.spec import load_study
from coupling.design import preset
from coupling.files.tables import column_si, read_csv
from coupling.options import RunOptions
from coupling.system import compliance
from tests.coupling.commands.sweep._helpers import ANALYTIC_BASE, write_study, write_study_file


def test_bad_parameters_give_failed_rows_and_analytic_rows_match_eq4(tmp_path):
    spec = load_study(
        write_study(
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
        write_study(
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


# What a sweep shows on the terminal.
#
# - Its bar notes the FEM of the membranes it is solving (the mesh, the load steps), serially and
#   from Dask workers (worker events), so a study whose points take minutes each does not sit
#   still at 0/n.
# - On a local Dask cluster the terminal stays quiet: no INFO lines of the scheduler and nannies
#   (Dask's import set its loggers back to INFO after the command had set them to WARNING), and no
#   warning that the HTTP port 8787 is taken when another study is running.
# - A study whose points are all recorded shows no empty bar.


def _recorder():
    notes = []

    @contextmanager
    def factory(total, desc):
        def update(n=1, **postfix):
            notes.append(dict(postfix))

        yield update

    return factory, notes


def _fem_study(tmp_path):
    return load_study(
        write_study_file(
            tmp_path,
            "fem_progress",
            """
        [base.fem]
        level = 0
        dp_max_kpa = 40
        [base.operation]
        supplies_kpa = [40]
    """,
            '"membrane.thickness_um" = [40]',
        )
    )


def test_a_serial_sweep_notes_the_fem_steps(tmp_path):
    factory, notes = _recorder()
    res = run_sweep(
        _fem_study(tmp_path), tmp_path / "out", RunOptions(cache_dir=None, progress=factory, figures=False), serial=True
    )
    assert res.n_ok == 1
    assert any("FEM load steps" in n.get("FEM", "") for n in notes), notes
    assert "FEM" not in notes[-1]  # the point is done: its membrane is no longer listed


def test_a_dask_sweep_notes_the_fem_of_its_workers(tmp_path):
    factory, notes = _recorder()
    res = run_sweep(
        _fem_study(tmp_path), tmp_path / "out", RunOptions(cache_dir=None, progress=factory, figures=False), n_workers=1
    )
    assert res.n_ok == 1
    assert any("/" in n.get("FEM", "") for n in notes), notes


# Valve-closing outputs of a design sweep: the closing
# pressures, the leak area and t_close / t_open of every point with a liquid side.
#
# - Physics: a neo-Hookean membrane against a rigid surface is similar under E → kE with every
#   pressure (steps, range, liquid pressure, supply) scaled by k, so the closing pressure of two
#   independent FEM solves (no cache, no curve mapping) scales by k exactly, to the solver's tolerance.
# - examples/pushup_thickness_sweep.toml, coarse: the sweep's outputs are the same as ``pneumact
#   run``'s closing.csv and valve_times.csv of the point's design (the FEM curve shared through the
#   cache), and a rounded channel's touch carries the note that it is a mesh artefact.
# Coarse: mesh level 0 and short sweeps (about 7 s and 22 s of FEM).


def _write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_closing_pressure_of_independent_solves_scales_with_the_modulus(tmp_path):
    """The doormat (a plane 8 µm above the membrane, P_l = 2 kPa): halving E and every pressure
    halves the touch pressure (to twice the touch search's tolerance of 1e-4 of ΔP: each value is
    within it of its own crossing, the two solves are independent, and the single-precision
    factor's rounding does not scale) and leaves δmax at
    the supply (to the Newton tolerance); t_close exists where the supply passes P_l + ΔP_touch."""
    (tmp_path / "plane.toml").write_text((DATA / "tiny_plane.toml").read_text(encoding="utf-8"), encoding="utf-8")
    study = _write(
        tmp_path / "study.toml",
        """
        name = "modulus"
        sampling = "list"
        [base]
        design = "plane.toml"
        [axes]
        "material.young_mpa" = [0.75, 0.375]
        "fem.dp_max_kpa" = [15, 7.5]
        "fem.dp_step_kpa" = [5, 2.5]
        "liquid.pressure_kpa" = [2, 1]
        "operation.supply_kpa" = [15, 7.5]
    """,
    )
    res = run_sweep(load_study(study), tmp_path / "out", RunOptions(cache_dir=None, figures=False), serial=True)
    assert res.n_ok == 2, [r["error"] for r in res.records.values()]
    by_e = {r["inputs"]["material.young_mpa"]: r for r in res.records.values()}
    full, half = by_e[0.75]["outputs"], by_e[0.375]["outputs"]
    assert full["dp_touch_pa"] is not None and 2e3 < full["dp_touch_pa"] < 13e3
    assert half["dp_touch_pa"] == pytest.approx(0.5 * full["dp_touch_pa"], rel=2e-4)
    assert half["delta_max_at_supply_m"] == pytest.approx(full["delta_max_at_supply_m"], rel=1e-5)
    for o in (full, half):  # a plane has no channel: no seal, no hydraulic pressure, no leak
        assert o["dp_seal_pa"] is None and o["dp_hydraulic_pa"] is None and o["leak_area_m2"] is None
        assert o["t_close_s"] is not None and o["t_open_s"] is not None and o["t_close_s"] > 0
    notes = by_e[0.75]["notes"]
    assert notes["dP_seal"] == notes["dP_hydraulic"] == "defined for a channel only"
    table = read_csv(tmp_path / "out" / "sweep.csv")
    assert table["dP_touch"][0] == "kPa" and table["t_close"][0] == "ms" and table["leak_area"][0] == "µm²"
    assert column_si(table, "dP_touch", allowed_units=("kPa",))[0] == pytest.approx(full["dp_touch_pa"], rel=1e-9)
