"""How long the network examples take (coupling.network: assembly + BDF with the sparse
Jacobian pattern), with the FEM membrane law of the examples (cached FEM curve in meshes/).

Cases: examples/peristaltic_pump.toml over 10 cycles, examples/eight_valve_line.toml over its
run. Targets of issue 13: ≤ 2 s each on the 2-core machine.

Run:  python benchmarks/bench_network.py [--repeat N] [--law fem|linear_fit]
Prints, per case, the median wall time of Network.simulate, the number of states, steps,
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
    ap.add_argument("--cache", default=str(ROOT / "meshes"), help="FEM cache folder")
    args = ap.parse_args()

    from coupling.network import load_network
    from coupling.options import RunOptions

    print(f"{platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f}")
    cases = [("peristaltic_pump (10 cycles)", ROOT / "examples/peristaltic_pump.toml", {"cycles": 10}),
             ("eight_valve_line", ROOT / "examples/eight_valve_line.toml", {})]
    for label, path, kw in cases:
        net = load_network(path, options=RunOptions(cache_dir=Path(args.cache)), law_override=args.law or None)
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = net.simulate(**kw)
            walls.append(time.perf_counter() - t0)
        s = res.stats
        print(f"{label:30s} {statistics.median(walls):7.3f} s  (integration {s['wall_s']:.3f} s)  states {s['states']}, "
              f"segments {s['segments']}, steps {s['steps']}, Jacobians {s['njev']}, RHS {s['nfev']}, LU {s['nlu']}, "
              f"mass balance {res.mass_balance['relative_error']:.1e}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
