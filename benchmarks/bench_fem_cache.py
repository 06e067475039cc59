"""Benchmark of the dimensionless FEM-curve cache: a sweep over E and uniform size costs one solve.

Runs :func:`coupling.stages.membrane.membrane_stage` (mesh + FEM sweep, or the cached curve mapped to
the design) for the default design at E × {0.5, 0.75, 1, 1.5, 2} and every length ×
{0.75, 1, 1.25} (dp_max × the modulus factor, so the dimensionless range is covered): 15 points,
one shape. Printed: points, FEM solves, total seconds, seconds of the one solve, the largest
relative difference of δmax between a mapped curve and a direct solve of that design (one
point, ``--check``), and the load average.

Run::

    python benchmarks/bench_fem_cache.py [--level 1] [--check]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--level", type=int, default=1)
    ap.add_argument("--check", action="store_true", help="also solve one mapped design directly and compare")
    args = ap.parse_args(argv)

    from coupling.design import Design, with_changes
    from coupling.options import RunOptions
    from coupling.stages import membrane

    base = with_changes(Design(), "fem", level=args.level)
    m, E0, dp0 = base.membrane, base.material.young_pa, base.fem.dp_max_pa
    designs = []
    for k in (0.5, 0.75, 1.0, 1.5, 2.0):
        for s in (0.75, 1.0, 1.25):
            d = with_changes(base, "material", young_pa=k * E0)
            d = with_changes(
                d, "membrane", length_m=s * m.length_m, width_m=s * m.width_m, thickness_m=s * m.thickness_m
            )
            designs.append(with_changes(d, "fem", dp_max_pa=k * dp0))
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp)
        t0 = time.perf_counter()
        stages = []
        for d in designs:
            t = time.perf_counter()
            st = membrane.membrane_stage(d, None, RunOptions(cache_dir=cache))
            stages.append((st, time.perf_counter() - t))
        total = time.perf_counter() - t0
        solves = [t for st, t in stages if not st.cached]
        hits = [t for st, t in stages if st.cached]
        print(
            f"level {args.level}: {len(designs)} points (E × 0.5…2, size × 0.75…1.25), {len(solves)} FEM solve(s), "
            f"{total:.2f} s in all; the solve {sum(solves):.2f} s, a mapped point "
            f"{np.mean(hits) * 1e3:.1f} ms on average; "
            f"without the dimensionless key: ≈ {len(designs)} solves ≈ "
            f"{len(designs) * sum(solves) / max(len(solves), 1):.0f} s"
        )
        if args.check:
            i = len(designs) - 1
            direct = membrane.membrane_stage(designs[i], None, RunOptions(cache_dir=None)).curve
            mapped = stages[i][0].curve
            # common output pressures (the last point of a curve that ends at its limit point is the
            # limit pressure found by each solve, within the limit-point resolution)
            common = np.intersect1d(np.round(mapped.dp_pa[1:], 3), np.round(direct.dp_pa[1:], 3))
            common = common[common < min(mapped.dp_max_pa, direct.dp_max_pa) - 1.0]
            a = np.interp(common, mapped.dp_pa, mapped.delta_max_m)
            b = np.interp(common, direct.dp_pa, direct.delta_max_m)
            rel = np.abs(a - b) / np.abs(b)
            lim = [c.limit_pressure_pa / 1e3 if c.limit_pressure_pa else float("nan") for c in (mapped, direct)]
            print(
                f"mapped (E × 2, size × 1.25) vs direct solve over {common.size} output pressures 5 … "
                f"{common[-1] / 1e3:g} kPa: largest relative δmax difference {rel.max():.2e} (at "
                f"{common[np.argmax(rel)] / 1e3:g} kPa), median {np.median(rel):.1e}; limit pressure "
                f"{lim[0]:.1f} (mapped) / {lim[1]:.1f} kPa (direct)"
            )
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
