"""Every example in ``examples/`` cold (empty cache) and cached, by the command its file documents.

    python benchmarks/bench_examples.py [--only NAME[,NAME…]] [--level L] [--threads N] [--keep DIR]

Each example runs twice in a fresh process, the command a user types (``pneumact run --design``,
``pneumact network``, ``pneumact sweep``, ``pneumact fit-material``), with its output in a
temporary folder: first with an empty cache (mesh, FEM and everything), then again with the
cache the first run filled. Printed per example: wall seconds cold and cached, CPU seconds (user +
system of the process and its children, ``getrusage(RUSAGE_CHILDREN)``), peak RSS of the largest
process, the 1-minute load average before each run, and the return code. ``--level`` runs the
valve designs at another mesh level (``pneumact run --level``; a quick check of the benchmark,
not its figures); ``--threads`` sets OMP/MKL threads (default: as the environment has them);
``--keep DIR`` keeps each example's cache and output under ``DIR/<name>/``. The machine is
shared: compare runs made back to back, and CPU seconds.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

#: name -> (pneumact arguments with {out} and {cache} placeholders, whether --level applies)
COMMANDS: dict[str, tuple[list[str], bool]] = {
    "doormat": (["run", "-q", "--design", "examples/doormat.toml", "--out", "{out}", "--cache", "{cache}"], True),
    "rect_channel_valve": (
        ["run", "-q", "--design", "examples/rect_channel_valve.toml", "--out", "{out}", "--cache", "{cache}"],
        True,
    ),
    "pushup_valve": (
        ["run", "-q", "--design", "examples/pushup_valve.toml", "--out", "{out}", "--cache", "{cache}"],
        True,
    ),
    "peristaltic_pump": (["network", "examples/peristaltic_pump.toml", "--out", "{out}", "--cache", "{cache}"], False),
    "eight_valve_line": (["network", "examples/eight_valve_line.toml", "--out", "{out}", "--cache", "{cache}"], False),
    "pushup_thickness_sweep": (
        ["sweep", "examples/pushup_thickness_sweep.toml", "--out", "{out}", "--cache", "{cache}"],
        False,
    ),
    "pdms_synthetic": (["fit-material", "examples/pdms_synthetic.csv", "--law", "yeoh", "--out", "{out}"], False),
}


def _children_cpu() -> tuple[float, int]:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime, r.ru_maxrss


def run_once(args: list[str], env: dict) -> dict:
    """One command in a fresh process: wall s, CPU s, peak RSS (MB; of the largest child so far,
    so a later, smaller run shows the earlier peak), load before, return code, last error line."""
    load = os.getloadavg()[0]
    cpu0, _ = _children_cpu()
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "coupling.commands", *args], cwd=ROOT, env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    cpu1, rss_kb = _children_cpu()
    err = proc.stderr.strip().splitlines()
    return {
        "wall": wall,
        "cpu": cpu1 - cpu0,
        "rss_mb": rss_kb / 1024,
        "load": load,
        "rc": proc.returncode,
        "error": err[-1] if proc.returncode and err else "",
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help=f"comma-separated, of {', '.join(COMMANDS)}")
    ap.add_argument("--level", type=int, default=None, help="mesh level of the valve designs (pneumact run --level)")
    ap.add_argument("--threads", type=int, default=None, help="OMP_NUM_THREADS and MKL_NUM_THREADS")
    ap.add_argument("--keep", default=None, help="keep each example's cache and output under this folder")
    args = ap.parse_args(argv)
    names = list(COMMANDS) if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in COMMANDS]
    if unknown or not names:
        ap.error(f"--only: {', '.join(unknown) or 'none'} not of {', '.join(COMMANDS)}")
    missing = sorted(set(COMMANDS) - {p.stem for p in EXAMPLES.glob("*.toml")} - {"pdms_synthetic"})
    if missing:
        print(f"note: no examples/{', '.join(missing)}.toml any more", file=sys.stderr)
    env = dict(os.environ)
    if args.threads is not None:
        env.update(OMP_NUM_THREADS=str(args.threads), MKL_NUM_THREADS=str(args.threads))
    base = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_examples_"))
    rows = []
    try:
        for name in names:
            template, levelled = COMMANDS[name]
            work = base / name
            shutil.rmtree(work, ignore_errors=True)
            cache, out = work / "cache", work / "out"
            cmd = [a.format(out=out, cache=cache) for a in template]
            if args.level is not None and levelled:
                cmd += ["--level", str(args.level)]
            print(f"{name}: pneumact {' '.join(template[:2])} …", flush=True)
            cold = run_once(cmd, env)
            cached = run_once(cmd, env) if cold["rc"] == 0 else None
            rows.append((name, cold, cached))
    finally:
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)
    level = "the examples' own levels" if args.level is None else f"valve designs at level {args.level}"
    print(f"\n{level}; threads {env.get('OMP_NUM_THREADS', 'default')}")
    print("| example | cold wall s | cold CPU s | cached wall s | cached CPU s | peak RSS MB | load before | rc |")
    print("|---|---|---|---|---|---|---|---|")
    for name, cold, cached in rows:
        c = cached or {"wall": float("nan"), "cpu": float("nan"), "load": float("nan")}
        rc = f"{cold['rc']}" + (f" ({cold['error']})" if cold["error"] else "")
        print(
            f"| {name} | {cold['wall']:.1f} | {cold['cpu']:.1f} | {c['wall']:.1f} | {c['cpu']:.1f} | "
            f"{cold['rss_mb']:.0f} | {cold['load']:.2f} / {c['load']:.2f} | {rc} |"
        )


if __name__ == "__main__":
    main()
