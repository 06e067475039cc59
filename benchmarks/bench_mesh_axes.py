"""Where the push-up valve's mesh error sits, axis by axis: the closing pressures with the node
lines along x, y and z each taken from the layout of its own mesh level (``fem.mesh.mesh_layout``
of the design's family), so that refining one axis at a time shows which one moves them.

    python benchmarks/bench_mesh_axes.py --levels 2,1,1 [--design examples/pushup_valve.toml]
                                         [--x-um X0,X1,…] [--json OUT]

``--levels LX,LY,LZ``: the level whose x, y and z node lines are used (``1,1,1`` is level 1
itself). ``--x-um``: the x node lines given instead, in µm of the quarter model, from 0 to the
layer's end (they must hold the node lines of every footprint edge, as the mesher's own do).
The mesh is built into an empty cache in a temporary directory, then the design's
membrane stage (:func:`coupling.stages.closing.solve_with_contact`) runs as ``pneumact run``
would, on one thread. Printed: the divisions, DOFs, the membrane stage's seconds and the touch,
crown, seal and hydraulic pressures.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", required=True, help="LX,LY,LZ: the level of the x, y and z node lines")
    ap.add_argument("--design", default=str(ROOT / "examples" / "pushup_valve.toml"))
    ap.add_argument("--x-um", default=None, help="X0,X1,…: the x node lines instead, µm, ascending from 0")
    ap.add_argument("--json", default=None, help="write the figures here")
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MKL_NUM_THREADS", "1")

    import fem.mesh as fem_mesh
    from coupling.build import fem_inputs
    from coupling.design import load_design
    from coupling.stages.closing import solve_with_contact

    lx, ly, lz = (int(v) for v in args.levels.split(","))
    x_given = None
    if args.x_um is not None:
        import numpy as np

        x_given = 1e-6 * np.array([float(v) for v in args.x_um.split(",")])
        if x_given[0] != 0.0 or np.any(np.diff(x_given) <= 0):
            ap.error("--x-um: ascending node lines from 0")
    design = load_design(args.design)
    geometry, settings, material = fem_inputs(design)
    layout_of = fem_mesh.mesh_layout

    def mixed_layout(g, s):
        parts = {axis: layout_of(g, s.with_level(level)) for axis, level in (("x", lx), ("y", ly), ("z", lz))}
        out = {axis: parts[axis][axis] for axis in ("x", "y", "z")}
        if x_given is not None:
            out["x"] = x_given
        out["divisions"] = tuple(out[axis].size - 1 for axis in ("x", "y", "z"))
        return out

    fem_mesh.mesh_layout = mixed_layout  # build_mesh looks it up at call time
    with tempfile.TemporaryDirectory(prefix="bench_mesh_axes_") as cache:
        mm = fem_mesh.build_mesh(geometry, settings, cache_dir=cache)
        t0 = time.perf_counter()
        curve, _ = solve_with_contact(design, mm, material)
        seconds = time.perf_counter() - t0
    prov = curve.provenance
    pressures = {k: prov.get(f"{k}_pa") for k in ("touch", "crown", "seal", "hydraulic")}
    n_dofs = int(mm.stats["n_dofs_p2"] + mm.stats["n_nodes"])
    print(
        f"levels x {'given' if x_given is not None else lx}, y {ly}, z {lz}: "
        f"divisions {mm.stats['divisions']}, {n_dofs} DOFs, "
        f"membrane stage {seconds:.1f} s (load {os.getloadavg()[0]:.2f})"
    )
    print(
        "closing pressures (kPa): "
        + ", ".join(f"{k} {v / 1e3:.6g}" if v is not None else f"{k} —" for k, v in pressures.items())
    )
    if args.json:
        Path(args.json).write_text(
            json.dumps({"levels": [lx, ly, lz], "n_dofs": n_dofs, "seconds": seconds, **pressures}, indent=1)
        )


if __name__ == "__main__":
    main()
