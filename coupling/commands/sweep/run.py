"""Design sweeps (``pneumact sweep STUDY.toml``): Dask execution, resumable results.

A study (:mod:`coupling.commands.sweep.spec`: the study file, its points) is run here: every point not
yet recorded is evaluated (:mod:`coupling.commands.sweep.points`) on Dask or serially, its record
written as it finishes, and ``<out>/sweep.csv`` built from the records.

Execution and results
---------------------
Points with the same membrane (:meth:`Design.fem_key`) share one FEM task; the points'
system-model tasks depend on it (a Dask graph: membranes → points). Membranes of the same
dimensionless FEM problem (:func:`coupling.build.fem_cache_key`: they differ only in E or in
uniform size) share one FEM solve: the first is solved, the others wait for it and read its
curve from the cache mapped to their E and size. The FEM curve cache
(:mod:`coupling.files.cache`, ``cache_dir``) makes a membrane solved in an earlier study free.
Every finished point is written at once to ``<out>/points/<key>.json`` (atomically), where
``key`` is a hash of the point's whole design; ``sweep.csv`` is rebuilt from those records
(atomically, at most once a second and at the end). Re-running a study skips the points whose
record exists (``retry_failed`` recomputes failed ones), so a killed study resumes where it
stopped and an edited study computes only its new points. A point that fails (bad value,
solver failure, membrane FEM failure, lost worker) gets a ``failed`` row with the message;
the others go on.

The local cluster (default) has one single-threaded worker process per core; an existing
cluster is used unchanged by its address. Workers must import ``pneumact``, and the cache
folder must be visible to them (a shared path on a multi-machine cluster); the records are
written by the process that runs the study.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
import uuid
from collections import deque
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

from coupling.build import fem_cache_key
from coupling.commands.sweep.points import (
    OUTPUT_COLUMNS,
    FemProgress,
    MembraneResult,
    PointResult,
    WorkerEvents,
    compute_membrane,
    compute_membrane_after,
    evaluate_point,
    fem_progress_text,
)
from coupling.commands.sweep.sampling import RECORD_FORMAT, StudyPoint, generate_points
from coupling.commands.sweep.spec import StudySpec
from coupling.design import Design
from coupling.files.tables import write_csv
from coupling.options import RunOptions
from coupling.plots.sweep import plot_sweep
from coupling.stages.versions import versions
from pneumact_common.atomic import atomic_write_json, remove_stale_temporaries

log = logging.getLogger(__name__)

__all__ = [
    "StudyResult",
    "dask_client",
    "quiet_dask_logs",
    "solve_membranes",
    "run_sweep",
    "read_point_records",
    "write_sweep_csv",
]

# ---------------------------------------------------------------------------------------------
# records and sweep.csv


def _record_path(out_dir: Path, key: str) -> Path:
    return Path(out_dir) / "points" / f"{key}.json"


def read_point_records(out_dir: str | Path, keys: Sequence[str] | None = None) -> dict[str, dict]:
    """The point records in ``<out_dir>/points/`` (all, or those of ``keys``). A record that
    cannot be read, or has another format, is skipped with a warning (its point is computed
    again)."""
    folder = Path(out_dir) / "points"
    paths = (
        [_record_path(out_dir, k) for k in keys]
        if keys is not None
        else sorted(folder.glob("*.json"))
        if folder.is_dir()
        else []
    )
    records = {}
    for p in paths:
        if not p.is_file():
            continue
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
            if rec.get("format") != RECORD_FORMAT or rec.get("key") != p.stem:
                raise ValueError(f"format {rec.get('format')}, key {rec.get('key')}")
            PointResult.from_record(rec)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("ignoring unreadable point record %s (%s); the point is computed again", p, exc)
            continue
        records[p.stem] = rec
    return records


def write_sweep_csv(
    path: str | Path, spec: StudySpec, points: Sequence[StudyPoint], records: Mapping[str, Mapping]
) -> Path:
    """``sweep.csv``: one row per point of the study (pending points have an empty status)."""
    cols: dict[str, tuple[str, list]] = {
        "point": ("-", [p.index for p in points]),
        "key": ("", [p.key for p in points]),
    }
    for axis in spec.axes:
        vals = []
        for p in points:
            v = p.inputs[axis.key]
            vals.append(("true" if v else "false") if isinstance(v, bool) else v)
        cols[axis.label] = ("", vals)  # display values as in the study file; the unit is in the label
    recs = [records.get(p.key) for p in points]
    for fld, name, unit in OUTPUT_COLUMNS:
        cols[name] = (unit, [None if r is None else r["outputs"].get(fld) for r in recs])
    cols["membrane_law"] = ("", [None if p.design is None else p.design.system.membrane_law for p in points])
    cols["fem_stop_reason"] = ("", [None if r is None else r["info"].get("fem_stop_reason") for r in recs])
    cols["fem_cached"] = (
        "",
        [
            None if r is None or "fem_cached" not in r["info"] else str(bool(r["info"]["fem_cached"])).lower()
            for r in recs
        ],
    )
    cols["seconds"] = ("s", [None if r is None else r["info"].get("seconds") for r in recs])
    cols["status"] = ("", ["pending" if r is None else r["status"] for r in recs])
    cols["error"] = ("", [None if r is None else r.get("error", "") for r in recs])
    cols["notes"] = (
        "",
        [None if r is None else "; ".join(f"{k}: {v}" for k, v in r.get("notes", {}).items()) for r in recs],
    )
    done = sum(r is not None for r in recs)
    return write_csv(
        path,
        cols,
        comment=f"pneumact sweep `{spec.name}` ({spec.sampling}, {len(points)} points, "
        f"{done} finished); point records in points/<key>.json; the "
        "dP_*, leak_area, t_close and t_open columns: designs with a liquid "
        "side only (dP = P2 - Pl)",
    )


# ---------------------------------------------------------------------------------------------
# execution


@dataclass
class StudyResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir, points
        The output folder and the study's points.
    records
        ``{key: record}`` of every finished point (this run's and earlier runs').
    computed
        Keys computed in this run (including failed ones), in completion order.
    skipped
        Keys of points that already had a record.
    n_ok, n_failed
        Rows by status.
    membranes
        ``{fem_key: seconds}`` of the membrane tasks run (FEM or cache read).
    paths, seconds, run_id
        Files written, wall time, the id written into this run's records.
    """

    out_dir: Path
    points: list[StudyPoint]
    records: dict[str, dict]
    computed: list[str]
    skipped: list[str]
    membranes: dict[str, float]
    paths: dict[str, Path]
    seconds: float
    run_id: str

    @property
    def n_ok(self) -> int:
        return sum(self.records.get(p.key, {}).get("status") == "ok" for p in self.points)

    @property
    def n_failed(self) -> int:
        return sum(self.records.get(p.key, {}).get("status") == "failed" for p in self.points)


