"""The main job end to end on a tiny design (coarsest mesh, short sweep) through ``main([...])``:
files, unit headers that parse back to SI, the cache, bad inputs and interruption."""

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from _paths import DATA

from coupling.commands import main
from coupling.files import tables

TINY = DATA / "tiny.toml"


def _run_tiny(out, cache):
    """The command line of a quiet ``pneumact run`` of the tiny design in a subprocess."""
    return [
        sys.executable,
        "-m",
        "coupling.commands",
        "run",
        "--design",
        str(TINY),
        "--out",
        str(out),
        "--cache",
        str(cache),
        "-q",
    ]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    out, cache = root / "out", root / "cache"
    rc = main(["run", "--design", str(TINY), "--out", str(out), "--cache", str(cache), "-q"])
    assert rc == 0
    return out, cache


EXPECTED = [
    "membrane.csv",
    "membrane.vtu",
    "membrane.png",
    "membrane_deflection.png",
    "membrane_volume.png",
    "valve_map.csv",
    "transients.csv",
    "response.csv",
    "summary.md",
    "run.json",
    "design.toml",
]


def test_every_output_is_written(tiny_run):
    out, _ = tiny_run
    for name in EXPECTED:
        assert (out / name).is_file(), name
    for png in out.glob("*.png"):
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[-8:-4] == b"IEND", png.name
    assert not list(out.glob(".*.tmp")), "temporary files left behind"


def test_csv_headers_parse_back_to_si(tiny_run):
    out, _ = tiny_run
    m = tables.read_csv(out / "membrane.csv")
    dp = tables.column_si(m, "dP", allowed_units=("kPa",))
    delta = tables.column_si(m, "delta_max", allowed_units=("µm",))
    vol = tables.column_si(m, "V", allowed_units=("nL",))
    assert dp[0] == 0 and dp[-1] == pytest.approx(40e3)
    assert np.all(np.diff(delta) > 0) and np.all(np.diff(vol) > 0)
    # the membrane's centre deflection at 40 kPa is tens of µm (between eq 4 and the paper's fit)
    assert 20e-6 < delta[-1] < 60e-6
    v = tables.read_csv(out / "valve_map.csv")
    rv, rw = tables.column_si(v, "Rv"), tables.column_si(v, "Rw")
    assert np.all(rw > rv) and np.all(rv > 0)
    r = tables.read_csv(out / "response.csv")
    assert {"opening", "P1", "direction", "T63", "t90", "t97", "t_target", "model"} <= set(r)
    assert r["T63"][0] == "ms" and r["P1"][0] == "kPa"
    t63 = tables.column_si({"T63": ("ms", [c for c in r["T63"][1] if c])}, "T63")
    assert np.all(t63 > 1e-4)  # with the gas the times are ms, not µs


def test_run_json_records_stages_and_versions(tiny_run):
    out, _ = tiny_run
    info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    assert all(s["status"] == "done" for s in info["stages"].values())
    assert info["membrane"]["mesh_stats"]["n_tets"] > 0
    assert "scikit-fem" in info["versions"]


def test_second_run_reuses_the_fem_and_a_changed_design_does_not(tiny_run, tmp_path, capsys):
    out, cache = tiny_run
    again = tmp_path / "again"
    assert main(["membrane", "--design", str(TINY), "--out", str(again), "--cache", str(cache), "-q"]) == 0
    assert "limit point" not in capsys.readouterr().err  # the tiny design reaches its fem.dp_max_kpa
    a = tables.read_csv(out / "membrane.csv")
    b = tables.read_csv(again / "membrane.csv")
    assert a["delta_max"] == b["delta_max"]
    n_entries = len(list(cache.glob("curve-*.npz")))
    thin = tmp_path / "thin.toml"
    thin.write_text(TINY.read_text(encoding="utf-8") + "\n[membrane]\nthickness_um = 36\n", encoding="utf-8")
    assert main(["membrane", "--design", str(thin), "--out", str(tmp_path / "thin"), "--cache", str(cache), "-q"]) == 0
    assert len(list(cache.glob("curve-*.npz"))) == n_entries + 1
    c = tables.read_csv(tmp_path / "thin" / "membrane.csv")
    # a thinner membrane deflects more at the same load
    assert float(c["delta_max"][1][-1]) > float(a["delta_max"][1][-1])


def test_cached_run_records_the_cache_hit(tiny_run, tmp_path):
    _, cache = tiny_run
    out = tmp_path / "cached"
    assert main(["run", "--design", str(TINY), "--out", str(out), "--cache", str(cache), "-q", "--no-figures"]) == 0
    info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    assert info["stages"]["membrane"]["cached"] is True


