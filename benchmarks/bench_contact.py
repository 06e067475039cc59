"""The contact solver before and after, in one run: the push-up valve's membrane stage with the
augmented Lagrangian (``formulation = "augmented"``, the former solver) and with the default
penalty, each profiled by ``benchmarks/profile_contact.py`` in its own process (empty mesh cache,
one thread), and the two side by side.

    python benchmarks/bench_contact.py [--design examples/pushup_valve.toml] [--level 0] [--coarse]

Printed per formulation: free DOFs, converged load steps, Newton iterations per converged step
(median / max, as membrane.csv records them), factorisations, the membrane stage's CPU
seconds and the location's share of them, the largest penetration, and the touch, crown, seal and
hydraulic pressures with the penalty's relative difference from the augmented Lagrangian.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("touch", "crown", "seal", "hydraulic")


def profile(formulation: str, args, out: Path) -> dict:
    cmd = [sys.executable, str(ROOT / "benchmarks" / "profile_contact.py"), "--design", args.design]
    cmd += ["--level", str(args.level), "--formulation", formulation, "--json", str(out)]
    if args.coarse:
        cmd.append("--coarse")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    subprocess.run(cmd, check=True, env=env, cwd=ROOT)
    return json.loads(out.read_text())


def summary(d: dict) -> dict:
    its = np.asarray(d["newton_iterations"][1:], dtype=float)  # every converged step after ΔP = 0
    located = sum(d["cpu_seconds"].get(k, 0.0) for k in PHASES)
    stage = d["cpu_seconds"]["sweep"] + located
    return {
        "free DOFs": d["n_free"],
        "steps": len(d["dp_pa"]) - 1,
        "Newton its per step, median / max": f"{np.median(its):.3g} / {its.max():.0f}",
        "factorisations": sum(s["factorizations"] for s in d["solves"]),
        "membrane stage, CPU s": f"{stage:.1f}",
        "location share": f"{100 * located / stage:.0f} %",
        "largest penetration / depth": f"{100 * d['contact_penetration_max_over_depth']:.3g} %",
        **{k: d["provenance"].get(f"{k}_pa") for k in PHASES},
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default=str(ROOT / "examples" / "pushup_valve.toml"))
    ap.add_argument("--level", type=int, default=0)
    ap.add_argument("--coarse", action="store_true", help="the coarse mesh of the closing tests (a check)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_contact_") as tmp:
        runs = {f: summary(profile(f, args, Path(tmp) / f"{f}.json")) for f in ("augmented", "penalty")}
    print(f"\nload average {os.getloadavg()[0]:.2f}; {args.design}, level {args.level}")
    print("| | augmented Lagrangian (before) | penalty (default) |\n|---|---|---|")
    for key in runs["penalty"]:
        a, p = runs["augmented"][key], runs["penalty"][key]
        if key in PHASES:
            diff = "" if a is None or p is None else f" ({(p - a) / a:+.2e})"
            a = "—" if a is None else f"{a / 1e3:.6g} kPa"
            p = "—" if p is None else f"{p / 1e3:.6g} kPa{diff}"
        print(f"| {key} | {a} | {p} |")


if __name__ == "__main__":
    main()