@contextmanager
def dask_client(scheduler_address: str | None = None, *, n_workers: int | None = None):
    """A ``distributed.Client``: of the cluster at ``scheduler_address`` (used as it is), or of
    a new local cluster of ``n_workers`` single-threaded worker processes (default one per
    core), closed on exit."""
    from distributed import Client, LocalCluster

    if scheduler_address:
        try:
            client = Client(scheduler_address)
        except OSError as exc:  # refused, timed out, unknown host
            raise OSError(f"cannot reach the Dask scheduler at {scheduler_address!r}: {exc}") from None
        with client:
            yield client
        return
    n = n_workers or os.cpu_count() or 1
    if n < 1:
        raise ValueError(f"`n_workers` = {n_workers} is outside the allowed range ≥ 1")
    # one thread per worker: the FEM (gmsh, PARDISO) is process-global / multithreaded itself;
    # no dashboard (it needs bokeh), and the scheduler's HTTP server, which starts regardless, on
    # a free port: on its default 8787 a second study on the machine warned that the port was taken
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            scheduler_kwargs={"dashboard": False},
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def quiet_dask_logs() -> None:
    """Keep the terminal to the progress bar: the in-process Dask scheduler and nannies log every
    worker at INFO. Importing ``distributed`` sets its loggers from Dask's configuration
    (``distributed: info``), so the level is set after that import, not before (where the import
    would undo it)."""
    import distributed  # noqa: F401 (its import configures the loggers set below)

    logging.getLogger("distributed").setLevel(logging.WARNING)


