"""Benchmark of ``pneumact chip``: the 24-valve grid cold and cached, and chips of up to 528 valves.

The larger chips are copies of the grid side by side (:mod:`tile_chip`); the benchmark shows how
the time and memory of a chip grow with its number of valves.

Cases (every run in a fresh process, the chip read and timed by
:func:`coupling.commands.chip.job.run_chip` with its outputs and figure, as ``pneumact chip`` does):

1. ``tests/data/chips/grid_04.json`` (24 valves) cold: an empty FEM cache, so its distinct valve
   designs are meshed and solved; the time of those solves (the cold network load minus the
   cached one) and the rest. Target: the rest ≤ 10 s.
2. the same chip with its valve curves cached. Target: ≤ 5 s.
3. tiled copies of the grid, cached: 1 × 1, 2 × 2, 2 × 5 and 2 × 11 copies (24, 96, 240, 528
   valves; two columns, so that the die stays within the reader's 1 m size cap). Per size: wall
   and CPU time (read, network load, solve, the rest: outputs and figure), time per valve, the
   peak resident memory and its growth after the imports (:data:`PRELOAD`), per valve, and the
   growth exponents k of time ∝ nᵏ and memory ∝ nᵏ fitted over the sizes. Targets: ≤ 20 s at
   528 valves, k ≤ 1.

The tiled chips are written into a temporary folder. Times exclude the interpreter's start and the
imports (the worker measures from just before reading the chip).

Run::

    python benchmarks/bench_chip.py [--level 1] [--config CHIP.toml] [--no-figures]
                                    [--tilings 1x1,2x2,2x5,2x11] [--cache DIR] [--quick]

``--cache DIR`` reuses a cache that holds the grid's valve curves and skips the cold run.

``--quick`` checks the machinery in seconds: the tiling of the grid and one tiny cached run (a
2 × 1 tiling of the single-valve chip at FEM level 0, a thick free membrane without a liquid
channel, after the cold run that fills its cache); its figures are not the benchmark's.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
GRID = ROOT / "tests/data/chips/grid_04.json"
SINGLE = ROOT / "tests/data/chips/valve.json"

#: The tilings of the grid timed for the growth (columns, rows).
TILINGS = ((1, 1), (2, 2), (2, 5), (2, 11))

#: The configuration of ``--quick``: the coarsest mesh, a membrane thick enough and no liquid
#: channel (a free membrane, its FEM without contact), so that its valve curve takes seconds.
QUICK_CONFIG = {"actuator": {"level": 0}, "membrane": {"thickness_um": 300}, "liquid": {"kind": "none"}}


def _maxrss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


#: Imported before the memory baseline of a worker, so that its growth is the run's data and not
#: the libraries the job imports on first use.
PRELOAD = (
    "numpy",
    "scipy.integrate",
    "scipy.interpolate",
    "scipy.optimize",
    "scipy.sparse.linalg",
    "meshio",
    "matplotlib.pyplot",
)


def worker(chip_file: Path, config: dict, cache: Path, out: Path, figures: bool) -> dict:
    """One timed ``run_chip`` in this process: its figures as a dict."""
    from coupling.commands.chip.config import config_from_mapping
    from coupling.commands.chip.job import run_chip
    from coupling.files.parchmint import read_chip
    from coupling.options import RunOptions

    os.environ.setdefault("MPLBACKEND", "Agg")
    for name in PRELOAD:
        importlib.import_module(name)
    cfg = config_from_mapping(config, source="benchmark config")
    rss0 = _maxrss_mb()
    c0, t0 = time.process_time(), time.perf_counter()
    chip = read_chip(chip_file)
    t1 = time.perf_counter()
    run = run_chip(chip, cfg, out, options=RunOptions(cache_dir=cache), figures=figures)
    t2, c2 = time.perf_counter(), time.process_time()
    return {
        "valves": len(run.valves),
        "ports": len(run.ports),
        "designs": run.network.distinct_designs,
        "fem_keys": run.fem_keys,
        "fem_cached": run.fem_cached,
        "closes": sum(v.closes for v in run.valves),
        "states": run.stats.get("states"),
        "read_s": t1 - t0,
        "load_s": run.load_s,
        "solve_s": run.solve_s,
        "total_s": t2 - t0,
        "cpu_s": c2 - c0,
        "rss_imports_mb": rss0,
        "rss_peak_mb": _maxrss_mb(),
    }


def _run(chip_file: Path, config: dict, cache: Path, out: Path, figures: bool) -> dict:
    """:func:`worker` in a fresh Python process (its own peak memory)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(chip_file), "--cache", str(cache)]
    cmd += ["--out", str(out), "--config-json", json.dumps(config)] + ([] if figures else ["--no-figures"])
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if r.returncode != 0:
        raise SystemExit(f"worker failed on {chip_file.name}:\n{r.stderr[-3000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def growth_exponent(ns: list[float], ys: list[float]) -> float:
    """The least-squares slope k of log y against log n (y ∝ nᵏ)."""
    xs, ls = [math.log(n) for n in ns], [math.log(max(y, 1e-12)) for y in ys]
    mx, my = sum(xs) / len(xs), sum(ls) / len(ls)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ls)) / sxx if sxx > 0 else float("nan")


