"""Start-up cost of the command line: ``import coupling.commands``, ``pneumact --help`` and
``pneumact run --help`` (target: ``--help`` ≤ 0.5 s), each in a fresh interpreter.

    python benchmarks/bench_startup.py [--repeat 5] [--top 12]

Prints, per command, the wall and CPU (user + system of the child) seconds, best and median of
``--repeat`` runs, the load average, the heavy libraries the import left in ``sys.modules``
(should be none: they are imported where they are used) and the ``--top`` largest cumulative
entries of ``python -X importtime -c "import coupling.commands"``. A figure, not a test.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

# the libraries `import coupling.commands` must not load (tests/test_layering.py checks it)
HEAVY = (
    "scipy.optimize",
    "scipy.integrate",
    "scipy.interpolate",
    "scipy.sparse",
    "scipy.linalg",
    "matplotlib",
    "gmsh",
    "skfem",
    "meshio",
    "pyvista",
    "dask",
)

COMMANDS = {
    "import coupling.commands": [sys.executable, "-c", "import coupling.commands"],
    "pneumact --help": [sys.executable, "-m", "coupling.commands", "--help"],
    "pneumact run --help": [sys.executable, "-m", "coupling.commands", "run", "--help"],
}


def timed(cmd: list[str]) -> tuple[float, float]:
    """(wall s, CPU s) of one run of ``cmd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def import_profile(top: int) -> list[tuple[float, str]]:
    """The ``top`` largest cumulative import times (s, module) of ``import coupling.commands``."""
    r = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import coupling.commands"],
        capture_output=True,
        text=True,
        check=True,
    )
    rows = []
    for line in r.stderr.splitlines():
        parts = line.split("|")
        if len(parts) == 3 and parts[1].strip().isdigit():
            rows.append((int(parts[1]) / 1e6, parts[2].rstrip()))
    return sorted(rows, reverse=True)[:top]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args()

    print(f"load average {os.getloadavg()[0]:.2f} (1 min), Python {sys.version.split()[0]}")
    print(f"{'command':<22} {'wall best':>10} {'wall med':>10} {'CPU best':>10} {'CPU med':>10}  [s]")
    for name, cmd in COMMANDS.items():
        timed(cmd)  # warm the file cache
        runs = [timed(cmd) for _ in range(args.repeat)]
        walls, cpus = [w for w, _ in runs], [c for _, c in runs]
        print(
            f"{name:<22} {min(walls):10.3f} {statistics.median(walls):10.3f} "
            f"{min(cpus):10.3f} {statistics.median(cpus):10.3f}"
        )
    code = f"import sys, coupling.commands; print([m for m in {HEAVY!r} if m in sys.modules])"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    print(f"heavy libraries loaded by `import coupling.commands`: {loaded}")
    print("largest cumulative import times (python -X importtime -c 'import coupling.commands'):")
    for seconds, module in import_profile(args.top):
        print(f"  {seconds:7.3f} s  {module}")


if __name__ == "__main__":
    main()
