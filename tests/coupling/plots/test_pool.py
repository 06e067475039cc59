"""coupling.plots.pool: figures drawn by a worker process are the figures drawn in place, a
figure's error reaches the caller, and an interrupted run leaves no worker and no temporary; the
jobs a run sends to its worker unpickle without scipy (the valve figures get the evaluated
ValveCurves, the compliance figure its ComplianceCurves, the other response figures the study's
figure view), and the figure view tells the figures what the study itself does."""

import os
import pickle
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from _paths import ROOT

from cfd_surrogate.valve_map import ValveMap
from coupling.build import system_model_of
from coupling.design import preset
from coupling.plots.pool import FigurePool, named_figure
from coupling.plots.response import response_figure_jobs, study_c0
from coupling.plots.valve import draw_valve_figures, valve_curves
from coupling.system.compliance import AnalyticLaw, FemCurveLaw
from coupling.system.flow import FlowFamily
from coupling.system.response import run_response_study
from fem.curve import MembraneCurve
from pneumact_common.owner import owner_alive


def test_results_and_errors_come_back_in_order():
    with FigurePool() as pool:
        pool.submit(dict, a=Path("a.png"))
        pool.submit(os.stat, "/no/such/file")  # raises FileNotFoundError in the worker
        pool.submit(dict, b=Path("b.png"))
        with pytest.raises(FileNotFoundError):
            pool.wait()
        assert pool.paths == {"a": Path("a.png"), "b": Path("b.png")}  # the others were awaited
        pool.submit(dict, c=Path("c.png"))
        assert set(pool.wait()) == {"a", "b", "c"}


def test_kill_ends_a_busy_worker():
    pool = FigurePool()
    pool.submit(time.sleep, 60)
    processes = list(pool._executor._processes.values())
    t0 = time.perf_counter()
    pool.close(kill=True)
    assert time.perf_counter() - t0 < 15
    # the OS's word, not Process.is_alive(): that says True for a process the executor's own
    # thread reaped first (its waitpid fails here), which made this test flaky when run alone
    assert processes and not any(owner_alive(p.pid) for p in processes)
    pool.close(kill=True)  # twice: nothing happens


def test_jobs_the_worker_has_not_started_are_drawn_by_the_caller():
    with FigurePool() as pool:
        pool.submit(time.sleep, 3)  # keeps the worker busy: the last jobs fall to the caller
        pool.submit(dict)
        for k in range(4):
            pool.submit(named_figure, f"j{k}", os.getpid)
        paths = pool.wait()
    assert set(paths) == {"j0", "j1", "j2", "j3"}  # each ran once, merged in submission order
    assert list(paths) == ["j0", "j1", "j2", "j3"]
    assert paths["j3"] == os.getpid()  # drawn here while the worker slept


def test_only_the_job_in_progress_is_out_of_the_callers_reach():
    # ProcessPoolExecutor alone queues two more jobs into the worker, where they cannot be
    # cancelled: the caller waited while the worker drew them. Handed over one at a time, every
    # job the worker has not begun is the caller's to draw.
    with FigurePool() as pool:
        pool.submit(named_figure, "up", os.getpid)
        time.sleep(0.2)  # handed to the worker (else the caller would draw it in wait())
        pool.wait()  # the worker is up
        pool.submit(time.sleep, 2)
        time.sleep(0.5)  # the worker is sleeping now
        for k in range(3):
            pool.submit(named_figure, f"j{k}", os.getpid)
        time.sleep(0.5)  # the caller computes on; the worker still sleeps
        paths = pool.wait()
    assert [paths[f"j{k}"] for k in range(3)] == [os.getpid()] * 3
    assert paths["up"] != os.getpid()


@pytest.mark.parametrize("threads, method", [(0, "fork"), (1, "spawn")])
def test_worker_is_a_fork_of_a_single_threaded_process(tmp_path, threads, method):
    # a fork starts with the caller's imports (numpy, pneumact): only matplotlib is left to
    # import; with another thread running, a lock it holds would stay locked in the fork
    import subprocess
    import sys

    code = (
        "import os, threading, time\n"
        "from coupling.plots.pool import FigurePool, named_figure\n"
        "if __name__ == '__main__':\n"
        f"    for _ in range({threads}):\n"
        "        threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
        "    with FigurePool() as pool:\n"
        "        pool.submit(named_figure, 'pid', os.getpid)\n"
        "        time.sleep(0.2)\n"
        "        print(pool.start_method, pool.wait()['pid'] != os.getpid(), flush=True)\n"
    )
    script = tmp_path / "run.py"
    script.write_text(code)
    out = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stderr
    expected = method if sys.platform.startswith("linux") else "spawn"
    assert out.stdout.split() == [expected, "True"]


def test_a_dead_worker_leaves_its_figures_to_the_caller():
    with FigurePool() as pool:
        pool.submit(dict)
        pool.wait()  # the worker is up
        for p in pool._executor._processes.values():
            p.kill()
            p.join()
        time.sleep(0.5)
        pool.submit(named_figure, "a", os.getpid)
        pool.submit(named_figure, "b", os.getpid)
        assert pool.wait() == {"a": os.getpid(), "b": os.getpid()}


