"""`pneumact sweep` end to end: the template parses and shares membranes; a killed study resumes where it
stopped; the closing outputs of a liquid-side study are those of the main job."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _paths import ROOT

from coupling.commands import main
from coupling.commands.sweep.run import read_point_records, run_sweep
from coupling.commands.sweep.sampling import generate_points
from coupling.commands.sweep.spec import load_study, study_from_mapping, study_template
from coupling.design import design_toml
from coupling.files.tables import read_csv
from coupling.options import RunOptions
from tests.coupling.commands.sweep._helpers import write_study, write_study_file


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


def test_killed_study_resumes_where_it_stopped(tmp_path):
    n = 24
    study = write_study(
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


# What a sweep shows on the terminal.
#
# - Its bar notes the FEM of the membranes it is solving (the mesh, the load steps), serially and
#   from Dask workers (worker events), so a study whose points take minutes each does not sit
#   still at 0/n.
# - On a local Dask cluster the terminal stays quiet: no INFO lines of the scheduler and nannies
#   (Dask's import set its loggers back to INFO after the command had set them to WARNING), and no
#   warning that the HTTP port 8787 is taken when another study is running.
# - A study whose points are all recorded shows no empty bar.


def test_a_dask_sweep_prints_only_its_summary(tmp_path):
    study = write_study_file(
        tmp_path,
        "q",
        """
        [base.system]
        membrane_law = "analytic"
    """,
        '"membrane.thickness_um" = [40, 50]',
    )
    with socket.socket() as held:  # another study's scheduler on the default HTTP port
        try:
            held.bind(("127.0.0.1", 8787))
            held.listen()
        except OSError:
            pass  # already taken: the same situation
        command = [
            sys.executable,
            "-m",
            "coupling.commands",
            "sweep",
            str(study),
            "--out",
            str(tmp_path / "out"),
            "--workers",
            "1",
            "--no-figures",
            "--cache",
            str(tmp_path / "cache"),
        ]
        r = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "INFO" not in r.stderr and "8787" not in r.stderr, r.stderr
    assert "2 points: 2 ok, 0 failed" in r.stdout
    assert "sweep points" in r.stderr  # the bar
    # again: every point is recorded, so there is no bar (it was an empty "sweep points: 0step")
    again = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert again.returncode == 0, again.stderr
    assert "sweep points" not in again.stderr, again.stderr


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


#: Every study file among the examples (examples/ also holds design and network files).
STUDIES = sorted(p for p in (ROOT / "examples").glob("*.toml") if "[axes]" in p.read_text(encoding="utf-8"))


def test_the_study_examples_are_listed():
    assert [p.stem for p in STUDIES] == ["pushup_thickness_sweep"]


@pytest.fixture(scope="module")
def channel(tmp_path_factory):
    """examples/pushup_thickness_sweep.toml, coarse: one thickness (the example valve's 10 µm),
    the membrane over 120 µm of the control channel instead of 300 µm, level 0 to 7.5 kPa (past
    first contact and the hydraulic closing); then `pneumact run` of the point's design with the
    same cache (its FEM curve is read, not solved again)."""
    import tomllib

    root = tmp_path_factory.mktemp("channel")
    (path,) = STUDIES
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    base = data["base"]
    base["membrane"] = {**base.get("membrane", {}), "length_um": 120}
    base["chamber"] = {**base.get("chamber", {}), "length_um": 120}
    base["fem"] = {**base.get("fem", {}), "level": 0, "dp_max_kpa": 7.5, "dp_step_kpa": 2.5}
    base["operation"] = {**base.get("operation", {}), "openings": [1.0], "supplies_kpa": [7.5]}
    data["axes"] = {"membrane.thickness_um": [10]}
    spec = study_from_mapping(data, source=str(path), base_dir=path.parent, default_name=path.stem)
    cache = root / "cache"
    res = run_sweep(spec, root / "sweep", RunOptions(cache_dir=cache), serial=True)
    (point,) = generate_points(spec)
    (root / "valve.toml").write_text(design_toml(point.design), encoding="utf-8")
    assert (
        main(
            [
                "run",
                "--design",
                str(root / "valve.toml"),
                "--out",
                str(root / "run"),
                "--cache",
                str(cache),
                "-q",
                "--no-figures",
            ]
        )
        == 0
    )
    return spec, res, root


def test_sweep_closing_outputs_are_those_of_the_main_job(channel):
    _, res, root = channel
    (rec,) = res.records.values()
    assert rec["status"] == "ok", rec["error"]
    o, notes = rec["outputs"], rec["notes"]
    rows = {r["definition"]: r for r in _rows(root / "run" / "closing.csv")}
    for name in ("touch", "hydraulic"):
        assert o[f"dp_{name}_pa"] == pytest.approx(float(rows[name]["dP [kPa]"]) * 1e3, rel=1e-5)
    assert o["dp_touch_pa"] < o["dp_hydraulic_pa"] < 7.5e3
    assert "mesh artefact" in notes["dP_touch"]
    # not sealed at 7.5 kPa: no seal pressure, and the open area left is the leak area
    assert o["dp_seal_pa"] is None and "does not seal up to P2 = 7.5 kPa" in notes["dP_seal"]
    assert o["leak_area_m2"] == pytest.approx(float(rows["seal"]["leak_area [µm²]"]) * 1e-12, rel=1e-5)
    (vt,) = _rows(root / "run" / "valve_times.csv")
    assert o["t_close_s"] == pytest.approx(float(vt["t_close [ms]"]) * 1e-3, rel=1e-5)  # the CSV: 6 digits
    assert o["t_open_s"] == pytest.approx(float(vt["t_open [ms]"]) * 1e-3, rel=1e-5)
    assert o["fem_gci_hydraulic"] is None  # no convergence study of this membrane


def test_sweep_figure_has_the_closing_panel(channel, tmp_path):
    from coupling.plots.sweep import plot_sweep

    spec, res, _ = channel
    paths = plot_sweep(spec, generate_points(spec), res.records, tmp_path)
    (png,) = paths.values()
    from PIL import Image

    with Image.open(png) as im:  # three panels: wider than the two-panel figure's 11 × 4.2 in
        w, h = im.size
    assert w / h > 3.0


def _rows(path: Path) -> list[dict]:
    import csv

    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    return list(csv.DictReader(lines))
