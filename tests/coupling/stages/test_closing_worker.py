"""The closing pressures located in a worker process beside the sweep
(coupling.stages.closing_worker).

- In a worker (``location_worker=True``: a spawned process, one PARDISO thread, started at the
  first step at which every closing pressure is bracketed) and in this process after the sweep
  (``False``), the located touch, crown, seal and hydraulic pressures and their brackets are the
  same bit for bit, and so is the curve: the location depends on the steps that bracket each
  pressure only, whoever runs it and on how many threads.
- A worker that fails (here: one whose job cannot be pickled) is replaced by the same location
  in this process, with the same answer.
- The sweep's element loop leaves the worker its core while it locates, and takes it back after.
- The rule of when a worker pays: not below :data:`MIN_WORKER_FREE_DOFS` free DOFs, not on one
  core, not from a daemonic process; ``True`` with the augmented formulation is refused.
"""

from __future__ import annotations

import dataclasses
import multiprocessing

import numpy as np
import pytest
from _paths import ROOT
from _valve_testmesh import coarse_valve_mesh

import coupling.stages.closing_worker as cw
from coupling.design import load_design, with_changes
from coupling.stages.closing import solve_with_contact

KEYS = (
    "touch_pa",
    "crown_pa",
    "crown_bracket_pa",
    "seal_pa",
    "seal_bracket_pa",
    "hydraulic_pa",
    "hydraulic_bracket_pa",
)


def _answered_by(monkeypatch) -> list:
    """The list that each LocationWorker appends its ``where`` to as it is closed."""
    where = []
    close = cw.LocationWorker.close

    def recorded(self):
        where.append(self.where)
        close(self)

    monkeypatch.setattr(cw.LocationWorker, "close", recorded)
    return where


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """The push-up example on a coarse mesh (twice the centre sizes, 2 layers), to 15 kPa."""
    design = load_design(ROOT / "examples" / "pushup_valve.toml")
    mm, material = coarse_valve_mesh(design, tmp_path_factory.mktemp("mesh"))
    return with_changes(design, "fem", dp_max_pa=15e3), mm, material


@pytest.fixture(scope="module")
def serial(case):
    design, mm, material = case
    return solve_with_contact(design, mm, material, location_worker=False)[0]


def test_the_worker_locates_the_same_pressures_as_this_process(case, serial, monkeypatch):
    design, mm, material = case
    where = _answered_by(monkeypatch)
    shares = []
    share = cw.sweep_assembly_threads

    def recorded(worker, default):
        n = share(worker, default)
        shares.append((worker is not None and worker.running, n))
        return n

    monkeypatch.setattr(cw, "sweep_assembly_threads", recorded)
    parallel, _ = solve_with_contact(design, mm, material, location_worker=True)
    assert where == ["worker"]  # the worker answered (no fallback to this process)
    # the element loop ran on one thread beside the running worker, on the default count otherwise
    assert shares and all(n == 1 for running, n in shares if running)
    assert any(running for running, _ in shares)
    assert serial.provenance["closed_from_pa"] < design.fem.dp_max_pa  # the worker started before the end
    for key in KEYS:
        assert serial.provenance[key] is not None, key
        assert parallel.provenance[key] == serial.provenance[key], key
    np.testing.assert_array_equal(parallel.delta_max_m, serial.delta_max_m)
    np.testing.assert_array_equal(
        parallel.diagnostics["R_liquid_pa_s_per_m3"], serial.diagnostics["R_liquid_pa_s_per_m3"]
    )


def test_a_channel_whose_corners_stay_open_is_located_after_the_sweep(tmp_path_factory):
    """The rectangular example: its corners stay open to 15 kPa, so its seal is never bracketed
    and no worker starts (its location needs the whole sweep); the answer is the serial one."""
    design = with_changes(load_design(ROOT / "examples" / "rect_channel_valve.toml"), "fem", dp_max_pa=15e3)
    mm, material = coarse_valve_mesh(design, tmp_path_factory.mktemp("mesh"), coarse_y=False)
    started = []
    init = cw.LocationWorker.__init__

    def counted(self, *args, **kwargs):
        started.append(True)
        init(self, *args, **kwargs)

    try:
        cw.LocationWorker.__init__ = counted
        parallel, _ = solve_with_contact(design, mm, material, location_worker=True)
    finally:
        cw.LocationWorker.__init__ = init
    serial, _ = solve_with_contact(design, mm, material, location_worker=False)
    assert not started
    assert min(parallel.diagnostics["open_area_m2"]) > 0.0  # the corners stay open
    for key in KEYS:
        assert parallel.provenance.get(key) == serial.provenance.get(key), key


def test_a_failed_worker_is_replaced_by_the_location_here(case, serial, monkeypatch):
    design, mm, material = case

    class Unpicklable(cw.LocationJob):
        def __reduce__(self):
            raise TypeError("this job cannot be pickled")

    submit = cw.LocationWorker.submit

    def submit_unpicklable(self, job):
        submit(self, Unpicklable(**{f.name: getattr(job, f.name) for f in dataclasses.fields(job)}))

    monkeypatch.setattr(cw.LocationWorker, "submit", submit_unpicklable)
    where = _answered_by(monkeypatch)
    curve, _ = solve_with_contact(design, mm, material, location_worker=True)
    assert where == ["here"]
    for key in KEYS:
        assert curve.provenance[key] == serial.provenance[key], key


def test_the_sweep_leaves_one_core_to_the_running_worker():
    """The sweep's element loop: one thread while the worker locates, the system's own count
    before it starts and once it has answered."""

    class Worker:
        running = True

    assert cw.sweep_assembly_threads(Worker(), 2) == 1
    Worker.running = False
    assert cw.sweep_assembly_threads(Worker(), 2) == 2
    assert cw.sweep_assembly_threads(None, 2) == 2
    assert cw.sweep_assembly_threads(None, 1) == 1


def test_when_a_worker_pays(monkeypatch):
    monkeypatch.setattr(cw, "usable_cores", lambda: 2)
    assert cw.worth_a_location_worker(cw.MIN_WORKER_FREE_DOFS)
    assert not cw.worth_a_location_worker(cw.MIN_WORKER_FREE_DOFS - 1)
    monkeypatch.setattr(cw, "usable_cores", lambda: 1)
    assert not cw.worth_a_location_worker(10 * cw.MIN_WORKER_FREE_DOFS)
    monkeypatch.setattr(cw, "usable_cores", lambda: 2)
    monkeypatch.setattr(multiprocessing.current_process(), "daemon", True, raising=False)
    assert not cw.worth_a_location_worker(10 * cw.MIN_WORKER_FREE_DOFS)


def test_the_augmented_formulation_is_not_located_in_a_worker(case):
    design, mm, material = case
    with pytest.raises(ValueError, match="location_worker"):
        solve_with_contact(design, mm, material, formulation="augmented", location_worker=True)
