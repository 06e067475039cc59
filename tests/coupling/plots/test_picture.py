"""The deformed-membrane picture is written by either renderer and is a real PNG."""

import numpy as np
import pytest

from coupling.plots.picture import _boundary_triangles, render_deformed_membrane


def _box():
    from skfem import MeshTet

    m = MeshTet.init_tensor(np.linspace(-250e-6, 250e-6, 6), np.linspace(-100e-6, 100e-6, 4), np.linspace(0, 40e-6, 2))
    p = m.p.T
    u = np.zeros_like(p)
    u[:, 2] = 50e-6 * np.cos(np.pi * p[:, 0] / 500e-6) * np.cos(np.pi * p[:, 1] / 200e-6)
    return p, m.t.T, u, m


def test_boundary_triangles_of_a_box_cover_its_surface():
    p, t, _, m = _box()
    tri = _boundary_triangles(t)
    a = 0.5 * np.linalg.norm(np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]), axis=1)
    lx, ly, lz = 500e-6, 200e-6, 40e-6
    assert a.sum() == pytest.approx(2 * (lx * ly + lx * lz + ly * lz), rel=1e-12)


@pytest.mark.parametrize("renderer", ["matplotlib", "auto"])
def test_picture_is_a_png(tmp_path, renderer):
    p, t, u, _ = _box()
    out = tmp_path / "membrane.png"
    used = render_deformed_membrane(p, t, u, out, title="test", renderer=renderer)
    assert used in ("pyvista", "matplotlib")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 5000
