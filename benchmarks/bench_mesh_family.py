"""A three-level study of one mapped mesh family of the plain clamped membrane, with its own maps.

Each axis of the quarter box has its level-0 element count and its map of s = i/n
(:func:`fem.mesh.clamp_map`, graded toward the clamped edge; :func:`fem.mesh.face_map`, graded
toward both faces; ``uniform``); level ℓ multiplies every count by ``ratio**ℓ`` (rounded) while
the maps stay the same, as :func:`fem.mesh.mesh_layout` does for the default family, and the
project's gmsh mesher (:mod:`fem.mesh_worker`) builds each level (``--element hex``: the
hexahedra of :mod:`fem.mesh_hex` on the same node lines, Q2/Q1 elements). Every level is swept from 0 to
the limit point (the default design: Table 1-2 membrane, neo-Hooke E = 0.75 MPa, ν = 0.499,
follower pressure). The script prints per level the element counts, the DOFs, δmax at 5, 20, 80
and 130 kPa, the highest converged pressure and why the sweep stopped, the smallest corner
element (y and z size at the top face of the clamped long edge) and the seconds; then the
observed order, the Richardson extrapolation and the GCI (fine grid, and medium grid) of every
triple (Roache 1998, ch. 5; Celik et al. 2008, J. Fluids Eng. 130, 078001), and, with
``--reference-um``, each level's error against that independent value (e.g. a much finer mesh).

    python benchmarks/bench_mesh_family.py --x 8,power,1.5 --y 4,power,1.5 --z 4,face,1 --levels 0,1,2
    python benchmarks/bench_mesh_family.py --x 10,power,2 --y 5,power,2 --z 4,face,1.5 --levels 0,1

The first is the default family (:class:`fem.mesh.MeshSettings`). Run it with
``OMP_NUM_THREADS=1 MKL_NUM_THREADS=1`` on a shared machine for comparable seconds.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

LOADS_PA = (5e3, 20e3, 80e3, 130e3)
MAPS = ("power", "face", "uniform")


def axis_spec(text: str) -> tuple[int, str, float]:
    """``"N,map,beta"`` (``map`` one of :data:`MAPS`) → (N, map, beta)."""
    n, kind, beta = text.split(",")
    if kind not in MAPS:
        raise argparse.ArgumentTypeError(f"map {kind!r} is not one of {MAPS}")
    return int(n), kind, float(beta)


def node_positions(extent: float, n: int, kind: str, beta: float):
    import numpy as np

    from fem.mesh import clamp_map, face_map

    s = np.arange(n + 1) / n
    g = clamp_map(s, beta) if kind == "power" else face_map(s, beta) if kind == "face" else s
    return extent * g


def layout(geometry, axes, level: int, ratio: float) -> dict:
    """The :func:`fem.mesh.mesh_layout` dictionary of this family at ``level``."""
    f = ratio**level
    out, counts = {}, []
    for name, extent, (n0, kind, beta) in zip("xyz", geometry.quarter_extent_m, axes):
        n = max(1, int(round(n0 * f)))
        counts.append(n)
        out[name] = node_positions(extent, n, kind, beta)
    out["divisions"] = tuple(counts)
    return out


def build(geometry, lay, element: str = "tet"):
    """The membrane mesh of ``lay`` from the project's mesher (as :func:`fem.mesh.build_mesh`):
    gmsh's tetrahedra, or with ``element`` ``"hex"`` the hexahedra of :mod:`fem.mesh_hex`."""
    from fem.mesh import MeshSettings, _generate_msh
    from fem.mesh_file import _read_cached
    from fem.mesh_hex import hex_mesh

    if element == "hex":
        return hex_mesh(geometry, lay)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "family.msh"
        _generate_msh(path, geometry, MeshSettings(), lay, 1, lambda f, m: None)
        return _read_cached(path, geometry)


