"""Kill series: ``pneumact run`` of a tiny level-0 design (tests/data/kill.toml) killed with SIGKILL and with
SIGTERM at five moments of a cold run (meshing, FEM sweep, valve map, transients, figures).

After every kill each file left in the output folder and in the cache parses completely; after
SIGTERM the exit status is 130, run.json says which stage was interrupted and no temporary is
left. A rerun with the same folders then completes, leaves no temporary behind, and agrees with
an uninterrupted run. And SIGTERM/SIGKILL inside gmsh itself (a mesh big enough to take a
second or two): exit 130 and no temporary folder; a folder left by SIGKILL is removed by the
next build.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from _filecheck import check_every_file_parses, temporaries
from _paths import DATA

from coupling.files import tables

KILL = DATA / "kill.toml"
TIMEOUT = 180


class Run:
    """A ``pneumact`` subprocess whose stderr (progress bars) is collected as it arrives."""

    def __init__(self, args, cwd=None):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "coupling.commands", *args],
            cwd=cwd,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        self.err = b""
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while chunk := self.proc.stderr.read1(65536):
            self.err += chunk

    def wait_for(self, condition, what: str) -> None:
        deadline = time.time() + TIMEOUT
        while not condition(self):
            assert self.proc.poll() is None, f"the run ended before {what}: the kill would prove nothing"
            assert time.time() < deadline, f"timed out waiting for {what}"
            time.sleep(0.01)

    def finish(self) -> int:
        rc = self.proc.wait(timeout=TIMEOUT)
        self._reader.join(timeout=10)
        return rc

    @property
    def text(self) -> str:
        return self.err.decode("utf-8", "replace")


def _stage_done(out: Path, stage: str) -> bool:
    try:
        info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return info.get("stages", {}).get(stage, {}).get("status") == "done"


#: moment -> (condition on the run, the stage the kill falls in or before)
MOMENTS = {
    "meshing": lambda r, out: "mesh:" in r.text,
    "fem-sweep": lambda r, out: re.search(r"dP=[1-9][0-9.]* kPa", r.text) is not None,
    "valve-map": lambda r, out: _stage_done(out, "membrane"),
    "transients": lambda r, out: "transients:" in r.text,
    "figures": lambda r, out: (out / "response.csv").exists(),
}


def run_args(out: Path, cache: Path, *extra):
    return ["run", "--design", str(KILL), "--out", str(out), "--cache", str(cache), *extra]


RESULT_COLUMNS = {
    "membrane.csv": ("dP", "delta_max", "delta_max_top", "V"),
    "valve_map.csv": ("opening", "dP", "Rv", "Rw"),
    "response.csv": ("T63", "t90", "t97", "t_target"),
}


def results_of(out: Path) -> dict:
    res = {}
    for name, cols in RESULT_COLUMNS.items():
        t = tables.read_csv(out / name)
        for c in cols:
            res[f"{name}:{c}"] = np.array([float(v) if v else np.nan for v in t[c][1]])
    return res


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted cold run."""
    root = tmp_path_factory.mktemp("reference")
    r = Run(run_args(root / "out", root / "cache", "-q", "--no-figures"))
    assert r.finish() == 0, r.text
    return results_of(root / "out")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("moment", list(MOMENTS))
def test_killed_run_leaves_parseable_files_and_a_rerun_agrees(tmp_path, reference, moment, sig):
    out, cache = tmp_path / "out", tmp_path / "cache"
    r = Run(run_args(out, cache))
    r.wait_for(lambda run: MOMENTS[moment](run, out), moment)
    r.proc.send_signal(sig)
    rc = r.finish()
    if sig == signal.SIGTERM:
        assert rc == 130, r.text[-2000:]
        assert "interrupted" in r.text
        info = json.loads((out / "run.json").read_text(encoding="utf-8"))
        failed = [s for s, st in info["stages"].items() if st["status"] == "failed"]
        assert len(failed) == 1 and "KeyboardInterrupt" in info["stages"][failed[0]]["error"], info["stages"]
        assert not temporaries(out, cache), temporaries(out, cache)
    else:
        assert rc == -signal.SIGKILL
    check_every_file_parses(out, cache)

    again = Run(run_args(out, cache, "-q", "--no-figures"))
    assert again.finish() == 0, again.text
    assert not temporaries(out, cache), "a rerun removes the temporaries a killed run left"
    assert check_every_file_parses(out, cache) >= 10
    got = results_of(out)
    for key, ref in reference.items():
        # the FEM is deterministic to round-off; the response times to the transient integrator's
        # tolerance (rtol 1e-8 on the state moves event times by ~1e-7 relative)
        rtol = 1e-9 if not key.startswith("response.csv") else 1e-6
        np.testing.assert_allclose(got[key], ref, rtol=rtol, equal_nan=True, err_msg=key)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_signal_inside_gmsh(tmp_path, sig):
    """Level 4 of the default membrane takes gmsh ~1–2 s: the signal arrives inside gmsh's
    mesh generation. SIGTERM ends the run with 130 and run.json; SIGKILL leaves the temporary
    folder, which the next build removes."""
    out, cache = tmp_path / "out", tmp_path / "cache"
    r = Run(["run", "--preset", "physical", "--level", "4", "--out", str(out), "--cache", str(cache)])
    r.wait_for(lambda run: "mesh:" in run.text, "meshing")
    time.sleep(0.4)  # past gmsh.initialize, inside mesh.generate (a coarse level would be done)
    assert r.proc.poll() is None
    r.proc.send_signal(sig)
    rc = r.finish()
    if sig == signal.SIGTERM:
        assert rc == 130, r.text[-2000:]
        info = json.loads((out / "run.json").read_text(encoding="utf-8"))
        assert info["stages"]["membrane"]["status"] == "failed"
        assert not temporaries(cache)
    else:
        assert rc == -signal.SIGKILL
        left = [p for p in temporaries(cache) if p.name.startswith(".mesh.")]
        assert left, "SIGKILL inside gmsh leaves the temporary folder (else the test proves nothing)"
        from pneumact_common.atomic import remove_stale_temporaries

        assert remove_stale_temporaries(cache) == left  # the dead process's folder is stale
        assert not temporaries(cache)
    assert not list(cache.glob("*.msh")), "no half-built mesh in the cache"


def test_a_live_process_temporary_is_kept(tmp_path):
    """A concurrent build's temporary folder (a live process) is not removed; a dead one's is."""
    from pneumact_common.atomic import remove_stale_temporaries, temporary_prefix

    live = tmp_path / (temporary_prefix("mesh") + "abc.tmp")
    live.mkdir()
    dead = tmp_path / (temporary_prefix("mesh").replace(f"-{os.getpid()}.", "-999999999.") + "abc.tmp")
    dead.mkdir()
    (dead / "part.msh").write_text("x", encoding="utf-8")
    assert remove_stale_temporaries(tmp_path) == [dead]
    assert live.is_dir()


def test_stale_atomic_temporaries_are_removed_and_live_ones_kept(tmp_path):
    """What SIGKILL leaves of an atomic write is removed by the next run; a live writer's is kept."""
    from pneumact_common.atomic import _host, remove_stale_temporaries

    live = tmp_path / f".run.json.{_host()}-{os.getpid()}.abcd.tmp"
    dead = tmp_path / f".run.json.{_host()}-999999999.abcd.tmp"
    for p in (live, dead):
        p.write_text("{", encoding="utf-8")
    assert remove_stale_temporaries(tmp_path) == [dead]
    assert live.is_file()
