"""Wall and CPU time of ``pneumact run`` cold (empty cache) and with the FEM cached, and where
the cached run's time goes (targets: cold ≤ 15 s, cached ≤ 3 s on the 2-core machine).

    python benchmarks/bench_run.py [--repeat 3] [--design FILE] [--cache DIR] [--checkout DIR]

Each run is the command a user types, ``pneumact run --out OUT --cache CACHE -q``, in a fresh
process (``python -m coupling.commands``). Printed per run: wall seconds, CPU seconds (user + system
of the process and of its figure worker, from ``getrusage(RUSAGE_CHILDREN)``) and the 1-minute
load average before it; cached runs: the median and best of ``--repeat``. The breakdown of the
cached run: imports (``import coupling.commands, coupling.commands.run.pipeline`` in a fresh process, CPU), the
stages' wall seconds from run.json (``response`` = the transients + transients.csv;
``figures`` = the wait for the figure worker at the end, when one was used), the same run with
``--no-figures`` (so the figures' share is the difference) and the process start and exit
(wall of the run − the stages). The machine is shared: compare CPU seconds, and runs made back
to back: ``--checkout DIR`` runs the pneumact source tree in DIR instead of the installed one
(e.g. ``git worktree add /tmp/before main``), ``--cache DIR`` starts from that cache (no cold
run if it holds the design's FEM curve).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed(cmd: list[str]) -> dict:
    """Run ``cmd``; wall, CPU of it and its children, load average before."""
    load = os.getloadavg()[0]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"wall": wall, "cpu": cpu, "load": load}


#: Run the command line of the source tree in argv[1], not the installed (editable) pneumact.
CHECKOUT = (
    "import sys; sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]; "
    "sys.path.insert(0, sys.argv.pop(1)); sys.argv[0] = 'pneumact'; from coupling.commands import main; "
    "sys.exit(main())"
)
ARGS: argparse.Namespace


def python(*code: str) -> list[str]:
    """``python -m coupling.commands``, or the same from ``--checkout``."""
    if ARGS.checkout is None:
        return [sys.executable, *code]
    if code[0] == "-m":
        return [sys.executable, "-c", CHECKOUT, str(ARGS.checkout), *code[2:]]
    return [
        sys.executable,
        "-c",
        f"import sys; sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in "
        f"repr(f).lower()]; sys.path.insert(0, {str(ARGS.checkout)!r}); {code[1]}",
    ]


def run_cmd(out: Path, cache: Path, design: str | None, *extra: str) -> list[str]:
    cmd = python("-m", "coupling.commands", "run", "--out", str(out), "--cache", str(cache), "-q", *extra)
    return cmd + (["--design", design] if design else [])


def stages(out: Path) -> dict:
    info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    return {k: v["seconds"] for k, v in info["stages"].items()}


def line(name: str, rows: list[dict]) -> str:
    walls, cpus = [r["wall"] for r in rows], [r["cpu"] for r in rows]
    return (
        f"{name:<26} wall {statistics.median(walls):6.2f} s (best {min(walls):5.2f})   "
        f"CPU {statistics.median(cpus):6.2f} s   load {rows[0]['load']:.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--design", default=None, help="a design file (default: the built-in default design)")
    ap.add_argument("--cache", type=Path, default=None, help="start from this cache (default: empty: a cold run)")
    ap.add_argument("--checkout", type=Path, default=None, help="run the pneumact source tree in this folder")
    global ARGS
    ARGS = args = ap.parse_args()
    print(
        f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}; load average {os.getloadavg()}; "
        f"pneumact from {args.checkout or 'the installed package'}"
    )
    with tempfile.TemporaryDirectory(prefix="bench_run.") as tmp:
        root = Path(tmp)
        cache = args.cache or root / "cache"
        cold = timed(run_cmd(root / "cold", cache, args.design))
        print(line("first run (cache given)" if args.cache else "cold (mesh + FEM + all)", [cold]))
        cold_stages = stages(root / "cold")
        print("   stages [s wall]: " + ", ".join(f"{k} {v:.2f}" for k, v in cold_stages.items()))
        cached, nofig, st = [], [], []
        for i in range(args.repeat):  # alternate, so both see the same machine
            cached.append(timed(run_cmd(root / f"c{i}", cache, args.design)))
            st.append(stages(root / f"c{i}"))
            nofig.append(timed(run_cmd(root / f"n{i}", cache, args.design, "--no-figures")))
        imports = []
        for _ in range(args.repeat):
            imports.append(timed(python("-c", "import coupling.commands, coupling.commands.run.pipeline")))
        print(line("cached", cached))
        print(line("cached, --no-figures", nofig))
        print(line("imports only", imports))
        keys = list(dict.fromkeys(k for s in st for k in s))
        med = {k: statistics.median(s.get(k, 0.0) for s in st) for k in keys}
        other = statistics.median(c["wall"] for c in cached) - sum(med.values())
        print(
            "cached run breakdown [s wall, median]: "
            + ", ".join(f"{k} {v:.2f}" for k, v in med.items())
            + f", process start/imports/exit {other:.2f}"
        )
        fig = statistics.median(c["cpu"] for c in cached) - statistics.median(c["cpu"] for c in nofig)
        print(
            f"figures: {fig:.2f} s CPU (cached − --no-figures)"
            + ("; drawn by a worker process beside the run" if "figures" in med else "; drawn in the run's process")
        )


if __name__ == "__main__":
    main()