def solve(geometry, lay, dp_max_pa: float, element: str = "tet") -> dict:
    from fem.load_path import LoadStepDidNotConverge
    from fem.material import NeoHooke
    from fem.sweep import SweepOptions, sweep_membrane

    mesh = build(geometry, lay, element)
    t0 = time.perf_counter()
    try:
        res = sweep_membrane(
            mesh, NeoHooke.from_young_poisson(0.75e6, 0.499), SweepOptions(dp_max_pa=dp_max_pa, dp_step_pa=5e3)
        )
        stop = res.curve.stop_reason or "reached the last load"
    except LoadStepDidNotConverge as exc:
        res = exc.partial_result
        msg = str(exc)
        local = "negative eigenvalue" in msg and "not lost" in msg
        reason = msg.split("]; ")[-1].split(";")[0] if "]; " in msg else msg[:60]
        stop = "did not converge: " + ("local instability (indefinite tangent)" if local else reason)
    seconds = time.perf_counter() - t0
    c = res.curve
    at = {round(float(p)): float(d) for p, d in zip(c.dp_pa, c.delta_max_m)}
    y, z = lay["y"], lay["z"]
    return {
        "divisions": lay["divisions"],
        "dofs": int(res.system.n_dofs),
        "delta": {p: at.get(round(p)) for p in LOADS_PA},
        "top_pa": float(c.dp_pa[-1]),
        "stop": stop,
        "corner_um": ((y[-1] - y[-2]) * 1e6, (z[-1] - z[-2]) * 1e6),
        "seconds": seconds,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--x", type=axis_spec, default=(8, "power", 1.5), help="N,map,beta along x (default 8,power,1.5)")
    ap.add_argument("--y", type=axis_spec, default=(4, "power", 1.5), help="N,map,beta along y (default 4,power,1.5)")
    ap.add_argument("--z", type=axis_spec, default=(4, "face", 1.0), help="N,map,beta along z (default 4,face,1)")
    ap.add_argument("--levels", default="0,1,2")
    ap.add_argument("--ratio", type=float, default=1.5)
    ap.add_argument("--dp-max-kpa", type=float, default=200.0)
    ap.add_argument("--reference-um", default=None, help="δmax at 5,20,80,130 kPa in µm (blank: none)")
    ap.add_argument("--element", choices=("tet", "hex"), default="tet", help="cells: tet (gmsh) or hex (fem.mesh_hex)")
    args = ap.parse_args(argv)

    from fem.convergence import three_grid_estimate
    from fem.mesh import MembraneGeometry

    geometry = MembraneGeometry()
    levels = [int(v) for v in args.levels.split(",")]
    ref = None
    if args.reference_um:
        vals = [v.strip() for v in args.reference_um.split(",")]
        ref = {p: float(v) * 1e-6 for p, v in zip(LOADS_PA, vals) if v}
    rows = []
    print("| level | divisions | DOFs | δmax 5 / 20 / 80 / 130 kPa [µm] | corner y, z [µm] | highest load, stop | s |")
    print("|---|---|---|---|---|---|---|")
    for lv in levels:
        row = solve(
            geometry, layout(geometry, (args.x, args.y, args.z), lv, args.ratio), args.dp_max_kpa * 1e3, args.element
        )
        rows.append(row)
        vals = " / ".join("—" if row["delta"][p] is None else f"{row['delta'][p] * 1e6:.4f}" for p in LOADS_PA)
        cy, cz = row["corner_um"]
        print(
            f"| {lv} | {row['divisions']} | {row['dofs']} | {vals} | {cy:.2f}, {cz:.2f} | "
            f"{row['top_pa'] / 1e3:.1f} kPa, {row['stop']} | {row['seconds']:.1f} |",
            flush=True,
        )
    if ref:
        for lv, row in zip(levels, rows):
            d = row["delta"]
            errs = " / ".join(
                "—" if d[p] is None or p not in ref else f"{100 * (d[p] - ref[p]) / ref[p]:+.2f} %" for p in LOADS_PA
            )
            print(f"level {lv}: error against the reference {errs}")
    for i in range(2, len(rows)):
        fine, medium, coarse = rows[i], rows[i - 1], rows[i - 2]
        parts = []
        for p in LOADS_PA:
            if None in (fine["delta"][p], medium["delta"][p], coarse["delta"][p]):
                parts.append(f"{p / 1e3:g} kPa: not reached by every level")
                continue
            e = three_grid_estimate(fine["delta"][p], medium["delta"][p], coarse["delta"][p], args.ratio)
            parts.append(
                f"{p / 1e3:g} kPa: p = {float(e.order):.2f}, extrapolated {float(e.extrapolated) * 1e6:.4f} µm, "
                f"GCI fine {100 * float(e.gci):.2f} %, medium {100 * float(e.gci_medium):.2f} % ({e.kind})"
            )
        print(f"levels {levels[i - 2]}-{levels[i - 1]}-{levels[i]}: " + "; ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
