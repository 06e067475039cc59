"""How long the network examples take (coupling.commands.network: assembly + LSODA with the closed-form
Jacobian, or --method BDF/Radau), with the FEM membrane law of the examples (cached FEM curve in meshes/).

Cases: examples/peristaltic_pump.toml over 10 cycles, examples/eight_valve_line.toml over its
run, each as in the file (tube gas inertia on: "auto") and with the tubes' inertance off (the
pressure front then diffuses; fewer, longer steps). Targets: ≤ 2 s each on the
2-core machine.

Run:  python benchmarks/bench_network.py [--repeat N] [--law fem|linear_fit] [--method LSODA|BDF|Radau]
Prints, per case, the median wall and CPU time of Network.simulate (integration + event
evaluation; CPU time is the fairer figure on a shared, loaded machine), the number of states, steps,
Jacobian evaluations, RHS evaluations, LU factorisations, and the load average.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--law", default="", help="override the actuators' membrane law (default: the examples')")
    ap.add_argument("--method", default="LSODA", choices=["LSODA", "BDF", "Radau"], help="solve_ivp method")
    ap.add_argument("--cache", default=str(ROOT / "meshes"), help="FEM cache folder")
    args = ap.parse_args()

    from coupling.commands.network import load_network
    from coupling.options import RunOptions

    print(
        f"{platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f}, method {args.method}"
    )
    cases = [
        ("peristaltic_pump (10 cycles)", ROOT / "examples/peristaltic_pump.toml", {"cycles": 10}),
        ("eight_valve_line", ROOT / "examples/eight_valve_line.toml", {}),
    ]
    import dataclasses

    runs = []
    for label, path, kw in cases:
        net = load_network(path, options=RunOptions(cache_dir=Path(args.cache)), law_override=args.law or None)
        runs.append((label, net, kw))
        off = dataclasses.replace(net, lines=tuple(dataclasses.replace(ln, inertance="off") for ln in net.lines))
        runs.append((label + ", no inertance", off, kw))
    for label, net, kw in runs:
        walls, cpus = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            res = net.simulate(method=args.method, **kw)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        s = res.stats
        print(
            f"{label:44s} {statistics.median(walls):7.3f} s wall, {statistics.median(cpus):7.3f} s CPU "
            f"(integration {s['wall_s']:.3f} s wall)  states {s['states']}, "
            f"segments {s['segments']}, steps {s['steps']}, Jacobians {s['njev']}, RHS {s['nfev']}, LU {s['nlu']}, "
            f"mass balance {res.mass_balance['relative_error']:.1e}"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