def solve_membranes(
    designs: Mapping[str, Design],
    *,
    cache_dir: Path | None,
    refresh_cache: bool = False,
    client=None,
    scheduler_address: str | None = None,
    n_workers: int | None = None,
    serial: bool = False,
    progress=None,
    solve: Callable[..., MembraneResult] = compute_membrane,
    poll_s: float = 0.5,
) -> dict[str, MembraneResult]:
    """The FEM curves of independent membranes, ``{label: design}`` (each its own FEM problem),
    solved into ``cache_dir`` by ``solve`` (:func:`~coupling.commands.sweep.points.compute_membrane`)
    on the sweep's engine: serially in this process, on ``client``, on the cluster at
    ``scheduler_address`` or on a new local cluster of ``n_workers`` (:func:`dask_client`).
    ``progress``: ``update(n=1, **postfix)``, called once per finished membrane and with the
    FEM's state as its note. Returns ``{label: MembraneResult}`` (a failure is a result with its
    ``error``, never raised)."""
    update = progress if progress is not None else (lambda n=1, **postfix: None)
    states: dict[str, dict] = {}
    results: dict[str, MembraneResult] = {}

    def on_fem(msg: dict) -> None:
        states[str(msg.get("membrane"))] = msg
        text = fem_progress_text(states)
        update(0, **({"FEM": text} if text else {}))

    def finished(label: str, res: MembraneResult) -> None:
        results[label] = res
        states.pop(label, None)
        update(1)

    if serial or not designs:
        for label, design in designs.items():
            finished(
                label,
                solve(design, cache_dir=cache_dir, refresh_cache=refresh_cache, progress=FemProgress(label, on_fem)),
            )
        return results
    ctx = nullcontext(client) if client is not None else dask_client(scheduler_address, n_workers=n_workers)
    with ctx as c:
        from distributed import as_completed

        run_id = uuid.uuid4().hex[:12]
        topic = f"pneumact-fem-{run_id}"
        events: deque[dict] = deque()
        c.subscribe_topic(topic, lambda event: events.append(event[1]))
        futures = {}
        try:
            for i, (label, design) in enumerate(designs.items()):
                fut = c.submit(
                    solve,
                    design,
                    cache_dir=cache_dir,
                    refresh_cache=refresh_cache,
                    progress=FemProgress(label, WorkerEvents(topic)),
                    key=f"pneumact-membrane-{i}-{run_id}",
                )
                futures[fut] = label
            done = as_completed(list(futures))
            while not done.is_empty():
                batch = done.next_batch(block=False)
                while events:
                    on_fem(events.popleft())
                if not batch:
                    time.sleep(poll_s)
                    continue
                for fut in batch:
                    label = futures.pop(fut)
                    if fut.status == "finished":
                        res = fut.result()
                    else:  # lost worker, cancelled, serialisation ...: the membrane's error
                        exc = fut.exception()
                        res = MembraneResult(label, None, error=f"{type(exc).__name__}: {exc}")
                    finished(label, res)
                    fut.release()
        finally:
            c.unsubscribe_topic(topic)
            if futures:
                c.cancel(list(futures))
    return results


def _group_by_membrane(points: Sequence[StudyPoint]) -> tuple[dict[str, dict[str, list[StudyPoint]]], list[StudyPoint]]:
    """FEM points grouped by their dimensionless FEM problem (:func:`coupling.build.fem_cache_key`),
    then by membrane (:meth:`Design.fem_key`); the other points (no FEM) apart."""
    groups: dict[str, dict[str, list[StudyPoint]]] = {}
    lone = []
    for p in points:
        if p.design.system.membrane_law == "fem":
            groups.setdefault(fem_cache_key(p.design), {}).setdefault(p.design.fem_key(), []).append(p)
        else:
            lone.append(p)
    return groups, lone


def _run_serial(groups, lone, *, cache_dir, refresh_cache, on_done, on_membrane, on_fem):
    for members in groups.values():
        for i, (fem_key, pts) in enumerate(members.items()):
            # the first membrane of a dimensionless problem is solved (or read); the others are
            # the same curve mapped to their E and size by the cache: never refreshed again
            mem = compute_membrane(
                pts[0].design,
                cache_dir=cache_dir,
                refresh_cache=refresh_cache and i == 0,
                progress=FemProgress(fem_key, on_fem),
            )
            on_membrane(mem)
            for p in pts:
                on_done(p, evaluate_point(p.design, mem, point_key=p.key))
    for p in lone:
        on_done(p, evaluate_point(p.design, None, point_key=p.key))


