"""Figures drawn in a worker process while the run goes on computing.

A cached ``pneumact run`` spends about half its CPU time drawing its PNG figures (matplotlib
lays out and rasterises every text and line in Python). Nothing computed waits for a figure, so
:class:`FigurePool` hands each stage's figure function, with the data it plots, to one worker
process (``spawn``: a fresh interpreter, no state shared with the caller; it imports matplotlib
while the caller is still reading the cache) and the caller continues with the next stage; on
a machine with two cores the figures then cost little wall time. :meth:`FigurePool.wait`
waits for them at the end of the run and returns their paths, or raises the first figure's
error.

The worker writes every file atomically like the caller (:mod:`coupling.files._atomic`); if
the run is interrupted, :meth:`FigurePool.close` with ``kill=True`` ends the worker and waits
for it, so that its unfinished temporaries belong to a dead process and the run's cleanup
removes them.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Callable

import coupling.plots.membrane  # noqa: F401 (imported by the worker before its first figure)
import coupling.plots.picture  # noqa: F401
import coupling.plots.response  # noqa: F401
import coupling.plots.valve  # noqa: F401
from coupling.plots._figure import pyplot
from fem.cores import usable_cores
from fem.owner import die_with_parent

__all__ = ["FigurePool", "named_figure", "worth_a_worker"]


def worth_a_worker() -> bool:
    """Whether a figure worker can run beside this process: two or more usable cores, and a
    1-minute load average below n − 0.5, i.e. about a core free (a run that just ended still
    counts in it for a minute). On a busy machine the worker does not pay: with the load
    average at 2.8 on 2 cores, a cached run of the default design took 8.7-10.7 s wall
    (8.8 s CPU in all) with it and 8.4-8.6 s wall (7.4 s CPU) without, back to back
    (the worker's start-up, 0.7 s CPU, and the contention for the cores)."""
    n = usable_cores()
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - no load average on this platform
        load = 0.0
    return n >= 2 and load < n - 0.5


def named_figure(name: str, fn: Callable[..., Path], *args, **kwargs) -> dict[str, Path]:
    """``{name: fn(*args, **kwargs)}``: a job of one figure function that returns its path."""
    return {name: fn(*args, **kwargs)}


def _exit_with_parent(parent: int, period_s: float = 0.2) -> None:
    """End this process when ``parent`` is gone (the worker's queue never reports it: the
    worker holds both ends of its pipe). A run killed with SIGKILL left its idle worker behind
    for good; now the worker follows within ``period_s`` (a figure it was writing is left as a
    temporary of a dead process, which the next run removes)."""
    while os.getppid() == parent:
        time.sleep(period_s)
    os._exit(1)


def _warm_up(parent: int) -> None:
    """The worker's initializer: a watch on the run's process ``parent`` (its pid, given by
    the parent: it may have died before the worker got here), then matplotlib (the figure
    modules came with this module), before the first job arrives; warnings (a bad cached
    picture) printed as the command line prints them."""
    die_with_parent(parent)  # a SIGKILLed run takes its worker with it (seen once in CI:
    # [valve-map-SIGKILL] found the worker's temporary after the rerun, the watch thread alone
    # having left a figure half-written while the drawing held the GIL)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True, name="parent watch").start()
    logging.basicConfig(level=logging.WARNING, format="pneumact: %(levelname)s: %(message)s")
    pyplot()


class FigurePool:
    """One worker process drawing figure functions ``fn(*args, **kwargs) -> {name: path}``.

    Use as a context manager (the worker is ended on leaving it) or call :meth:`close`.
    """

    def __init__(self) -> None:
        # the worker imports pneumact from where this process did, whatever its sys.path says
        # first (under pytest a tests/coupling folder would shadow the package)
        root = str(Path(__file__).resolve().parents[2])
        bootstrap = (f"import sys; sys.path.insert(0, {root!r}); from coupling.plots.pool import _warm_up; "
                     f"_warm_up({os.getpid()})")
        self._executor = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=exec, initargs=(bootstrap, {}))
        self._jobs: list = []
        self.paths: dict[str, Path] = {}
        self._closed = False
        self._executor.submit(int)  # start the worker (and its imports) now, not at the first figure

    def submit(self, fn: Callable[..., dict], *args, **kwargs) -> None:
        """Draw ``fn(*args, **kwargs)`` in the worker (``fn`` and its arguments are pickled);
        if the worker has died (a crash, a script without the ``__main__`` guard that
        ``spawn`` needs), the figure is drawn here and now instead."""
        try:
            future = self._executor.submit(fn, *args, **kwargs)
        except (BrokenProcessPool, RuntimeError):  # RuntimeError: submit after shutdown
            future = Future()
            future.set_result(fn(*args, **kwargs))
        self._jobs.append((future, (fn, args, kwargs)))

    def wait(self) -> dict[str, Path]:
        """Wait for every figure submitted so far; the paths of all figures drawn, merged in
        submission order. Jobs the worker has not started yet are drawn here, from the last one
        back, while the worker goes on with the first ones (so both cores finish together).
        The first error of a figure function is raised here (after the others have finished)."""
        error = None
        jobs, self._jobs = self._jobs, []
        results: list = [None] * len(jobs)
        broken = getattr(self._executor, "_broken", False)  # then its futures all fail: drawn below
        for i in reversed(range(len(jobs))):
            future, (fn, args, kwargs) = jobs[i]
            if not broken and future.cancel():  # not started by the worker: draw it in this process
                try:
                    results[i] = fn(*args, **kwargs)
                except Exception as exc:  # noqa: BLE001 - re-raised below, after the rest have finished
                    error = exc
        for i, (future, (fn, args, kwargs)) in enumerate(jobs):
            if results[i] is None and not future.cancelled():
                try:
                    try:
                        results[i] = future.result()
                    except BrokenProcessPool:  # the worker died: this figure is drawn here
                        results[i] = fn(*args, **kwargs)
                except Exception as exc:  # noqa: BLE001
                    error = error or exc
        for r in results:
            if r is not None:
                self.paths.update(r)
        if error is not None:
            raise error
        return dict(self.paths)

    def close(self, *, kill: bool = False) -> None:
        """End the worker: after its jobs (``kill=False``) or at once (``kill=True``: an
        interrupted run; the worker is killed and awaited). A worker with no job left is killed
        at once too: it has written and closed every file, and ending it normally made the run
        wait about 0.1 s for its interpreter to tear down matplotlib, numpy and the rest (measured
        with an idle worker: close 0.095 s, against a few ms killed). Closing twice does nothing."""
        if self._closed:
            return
        self._closed = True
        if kill or all(future.done() for future, _ in self._jobs):
            # ProcessPoolExecutor has no public way to stop a running job (Python < 3.14)
            processes = list(getattr(self._executor, "_processes", {}).values())
            self._executor.shutdown(wait=False, cancel_futures=True)
            for p in processes:
                p.kill()  # SIGKILL: SIGTERM may be blocked or ignored in a worker that inherited that
            for p in processes:
                p.join(timeout=10)
            self._executor.shutdown(wait=True)  # its threads and queues (the pool is broken now)
        else:
            self._executor.shutdown(wait=True)

    def __enter__(self) -> "FigurePool":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(kill=exc_type is not None)