def test_broken_design_file_is_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\npoisson = 0.5\n", encoding="utf-8")
    assert main(["run", "--design", str(bad), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "`material.poisson` = 0.5 is outside the allowed range" in err
    assert "Traceback" not in err


def test_corrupt_cache_is_regenerated_with_a_warning(tiny_run, tmp_path, capsys, caplog):
    out, cache = tiny_run
    broken = tmp_path / "cache"
    shutil.copytree(cache, broken)
    for entry in broken.glob("curve-*.npz"):
        entry.write_bytes(b"PK\x03\x04 truncated")
    rc = main(["membrane", "--design", str(TINY), "--out", str(tmp_path / "o"), "--cache", str(broken), "-q"])
    warned = " ".join(r.getMessage() for r in caplog.records)
    assert rc == 0 and "is corrupt" in warned and "regenerating it" in warned
    assert "Traceback" not in capsys.readouterr().err
    assert (
        tables.read_csv(tmp_path / "o" / "membrane.csv")["delta_max"]
        == tables.read_csv(out / "membrane.csv")["delta_max"]
    )


def test_killed_run_leaves_no_half_written_file(tmp_path):
    """SIGKILL a cold run part-way: every file present is complete (written atomically)."""
    out = tmp_path / "out"
    cmd = _run_tiny(out, tmp_path / "cache")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "membrane.csv").exists() and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.5)
    assert proc.poll() is None, "the run ended before it could be killed: the test would prove nothing"
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL
    for csv in out.glob("*.csv"):
        table = tables.read_csv(csv)  # raises on a ragged (truncated) row
        assert all(len(cells) == len(next(iter(table.values()))[1]) for _, cells in table.values())
    for png in out.glob("*.png"):
        assert png.read_bytes()[-8:-4] == b"IEND", png.name
    for js in out.glob("*.json"):
        json.loads(js.read_text(encoding="utf-8"))


def test_mesh_command_writes_the_quarter_mesh(tiny_run, tmp_path):
    import meshio

    _, cache = tiny_run
    assert main(["mesh", "--design", str(TINY), "--out", str(tmp_path), "--cache", str(cache), "-q"]) == 0
    m = meshio.read(tmp_path / "mesh.vtu")
    p, t = m.points, m.cells_dict["tetra"]
    a, b, c, d = (p[t[:, i]] for i in range(4))
    vol = np.abs(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)).sum() / 6
    assert vol == pytest.approx(500e-6 * 200e-6 * 40e-6 / 4, rel=1e-12)


