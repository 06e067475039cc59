"""Deformed membrane states as VTK unstructured grids (``.vtu``, meshio) for ParaView.

The P2 displacement is written on quadratic tetrahedra (VTK ``tetra10``: the 4 vertices and
the 6 edge nodes in VTK order (0,1), (1,2), (0,2), (0,3), (1,3), (2,3)), the Q2 displacement of a
hexahedral mesh (:mod:`fem.mesh_hex`) on triquadratic hexahedra (VTK ``hexahedron27``: 8
vertices, 12 edge, 6 face and 1 body node, ordered by their place in each box), so ParaView
renders the exact field. Points are the *reference* coordinates (m); apply "Warp By Vector" with
``displacement [m]`` to see the deformed shape (or pass ``deformed=True`` to write the deformed
coordinates directly). With ``mirror=True`` the quarter model is reflected about x = 0 and
y = 0 into the full membrane (u_x, u_y change sign with the reflection).

Fields
------
point data: ``displacement [m]``; with contact (:class:`fem.contact.ContactSystem`) also
``contact pressure [Pa]`` (``extra_point_fields`` of the system); ``hydrostatic stress p [Pa]`` (the mixed
formulation's field
p ≈ κ(J − 1), the Kirchhoff mean stress: positive in tension, i.e. minus the usual pressure;
linear, so its edge-node values are the means of the vertex values).
cell data (means over the cell's quadrature points): ``J [-]`` (det F), ``min J [-]``,
``max principal stretch [-]`` (√ of the largest eigenvalue of C = FᵀF) and
``von Mises stress [Pa]`` of the Cauchy stress σ = J⁻¹ P Fᵀ.

Files are written atomically (temporary file in the target folder, then ``os.replace``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import meshio
import numpy as np

from fem.forms import MembraneSystem
from fem.material import cofactor, determinant
from fem.mesh_hex import nodes_by_place

__all__ = ["write_state_vtu", "write_vtu", "StepWriter", "state_fields", "scale_state_vtu"]

_VTK_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))
# vertex order (0, 2, 1, 3) reverses a cell's orientation; the edge nodes follow
_FLIP = np.array([0, 2, 1, 3, 6, 5, 4, 7, 9, 8])


def _tetra10_cells(system: MembraneSystem) -> np.ndarray:
    """(n_elements, 10) P2 node indices in VTK tetra10 order."""
    if system.u_order != 2:
        raise ValueError("VTU export needs the P2 displacement (u_order = 2)")
    X = system.node_locations()
    dofs = system.basis.element_dofs  # (10, ne): 4 vertices, then 6 edges in skfem's order
    verts = dofs[:4]
    edges = dofs[4:]
    cells = np.empty((dofs.shape[1], 10), dtype=np.int64)
    cells[:, :4] = verts.T
    ex = X[:, edges]  # (3, 6, ne)
    for k, (a, b) in enumerate(_VTK_EDGES):
        mid = 0.5 * (X[:, verts[a]] + X[:, verts[b]])  # (3, ne)
        dist = np.linalg.norm(ex - mid[:, None, :], axis=0)  # (6, ne)
        j = np.argmin(dist, axis=0)
        cells[:, 4 + k] = edges[j, np.arange(edges.shape[1])]
    return cells


#: Places of the 27 nodes of VTK's triquadratic hexahedron in its box (0, ½, 1 along x, y, z).
_VTK_HEX27 = (
    np.array(
        [
            [0, 0, 0],
            [2, 0, 0],
            [2, 2, 0],
            [0, 2, 0],
            [0, 0, 2],
            [2, 0, 2],
            [2, 2, 2],
            [0, 2, 2],
            [1, 0, 0],
            [2, 1, 0],
            [1, 2, 0],
            [0, 1, 0],
            [1, 0, 2],
            [2, 1, 2],
            [1, 2, 2],
            [0, 1, 2],
            [0, 0, 1],
            [2, 0, 1],
            [2, 2, 1],
            [0, 2, 1],
            [0, 1, 1],
            [2, 1, 1],
            [1, 0, 1],
            [1, 2, 1],
            [1, 1, 0],
            [1, 1, 2],
            [1, 1, 1],
        ],
        dtype=float,
    )
    / 2.0
)


def _node_pressure(system: MembraneSystem, p: np.ndarray) -> np.ndarray:
    """The linear pressure (vertex values ``p``) at every displacement node: a higher-order
    node's value is the mean of the vertices of its edge, face or cell (exact for P1 on a
    tetrahedron and for Q1 on a box); the node numbering is vertices, edges, faces, cells."""
    m = system.mesh
    parts = [p, p[m.edges].mean(axis=0)]
    if system.n_nodes > m.nvertices + m.edges.shape[1]:  # Q2: face and body nodes
        parts += [p[m.facets].mean(axis=0), p[m.t].mean(axis=0)]
    return np.concatenate(parts)[: system.n_nodes]


def state_fields(system: MembraneSystem, state: np.ndarray) -> tuple[dict, dict]:
    """Point and cell fields of one state (see module docstring), on the meshed part."""
    u = system.displacement(state).T  # (n_nodes, 3)
    point = {"displacement [m]": u}
    p = system.pressure_field(state)
    if p is not None:
        point["hydrostatic stress p [Pa]"] = _node_pressure(system, p)
    extra = getattr(system, "extra_point_fields", None)
    if callable(extra):  # e.g. the contact pressure of fem.contact.ContactSystem
        point.update(extra(state))
    F = system.deformation_gradient(state)  # (3, 3, e, q)
    J = determinant(F)
    C = np.einsum("kIeq,kJeq->eqIJ", F, F)
    stretch = np.sqrt(np.linalg.eigvalsh(C)[..., -1])
    mat = system.material
    if system.mixed:
        pq = system._p_volume(state)
        P = mat.isochoric_stress(F) + pq * cofactor(F)
    else:
        P = mat.stress(F)
    sigma = np.einsum("iJeq,kJeq->eqik", P, F) / J[..., None, None]
    dev = sigma - np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] / 3 * np.eye(3)
    vm = np.sqrt(1.5 * np.einsum("eqik,eqik->eq", dev, dev))
    cell = {
        "J [-]": J.mean(axis=1),
        "min J [-]": J.min(axis=1),
        "max principal stretch [-]": stretch.mean(axis=1),
        "von Mises stress [Pa]": vm.mean(axis=1),
    }
    return point, cell


def _mirror(points, cells, point_data, cell_data):
    P, Cs, PD, CD = [], [], {k: [] for k in point_data}, {k: [] for k in cell_data}
    n = points.shape[0]
    for copy, (sx, sy) in enumerate(((1, 1), (-1, 1), (1, -1), (-1, -1))):
        s = np.array([sx, sy, 1.0])
        P.append(points * s)
        c = cells + copy * n
        Cs.append(c)
        for k, v in point_data.items():
            PD[k].append(v * s if v.ndim == 2 and v.shape[1] == 3 else v)
        for k, v in cell_data.items():
            CD[k].append(v)
    return (
        np.vstack(P),
        np.vstack(Cs),
        {k: np.concatenate(v) for k, v in PD.items()},
        {k: np.concatenate(v) for k, v in CD.items()},
    )


def write_state_vtu(
    path: str | os.PathLike,
    system: MembraneSystem,
    state: np.ndarray,
    *,
    mirror: bool = True,
    deformed: bool = False,
    field_data: dict | None = None,
) -> Path:
    """Write one state of ``system`` to ``path`` (``.vtu``), atomically.

    Parameters
    ----------
    path
        Output file; its folder must exist.
    system
        The :class:`fem.forms.MembraneSystem` the state belongs to (``SweepResult.system``).
    state
        Full DOF vector (``SweepResult.final_state`` or ``SweepPoint.state``).
    mirror
        Reflect the quarter into the full membrane (default ``True``).
    deformed
        Write deformed coordinates x = X + u instead of the reference ones.
    field_data
        Scalars stored as VTK field data (e.g. ``{"dp [Pa]": 8e4}``).

    Returns
    -------
    Path
        The written file.
    """
    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"`path` = {str(path)!r} must end in .vtu")
    state = np.asarray(state, dtype=float)
    if state.shape != (system.n_dofs,):
        raise ValueError(f"`state` has shape {state.shape}, expected ({system.n_dofs},)")
    hexahedral = system.basis.Nbfun == 27
    if system.u_order != 2:
        raise ValueError("VTU export needs the quadratic displacement (u_order = 2)")
    cells = system.basis.element_dofs.T.copy() if hexahedral else _tetra10_cells(system)
    points = system.node_locations().T.copy()
    point, cell = state_fields(system, state)
    if mirror:
        points, cells, point, cell = _mirror(points, cells, point, cell)
    if hexahedral:
        cells = nodes_by_place(points, cells, _VTK_HEX27)  # positive for the mirrored copies too
    else:
        a, b, c, d = (points[cells[:, i]] for i in range(4))
        negative = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) < 0
        cells[negative] = cells[negative][:, _FLIP]  # VTK expects positively oriented cells
    if deformed:
        points = points + point["displacement [m]"]
    mesh = meshio.Mesh(
        points,
        [("hexahedron27" if hexahedral else "tetra10", cells)],
        point_data=point,
        cell_data={k: [v] for k, v in cell.items()},
        field_data={k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in (field_data or {}).items()},
    )
    return _write_mesh(path, mesh)


def _unit_scale(name: str, length_scale: float, stress_scale: float) -> float:
    """Factor of a field named ``"... [unit]"`` under the scaling of :func:`scale_state_vtu`."""
    unit = name.rsplit("[", 1)[-1].rstrip("]").strip() if name.endswith("]") else ""
    factors = {"m": length_scale, "Pa": stress_scale, "-": 1.0}
    if unit not in factors:
        raise ValueError(f"field {name!r} has no unit among {sorted(factors)}: it cannot be scaled")
    return factors[unit]


def scale_state_vtu(
    src: str | os.PathLike, dst: str | os.PathLike, *, length_scale: float, stress_scale: float
) -> Path:
    """Write the state of ``src`` (:func:`write_state_vtu`) mapped to a membrane ``length_scale``
    times larger in every length and ``stress_scale`` times stiffer, to ``dst`` (atomically).

    For a neo-Hookean solid at fixed ν the deformation at ΔP/μ is the same (the exact modulus
    and size scaling of :meth:`fem.curve.MembraneCurve.scaled`): coordinates and every field in
    metres scale by ``length_scale``, every field in pascals (stresses, the pressure of the
    state) by ``stress_scale``, dimensionless ones (J, stretches) not at all. A field without one
    of these units raises ``ValueError``.
    """
    for name, v in (("length_scale", length_scale), ("stress_scale", stress_scale)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"`{name}` = {v!r} is outside the allowed range {name} > 0")
    mesh = meshio.read(src)
    scale = lambda name: _unit_scale(name, length_scale, stress_scale)  # noqa: E731
    out = meshio.Mesh(
        mesh.points * length_scale,
        mesh.cells,
        point_data={k: v * scale(k) for k, v in mesh.point_data.items()},
        cell_data={k: [c * scale(k) for c in v] for k, v in mesh.cell_data.items()},
        field_data={k: np.asarray(v, dtype=float) * scale(k) for k, v in mesh.field_data.items()},
    )
    return _write_mesh(Path(dst), out)


def _write_mesh(path: Path, mesh: meshio.Mesh) -> Path:
    """``meshio.write`` as VTU, atomically (a temporary file in the target folder, then
    ``os.replace``), readable by all like the other results."""
    fd, tmp = tempfile.mkstemp(suffix=".vtu", prefix=f".{path.stem}.", dir=path.parent)
    os.close(fd)
    try:
        meshio.write(tmp, mesh, file_format="vtu")
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; results are for sharing
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class StepWriter:
    """``on_step`` callback of :func:`fem.sweep.sweep_membrane` writing every ``every``-th state.

    Files are ``<folder>/<stem>_<index:04d>.vtu`` with the pressure as field data
    ``"dp [Pa]"``; ``written`` lists them in order.

    Parameters
    ----------
    folder
        Existing output folder.
    system
        The :class:`fem.forms.MembraneSystem` of the sweep.
    every
        Write one step in ``every`` (≥ 1).
    stem, mirror
        File name stem and mirroring (see :func:`write_state_vtu`).
    """

    def __init__(
        self,
        folder: str | os.PathLike,
        system: MembraneSystem,
        *,
        every: int = 1,
        stem: str = "membrane_step",
        mirror: bool = True,
    ) -> None:
        if every < 1:
            raise ValueError(f"`every` = {every} must be ≥ 1")
        self.folder, self.system, self.every, self.stem, self.mirror = Path(folder), system, every, stem, mirror
        self.written: list[Path] = []
        self._count = 0

    def __call__(self, point) -> None:
        if self._count % self.every == 0:
            path = self.folder / f"{self.stem}_{self._count:04d}.vtu"
            self.written.append(
                write_state_vtu(path, self.system, point.state, mirror=self.mirror, field_data={"dp [Pa]": point.dp_pa})
            )
        self._count += 1


def write_vtu(path: str | os.PathLike, result, *, mirror: bool = True, deformed: bool = False) -> Path:
    """Write the final converged state of a :class:`fem.sweep.SweepResult` to ``path`` (``.vtu``).

    Shorthand for ``write_state_vtu(path, result.system, result.final_state, ...)`` with the
    last pressure as field data ``"dp [Pa]"``.
    """
    if not (hasattr(result, "system") and hasattr(result, "final_state")):
        raise ValueError(f"`result` must be a fem.sweep.SweepResult, got {type(result).__name__}")
    dp = float(result.curve.dp_pa[-1]) if hasattr(result, "curve") else float("nan")
    return write_state_vtu(
        path, result.system, result.final_state, mirror=mirror, deformed=deformed, field_data={"dp [Pa]": dp}
    )
