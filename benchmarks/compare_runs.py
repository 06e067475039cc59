"""Regression guard for refactors: compare two run folders of ``pneumact run``.

    python benchmarks/compare_runs.py OLD NEW [--tol 1e-9]

Compares every CSV present in OLD (``membrane.csv``, ``valve_map.csv``, ``response.csv``,
``transients.csv``, ``convergence.csv``, ...) cell by cell, the numbers of every table in
``summary.md`` (the headline table first) and the numeric leaves of ``run.json``, and prints the
largest relative difference per file, |a − b| / max(|a|, |b|). Text cells must be equal (their
numbers are compared as numbers). Wall-clock times (``seconds`` columns, ``*seconds*`` and
``fem_timings_s`` keys), cache hits (``cached``), library versions and the ``figures`` stage
(present when a worker drew the figures) are not results and are skipped.

Exit status 0 when every file is present in NEW, has the same shape and every difference is
≤ ``--tol``; 1 otherwise. This is a guard for behaviour-preserving changes, not a physics test.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from pathlib import Path

NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
SKIP_COLUMNS = {"seconds [s]"}
SKIP_KEYS = ("seconds", "fem_timings_s", "versions", "platform", "cached")
#: run.json stages that say how a run was carried out: `figures` (drawn by a worker process
#: while the run computed, coupling.plots.pool) is there or not depending on the cores free
EXECUTION_STAGES = {"figures"}


def rel(a: float, b: float) -> float:
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    if math.isnan(a) or math.isnan(b) or math.isinf(a) or math.isinf(b):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def numbers(text: str) -> list[float]:
    return [float(x) for x in NUMBER.findall(text)]


class Diff:
    def __init__(self):
        self.worst, self.where, self.problems, self.n = 0.0, "", [], 0

    def num(self, a: float, b: float, where: str):
        self.n += 1
        r = rel(a, b)
        if r > self.worst:
            self.worst, self.where = r, where

    def text(self, a: str, b: str, where: str):
        na, nb = numbers(a), numbers(b)
        if NUMBER.sub("#", a) != NUMBER.sub("#", b) or len(na) != len(nb):
            self.problems.append(f"{where}: {a[:80]!r} != {b[:80]!r}")
            return
        for k, (x, y) in enumerate(zip(na, nb)):
            self.num(x, y, f"{where} number {k}")


def _rows(path: Path) -> list[list[str]]:
    with path.open(encoding="utf-8", newline="") as fh:
        return [r for r in csv.reader(line for line in fh if not line.startswith("#"))]


def compare_csv(old: Path, new: Path, d: Diff) -> None:
    a, b = _rows(old), _rows(new)
    if not a or not b or a[0] != b[0]:
        d.problems.append(f"header differs: {a[0] if a else None} vs {b[0] if b else None}")
        return
    if len(a) != len(b):
        d.problems.append(f"{len(a) - 1} rows vs {len(b) - 1}")
        return
    header = a[0]
    for i, (ra, rb) in enumerate(zip(a[1:], b[1:]), start=1):
        if len(ra) != len(rb):
            d.problems.append(f"row {i}: {len(ra)} vs {len(rb)} cells")
            continue
        for col, x, y in zip(header, ra, rb):
            if col in SKIP_COLUMNS:
                continue
            where = f"row {i}, {col}"
            try:
                d.num(float(x), float(y), where)
            except ValueError:
                d.text(x, y, where)


def _tables(md: str) -> list[list[str]]:
    """Rows of every markdown table (cells joined), skipping separator rows."""
    rows = [line for line in md.splitlines() if line.startswith("|") and not re.match(r"^\|[-| ]+\|$", line)]
    return rows


def compare_summary(old: Path, new: Path, d: Diff) -> None:
    a, b = _tables(old.read_text(encoding="utf-8")), _tables(new.read_text(encoding="utf-8"))
    if len(a) != len(b):
        d.problems.append(f"{len(a)} table rows vs {len(b)}")
        return
    for i, (x, y) in enumerate(zip(a, b)):
        d.text(x, y, f"table row {i}")


def _walk(a, b, path: str, d: Diff) -> None:
    if any(k in path.rsplit(".", 1)[-1] for k in SKIP_KEYS):
        return
    if isinstance(a, dict) and isinstance(b, dict):
        if path == ".stages":  # how the run was carried out, not a result
            a, b = ({k: v for k, v in x.items() if k not in EXECUTION_STAGES} for x in (a, b))
        if set(a) != set(b):
            d.problems.append(f"{path}: keys differ: {sorted(set(a) ^ set(b))}")
        for k in set(a) & set(b):
            _walk(a[k], b[k], f"{path}.{k}", d)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            d.problems.append(f"{path}: length {len(a)} vs {len(b)}")
        for k, (x, y) in enumerate(zip(a, b)):
            _walk(x, y, f"{path}[{k}]", d)
    elif isinstance(a, bool) or isinstance(b, bool):
        if a != b:
            d.problems.append(f"{path}: {a!r} != {b!r}")
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
        d.num(float(a), float(b), path)
    elif isinstance(a, str) and isinstance(b, str):
        if path.endswith(("cached", "status")) or a == b:
            return
        d.text(a, b, path)
    elif a != b:
        d.problems.append(f"{path}: {a!r} != {b!r}")


def compare_json(old: Path, new: Path, d: Diff) -> None:
    _walk(json.loads(old.read_text(encoding="utf-8")), json.loads(new.read_text(encoding="utf-8")), "", d)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--tol", type=float, default=1e-9)
    args = ap.parse_args(argv)
    files = sorted(p.name for p in args.old.glob("*.csv"))
    files += [n for n in ("summary.md", "run.json", "valve.json") if (args.old / n).exists()]
    ok, overall = True, 0.0
    for name in files:
        d = Diff()
        if not (args.new / name).exists():
            print(f"{name:18s} MISSING in {args.new}")
            ok = False
            continue
        fn = compare_csv if name.endswith(".csv") else compare_summary if name.endswith(".md") else compare_json
        fn(args.old / name, args.new / name, d)
        bad = d.worst > args.tol or d.problems
        ok &= not bad
        overall = max(overall, d.worst)
        print(
            f"{name:18s} {d.n:8d} numbers  max rel diff {d.worst:.3e}{'  at ' + d.where if d.worst else ''}"
            f"{'  FAIL' if bad else ''}"
        )
        for p in d.problems[:5]:
            print(f"    {p}")
    print(f"largest relative difference: {overall:.3e} (tolerance {args.tol:g}) -> {'OK' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
