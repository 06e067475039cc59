"""The contact solver before and after, in one run: the push-up valve's membrane stage in
several configurations, each profiled by ``benchmarks/profile_contact.py`` in its own process
(empty mesh cache, one thread), side by side:

- ``augmented``: the augmented Lagrangian (the solver before the penalty), every step 2.5 kPa;
- ``every-step``: the penalty with every step an output step (``dp_step_closed_kpa`` =
  ``dp_step_kpa``: the solver before the steps grew after closing);
- ``default``: the design as it is (penalty, steps growing once the valve has closed).

    python benchmarks/bench_contact.py [--design examples/pushup_valve.toml] [--level 0] [--coarse]
                                       [--configs every-step,default]

Printed per configuration: free DOFs, converged load steps, Newton iterations in the sweep and per
converged step (median / max, as membrane.csv records them), factorisations, the membrane
stage's wall and CPU seconds and the location's share of them, the largest penetration, and the
touch, crown, seal and hydraulic pressures with their relative difference from the first
configuration.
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


#: profile_contact.py options of each configuration ("every-step" adds the design's dp_step_kpa)
CONFIGS = {"augmented": ["--formulation", "augmented"], "every-step": [], "default": []}
TITLES = {
    "augmented": "augmented Lagrangian, every step",
    "every-step": "penalty, every step",
    "default": "penalty, steps grow after closing (default)",
}


def profile(config: str, args, out: Path) -> dict:
    cmd = [sys.executable, str(ROOT / "benchmarks" / "profile_contact.py"), "--design", args.design]
    cmd += ["--level", str(args.level), "--json", str(out), *CONFIGS[config]]
    if config in ("augmented", "every-step"):
        from coupling.design import load_design

        cmd += ["--dp-step-closed-kpa", f"{load_design(args.design).fem.dp_step_pa / 1e3:.12g}"]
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
        "Newton its in the sweep": int(sum(s["iterations"] for s in d["solves"] if s["phase"] == "sweep")),
        "failed attempts in the sweep (their Newton its)": "{} ({})".format(
            sum(1 for s in d["solves"] if s["phase"] == "sweep" and not s["converged"]),
            sum(s["iterations"] for s in d["solves"] if s["phase"] == "sweep" and not s["converged"]),
        ),
        "Newton its per step, median / max": f"{np.median(its):.3g} / {its.max():.0f}",
        "factorisations": sum(s["factorizations"] for s in d["solves"]),
        "membrane stage, wall s": f"{d['total_seconds']:.1f}",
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
    ap.add_argument("--configs", default="every-step,default", help=f"comma-separated, of {', '.join(CONFIGS)}")
    args = ap.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown or not configs:
        ap.error(f"--configs: {', '.join(unknown) or 'none'} not of {', '.join(CONFIGS)}")
    with tempfile.TemporaryDirectory(prefix="bench_contact_") as tmp:
        runs = {c: summary(profile(c, args, Path(tmp) / f"{c}.json")) for c in configs}
    print(f"\nload average {os.getloadavg()[0]:.2f}; {args.design}, level {args.level}")
    print("| | " + " | ".join(TITLES[c] for c in configs) + " |\n|---|" + "---|" * len(configs))
    first = runs[configs[0]]
    for key in first:
        cells = []
        for c in configs:
            v = runs[c][key]
            if key in PHASES:
                a = first[key]
                diff = "" if c == configs[0] or a is None or v is None else f" ({(v - a) / a:+.2e})"
                v = "—" if v is None else f"{v / 1e3:.6g} kPa{diff}"
            cells.append(str(v))
        print(f"| {key} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
