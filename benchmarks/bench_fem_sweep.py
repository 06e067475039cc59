"""Benchmark of the membrane FEM sweep, and the same problem solved with FElupe.

Our sweep (:func:`fem.sweep.sweep_membrane`: P2/P1 Taylor–Hood u–p, follower pressure, Newton
with load stepping) on the mesh level of the main job, against FElupe 11 (an open FEM code,
the ``bench`` extra) on the *same* mesh and the *same* load steps:

- FElupe: ``RegionQuadraticTetra`` on the tetra10 mesh of our P2 nodes (identical node
  positions and numbering) with our 11-point volume quadrature (FElupe's default has 4 points:
  with it δmax differs by ~2e-4), ``FieldsMixed(region, n=3)`` (P2 displacement, continuous P1
  pressure and P1 volume ratio), ``NearlyIncompressible(NeoHooke(mu), bulk)`` in a
  ``SolidBody``, the same symmetry and clamp conditions, ``felupe.newtonraphson`` per load
  step from the previous converged state. With J̄ and p in the same P1 space the three-field
  form is the two-field perturbed Lagrangian of our solver (J̄ = 1 + p/κ), so both codes solve
  the same discrete equations and δmax must agree to the Newton tolerance: "equal accuracy".
- FElupe 11.3 has no boundary region for tetrahedra (``RegionBoundary`` supports quads and
  hexahedra only), so the follower pressure on the chamber face is a small FElupe item that
  calls our :class:`fem.forms.MembraneSystem` facet kernel (``external_force`` and
  ``load_stiffness``). Its time is measured and reported; the ratio is given with and
  without it.

Printed: the machine (CPU model, cores, load average before and after), versions, DOFs,
Newton iterations, seconds per load step and in total, peak resident memory of each run
(``resource.getrusage``, each code in its own process), the time ratio FElupe / ours and the
largest relative δmax difference.

Run::

    python benchmarks/bench_fem_sweep.py [--level 1] [--dp-max-kpa 150] [--dp-step-kpa 5]
                                         [--felupe-solver pardiso|superlu] [--skip-felupe]

Ours runs twice: with every output pressure a converged step (the same load steps as FElupe:
the time ratio and the δmax agreement are taken on this run) and with the default adaptive steps
and cubic Hermite dense output (the same output table; its difference from the first run is
printed). The last lines are the README's benchmark table.

The machine may be shared with other jobs (it was, when the figures in the report were
taken): the load average is printed before and after, and timings under load are upper bounds.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import resource
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


def _setup(level: int):
    from fem.material import NeoHooke
    from fem.mesh import MembraneGeometry, MeshSettings, build_mesh

    material = NeoHooke.from_young_poisson(0.75e6, 0.499)  # Table 2 (ν = 0.499)
    t0 = time.perf_counter()
    mm = build_mesh(MembraneGeometry(), MeshSettings(level=level))
    return mm, material, time.perf_counter() - t0


def run_ours(level: int, dp_max_pa: float, dp_step_pa: float, adaptive: bool, queue) -> None:
    """Child process: our sweep (``adaptive``: the default adaptive steps with dense output, else
    every output pressure converged, the same load steps as FElupe); puts a dict on ``queue``."""
    from fem.load_path import LoadPathOptions, LoadStepDidNotConverge
    from fem.sweep import DEFAULT_MAX_STEP_PA, SweepOptions, sweep_membrane

    mm, material, t_mesh = _setup(level)
    t0 = time.perf_counter()
    note = ""
    try:
        res = sweep_membrane(
            mm,
            material,
            SweepOptions(
                dp_max_pa=dp_max_pa,
                dp_step_pa=dp_step_pa,
                path=LoadPathOptions(max_step_pa=DEFAULT_MAX_STEP_PA if adaptive else None),
            ),
        )
    except LoadStepDidNotConverge as exc:
        res, note = exc.partial_result, str(exc)
    total = time.perf_counter() - t0
    c = res.curve
    queue.put(
        {
            "mesh_s": t_mesh,
            "total_s": total,
            "timings": dict(res.timings),
            "note": note or c.stop_reason,
            "n_dofs": int(res.system.n_dofs),
            "n_free": int(res.system.n_free),
            "dp_pa": c.dp_pa,
            "delta_m": c.delta_max_m,
            "volume_m3": c.swept_volume_m3,
            "iterations": c.diagnostics["newton_iterations"],
            "step_s": c.diagnostics["seconds"],
            "stats": {k: v for k, v in mm.stats.items()},
            "peak_rss_mb": _peak_rss_mb(),
        }
    )


def _felupe_problem(mm, material):
    """FElupe model on our P2 nodes: (field, solid, pressure item, dof0, dof1, centre index)."""
    import felupe as fe
    import scipy.sparse as sp

    from fem.forms import MembraneSystem

    system = MembraneSystem(mm, material)  # only for the node layout and the pressure kernel
    pts = system.basis.doflocs.T.copy()
    cells = system.basis.element_dofs.T
    # VTK/FElupe tetra10 order: v0 v1 v2 v3, then edges 01 12 02 03 13 23 (matched by midpoint)
    vtk = np.empty_like(cells)
    vtk[:, :4] = cells[:, :4]
    for k, (a, b) in enumerate([(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]):
        mid = 0.5 * (pts[cells[:, a]] + pts[cells[:, b]])
        found = np.zeros(cells.shape[0], dtype=bool)
        for j in range(4, 10):
            hit = np.all(np.abs(pts[cells[:, j]] - mid) < 1e-12, axis=1)
            vtk[hit, 4 + k] = cells[hit, j]
            found |= hit
        if not found.all():
            raise RuntimeError("could not map the P2 edge nodes to the tetra10 ordering")
    mesh = fe.Mesh(pts, vtk, "tetra10")
    # the same 11-point quadrature as ours (scikit-fem intorder 4; both on the unit reference
    # tetrahedron), so that both codes solve the same discrete equations
    qb = system.basis.quadrature
    region = fe.RegionQuadraticTetra(mesh, quadrature=fe.quadrature.Scheme(qb[0].T.copy(), qb[1].copy()))
    field = fe.FieldsMixed(region, n=3)  # u: P2, p: P1, J̄: P1 (continuous)
    umat = fe.NearlyIncompressible(fe.NeoHooke(mu=material.mu_pa), bulk=material.kappa_pa)
    solid = fe.SolidBody(umat, field)
    lx, ly, _ = mm.geometry.quarter_extent_m
    X, Y, _ = pts.T
    tol = 1e-12
    bounds = {
        "symmetry_x": fe.Boundary(field[0], mask=np.abs(X) < tol, skip=(0, 1, 1)),
        "symmetry_y": fe.Boundary(field[0], mask=np.abs(Y) < tol, skip=(1, 0, 1)),
        "clamped_x": fe.Boundary(field[0], mask=np.abs(X - lx) < tol),
        "clamped_y": fe.Boundary(field[0], mask=np.abs(Y - ly) < tol),
    }
    dof0, dof1 = fe.dof.partition(field, bounds)
    n_u, free = system.n_u, system.free_dofs

    class _NoState:
        def update_statevars(self):
            pass

    class FollowerPressure:
        """FElupe item: residual −f_ext and tangent −∂f_ext/∂u of the follower pressure."""

        multiplier = None

        def __init__(self, field):
            self.field, self.dp_pa, self.seconds, self.results = field, 0.0, 0.0, _NoState()
            self.assemble = self

        def _x(self, field):
            x = np.zeros(system.n_dofs)
            x[:n_u] = field[0].values.ravel()
            return x

        def vector(self, field=None, parallel=False):
            t0 = time.perf_counter()
            f = system.external_force(self._x(self.field if field is None else field), self.dp_pa)[:n_u]
            self.seconds += time.perf_counter() - t0
            return sp.csr_matrix(-f.reshape(-1, 1))

        def matrix(self, field=None, parallel=False):
            t0 = time.perf_counter()
            K = system.load_stiffness(self._x(self.field if field is None else field), self.dp_pa).tocoo()
            r, c = free[K.row], free[K.col]
            keep = (r < n_u) & (c < n_u) & (K.data != 0)
            M = sp.csr_matrix((-K.data[keep], (r[keep], c[keep])), shape=(n_u, n_u))
            self.seconds += time.perf_counter() - t0
            return M

    centre = int(np.flatnonzero(np.all(np.abs(pts) < tol, axis=1))[0])
    n_dofs = int(sum(f.values.size for f in field.fields))
    return field, solid, FollowerPressure(field), dof0, dof1, centre, n_dofs


def run_felupe(level: int, dp_max_pa: float, dp_step_pa: float, solver_name: str, queue) -> None:
    """Child process: the same sweep with FElupe; puts a dict of figures on ``queue``."""
    import warnings

    import felupe as fe

    from fem.sweep import pressure_targets

    # the 11-point rule has one negative weight, which FElupe's volume check reports as
    # "negative volumes" (the cells are fine: positive with its own 4-point rule)
    warnings.filterwarnings("ignore", message="Negative volumes")
    mm, material, _ = _setup(level)
    if solver_name == "pardiso":
        import pypardiso

        solver = pypardiso.spsolve
    else:
        from scipy.sparse.linalg import spsolve as solver
    t0 = time.perf_counter()
    field, solid, pressure, dof0, dof1, centre, n_dofs = _felupe_problem(mm, material)
    t_setup = time.perf_counter() - t0
    dps, deltas, its, step_s = [0.0], [0.0], [0], [0.0]
    note = "reached dp_max"
    for dp in pressure_targets(dp_max_pa, dp_step_pa)[1:]:
        ts = time.perf_counter()
        pressure.dp_pa = float(dp)
        try:
            res = fe.newtonraphson(
                items=[solid, pressure], x0=field, dof1=dof1, dof0=dof0, tol=1e-8, solver=solver, verbose=0
            )
        except Exception as exc:  # FElupe raises on non-convergence
            note = f"FElupe stopped at {dp / 1e3:.1f} kPa: {type(exc).__name__}: {exc}"
            break
        if not res.success:
            note = f"FElupe did not converge at {dp / 1e3:.1f} kPa"
            break
        field = res.x
        pressure.field = field
        dps.append(float(dp))
        deltas.append(float(field[0].values[centre, 2]))
        its.append(int(res.iterations))
        step_s.append(time.perf_counter() - ts)
    total = time.perf_counter() - t0
    queue.put(
        {
            "setup_s": t_setup,
            "total_s": total,
            "pressure_item_s": pressure.seconds,
            "n_dofs": n_dofs,
            "n_active": int(len(dof1)),
            "dp_pa": np.array(dps),
            "delta_m": np.array(deltas),
            "iterations": np.array(its),
            "step_s": np.array(step_s),
            "note": note,
            "peak_rss_mb": _peak_rss_mb(),
        }
    )


def _in_child(target, *args):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=target, args=(*args, q))
    p.start()
    out = q.get()
    p.join()
    return out


def _row(name: str, level: int, r: dict, seconds: float, ratio: str) -> str:
    t = r["timings"]
    return (
        f"| {name} | {level} | {r['n_dofs']} | {int(t.get('load_steps', len(r['dp_pa']) - 1))} | "
        f"{int(t.get('newton_iterations', 0))} | {int(t.get('factorizations', 0))} | {seconds:.2f} | "
        f"{r['peak_rss_mb']:.0f} | {ratio} |"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--level", type=int, default=1, help="mesh level (default 1)")
    ap.add_argument("--dp-max-kpa", type=float, default=150.0)
    ap.add_argument("--dp-step-kpa", type=float, default=5.0)
    ap.add_argument(
        "--felupe-solver",
        choices=("superlu", "pardiso"),
        default="pardiso",
        help="linear solver handed to felupe.newtonraphson (default PARDISO, its best here)",
    )
    ap.add_argument("--skip-felupe", action="store_true")
    args = ap.parse_args(argv)
    dp_max, dp_step = args.dp_max_kpa * 1e3, args.dp_step_kpa * 1e3

    print(f"machine: {_cpu_model()}, {os.cpu_count()} logical cores, {platform.platform()}")
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(
        f"python {sys.version.split()[0]}, numpy {_version('numpy')}, scipy {_version('scipy')}, "
        f"scikit-fem {_version('scikit-fem')}, felupe {_version('felupe')}, pypardiso {_version('pypardiso')}"
    )
    print(
        f"problem: Table 1-2 membrane, neo-Hooke E = 0.75 MPa, ν = 0.499, follower pressure "
        f"0 … {args.dp_max_kpa:g} kPa, output every {args.dp_step_kpa:g} kPa, mesh level {args.level}"
    )

    rows = []
    runs = {}
    for name, adaptive in (("ours, every output converged", False), ("ours, adaptive + dense output", True)):
        r = _in_child(run_ours, args.level, dp_max, dp_step, adaptive)
        runs[adaptive] = r
        s, t = r["stats"], r["timings"]
        if not adaptive:
            print(
                f"\nmesh: divisions {s['divisions']}, {s['n_nodes']} vertices, {s['n_tets']} tets; "
                f"built in {r['mesh_s']:.2f} s"
            )
        print(
            f"{name}: {r['n_dofs']} DOFs ({r['n_free']} free), {int(t['load_steps'])} load steps, "
            f"{int(t['newton_iterations'])} Newton iterations, {int(t['factorizations'])} factorisations, "
            f"stop: {r['note']}"
        )
        print(
            f"    total {r['total_s']:.2f} s (setup {t.get('setup', 0):.2f}, assembly {t.get('assembly', 0):.2f}, "
            f"factor+solve {t.get('solve', 0):.2f}); peak RSS {r['peak_rss_mb']:.0f} MB"
        )
    fixed, dense = runs[False], runs[True]
    common = np.intersect1d(np.round(fixed["dp_pa"][1:], 6), np.round(dense["dp_pa"][1:], 6))
    if common.size:
        i_f = np.searchsorted(np.round(fixed["dp_pa"], 6), common)
        i_d = np.searchsorted(np.round(dense["dp_pa"], 6), common)
        for key, label in (("delta_m", "δmax"), ("volume_m3", "V")):
            a, b = fixed[key][i_f], dense[key][i_d]
            print(
                f"dense output vs every-5-kPa solve: largest relative {label} difference "
                f"{np.max(np.abs(a - b) / np.abs(a)):.2e} over {common.size} output pressures"
            )
    rows.append(_row("ours (same steps as FElupe)", args.level, fixed, fixed["total_s"], "{ratio}"))
    rows.append(_row("ours (default: adaptive + dense output)", args.level, dense, dense["total_s"], "{ratio_d}"))
    ratio = ratio_d = "-"
    if not args.skip_felupe:
        fel = _in_child(run_felupe, args.level, dp_max, dp_step, args.felupe_solver)
        n_fel = len(fel["dp_pa"]) - 1
        print(
            f"FElupe : {fel['n_dofs']} DOFs ({fel['n_active']} active), {n_fel} load steps, "
            f"{int(fel['iterations'].sum())} Newton iterations, solver {args.felupe_solver}, stop: {fel['note']}"
        )
        print(
            f"         total {fel['total_s']:.2f} s (setup {fel['setup_s']:.2f}; of which our pressure "
            f"item {fel['pressure_item_s']:.2f}); per step mean {np.mean(fel['step_s'][1:]):.3f} s; "
            f"peak RSS {fel['peak_rss_mb']:.0f} MB"
        )
        common = np.intersect1d(np.round(fixed["dp_pa"], 6), np.round(fel["dp_pa"], 6))
        common = common[common > 0]
        i_o = np.searchsorted(np.round(fixed["dp_pa"], 6), common)
        i_f = np.searchsorted(np.round(fel["dp_pa"], 6), common)
        rel = np.abs(fel["delta_m"][i_f] - fixed["delta_m"][i_o]) / np.abs(fixed["delta_m"][i_o])
        full = common.size == len(fixed["dp_pa"]) - 1 == n_fel
        t_ours = fixed["total_s"] if full else float(np.sum(fixed["step_s"][: i_o[-1] + 1])) + fixed["timings"]["setup"]
        t_fel = fel["total_s"] if full else float(np.sum(fel["step_s"][: i_f[-1] + 1])) + fel["setup_s"]
        t_fel_own = t_fel - fel["pressure_item_s"]
        print(
            f"\nsame {common.size} load steps (0 … {common[-1] / 1e3:g} kPa): ours {t_ours:.2f} s, "
            f"FElupe {t_fel:.2f} s ({t_fel_own:.2f} s without our pressure item)"
        )
        ratio = f"{t_fel / t_ours:.1f}"
        ratio_d = f"{t_fel / dense['total_s']:.1f}"
        print(
            f"ratio FElupe / ours: {t_fel / t_ours:.2f} ({t_fel_own / t_ours:.2f} without the pressure item); "
            f"FElupe / ours adaptive (same output table): {t_fel / dense['total_s']:.2f}"
        )
        print(f"δmax agreement (same steps): largest relative difference {rel.max():.2e}")
        rows.append(
            f"| FElupe {_version('felupe')} ({args.felupe_solver}) | {args.level} | {fel['n_dofs']} | {n_fel} | "
            f"{int(fel['iterations'].sum())} | {int(fel['iterations'].sum())} | {fel['total_s']:.2f} | "
            f"{fel['peak_rss_mb']:.0f} | 1 |"
        )
    print(
        "\n| code | level | DOFs | load steps | Newton iterations | factorisations | s | peak RSS MB | FElupe s / s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(row.format(ratio=ratio, ratio_d=ratio_d))
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
