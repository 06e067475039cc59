"""A mesh read from file (fem.mesh_file): the size and quality figures of a mesh, and the checks
a cached mesh must pass."""

from types import SimpleNamespace

import numpy as np
import pytest
import skfem

from fem.mesh_file import _check_mesh, _tet_volumes, mesh_statistics


def _regular_tet() -> skfem.MeshTet:
    p = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]).T
    return skfem.MeshTet(p, np.array([[0], [2], [1], [3]]))  # positively oriented


def test_statistics_of_the_regular_tetrahedron():
    """Edge 2√2, volume 8/3, mean-ratio quality 1; P2 DOFs 3 × (4 nodes + 6 edges)."""
    s = mesh_statistics(_regular_tet())
    assert (s["n_nodes"], s["n_tets"], s["n_edges"], s["n_dofs_p2"]) == (4, 1, 6, 30)
    assert s["min_edge_m"] == pytest.approx(2 * np.sqrt(2)) == s["max_edge_m"]
    assert s["volume_m3"] == pytest.approx(8 / 3) and s["quality_min"] == pytest.approx(1.0)
    assert s["h_rep_m"] == pytest.approx((8 / 3) ** (1 / 3))


def test_tet_volumes_are_signed():
    m = _regular_tet()
    assert _tet_volumes(m.p, m.t)[0] == pytest.approx(8 / 3)
    assert _tet_volumes(m.p, m.t[[1, 0, 2, 3]])[0] == pytest.approx(-8 / 3)  # two vertices swapped


def test_a_mesh_of_the_wrong_volume_is_refused():
    corner = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).T
    m = skfem.MeshTet(corner, np.array([[0], [1], [2], [3]]))  # volume 1/6, box (1, 1, 1)
    geometry = SimpleNamespace(model_volume_m3=2.0, model_extent_m=(1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="differs from the quarter layer's"):
        _check_mesh(m, geometry)
    geometry = SimpleNamespace(model_volume_m3=1 / 6, model_extent_m=(1.0, 1.0, 2.0))
    with pytest.raises(ValueError, match="is not the quarter membrane"):
        _check_mesh(m, geometry)
    geometry = SimpleNamespace(model_volume_m3=1 / 6, model_extent_m=(1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="mesh lacks boundaries"):
        _check_mesh(m, geometry)
