"""What a sweep shows on the terminal.

- Its bar notes the FEM of the membranes it is solving (the mesh, the load steps), serially and
  from Dask workers (worker events), so a study whose points take minutes each does not sit
  still at 0/n.
- On a local Dask cluster the terminal stays quiet: no INFO lines of the scheduler and nannies
  (Dask's import set its loggers back to INFO after the command had set them to WARNING), and no
  warning that the HTTP port 8787 is taken when another study is running.
- A study whose points are all recorded shows no empty bar.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import textwrap
from contextlib import contextmanager
from pathlib import Path

from _paths import ROOT

from coupling.commands.sweep.points import FemProgress, fem_progress_text
from coupling.commands.sweep.run import run_sweep
from coupling.commands.sweep.spec import load_study
from coupling.options import RunOptions


def _study_file(tmp_path, name: str, base: str, axis: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'name = "{name}"\n[base]\npreset = "physical"\n' + textwrap.dedent(base) + f"\n[axes]\n{axis}\n",
        encoding="utf-8",
    )
    return path


def test_fem_progress_sends_each_bar_at_its_start_and_end_and_at_most_once_per_period():
    sent = []
    factory = FemProgress("abc", sent.append, period_s=3600.0)
    with factory(8, "FEM load steps") as update:
        for _ in range(8):
            update(1)
    assert sent == [
        {"membrane": "abc", "stage": "FEM load steps", "done": 0, "total": 8},
        {"membrane": "abc", "stage": "FEM load steps", "done": 8, "total": 8},
    ]
    every = []
    with FemProgress("abc", every.append, period_s=0.0)(3, "mesh") as update:
        update(1)
        update(2)
    assert [m["done"] for m in every] == [0, 1, 3, 3]


def test_fem_progress_text_lists_the_unfinished_bars():
    states = {
        "a": {"stage": "FEM load steps", "done": 7, "total": 16},
        "b": {"stage": "FEM load steps", "done": 3, "total": 16},
        "c": {"stage": "mesh", "done": 100, "total": 100},
    }
    assert fem_progress_text(states) == "FEM load steps 7/16, 3/16"
    assert fem_progress_text({}) == ""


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
        _study_file(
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


def test_a_dask_sweep_prints_only_its_summary(tmp_path):
    study = _study_file(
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
