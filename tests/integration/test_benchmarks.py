"""Benchmarks must not rot: every script with options parses them (its imports
resolve), and the fast one runs to the end and prints its figures. (Timings are the benchmarks' business, not
a test's.)"""

import subprocess
import sys

import pytest
from _paths import ROOT

BENCH = ROOT / "benchmarks"


@pytest.mark.parametrize("script", sorted(p.name for p in BENCH.glob("bench_*.py") if "argparse" in p.read_text()))
def test_benchmark_script_starts(script):
    r = subprocess.run([sys.executable, str(BENCH / script), "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "usage" in r.stdout.lower(), r.stderr


def test_valve_benchmark_runs():
    r = subprocess.run([sys.executable, str(BENCH / "bench_valve.py")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "µs" in r.stdout and "valve map" in r.stdout


def test_chip_benchmark_quick_runs():
    """The tiling and one tiny cached chip run (FEM level 0, a thick membrane: seconds)."""
    r = subprocess.run(
        [sys.executable, str(BENCH / "bench_chip.py"), "--quick", "--no-figures"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "grid 2 × 2 = 96 valves, 28 control ports" in r.stdout
    assert "1 of 1 curves cached" in r.stdout and "| valve 2 × 1" in r.stdout and "per valve [ms]" in r.stdout
