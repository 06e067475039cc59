"""Does the figure worker pay on a busy machine? A cached ``pneumact run`` of the default design
with and without its figure worker, while busy loops occupy 0, 1, … cores.

    python benchmarks/bench_worker_load.py [--cache DIR] [--hogs 0,1,2] [--repeat 3]

Each run is ``pneumact run -q --cache DIR --out OUT`` in a fresh process with
:func:`coupling.plots.pool.worth_a_worker` forced to True or False (the two alternated, so both
see the same load); ``--cache`` must hold the design's FEM curve (a first run fills it). Printed
per number of busy loops: the median and best wall seconds with and without the worker and the
1-minute load average at the end.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

RUN = (
    "import sys; import coupling.commands.run.pipeline as p; p.worth_a_worker = (lambda: {force}); "
    "from coupling.commands import main; sys.exit(main(['run', '-q', '--cache', sys.argv[1], '--out', sys.argv[2]]))"
)


def timed_run(cache: str, force: bool) -> float:
    out = tempfile.mkdtemp(prefix="pneumact-bench-")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", RUN.format(force=force), cache, out], check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", default="meshes")
    ap.add_argument("--hogs", default="0,1,2", help="numbers of busy loops, comma-separated")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    timed_run(args.cache, True)  # fills the cache if it is empty
    print(f"{os.cpu_count()} CPUs; cached run of the default design, with and without the figure worker")
    for n in [int(x) for x in args.hogs.split(",")]:
        hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
        try:
            time.sleep(1.0)
            walls: dict[bool, list[float]] = {True: [], False: []}
            for _ in range(args.repeat):
                for force in (True, False):
                    walls[force].append(timed_run(args.cache, force))
            print(
                f"{n} busy loop(s): with the worker {statistics.median(walls[True]):.2f} s "
                f"(best {min(walls[True]):.2f}), without {statistics.median(walls[False]):.2f} s "
                f"(best {min(walls[False]):.2f}); load average {os.getloadavg()[0]:.2f}"
            )
        finally:
            for h in hogs:
                h.kill()
                h.wait()


if __name__ == "__main__":
    main()
