"""The mesh stage: the design's graded quarter-membrane mesh, built or reused, written as mesh.vtu."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from coupling.build import fem_inputs
from coupling.design import Design
from coupling.options import RunOptions
from fem.mesh import build_mesh
from fem.mesh_hex import vtk_hexahedra


def build_mesh_with_progress(geometry, settings, options: RunOptions = RunOptions()):
    """:func:`fem.mesh.build_mesh` with its fractional progress shown as a 0-100 bar."""
    with options.progress(100, "mesh") as update:
        done = [0]

        def mesh_progress(frac, msg=""):
            n = int(round(100 * float(frac))) - done[0]
            if n > 0:
                update(n)
                done[0] += n

        mm = build_mesh(geometry, settings, cache_dir=options.cache_dir, progress=mesh_progress)
        mesh_progress(1.0)
    return mm


def mesh_stage(design: Design, out_dir: Path, options: RunOptions = RunOptions()):
    """Build (or reuse) the design's mesh and write it as ``mesh.vtu``; returns (MembraneMesh, path)."""
    import meshio

    geometry, settings, _ = fem_inputs(design)
    mm = build_mesh_with_progress(geometry, settings, options)
    m = mm.mesh
    path = Path(out_dir) / "mesh.vtu"
    fd, tmp = tempfile.mkstemp(prefix=".mesh.", suffix=".vtu", dir=out_dir)  # meshio writes by name
    os.close(fd)
    try:
        cells = ("hexahedron", vtk_hexahedra(m)) if mm.settings.element == "hex" else ("tetra", m.t.T)
        meshio.write(tmp, meshio.Mesh(m.p.T, [cells]), file_format="vtu")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return mm, path
