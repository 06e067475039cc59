"""Where the time of the membrane sweep goes: assembly, factorisation, solve, other.

Runs :func:`fem.sweep.sweep_membrane` on the default design (Table 1-2 membrane, neo-Hooke
E = 0.75 MPa, ν = 0.499, follower pressure) with timers wrapped around the system's assembly
methods (``residual_and_tangent``, ``residual_free``) and the linear solver's ``factorize`` and
``solve``, and prints the split, the counts and the load average.

Run::

    python benchmarks/profile_fem_sweep.py [--level 1] [--dp-max-kpa 200] [--dp-step-kpa 5]
        [--centre-size-x-rel X] [--centre-size-y-rel Y] [--hold-factor]

The centre sizes choose another mesh family (:class:`fem.mesh.MeshSettings`); the cube family
4 × 4 × 4 → 6 × 6 × 6 → 9 × 9 × 9 is ``--centre-size-x-rel 2.34375 --centre-size-y-rel 0.9375``.
``--hold-factor`` holds the factor across the adaptive steps
(:attr:`fem.load_path.LoadPathOptions.factor_each_step` ``False``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _timed(owner, name, bucket, key):
    original = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            bucket[key][0] += time.perf_counter() - t0
            bucket[key][1] += 1

    setattr(owner, name, wrapper)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--level", type=int, default=1)
    ap.add_argument("--dp-max-kpa", type=float, default=200.0)
    ap.add_argument("--dp-step-kpa", type=float, default=5.0)
    ap.add_argument("--centre-size-x-rel", type=float, default=None)
    ap.add_argument("--centre-size-y-rel", type=float, default=None)
    ap.add_argument("--hold-factor", action="store_true")
    args = ap.parse_args(argv)

    from fem import linsolve
    from fem.forms import MembraneSystem
    from fem.load_path import LoadStepDidNotConverge
    from fem.material import NeoHooke
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh
    from fem.sweep import SweepOptions, sweep_membrane

    bucket = defaultdict(lambda: [0.0, 0])
    _timed(MembraneSystem, "residual_and_tangent", bucket, "assembly: residual + tangent")
    _timed(MembraneSystem, "residual_free", bucket, "assembly: residual only")
    for cls in (linsolve.PardisoSolver, linsolve.SuperLUSolver):
        _timed(cls, "factorize", bucket, "factorisation")
        _timed(cls, "solve", bucket, "solve (substitution)")

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    given = {"centre_size_x_rel": args.centre_size_x_rel, "centre_size_y_rel": args.centre_size_y_rel}
    sizes = {name: value for name, value in given.items() if value is not None}
    mm = build_mesh(MembraneGeometry(), MeshSettings(level=args.level, **sizes))
    material = NeoHooke.from_young_poisson(0.75e6, 0.499)
    t0 = time.perf_counter()
    try:
        options = SweepOptions(dp_max_pa=args.dp_max_kpa * 1e3, dp_step_pa=args.dp_step_kpa * 1e3)
        if args.hold_factor:
            options = dataclasses.replace(options, path=dataclasses.replace(options.path, factor_each_step=False))
        res = sweep_membrane(mm, material, options)
    except LoadStepDidNotConverge as exc:
        res = exc.partial_result
    total = time.perf_counter() - t0
    c = res.curve
    t = res.timings
    print(
        f"level {args.level}: {res.system.n_dofs} DOFs ({res.system.n_free} free); sweep 0 → "
        f"{c.dp_pa[-1] / 1e3:.4g} kPa ({c.stop_reason}), {c.dp_pa.size - 1} output pressures, "
        f"{int(t.get('load_steps', c.dp_pa.size - 1))} converged load steps, "
        f"{int(t['newton_iterations'])} Newton iterations, {int(t.get('factorizations', 0))} factorisations, "
        f"{int(t.get('krylov_corrections', 0))} GMRES corrections, {int(t.get('rejected_steps', 0))} rejected "
        f"steps, {int(t.get('cutbacks', 0))} cutbacks"
    )
    accounted = 0.0
    for key, (sec, n) in sorted(bucket.items()):
        print(f"  {key:32s} {sec:7.2f} s  {n:5d} calls  {100 * sec / total:5.1f} %")
        accounted += sec
    print(
        f"  {'other (setup, predictor, measures)':32s} {total - accounted:7.2f} s         "
        f"{100 * (total - accounted) / total:5.1f} %"
    )
    print(
        f"  {'total':32s} {total:7.2f} s; peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB"
    )
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
