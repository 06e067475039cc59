"""Benchmark of ``pneumact sweep``: a 24-point study on a local Dask cluster against the same
points run serially, the engine's per-point overhead, and how the time scales with workers.

The study (a full grid): membrane law {FEM (level 0), analytic eq 4} × thickness {30, 40, 50,
60 µm} × valve opening {0.4, 0.7, 1.0} at 50 kPa supply: 24 points, 4 FEM membranes (each
shared by 3 points), inflation and deflation per point. Each run uses a fresh FEM cache.

Measured:

1. serial wall time (the engine with ``serial=True``: same code, one process);
2. Dask wall time on a new local cluster of ``--workers`` single-threaded processes, with and
   without the cluster start-up; the ratio serial / Dask;
3. the per-point overhead of the engine: bookkeeping (records, sweep.csv) from a serial run
   of analytic points minus the points' own compute time; the Dask round trip of one task
   (submit → result, one at a time) and the scheduler cost per task in a batch; both against
   one FEM sweep;
4. a control: the throughput of ``--workers`` plain processes (no Dask) running FEM sweeps at
   once, relative to one: the parallelism the shared machine offers at that moment;
5. the predicted wall time on W workers (W = 1 … 64) by list-scheduling the measured task
   times (membranes first, each point after its membrane), which is what Dask does with this
   graph when W ≤ the number of ready tasks.

PARDISO/MKL and OpenMP are limited to one thread in this process (as Dask's nanny does for
its workers), so that the serial baseline and a worker do the same work per core.

Run::

    python benchmarks/bench_sweep.py [--workers 2] [--level 0]

The machine may be shared: the load average is printed before and after.
"""

from __future__ import annotations

import os

