"""Linear-solver benchmark on the actual membrane tangent (mixed P2/P1, follower load).

For mesh levels (default 1 2 3) of :func:`fem.mesh.build_mesh`, assembles the scaled tangent
D K D at a deformed state (one Newton step from zero at 40 kPa, then the tangent there) and
times, for each solver: SciPy SuperLU, PARDISO symmetric indefinite (what ``"auto"`` uses for
the symmetric quarter-model tangent) and PARDISO non-symmetric LU: the first factorisation
(PARDISO: analysis + numerical factorisation), a refactorisation with the same pattern, and one
solve.
Prints DOFs, nnz and the best of ``--repeat`` wall times, and the machine's core count and load
average (timings on a shared machine are upper bounds).

Run: ``python benchmarks/bench_linear_solvers.py [--levels 1 2 3] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def _best(fun, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fun()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    from fem.forms import MembraneSystem
    from fem.linsolve import PardisoSolver, SuperLUSolver, available_solvers, make_solver
    from fem.material import NeoHooke
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--solvers", nargs="+", default=None)
    args = ap.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f} (shared machine: times are upper bounds)"
    )
    material = NeoHooke.from_young_poisson(0.75e6, 0.499)
    factories = {"superlu": SuperLUSolver}
    if "pardiso" in available_solvers():
        factories["pardiso-sym"] = lambda: PardisoSolver(symmetric=True)  # what "auto" uses here
        factories["pardiso-lu"] = lambda: PardisoSolver(symmetric=False)
    solvers = args.solvers or list(factories)
    print(
        f"{'level':>5} {'free DOFs':>10} {'nnz':>10} {'assembly s':>11} "
        + " ".join(f"{s + ' ' + k:>22}" for s in solvers for k in ("first", "refactor", "solve"))
    )
    for level in args.levels:
        mm = build_mesh(MembraneGeometry(), MeshSettings(level=level))
        system = MembraneSystem(mm, material)
        d = system.dof_scale()
        x = system.zero_state()
        r, K = system.residual_and_tangent(x, 40e3)
        lin = make_solver("auto")
        rows = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr))
        K.data *= d[rows] * d[K.indices]
        lin.factorize(K)
        x[system.free_dofs] = d * lin.solve(-d * r)
        t_asm = _best(lambda: system.residual_and_tangent(x, 40e3), args.repeat)
        r, K = system.residual_and_tangent(x, 40e3)
        K.data *= d[rows] * d[K.indices]
        b = -d * r
        cells = []
        for name in solvers:

            def first():
                s = factories[name]()
                s.factorize(K)

            s = factories[name]()
            t_first = _best(first, 1 if name == "superlu" and K.shape[0] > 5e4 else args.repeat)
            s.factorize(K)
            t_re = _best(lambda: s.factorize(K), 1 if name == "superlu" and K.shape[0] > 5e4 else args.repeat)
            t_solve = _best(lambda: s.solve(b), args.repeat)
            res = np.linalg.norm(K @ s.solve(b) - b) / np.linalg.norm(b)
            assert res < 1e-8, f"{name}: relative residual {res:.2e}"
            cells += [t_first, t_re, t_solve]
        print(f"{level:>5} {system.n_free:>10} {K.nnz:>10} {t_asm:>11.3f} " + " ".join(f"{c:>22.3f}" for c in cells))


if __name__ == "__main__":
    main()