def test_version_names_the_solver_stack(capsys):
    assert main(["--version"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("pneumact ") and "gmsh" in out and "scikit-fem" in out and "Python" in out


def test_diverged_sweep_fails_the_main_job_keeps_its_steps_and_feeds_the_study(monkeypatch, tmp_path, capsys):
    """A load step that fails away from a limit point: the main job stops with a clear message
    and the converged steps on disk; the convergence study uses (and caches) the partial curve."""
    import fem.sweep as fs
    from coupling.design import load_design
    from coupling.options import RunOptions
    from coupling.stages import membrane
    from fem.load_path import LoadStepDidNotConverge

    real = fs.sweep_membrane

    def diverging(mesh, material, options, **kw):
        res = real(mesh, material, dataclasses.replace(options, dp_max_pa=20e3), **kw)
        exc = LoadStepDidNotConverge(25e3, 20e3, res.final_state, [1e-3, 2e-3])
        exc.partial_result = res
        raise exc

    monkeypatch.setattr(fs, "sweep_membrane", diverging)
    out, cache = tmp_path / "out", tmp_path / "cache"
    rc = main(["membrane", "--design", str(TINY), "--out", str(out), "--cache", str(cache), "-q"])
    err = capsys.readouterr().err
    assert rc == 1 and "did not converge" in err and "membrane.partial.csv" in err
    kept = tables.read_csv(out / "membrane.partial.csv")
    assert tables.column_si(kept, "dP")[-1] == pytest.approx(20e3)
    st = membrane.membrane_stage(load_design(TINY), None, RunOptions(cache_dir=cache), accept_partial=True)
    assert st.curve.dp_max_pa == pytest.approx(20e3) and st.curve.stop_reason.startswith("did not converge")
    # the cached partial curve does not pass for a complete one in the main job
    rc = main(["membrane", "--design", str(TINY), "--out", str(out), "--cache", str(cache), "-q"])
    assert rc == 1 and "(cached)" in capsys.readouterr().err


def test_summary_paper_column_matches_physics_md(tiny_run):
    """physics.md §6: model (i) at 80 kPa T = 0.3232 ms (t = 3.5 T = 1.131 ms); with ΔP* = 44.6 kPa
    the printed 0.477 / 1.67 ms; Ri = 1.4976e10 vs the printed 1.57e12; C0 = 1.900e-14."""
    out, _ = tiny_run
    text = (out / "summary.md").read_text(encoding="utf-8")
    for expected in (
        "T = 0.323 ms, t97 = 1.13 ms",
        "at ΔP_eval = 44.6 kPa: T = 0.477 ms, t97 = 1.67 ms",
        "1.498e+10 Pa·s/m³",
        "1.57e+12 Pa·s/m³",
        "1.9e-14 m³·Pa^-1/3",
    ):
        assert expected in text, expected
    assert text.count("confirmed error") >= 12


def test_terminated_run_records_finished_stages(tmp_path):
    """SIGTERM ends a run like Ctrl-C: exit 130, no temporary files, run.json says what finished."""
    out = tmp_path / "out"
    cmd = _run_tiny(out, tmp_path / "cache")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120

    def membrane_done() -> bool:
        # run.json is rewritten (atomically) as each stage ends: signal as soon as the membrane
        # stage is on record, so that the valve, response and summary stages are still to come
        # (waiting for valve_map.csv raced a fast run to its end)
        try:
            info = json.loads((out / "run.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return False
        return info.get("stages", {}).get("membrane", {}).get("status") == "done"

    while time.time() < deadline and not membrane_done() and proc.poll() is None:
        time.sleep(0.01)
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert not list(out.glob(".*.tmp"))
    info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    assert info["stages"]["membrane"]["status"] == "done"


def test_a_run_whose_cases_all_fail_exits_non_zero(tiny_run, tmp_path, capsys):
    _, cache = tiny_run
    d = tmp_path / "high.toml"
    d.write_text(
        TINY.read_text(encoding="utf-8").replace("supplies_kpa = [20, 40]", "supplies_kpa = [60]"), encoding="utf-8"
    )
    rc = main(["run", "--design", str(d), "--out", str(tmp_path / "o"), "--cache", str(cache), "-q", "--no-figures"])
    assert rc == 1 and "none of the 2 transients could be computed" in capsys.readouterr().err
    assert (tmp_path / "o" / "response.csv").is_file()


def test_a_sweep_failing_at_its_first_load_step_names_no_partial_file(monkeypatch, tmp_path, capsys):
    """With no converged step above 0 kPa nothing is kept, and the message
    says so instead of naming a membrane.partial.csv that was never written."""
    import fem.sweep as fs
    from fem.load_path import LoadStepDidNotConverge

    def failing_at_once(mesh, material, options, **kw):
        raise LoadStepDidNotConverge(5e3, 0.0, None, [1.0])

    monkeypatch.setattr(fs, "sweep_membrane", failing_at_once)
    out = tmp_path / "out"
    rc = main(["membrane", "--design", str(TINY), "--out", str(out), "--cache", str(tmp_path / "cache"), "-q"])
    err = capsys.readouterr().err
    assert rc == 1 and "no load step above 0 kPa converged" in err and "partial.csv" not in err, err
    assert not (out / "membrane.partial.csv").exists()


def test_an_interrupt_between_stages_is_on_record(tiny_run, tmp_path, monkeypatch):
    """A KeyboardInterrupt that lands after one stage is on record and before the next begins
    (the kill series saw one right after the membrane stage's run.json): exit 130, run.json
    says where the run ended, no temporary left."""
    from coupling.commands.run import pipeline

    _, cache = tiny_run

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "load_gci", interrupted)  # runs between the membrane and valve stages
    out = tmp_path / "out"
    rc = main(["run", "--design", str(TINY), "--out", str(out), "--cache", str(cache), "-q", "--no-figures"])
    assert rc == 130
    info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    assert info["stages"]["membrane"]["status"] == "done"
    failed = {k: v for k, v in info["stages"].items() if v["status"] == "failed"}
    assert list(failed) == ["interrupted"] and "KeyboardInterrupt" in failed["interrupted"]["error"]
    assert "after `membrane`" in failed["interrupted"]["error"]
    assert not list(out.glob(".*.tmp")) and not list(cache.glob(".*.tmp"))
