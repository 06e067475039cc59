"""Figures drawn in a worker process while the run goes on computing.

A cached ``pneumact run`` spends more than half its CPU time drawing its PNG figures
(matplotlib lays out and rasterises every text and line in Python). Nothing computed waits for
a figure, so :class:`FigurePool` hands each stage's figure function, with the data it plots, to
one worker process and the caller continues with the next stage; on a machine with two cores
the figures then cost little wall time. The worker is a fork of the caller where that is safe
(Linux, no other thread: it starts with numpy and pneumact imported and imports matplotlib
while the caller reads the cache), else a spawned fresh interpreter. Jobs are handed to it one
at a time, so :meth:`FigurePool.wait`, at the end of the run, draws those it has not begun in
the caller, from the last one back, and returns the paths of all, or raises the first
figure's error.

The worker writes every file atomically like the caller (:mod:`pneumact_common.atomic`); if
the run is interrupted, :meth:`FigurePool.close` with ``kill=True`` ends the worker and waits
for it, so that its unfinished temporaries belong to a dead process and the run's cleanup
removes them.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import sys
import threading
import time
from collections import deque
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import wait as futures_wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import coupling.plots.membrane  # noqa: F401 (imported by the worker before its first figure)
import coupling.plots.picture  # noqa: F401
import coupling.plots.response  # noqa: F401
import coupling.plots.valve  # noqa: F401
from coupling.plots._figure import pyplot
from fem.cores import usable_cores
from pneumact_common.owner import die_with_parent

__all__ = ["FigurePool", "named_figure", "worth_a_worker"]


def worth_a_worker() -> bool:
    """Whether a figure worker can run beside this process: two or more usable cores, and
    either a worker that is a fork of this process (:func:`_can_fork`) or a 1-minute load
    average below n − 0.5, i.e. about a core free (a run that just ended still counts in it for
    a minute). A spawned worker does not pay on a busy machine (its start-up and the contention
    for the cores); a forked one starts with the run's imports and pays at any load
    (``python benchmarks/bench_worker_load.py``, docs/performance.md)."""
    n = usable_cores()
    if n < 2:
        return False
    if _can_fork():
        return True
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - no load average on this platform
        load = 0.0
    return load < n - 0.5


def _can_fork() -> bool:
    """Whether the worker may be a fork of this process: on Linux, with no other Python thread
    running (a lock held by another thread at the fork would stay locked in the copy; the
    BLAS threads of numpy's OpenBLAS are reset by its own fork handler). macOS and Windows, or
    a process with threads (a test runner's, a caller's), get a spawned worker."""
    return sys.platform.startswith("linux") and threading.active_count() == 1


def named_figure(name: str, fn: Callable[..., Path], *args, **kwargs) -> dict[str, Path]:
    """``{name: fn(*args, **kwargs)}``: a job of one figure function that returns its path."""
    return {name: fn(*args, **kwargs)}


def _exit_with_parent(parent: int, period_s: float = 0.2) -> None:
    """End this process when ``parent`` is gone (the worker's queue never reports it: the
    worker holds both ends of its pipe), so a run killed with SIGKILL does not leave its worker
    behind: it follows within ``period_s`` (a figure it was writing is left as a temporary of a
    dead process, which the next run removes)."""
    while os.getppid() == parent:
        time.sleep(period_s)
    os._exit(1)


def _warm_up(parent: int) -> None:
    """The worker's initializer: a watch on the run's process ``parent`` (its pid, given by
    the parent: it may have died before the worker got here), then matplotlib (the figure
    modules came with this module), before the first job arrives; warnings (a bad cached
    picture) printed as the command line prints them."""
    die_with_parent(parent)  # a SIGKILLed run takes its worker with it at once (the watch thread
    # alone can be late while the drawing holds the GIL, leaving a figure half-written)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True, name="parent watch").start()
    logging.basicConfig(level=logging.WARNING, format="pneumact: %(levelname)s: %(message)s")
    pyplot()


@dataclass(eq=False)
class _Job:
    """One figure function with its arguments; ``future`` once handed to the worker."""

    fn: Callable[..., dict]
    args: tuple
    kwargs: dict
    future: Future | None = None
    result: dict | None = None
    error: BaseException | None = None
    done_here: bool = False

    def run_here(self) -> None:
        """Draw it in this process (its error kept for :meth:`FigurePool.wait`)."""
        self.done_here = True
        try:
            self.result = self.fn(*self.args, **self.kwargs)
        except Exception as exc:  # noqa: BLE001 - raised by wait(), after the rest have finished
            self.error = exc


class FigurePool:
    """One worker process drawing figure functions ``fn(*args, **kwargs) -> {name: path}``.

    Use as a context manager (the worker is ended on leaving it) or call :meth:`close`.
    """

    def __init__(self) -> None:
        if _can_fork():
            # a copy of this process: numpy and pneumact are already imported, only matplotlib is
            # left to import (a spawned worker is a fresh interpreter that imports pneumact again)
            context, initializer, initargs = multiprocessing.get_context("fork"), _warm_up, (os.getpid(),)
        else:
            # the worker imports pneumact from where this process did, whatever its sys.path says
            # first (under pytest a tests/coupling folder would shadow the package)
            root = str(Path(__file__).resolve().parents[2])
            bootstrap = (
                f"import sys; sys.path.insert(0, {root!r}); from coupling.plots.pool import _warm_up; "
                f"_warm_up({os.getpid()})"
            )
            context, initializer, initargs = multiprocessing.get_context("spawn"), exec, (bootstrap, {})
        self.start_method = context.get_start_method()
        self._executor = ProcessPoolExecutor(
            max_workers=1, mp_context=context, initializer=initializer, initargs=initargs
        )
        self._jobs: list[_Job] = []  # every job since the last wait, in submission order
        self._waiting: deque[_Job] = deque()  # those not handed to the worker yet
        self._cv = threading.Condition()
        self._stopped = False
        self.paths: dict[str, Path] = {}
        self._closed = False
        self._executor.submit(int)  # start the worker (and its imports) now, not at the first figure
        self._feeder = threading.Thread(target=self._feed, name="figure feeder", daemon=True)
        self._feeder.start()

    def submit(self, fn: Callable[..., dict], *args, **kwargs) -> None:
        """Queue ``fn(*args, **kwargs)`` for the worker (``fn`` and its arguments are pickled
        when it is handed over). If the worker has died (a crash, a script without the
        ``__main__`` guard that ``spawn`` needs), :meth:`wait` draws the figure here instead."""
        job = _Job(fn, args, kwargs)
        with self._cv:
            self._jobs.append(job)
            self._waiting.append(job)
            self._cv.notify_all()

    def _feed(self) -> None:
        """The feeder thread: hand the worker one job at a time, the oldest first, and the next
        only when it has finished that one. ProcessPoolExecutor itself moves up to two more
        jobs into the worker's queue, where they can no longer be cancelled, and the caller, done
        computing, would sit idle while the worker drew them."""
        while True:
            with self._cv:
                while not self._waiting and not self._stopped:
                    self._cv.wait()
                if self._stopped:
                    return
                job = self._waiting.popleft()
                try:
                    job.future = self._executor.submit(job.fn, *job.args, **job.kwargs)
                except (BrokenProcessPool, RuntimeError):  # the worker died, or the pool was shut down
                    self._waiting.appendleft(job)  # left to the caller (wait), with the rest
                    self._stopped = True
                    return
            futures_wait([job.future])

    def _take_last(self) -> "_Job | None":
        with self._cv:
            return self._waiting.pop() if self._waiting else None

    def wait(self) -> dict[str, Path]:
        """Wait for every figure submitted so far; the paths of all figures drawn, merged in
        submission order. Jobs not handed to the worker yet are drawn here, from the last one
        back, while the worker goes on with the first ones (so both cores finish together).
        The first error of a figure function (in submission order) is raised here, after the
        others have finished."""
        while (job := self._take_last()) is not None:  # not handed over: draw it in this process
            job.run_here()
        with self._cv:
            jobs, self._jobs = self._jobs, []
        for job in jobs:
            if job.future is not None and not job.done_here:
                try:
                    job.result = job.future.result()
                except BrokenProcessPool:  # the worker died: this figure is drawn here
                    job.run_here()
                except Exception as exc:  # noqa: BLE001 - raised below, after the rest have finished
                    job.error = exc
        for job in jobs:
            if job.result is not None:
                self.paths.update(job.result)
        error = next((job.error for job in jobs if job.error is not None), None)
        if error is not None:
            raise error
        return dict(self.paths)

    def close(self, *, kill: bool = False) -> None:
        """End the worker: after its jobs (``kill=False``; jobs not handed over yet are queued to
        it first) or at once (``kill=True``: an interrupted run; the worker is killed and
        awaited). A worker with no job left is killed at once too: it has written and closed
        every file, and ending it normally would make the run wait for its interpreter to tear
        down matplotlib, numpy and the rest. Closing twice does nothing."""
        if self._closed:
            return
        self._closed = True
        with self._cv:
            self._stopped = True
            self._cv.notify_all()
            left = list(self._waiting)
            self._waiting.clear()
        if not kill:
            for job in left:
                try:
                    job.future = self._executor.submit(job.fn, *job.args, **job.kwargs)
                except (BrokenProcessPool, RuntimeError):
                    break
        if kill or all(job.future is None or job.future.done() for job in self._jobs):
            # ProcessPoolExecutor has no public way to stop a running job (Python < 3.14)
            processes = list(getattr(self._executor, "_processes", {}).values())
            for p in processes:
                p.kill()  # SIGKILL: SIGTERM may be blocked or ignored in a worker that inherited that
            # after the kill: told to shut down first, a forked worker (no interpreter teardown)
            # sometimes exited on its own before the kill reached it
            self._executor.shutdown(wait=False, cancel_futures=True)
            for p in processes:
                p.join(timeout=10)
            self._executor.shutdown(wait=True)  # its threads and queues (the pool is broken now)
        else:
            self._executor.shutdown(wait=True)
        self._feeder.join(timeout=10)

    def __enter__(self) -> "FigurePool":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(kill=exc_type is not None)