def _tiled(source: Path, nx: int, ny: int, folder: Path) -> Path:
    sys.path.insert(0, str(HERE))
    from tile_chip import tile_chip

    doc = json.loads(source.read_text(encoding="utf-8"))
    path = folder / f"{source.stem}_x{nx}x{ny}.json"
    path.write_text(json.dumps(tile_chip(doc, nx, ny)), encoding="utf-8")
    return path


def _check_tiling(folder: Path) -> str:
    """Tile the grid 2 × 2 and read it back: the counts and the ids (a line of text)."""
    from coupling.files.parchmint import read_chip

    base = read_chip(GRID)
    chip = read_chip(_tiled(GRID, 2, 2, folder))
    ids = [c.id for c in chip.components] + [c.id for c in chip.connections]
    ok = (
        len(chip.valves) == 4 * len(base.valves)
        and len(chip.control_ports) == 4 * len(base.control_ports)
        and len(set(ids)) == len(ids) == 4 * (len(base.components) + len(base.connections))
    )
    if not ok:
        raise SystemExit("the 2 × 2 tiling of the grid does not have 4 × its valves, ports and unique ids")
    return (
        f"tiling: grid 2 × 2 = {len(chip.valves)} valves, {len(chip.control_ports)} control ports, "
        f"{len(ids)} unique ids, {len(chip.warnings)} reader warnings"
    )


def _row(label: str, r: dict) -> str:
    n = r["valves"]
    rest = r["total_s"] - r["read_s"] - r["load_s"] - r["solve_s"]
    growth = r["rss_peak_mb"] - r["rss_imports_mb"]
    return (
        f"| {label:<18} | {n:>6} | {r['ports']:>5} | {r['states'] or 0:>6} | {r['total_s']:>8.2f} | "
        f"{r['cpu_s']:>7.2f} | {r['read_s']:>6.2f} | {r['load_s']:>6.2f} | {r['solve_s']:>7.2f} | {rest:>6.2f} | "
        f"{1e3 * r['total_s'] / n:>10.1f} | {r['rss_peak_mb']:>8.0f} | {growth:>8.0f} | {1e3 * growth / n:>10.0f} |"
    )


HEADER = (
    "| chip               | valves | ports | states | wall [s] | CPU [s] | read [s] | load [s] | solve [s] | "
    "rest [s] | per valve [ms] | peak RSS [MB] | growth [MB] | per valve [kB] |"
)


def _table(rows: list[tuple[str, dict]]) -> str:
    lines = [HEADER, "|" + "|".join("---" for _ in range(14)) + "|"]
    return "\n".join(lines + [_row(label, r) for label, r in rows])


def _config(args) -> dict:
    data: dict = {}
    if args.config:
        with open(args.config, "rb") as f:
            data = tomllib.load(f)
    if args.level is not None:
        data.setdefault("actuator", {})["level"] = args.level
    return data


