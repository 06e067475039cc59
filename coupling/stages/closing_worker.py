"""The closing pressures of a contact sweep, located in a worker process while the sweep goes on.

Once every pressure it locates is bracketed by two load steps (for a rounded channel the step
from which :func:`coupling.stages.closing.solve_with_contact` grows the steps), the rest of the
sweep only presses the
closed membrane on (on the push-up example 8 of its 12 steps, about two thirds of the sweep), and
the location of the touch, crown, seal and hydraulic pressures needs nothing from it: each trial
starts from the states of the two steps that bracket its pressure. So on a machine with a core
to spare, :class:`LocationWorker` hands those states to one spawned process, which builds the
same :class:`fem.contact.ContactSystem` and locates the pressures beside the sweep; the wall time
of the membrane stage is then about that of the sweep alone.

:func:`coupling.stages.closing.locate_steps` is the one location both paths run:
:func:`fem.contact_location.touch_pressure` and :func:`coupling.stages.closing.locate_closing` on a
:class:`LocationJob`, with a linear solver of its own (of the sweep's kind and precision, not the
sweep's, which holds a factor of a later state). In this process or in the worker it makes the
same trials from the same states, and PARDISO's reproducibility mode makes the factor the same on
one thread or two (:mod:`fem.linsolve`), so the closing pressures do not depend on where they were located
(``tests/coupling/stages/test_closing_worker.py``). Anything that goes wrong in the worker (it
cannot start, dies, or a trial raises) is logged and the job is run again here, where an error
is raised as the serial path raises it.

The worker runs PARDISO and the element loop on one thread (``MKL_NUM_THREADS=1``, as
:func:`fem.linsolve.pardiso_threads` reads it), ends with its parent
(:func:`pneumact_common.owner.die_with_parent`), and is started only where it pays
(:func:`worth_a_location_worker`: two or more cores and a large enough system);
``docs/valve-closing.md`` has the measurements.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import os
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np

from fem.cores import usable_cores
from pneumact_common.owner import die_with_parent

logger = logging.getLogger(__name__)

__all__ = [
    "MIN_WORKER_FREE_DOFS",
    "LocationJob",
    "LocationWorker",
    "SystemInputs",
    "sweep_assembly_threads",
    "worth_a_location_worker",
]

#: Free DOFs from which a location worker pays for its start (a fresh interpreter that imports
#: scikit-fem and builds the contact system, 3–5 s on the 2-core machine): the push-up example's
#: level 0 (15 604 free DOFs) locates its pressures in about 10 s, the coarse test meshes
#: (about 3 000) in 1–2 s.
MIN_WORKER_FREE_DOFS = 10_000


def sweep_assembly_threads(worker: "LocationWorker | None", default: int) -> int:
    """Threads of the sweep's element loop (:attr:`fem.forms.MembraneSystem.assembly_threads`)
    beside a location worker: one while the worker locates, else ``default`` (the system's own
    count before the sweep set it; the loop's result does not depend on the count,
    :mod:`fem.compiled_kernel`). PARDISO keeps the one thread it started with: its count is
    fixed while a handle holds a factor (:mod:`fem.linsolve`)."""
    return 1 if worker is not None and worker.running else max(1, int(default))


def worth_a_location_worker(n_free: int) -> bool:
    """Whether a location worker may run beside this process: a system of at least
    :data:`MIN_WORKER_FREE_DOFS` free DOFs, two or more usable cores, and a process that may have
    children (a daemonic one, e.g. a multiprocessing pool's worker, may not).

    The load of the machine is not asked: the worker adds no work, it moves the location beside
    the sweep, so on cores busy with other jobs the two share them about as the serial stage
    would (a 1-minute load average, as the figure pool uses, still counts a run that has just
    ended, and refused the worker to every run that followed another)."""
    if n_free < MIN_WORKER_FREE_DOFS or usable_cores() < 2:
        return False
    return not multiprocessing.current_process().daemon


@dataclasses.dataclass(frozen=True)
class SystemInputs:
    """What builds the sweep's :class:`fem.contact.ContactSystem` again in the worker: the mesh,
    the material, the counter-surface, the liquid pressure (Pa) and the
    :class:`fem.contact.ContactSettings` (``None``: the defaults)."""

    mesh: object
    material: object
    surface: object
    liquid_pressure_pa: float
    settings: object = None

    def build(self):
        from fem.contact import ContactSystem  # heavy (scikit-fem)

        return ContactSystem(
            self.mesh,
            self.material,
            surface=self.surface,
            liquid_pressure_pa=self.liquid_pressure_pa,
            settings=self.settings,
        )


@dataclasses.dataclass(frozen=True, eq=False)
class LocationJob:
    """The converged steps of a contact sweep up to the one at which every closing pressure is
    bracketed (or all of them), with what the location reads of them.

    ``dp_pa`` [Pa] and ``states`` (full DOF vectors) of the steps, their
    :class:`fem.contact.ContactState` (``contact``) and multipliers; the channel (``spec``,
    ``side``, ``r_open`` [Pa·s/m³]; ``None`` for a plane: touch only), the open area [m²] and
    R_liquid [Pa·s/m³] of every step, the contact formulation and the linear solver's name and
    precision (:func:`fem.linsolve.make_solver`).
    """

    dp_pa: tuple
    states: tuple
    contact: tuple
    multipliers: tuple
    spec: object
    side: object
    r_open: float | None
    open_area_m2: tuple
    r_liquid_pa_s_per_m3: tuple
    formulation: str = "penalty"
    solver: str = "auto"
    precision: str = "single"

    @classmethod
    def first(cls, n: int, steps, channel, solving) -> "LocationJob":
        """The job of the first ``n`` steps: ``steps`` = (ΔP, states, contact states, multipliers,
        open areas, R_liquid), each a sequence over the steps (the last two empty for a plane;
        the states are copied); ``channel`` = (spec, side, r_open); ``solving`` = (formulation,
        solver name, precision)."""
        dp_pa, states, contact, multipliers, area, r_liquid = steps
        return cls(
            tuple(dp_pa[:n]),
            tuple(np.array(x, dtype=float, copy=True) for x in states[:n]),
            tuple(contact[:n]),
            tuple(multipliers[:n]),
            *channel,
            tuple(area[:n]),
            tuple(r_liquid[:n]),
            *solving,
        )

    def contact_sweep(self, linear_solver):
        """The steps as a :class:`fem.contact_sweep.ContactSweep` whose solver is ``linear_solver``."""
        from fem.contact_sweep import ContactSweep

        return ContactSweep(_Steps(self.dp_pa, self.states), self.contact, linear_solver, self.multipliers)


@dataclasses.dataclass(frozen=True, eq=False)
class _Point:
    dp_pa: float
    state: np.ndarray


class _Curve:
    def __init__(self, dp_pa) -> None:
        self.dp_pa = np.asarray(dp_pa, dtype=float)


class _Steps:
    """The part of a :class:`fem.sweep.SweepResult` the location reads: its points and ΔP."""

    def __init__(self, dp_pa, states) -> None:
        self.points = tuple(_Point(float(p), x) for p, x in zip(dp_pa, states))
        self.curve = _Curve(dp_pa)


def _locate_there(inputs: SystemInputs, locate, job: LocationJob) -> dict:
    """The worker's job: the contact system built from ``inputs``, then ``locate(system, job)``."""
    return locate(inputs.build(), job)


def _warm_up(parent: int) -> None:
    """The worker's initializer: one thread for PARDISO and the element loop, a watch on the
    parent (the worker ends with it), and the heavy imports before the job arrives."""
    os.environ["MKL_NUM_THREADS"] = "1"
    die_with_parent(parent)
    logging.basicConfig(level=logging.WARNING, format="pneumact: %(levelname)s: %(message)s")
    import fem.contact  # noqa: F401
    import fem.contact_location  # noqa: F401


class LocationWorker:
    """One spawned process that runs ``locate(system, job)`` for a :class:`LocationJob` while the
    caller goes on (``locate``: a module-level function, pickled by reference, e.g.
    :func:`coupling.stages.closing.locate_steps`); :meth:`result` waits for it, or runs the job
    here if the worker failed. :attr:`where` says which: ``"worker"`` or ``"here"``.

    Use as a context manager (the worker is ended on leaving it) or call :meth:`close`.
    """

    def __init__(self, inputs: SystemInputs, locate) -> None:
        # the worker imports pneumact from where this process did, whatever its sys.path says
        # first (under pytest a tests/coupling folder would shadow the package)
        root = str(Path(__file__).resolve().parents[2])
        bootstrap = (
            f"import sys; sys.path.insert(0, {root!r}); from coupling.stages.closing_worker import _warm_up; "
            f"_warm_up({os.getpid()})"
        )
        self.inputs = inputs
        self._locate = locate
        self.where: str | None = None
        self._executor = ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=exec, initargs=(bootstrap, {})
        )
        self._future: Future | None = None
        self._lock = threading.Lock()

    @property
    def submitted(self) -> bool:
        return self._future is not None

    @property
    def running(self) -> bool:
        """Whether the job was submitted and the worker has not answered yet."""
        return self._future is not None and not self._future.done()

    def submit(self, job: LocationJob) -> None:
        """Hand ``job`` to the worker (once; its states are pickled now)."""
        with self._lock:
            if self._future is not None:
                raise RuntimeError("LocationWorker.submit: a job was already submitted")
            self._future = self._executor.submit(_locate_there, self.inputs, self._locate, job)
            self._job = job

    def result(self, system) -> dict:
        """The worker's answer; if it failed, ``locate`` of the same job on ``system`` here."""
        if self._future is None:
            raise RuntimeError("LocationWorker.result: no job was submitted")
        try:
            out = self._future.result()
            self.where = "worker"
            return out
        except Exception as exc:  # noqa: BLE001 - the serial path decides (and raises) below
            self.where = "here"
            logger.info(
                "the location worker failed (%s: %s); locating the closing pressures here", type(exc).__name__, exc
            )
            return self._locate(system, self._job)

    def close(self) -> None:
        """End the worker (a job still running is abandoned)."""
        procs = list(getattr(self._executor, "_processes", {}).values())
        self._executor.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.kill()
        for p in procs:
            p.join(timeout=5)

    def __enter__(self) -> "LocationWorker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
