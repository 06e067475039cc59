"""The gmsh side of a mesh build, run in a child process of its own (:func:`fem.mesh.build_mesh`).

Why a child process. gmsh holds process-global state, and loading and initialising it replaces
the process's C-level handlers of SIGTERM and SIGINT (by gmsh's own, then by the default
"end the process") and of SIGPIPE, for a few milliseconds each time. Blocking the two signals
in the calling thread meanwhile was not enough: Linux delivers a process-directed signal to any
thread that does not block it, and a run has others (the progress bar's monitor, the figure
pool's manager). A SIGTERM in such a window ended the run at once with status −15, without its
run.json and with the temporary mesh folder left behind (CI, kill series
[meshing-SIGTERM]). In a child the caller's signal handling is never touched: a SIGTERM or
Ctrl-C reaches the caller as ``KeyboardInterrupt`` at any moment, and the caller ends the child.

Protocol (private to :mod:`fem.mesh`). The caller writes the pickled request, plain Python data
(:func:`request_of`: the box, the layer heights, the order, the threads, the file, its own pid),
to the child's stdin, so that the child imports nothing of pneumact's but this module; the child
prints one line ``PROGRESS <fraction> <message>`` per step on stdout, writes the mesh file to
``path`` (MSH 4.1, binary, second order) and exits 0. On an error it prints the message as
``ERROR <message>`` and exits 1. The child asks the kernel to SIGKILL it when the caller dies
(:func:`pneumact_common.owner.die_with_parent`), so a SIGKILLed run leaves no mesher behind.

Reference: C. Geuzaine, J.-F. Remacle, "Gmsh: a 3-D finite element mesh generator",
Int. J. Numer. Meth. Eng. 79 (2009) 1309–1331.
"""

from __future__ import annotations

import pickle
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ["BOUNDARY_NAMES", "ERROR", "PROGRESS", "VOLUME_NAME", "main", "request_of", "write_msh"]

#: Names of the facet groups (quarter model) and of the volume group the mesher writes
#: (re-exported by :mod:`fem.mesh`, whose docstring tabulates them).
BOUNDARY_NAMES = ("symmetry_x", "symmetry_y", "clamped", "pressure_face", "top_face")
VOLUME_NAME = "membrane"

#: Line prefixes of the child's stdout.
PROGRESS = "PROGRESS"
ERROR = "ERROR"


@contextmanager
def gmsh_session(*, num_threads: int = 1) -> Iterator[object]:
    """gmsh opened for one mesh in this (child) process, and closed."""
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 2)
        gmsh.option.setNumber("General.NumThreads", int(num_threads))
        yield gmsh
    finally:
        gmsh.finalize()


def request_of(geometry, settings, layout: dict, num_threads: int) -> dict:
    """The mesher's inputs as plain data: the quarter box ``extent_m`` (lx, ly, lz), the
    cumulative layer heights along x, y, z as fractions in (0, 1] (``layout["x"|"y"|"z"]`` of
    :func:`fem.mesh.mesh_layout`, node positions from 0), the element ``order`` and gmsh's
    ``num_threads``."""

    def heights(nodes) -> list[float]:
        return [float(v) / float(nodes[-1]) for v in nodes[1:]]

    return {
        "extent_m": tuple(float(v) for v in geometry.model_extent_m),
        "heights": [heights(layout[a]) for a in ("x", "y", "z")],
        "order": int(settings.order),
        "num_threads": int(num_threads),
    }


def write_msh(path: Path, request: dict, report) -> None:
    """Build the quarter box of :func:`request_of` by three extrusions, mesh it and write
    ``path`` (MSH 4.1); the six faces are named by their bounding boxes (:data:`BOUNDARY_NAMES`).
    """
    lx, ly, lz = request["extent_m"]
    hx, hy, hz = request["heights"]
    with gmsh_session(num_threads=request["num_threads"]) as gmsh:
        gmsh.model.add("membrane_quarter")
        geo = gmsh.model.geo
        p0 = geo.addPoint(0.0, 0.0, 0.0)
        ex = geo.extrude([(0, p0)], lx, 0.0, 0.0, numElements=[1] * len(hx), heights=hx)
        lines = [d for d in ex if d[0] == 1]
        ey = geo.extrude(lines, 0.0, ly, 0.0, numElements=[1] * len(hy), heights=hy)
        surfs = [d for d in ey if d[0] == 2]
        ez = geo.extrude(surfs, 0.0, 0.0, lz, numElements=[1] * len(hz), heights=hz)
        vols = [d[1] for d in ez if d[0] == 3]
        geo.synchronize()

        # identify the six faces by their bounding boxes (robust to gmsh's tag numbering)
        tol = 1e-9 * max(lx, ly, lz)
        groups: dict[str, list[int]] = {name: [] for name in BOUNDARY_NAMES}
        for dim, tag in gmsh.model.getEntities(2):
            x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(dim, tag)
            if abs(x1 - x0) < tol:
                groups["symmetry_x" if abs(x0) < tol else "clamped"].append(tag)
            elif abs(y1 - y0) < tol:
                groups["symmetry_y" if abs(y0) < tol else "clamped"].append(tag)
            elif abs(z1 - z0) < tol:
                groups["pressure_face" if abs(z0) < tol else "top_face"].append(tag)
        for name, tags in groups.items():
            if not tags:
                raise RuntimeError(f"gmsh: no surface found for physical group `{name}`")
            gmsh.model.addPhysicalGroup(2, tags, name=name)
        gmsh.model.addPhysicalGroup(3, vols, name=VOLUME_NAME)

        report(0.2, "meshing (gmsh)")
        gmsh.model.mesh.generate(3)
        if request["order"] == 2:
            report(0.6, "second-order elements (gmsh)")
            gmsh.model.mesh.setOrder(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 1)
        gmsh.option.setNumber("Mesh.SaveAll", 0)  # only elements of physical groups
        report(0.7, "writing mesh file")
        gmsh.write(str(path))


def _report(fraction: float, message: str) -> None:
    print(f"{PROGRESS} {fraction:.6g} {' '.join(message.split())}", flush=True)


def main() -> int:
    """The child's entry point: read the request from stdin, write the mesh, exit 0 (or 1)."""
    from pneumact_common.owner import die_with_parent

    request, path, parent = pickle.load(sys.stdin.buffer)
    die_with_parent(parent)
    try:
        write_msh(Path(path), request, _report)
    except Exception as exc:  # the caller raises it as RuntimeError with this message
        print(f"{ERROR} {type(exc).__name__}: {' '.join(str(exc).split())}", flush=True)
        return 1
    return 0