# one thread per process, as in the workers (set before numpy/MKL load)
for _var in ("MKL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import heapq  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

STUDY = """
name = "bench"
[base]
preset = "physical"
[base.fem]
level = {level}
dp_max_kpa = 50
[base.operation]
target_deflection_um = 30
deflate = true
[axes]
"system.membrane_law" = ["fem", "analytic"]
"membrane.thickness_um" = [30, 40, 50, 60]
"operation.opening" = [0.4, 0.7, 1.0]
"operation.supply_kpa" = [50]
"""


def _noop(x):
    return x


def _fem_once(args) -> float:
    """Wall time of one FEM sweep of the bench membrane (fresh curve; the mesh may be cached)."""
    level, cache = args
    from coupling.commands.sweep.points import compute_membrane
    from coupling.design import design_from_mapping

    d = design_from_mapping({"fem": {"level": level, "dp_max_kpa": 50}})
    t = time.perf_counter()
    compute_membrane(d, cache_dir=cache, refresh_cache=True)
    return time.perf_counter() - t


def available_parallelism(level: int, tmp: Path, workers: int) -> float:
    """Throughput of ``workers`` plain processes (no Dask) running the same FEM sweep at once,
    relative to one: what the (shared) machine offers right now; Dask can do no better."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as ex:
        caches = [str(tmp / f"par{i}") for i in range(workers)]
        list(ex.map(_fem_once, [(level, c) for c in caches]))  # imports, meshes
        one = min(ex.submit(_fem_once, (level, caches[0])).result() for _ in range(2))
        many = list(ex.map(_fem_once, [(level, c) for c in caches]))
    return workers * one / max(many)


def list_schedule(membrane_s: dict[str, float], points: list[tuple[str | None, float]], workers: int) -> float:
    """Makespan of greedy list scheduling: membranes first (in order), each point ready when its
    membrane is done (``None`` = no membrane), each task on the earliest free worker."""
    free = [0.0] * workers
    heapq.heapify(free)
    done_at = {}
    for key, dur in membrane_s.items():
        t = heapq.heappop(free)
        done_at[key] = t + dur
        heapq.heappush(free, t + dur)
    ready = sorted(((done_at[m] if m is not None else 0.0), d) for m, d in points)
    end = max(done_at.values(), default=0.0)
    for r, d in ready:
        t = heapq.heappop(free)
        start = max(t, r)
        heapq.heappush(free, start + d)
        end = max(end, start + d)
    return end


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--level", type=int, default=0, help="FEM mesh level of the FEM points")
    args = ap.parse_args(argv)

    import tomllib

    from coupling.commands.sweep.points import evaluate_point
    from coupling.commands.sweep.run import dask_client, run_sweep
    from coupling.commands.sweep.sampling import generate_points
    from coupling.commands.sweep.spec import study_from_mapping
    from coupling.options import RunOptions

    print(
        f"machine: {platform.platform()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
        f"load average before {os.getloadavg()[0]:.2f} (shared with other jobs)"
    )
    spec = study_from_mapping(tomllib.loads(STUDY.format(level=args.level)), source="bench")
    points = generate_points(spec)
    n_mem = len({p.design.fem_key() for p in points if p.design.system.membrane_law == "fem"})
    print(
        f"study: {len(points)} points, {n_mem} FEM membranes (level {args.level}, 0-50 kPa), "
        f"{len(points) - 3 * n_mem} analytic points"
    )

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)

        def serial(tag):
            t0 = time.perf_counter()
            res = run_sweep(
                spec,
                tmp / f"serial_{tag}",
                RunOptions(cache_dir=tmp / f"cache_serial_{tag}", figures=False),
                serial=True,
            )
            assert res.n_ok == len(points), f"{res.n_failed} points failed"
            return time.perf_counter() - t0, res

        def dask(client, tag):
            t0 = time.perf_counter()
            res = run_sweep(
                spec, tmp / f"dask_{tag}", RunOptions(cache_dir=tmp / f"cache_dask_{tag}", figures=False), client=client
            )
            assert res.n_ok == len(points), f"{res.n_failed} points failed"
            return time.perf_counter() - t0, res

        def busy(res):
            return sum(res.membranes.values()) + sum(float(r["info"]["seconds"]) for r in res.records.values())

        par_x = available_parallelism(args.level, tmp, args.workers)
        print(
            f"control: {args.workers} plain processes running FEM sweeps at once give {par_x:.2f}× the "
            f"throughput of one (the parallelism the shared machine offers now; ideal {args.workers})"
        )

        # --- 1.-2. cold: this process and new worker processes import everything in their first task
        t_ser_cold, ser = serial("cold")
        t0 = time.perf_counter()
        with dask_client(n_workers=args.workers) as client:
            t_start = time.perf_counter() - t0
            t_dask_cold, par = dask(client, "cold")
            same = all(par.records[p.key]["outputs"] == ser.records[p.key]["outputs"] for p in points)
            print(
                f"cold: serial {t_ser_cold:.2f} s; dask ({args.workers} workers) {t_dask_cold:.2f} s + cluster "
                f"start {t_start:.2f} s; ratio serial/dask {t_ser_cold / t_dask_cold:.2f} "
                f"({t_ser_cold / (t_dask_cold + t_start):.2f} with start-up); rows identical: {same}"
            )
            # warm, interleaved against the drifting load of the shared machine: the steady state
            # of a long study (imports done, fresh caches so every FEM is solved)
            pairs = []
            for k in range(2):
                pairs.append((serial(f"warm{k}"), dask(client, f"warm{k}")))
            for (ts, rs), (td, rd) in pairs:
                print(
                    f"warm: serial {ts:.2f} s (task time {busy(rs):.2f} s); dask {td:.2f} s (task time on the "
                    f"workers {busy(rd):.2f} s, utilisation {busy(rd) / (args.workers * td) * 100:.0f} %); "
                    f"ratio serial/dask {ts / td:.2f}"
                )
            t_serial = min(ts for (ts, _), _ in pairs)
            ser = min(pairs, key=lambda pr: pr[0][0])[0][1]
            t_dask = min(td for _, (td, _) in pairs)
            print(f"warm best of 2: serial {t_serial:.2f} s, dask {t_dask:.2f} s, ratio {t_serial / t_dask:.2f}")
            mem_s = dict(ser.membranes)
            pts = [
                (ser.records[p.key]["info"].get("fem_key"), float(ser.records[p.key]["info"]["seconds"]))
                for p in points
            ]
            t_fem = statistics.mean(mem_s.values())
            t_pt = statistics.mean(d for _, d in pts)
            work = sum(mem_s.values()) + sum(d for _, d in pts)
            print(
                f"   serial breakdown: FEM sweeps {sum(mem_s.values()):.2f} s = {n_mem} × {t_fem:.2f} s; points "
                f"{sum(d for _, d in pts):.2f} s = {len(pts)} × {t_pt:.3f} s; engine rest {t_serial - work:.2f} s"
            )
            print(
                f"   ideal for {args.workers} workers by list scheduling of these task times: "
                f"{list_schedule(mem_s, pts, args.workers):.2f} s"
            )

            # --- 3. per-point overhead
            rtt = []
            for i in range(30):
                t = time.perf_counter()
                client.submit(_noop, i, pure=False).result()
                rtt.append(time.perf_counter() - t)
            t = time.perf_counter()
            client.gather([client.submit(_noop, i, pure=False) for i in range(300)])
            batch = (time.perf_counter() - t) / 300
        an_spec = study_from_mapping(
            tomllib.loads(
                STUDY.format(level=args.level)
                .replace('["fem", "analytic"]', '["analytic"]')
                .replace("[30, 40, 50, 60]", "{start = 30, stop = 60, num = 10}")
            ),
            source="bench-analytic",
        )
        an_points = generate_points(an_spec)
        direct = []
        for p in an_points[:10]:
            t = time.perf_counter()
            evaluate_point(p.design)
            direct.append(time.perf_counter() - t)
        t = time.perf_counter()
        an = run_sweep(an_spec, tmp / "analytic", RunOptions(cache_dir=None, figures=False), serial=True)
        t_an = time.perf_counter() - t
        own = sum(float(r["info"]["seconds"]) for r in an.records.values())
        bookkeeping = (t_an - own) / len(an_points)
        print(
            f"per point: analytic point computed directly {statistics.median(direct) * 1e3:.1f} ms; "
            f"engine bookkeeping (records, sweep.csv, points) {bookkeeping * 1e3:.2f} ms/point; Dask round "
            f"trip of one task {statistics.median(rtt) * 1e3:.2f} ms (median of 30), scheduler cost in a "
            f"batch {batch * 1e3:.2f} ms/task"
        )
        over = bookkeeping + statistics.median(rtt)
        print(
            f"   engine overhead ≈ {over * 1e3:.1f} ms per point = {over / t_fem * 100:.2f} % of one FEM sweep "
            f"({t_fem:.2f} s, level {args.level}), {over / statistics.median(direct) * 100:.0f} % of an analytic "
            "point (these are latency, hidden behind other tasks when the cluster is busy)"
        )

    # --- 4. scaling
    print(
        "predicted wall time on W workers (list scheduling of the measured task times; + start-up, "
        "+ ≈ per-task overhead):"
    )
    for w in (1, 2, 4, 8, 16, 32, 64):
        print(f"   W = {w:>2}: {list_schedule(mem_s, pts, w):7.2f} s")
    longest_chain = max(mem_s[m] + max(d for k, d in pts if k == m) for m in mem_s)
    print(
        f"   the floor is the longest membrane + its slowest point ({longest_chain:.2f} s): beyond "
        f"W ≈ {n_mem} workers this study cannot go faster (its {n_mem} FEM sweeps are its parallel width); "
        f"a study of M membranes and N points scales as T(W) ≈ (M·t_FEM + N·t_point)/W "
        f"(t_FEM = {t_fem:.2f} s, t_point = {t_pt:.3f} s here) until W ≈ M"
    )
    print(f"load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