def quick(figures: bool) -> None:
    with tempfile.TemporaryDirectory(prefix="bench_chip_") as tmp:
        folder = Path(tmp)
        print(_check_tiling(folder))
        chip = _tiled(SINGLE, 2, 1, folder)
        cold = _run(chip, QUICK_CONFIG, folder / "cache", folder / "cold", figures)
        cached = _run(chip, QUICK_CONFIG, folder / "cache", folder / "cached", figures)
        print(
            f"cold {cold['total_s']:.2f} s ({cold['fem_keys']} FEM solves, {cold['fem_cached']} cached), "
            f"cached {cached['total_s']:.2f} s ({cached['fem_cached']} of {cached['fem_keys']} curves cached)"
        )
        print(_table([(f"{SINGLE.stem} 2 × 1", cached)]))


def _tilings(text: str) -> list[tuple[int, int]]:
    try:
        return [(int(a), int(b)) for a, b in (t.split("x") for t in text.replace(" ", "").split(",") if t)]
    except ValueError:
        raise SystemExit(f"--tilings: {text!r} is not a list like 1x1,2x2") from None


def full(config: dict, figures: bool, tilings: list[tuple[int, int]], cache_dir: str) -> None:
    with tempfile.TemporaryDirectory(prefix="bench_chip_") as tmp:
        folder = Path(tmp)
        print(_check_tiling(folder))
        rows = []
        if cache_dir:
            cache = Path(cache_dir)
        else:
            cache = folder / "cache"
            cold = _run(GRID, config, cache, folder / "cold", figures)
            rows.append(("grid_04 cold", cold))
        cached = _run(GRID, config, cache, folder / "cached", figures)
        rows.append(("grid_04 cached", cached))
        if not cache_dir:
            fem_s = cold["load_s"] - cached["load_s"]
            print(
                f"grid_04 cold (empty cache): {cold['total_s']:.2f} s = {cold['fem_keys']} distinct valve FEM "
                f"solves {fem_s:.2f} s + the rest {cold['total_s'] - fem_s:.2f} s (target: the rest ≤ 10 s)"
            )
        print(
            f"grid_04 cached: {cached['total_s']:.2f} s, {cached['fem_cached']} of {cached['fem_keys']} curves "
            "cached (target ≤ 5 s)"
        )
        tiled = []
        for nx, ny in tilings:
            r = _run(_tiled(GRID, nx, ny, folder), config, cache, folder / f"x{nx}x{ny}", figures)
            tiled.append((f"grid_04 {nx} × {ny}", r))
        print(_table(rows + tiled))
        if len(tiled) < 2:
            return
        rows = tiled
        ns = [r["valves"] for _, r in rows]
        k_t = growth_exponent(ns, [r["total_s"] for _, r in rows])
        k_s = growth_exponent(ns, [r["solve_s"] for _, r in rows])
        k_m = growth_exponent(ns, [r["rss_peak_mb"] - r["rss_imports_mb"] for _, r in rows])
        print(
            f"growth exponents over {ns[0]}-{ns[-1]} valves: wall ∝ n^{k_t:.2f}, solve ∝ n^{k_s:.2f}, "
            f"memory growth ∝ n^{k_m:.2f} (target k ≤ 1); {ns[-1]} valves cached: "
            f"{rows[-1][1]['total_s']:.2f} s (target ≤ 20 s)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=None, help="FEM level of the valve designs (default: the config's)")
    ap.add_argument("--config", default="", help="chip configuration TOML (default: pneumact chip's defaults)")
    ap.add_argument("--no-figures", action="store_true", help="tables only (no chip_timing.png)")
    ap.add_argument("--quick", action="store_true", help="the tiling and one tiny cached run, in seconds")
    ap.add_argument(
        "--tilings",
        default=",".join(f"{a}x{b}" for a, b in TILINGS),
        help="the tilings of the grid timed cached, columns x rows (default: %(default)s; '' for none)",
    )
    ap.add_argument(
        "--cache",
        default="",
        help="an FEM cache folder that holds the grid's valve curves (skips the cold run; default: a new, empty one)",
    )
    ap.add_argument("--worker", default="", help=argparse.SUPPRESS)
    ap.add_argument("--out", default="", help=argparse.SUPPRESS)
    ap.add_argument("--config-json", default="{}", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        r = worker(
            Path(args.worker), json.loads(args.config_json), Path(args.cache), Path(args.out), not args.no_figures
        )
        print(json.dumps(r))
        return
    print(
        f"{platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    if args.quick:
        quick(not args.no_figures)
    else:
        full(_config(args), not args.no_figures, _tilings(args.tilings), args.cache)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