def _run_dask(
    client, groups, lone, *, cache_dir, refresh_cache, on_done, on_membrane, on_fem, run_id, poll_s: float = 0.5
):
    from distributed import as_completed

    futures = {}
    mem_futures = {}
    # the FEM's progress on the workers arrives as events of this topic (FemProgress, WorkerEvents);
    # the handler runs on the client's event loop, so it only stores them: the loop below shows them
    topic = f"pneumact-fem-{run_id}"
    fem_events: deque[dict] = deque()
    client.subscribe_topic(topic, lambda event: fem_events.append(event[1]))
    try:
        for members in groups.values():
            first = None
            for fem_key, pts in members.items():
                # the membrane first (priority), then its points depend on it through the graph;
                # the other membranes of the same dimensionless problem wait for the first one
                # and read its cached curve mapped to their E and size (one FEM solve per problem)
                if first is None or cache_dir is None:
                    mf = client.submit(
                        compute_membrane,
                        pts[0].design,
                        cache_dir=cache_dir,
                        refresh_cache=refresh_cache,
                        progress=FemProgress(fem_key, WorkerEvents(topic)),
                        key=f"pneumact-membrane-{fem_key}-{run_id}",
                        priority=10,
                    )
                    first = mf
                else:
                    mf = client.submit(
                        compute_membrane_after,
                        first,
                        pts[0].design,
                        cache_dir=cache_dir,
                        key=f"pneumact-membrane-{fem_key}-{run_id}",
                        priority=10,
                    )
                mem_futures[mf] = fem_key
                for p in pts:
                    futures[
                        client.submit(
                            evaluate_point, p.design, mf, point_key=p.key, key=f"pneumact-point-{p.key}-{run_id}"
                        )
                    ] = p
        for p in lone:
            futures[
                client.submit(evaluate_point, p.design, None, point_key=p.key, key=f"pneumact-point-{p.key}-{run_id}")
            ] = p
        done = as_completed(list(futures) + list(mem_futures))
        while not done.is_empty():
            batch = done.next_batch(block=False)
            while fem_events:
                on_fem(fem_events.popleft())
            if not batch:
                time.sleep(poll_s)
                continue
            for fut in batch:
                if fut in mem_futures:
                    if fut.status == "finished":
                        on_membrane(fut.result())
                    fut.release()
                    continue
                p = futures.pop(fut)
                if fut.status == "finished":
                    res = fut.result()
                else:  # lost worker, cancelled, serialisation ...: record and go on
                    exc = fut.exception()
                    res = PointResult.failed(p.key, f"{type(exc).__name__}: {exc}")
                on_done(p, res)
                fut.release()
    finally:
        client.unsubscribe_topic(topic)
        left = list(futures) + [f for f in mem_futures if f.status == "pending"]
        if left:
            client.cancel(left)