def test_the_worker_ends_when_the_run_is_killed(tmp_path):
    # a process with a figure worker, killed with SIGKILL (here while the worker may still be
    # starting: the caller drew the one figure itself): its worker must not stay behind
    import signal
    import subprocess
    import sys

    code = (
        "import sys, time\n"
        "from coupling.plots.pool import FigurePool\n"
        "if __name__ == '__main__':\n"
        "    pool = FigurePool()\n"
        "    pool.submit(dict)\n"
        "    pool.wait()\n"
        "    print(*[p.pid for p in pool._executor._processes.values()], flush=True)\n"
        "    time.sleep(60)\n"
    )
    script = tmp_path / "run.py"
    script.write_text(code)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = int(proc.stdout.readline())
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.time() + 15
    while time.time() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(worker, signal.SIGKILL)
    raise AssertionError("the figure worker outlived its killed parent")


def test_an_idle_worker_is_ended_at_once():
    """Nothing left to draw: close() kills the worker (SIGKILL) instead of letting it tear down its
    interpreter while the run waits; a worker with a job in progress is still awaited."""
    import signal

    pool = FigurePool()
    pool.submit(named_figure, "a", os.getpid)
    assert set(pool.wait()) == {"a"}
    processes = list(pool._executor._processes.values())
    pool.close()
    # the OS's word: the executor's own thread may reap the killed worker before close() joins
    # it, and then its Process object never learns the exit status (seen once in CI)
    assert processes and not any(owner_alive(p.pid) for p in processes)
    assert all(p.exitcode in (None, -signal.SIGKILL) for p in processes)

    pool = FigurePool()
    pool.submit(time.sleep, 1.0)
    processes = list(pool._executor._processes.values())
    pool.close()  # the job is in progress: awaited, then the worker exits normally
    assert all(p.exitcode == 0 for p in processes)
    assert pool._jobs[0].future.done() and pool._jobs[0].future.exception() is None


def test_a_forked_worker_is_used_whatever_the_load(monkeypatch):
    import coupling.plots.pool as pool

    monkeypatch.setattr(pool, "usable_cores", lambda: 2)
    monkeypatch.setattr(pool.os, "getloadavg", lambda: (3.0, 3.0, 3.0))
    monkeypatch.setattr(pool, "_can_fork", lambda: True)
    assert pool.worth_a_worker()  # a fork pays even then (benchmarks/bench_worker_load.py)
    monkeypatch.setattr(pool, "_can_fork", lambda: False)
    assert not pool.worth_a_worker()  # a spawned one does not
    monkeypatch.setattr(pool.os, "getloadavg", lambda: (0.4, 0.4, 0.4))
    assert pool.worth_a_worker()
    monkeypatch.setattr(pool, "usable_cores", lambda: 1)
    assert not pool.worth_a_worker()


# The figure jobs a run sends to its worker (coupling.plots.pool) unpickle without scipy: the valve
# figures get the evaluated ValveCurves, the compliance figure its ComplianceCurves, the other
# response figures the study's figure view (ResponseStudy.for_figures, the law as a LawLabel); and
# the figure view tells the figures what the study itself does.


MODEL = replace(system_model_of(preset()), n_output=21)


FLOWS = FlowFamily.linear({0.5: 6e13, 1.0: 3e13})


def _fem_law():
    dp = np.linspace(0.0, 150e3, 16)
    delta = 1.1e-9 * dp / (1 + dp / 4e5)
    return FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=delta, swept_volume_m3=5e-8 * delta))


def test_the_workers_jobs_unpickle_without_scipy(tmp_path):
    vm = ValveMap(np.array([0.2, 0.5, 1.0]), np.array([5e3, 80e3, 200e3]), np.geomspace(1e15, 1e13, 9).reshape(3, 3))
    study = run_response_study(_fem_law(), FLOWS, MODEL, openings=(0.5, 1.0), supplies_pa=(80e3,))
    jobs = [(draw_valve_figures, (valve_curves(vm), tmp_path), {"ri_pa_s_per_m3": 1e10})]
    jobs += [(fn, args, kwargs) for _, fn, args, kwargs in response_figure_jobs(study, tmp_path)]
    blob = tmp_path / "jobs.pkl"
    blob.write_bytes(pickle.dumps(jobs))
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT)!r}); import pickle, coupling.plots.pool; "
        f"pickle.loads(open({str(blob)!r}, 'rb').read()); "
        "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_figure_view_keeps_what_the_figures_read():
    for law in (AnalyticLaw(), _fem_law()):
        study = run_response_study(law, FLOWS, MODEL, openings=(1.0,), supplies_pa=(80e3,))
        view = study.for_figures()
        assert study_c0(view) == study_c0(study)
        assert (view.law.name, view.law.description, view.law.dp_max_pa) == (law.name, law.description, law.dp_max_pa)
        assert [c.times for c in view.cases] == [c.times for c in study.cases]
        for a, b in zip(view.cases, study.cases):
            np.testing.assert_array_equal(a.transient.p2_gauge_pa, b.transient.p2_gauge_pa)
            assert a.transient._sol is None