def run_sweep(
    spec: StudySpec,
    out_dir: str | Path,
    options: RunOptions = RunOptions(),
    *,
    client=None,
    scheduler_address: str | None = None,
    n_workers: int | None = None,
    serial: bool = False,
    retry_failed: bool = False,
    csv_interval_s: float = 1.0,
) -> StudyResult:
    """Run a study: every point not yet recorded, on Dask (or serially), written as it finishes.

    Parameters
    ----------
    spec
        The study (:func:`coupling.commands.sweep.spec.load_study`).
    out_dir
        Output folder: ``sweep.csv``, ``study.json``, ``points/<key>.json``, figures.
    client
        An existing ``distributed.Client`` to use (not closed). Else ``scheduler_address``
        (an existing cluster, used unchanged) or a new local cluster of ``n_workers``
        single-threaded processes (default one per core).
    options
        The :class:`~coupling.options.RunOptions`: the FEM curve and mesh cache (its absolute
        path is passed to the workers; ``None`` = no cache), ``refresh`` (recompute the FEM
        curves of this run's membranes), ``progress`` (``progress(total, "sweep points")``
        yields ``update(n=1, ok=.., failed=..)``, called once per finished point) and
        ``figures`` (the figures are drawn if it and the study's ``outputs.figures`` are true).
    serial
        Run in this process without Dask.
    retry_failed
        Recompute points whose record says ``failed`` (default: a failed point is finished).
    csv_interval_s
        ``sweep.csv`` is rebuilt at most this often while the study runs (and at the end); the
        per-point records are written at once regardless.

    Returns
    -------
    StudyResult
    """
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    (out_dir / "points").mkdir(parents=True, exist_ok=True)
    for folder in (out_dir, out_dir / "points", options.cache_dir):  # what a killed study left behind
        if folder is not None:
            remove_stale_temporaries(folder)
    cache_dir = Path(options.cache_dir).resolve() if options.cache_dir is not None else None
    refresh_cache = options.refresh
    run_id = uuid.uuid4().hex[:12]
    points = generate_points(spec)
    atomic_write_json(
        out_dir / "study.json",
        {
            "study": spec.to_dict(),
            "versions": versions(),
            "run_id": run_id,
            "points": [{"index": p.index, "key": p.key, "inputs": dict(p.inputs), "error": p.error} for p in points],
        },
    )
    keys = list(dict.fromkeys(p.key for p in points))
    records = read_point_records(out_dir, keys)
    done = {k for k, r in records.items() if r["status"] == "ok" or not retry_failed}
    skipped = [k for k in keys if k in done]
    todo: dict[str, StudyPoint] = {}
    for p in points:
        if p.key not in done and p.key not in todo:
            todo[p.key] = p
    computed: list[str] = []
    membranes: dict[str, float] = {}
    paths = {"csv": out_dir / "sweep.csv", "study": out_dir / "study.json"}
    last_csv = [0.0]
    counts = {"ok": 0, "failed": 0}
    fem_states: dict[str, dict] = {}  # the latest FEM progress of each membrane being solved

    def flush_csv(force: bool = False) -> None:
        now = time.perf_counter()
        if force or now - last_csv[0] >= csv_interval_s:
            write_sweep_csv(paths["csv"], spec, points, records)
            last_csv[0] = time.perf_counter()

    log.info("study %s: %d points, %d finished earlier, %d to compute", spec.name, len(points), len(skipped), len(todo))
    with options.progress(len(todo), "sweep points") as update:

        def on_done(p: StudyPoint, res: PointResult) -> None:
            if not res.key:
                res = dataclasses.replace(res, key=p.key)
            rec = res.to_record(inputs=p.inputs, run_id=run_id)
            atomic_write_json(_record_path(out_dir, p.key), rec)
            records[p.key] = rec
            computed.append(p.key)
            counts[res.status] = counts.get(res.status, 0) + 1
            if res.status == "failed":
                log.info("point %d (%s) failed: %s", p.index, p.key, res.error)
            update(1, **bar_note())
            flush_csv()

        def on_membrane(mem: MembraneResult) -> None:
            membranes[mem.fem_key] = mem.seconds
            fem_states.pop(mem.fem_key, None)

        def on_fem(msg: dict) -> None:
            fem_states[str(msg.get("membrane"))] = msg
            update(0, **bar_note())

        def bar_note() -> dict:
            note = {"ok": counts["ok"], "failed": counts["failed"]}
            text = fem_progress_text(fem_states)
            return {**note, "FEM": text} if text else note

        try:
            invalid = [p for p in todo.values() if p.design is None]
            for p in invalid:
                on_done(p, PointResult.failed(p.key, p.error))
            valid = [p for p in todo.values() if p.design is not None]
            groups, lone = _group_by_membrane(valid)
            engine = dict(
                cache_dir=cache_dir,
                refresh_cache=refresh_cache,
                on_done=on_done,
                on_membrane=on_membrane,
                on_fem=on_fem,
            )
            if valid and serial:
                _run_serial(groups, lone, **engine)
            elif valid:
                ctx = nullcontext(client) if client is not None else dask_client(scheduler_address, n_workers=n_workers)
                with ctx as c:
                    _run_dask(c, groups, lone, **engine, run_id=run_id)
        finally:
            flush_csv(force=True)
    if spec.figures and options.figures:
        paths.update(plot_sweep(spec, points, records, out_dir))
    return StudyResult(
        out_dir, points, records, computed, skipped, membranes, paths, time.perf_counter() - t_start, run_id
    )
