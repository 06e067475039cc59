"""Verification of the membrane mesh generator (fem.mesh).

References are geometric facts (box volume, face areas, the grading map), never numbers the
code printed earlier.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

from fem import mesh as fm
from fem.mesh import BOUNDARY_NAMES, MembraneGeometry, MeshSettings, build_mesh
from fem.mesh_file import _tet_volumes

GEOM = MembraneGeometry()  # Liu, Li & Bao 2015, Table 1


@pytest.fixture(scope="module")
def coarse():
    return build_mesh(GEOM, MeshSettings(level=0))


def _facet_areas(mesh, facets):
    p = mesh.p[:, mesh.facets[:, facets]]  # (3, 3 vertices, n)
    a, b = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return 0.5 * np.linalg.norm(np.cross(a, b, axis=0), axis=0)


@pytest.mark.parametrize("level", [0, 1])
def test_quarter_volume_is_lm_wm_tm_over_4(level):
    mm = build_mesh(GEOM, MeshSettings(level=level))
    vol = _tet_volumes(mm.mesh.p, mm.mesh.t)
    assert np.all(vol > 0), "every tetrahedron must be positively oriented"
    ref = 500e-6 * 200e-6 * 40e-6 / 4
    assert vol.sum() == pytest.approx(ref, rel=1e-12)


def test_boundaries_exist_with_analytic_face_areas(coarse):
    m = coarse.mesh
    assert set(m.boundaries) == set(BOUNDARY_NAMES)
    assert set(m.subdomains) == {"membrane"}
    lx, ly, lz = GEOM.quarter_extent_m
    expected = {
        "symmetry_x": ly * lz,
        "symmetry_y": lx * lz,
        "clamped": ly * lz + lx * lz,
        "pressure_face": lx * ly,
        "top_face": lx * ly,
    }
    for name, area in expected.items():
        assert _facet_areas(m, m.boundaries[name]).sum() == pytest.approx(area, rel=1e-12), name


def test_boundary_facets_lie_on_their_planes_and_cover_the_boundary(coarse):
    m = coarse.mesh
    lx, ly, lz = GEOM.quarter_extent_m
    mid = m.p[:, m.facets].mean(axis=1)
    tol = 1e-12
    on = {
        "symmetry_x": lambda c: np.abs(c[0]) < tol,
        "symmetry_y": lambda c: np.abs(c[1]) < tol,
        "clamped": lambda c: (np.abs(c[0] - lx) < tol) | (np.abs(c[1] - ly) < tol),
        "pressure_face": lambda c: np.abs(c[2]) < tol,
        "top_face": lambda c: np.abs(c[2] - lz) < tol,
    }
    for name, test in on.items():
        facets = m.boundaries[name]
        assert np.all(test(mid[:, facets])), f"{name}: a facet is off its plane"
        # and every boundary facet on that plane is in the group
        expected = np.intersect1d(np.flatnonzero(test(mid)), m.boundary_facets())
        np.testing.assert_array_equal(np.sort(facets), expected)
    union = np.unique(np.concatenate([m.boundaries[n] for n in BOUNDARY_NAMES]))
    np.testing.assert_array_equal(union, np.sort(m.boundary_facets()))


def test_levels_refine_by_ratio_cubed():
    s = MeshSettings()
    r = s.ratio
    n = [build_mesh(GEOM, s.with_level(k)).stats for k in (0, 1, 2)]
    # the default counts 8 × 4 × 4 scale exactly by r = 1.5 for levels 0–2: tets × r³
    assert n[1]["n_tets"] / n[0]["n_tets"] == pytest.approx(r**3, rel=1e-12)
    assert n[2]["n_tets"] / n[1]["n_tets"] == pytest.approx(r**3, rel=1e-12)
    np.testing.assert_allclose(np.array(n[2]["divisions"]) / np.array(n[0]["divisions"]), r**2)
    # representative size h = (V/N)^(1/3) shrinks by r per level
    assert n[0]["h_rep_m"] / n[1]["h_rep_m"] == pytest.approx(r, rel=1e-12)


def test_grading_finer_at_clamped_long_edge_than_at_centre():
    st = MeshSettings(level=2)
    m = build_mesh(GEOM, st).mesh
    lx, ly, lz = GEOM.quarter_extent_m
    y = np.unique(np.round(m.p[1] / ly, 12)) * ly  # node planes along y
    dy = np.diff(y)
    assert dy[-1] < 0.25 * dy[0], "elements next to y = wm/2 must be finer than at y = 0"
    assert np.all(np.diff(dy) < 0), "sizes must fall monotonically toward the clamp"
    x = np.unique(np.round(m.p[0] / lx, 12)) * lx
    assert np.all(np.diff(np.diff(x)) < 0), "x sizes must fall toward the clamped short edge"
    # node planes on the power map 1 − (1 − i/n)^β
    ny = y.size - 1
    np.testing.assert_allclose(y, ly * (1 - (1 - np.arange(ny + 1) / ny) ** st.clamp_grading), atol=1e-15)
    z = np.unique(np.round(m.p[2] / lz, 12)) * lz
    assert z.size - 1 >= 4, "several layers through the thickness"
    np.testing.assert_allclose(np.diff(z), lz / (z.size - 1), rtol=1e-9)  # default: uniform layers
    # optional face grading: finer at both faces, symmetric about the mid-plane
    mf = build_mesh(GEOM, MeshSettings(level=0, face_grading=1.5)).mesh
    dz = np.diff(np.unique(np.round(mf.p[2] / lz, 12)) * lz)
    assert dz[0] < dz[dz.size // 2] and dz[-1] < dz[dz.size // 2], "finer at both faces"
    np.testing.assert_allclose(dz, dz[::-1], rtol=1e-9)


def test_grading_maps_endpoints_monotone_and_identity():
    s = np.linspace(0, 1, 9)
    for g in (fm.clamp_map(s, 2.0), fm.face_map(s, 1.5)):
        assert g[0] == 0.0 and g[-1] == pytest.approx(1.0, abs=1e-15)
        assert np.all(np.diff(g) > 0)
    np.testing.assert_allclose(fm.clamp_map(s, 1.0), s)
    np.testing.assert_allclose(fm.face_map(s, 1.0), s)
    # the clamp element shrinks as n^-β: last interval of n = 10 is 10^-2 for β = 2
    assert np.diff(fm.clamp_map(np.linspace(0, 1, 11), 2.0))[-1] == pytest.approx(1e-2)


def test_cache_hit_returns_same_mesh_without_gmsh(tmp_path, monkeypatch):
    st = MeshSettings(level=0)
    first = build_mesh(GEOM, st, cache_dir=tmp_path)
    assert first.path is not None and first.path.is_file()
    assert first.path.parent == tmp_path and first.path.name == f"{first.key}.msh"
    assert not first.stats["cache_hit"]

    def no_gmsh(*a, **k):
        raise AssertionError("gmsh must not be called on a cache hit")

    monkeypatch.setattr(fm, "_generate_msh", no_gmsh)
    second = build_mesh(GEOM, st, cache_dir=tmp_path)
    assert second.stats["cache_hit"]
    np.testing.assert_array_equal(second.mesh.p, first.mesh.p)
    np.testing.assert_array_equal(second.mesh.t, first.mesh.t)
    for name in BOUNDARY_NAMES:
        np.testing.assert_array_equal(second.mesh.boundaries[name], first.mesh.boundaries[name])
    # no temporary files left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == [first.path.name]


def test_cache_key_depends_on_geometry_and_settings():
    k = fm.cache_key(GEOM, MeshSettings(level=1))
    assert k != fm.cache_key(GEOM, MeshSettings(level=2))
    assert k != fm.cache_key(MembraneGeometry(thickness_m=30e-6), MeshSettings(level=1))
    assert k == fm.cache_key(MembraneGeometry(), MeshSettings(level=1))


def test_corrupt_cache_file_is_regenerated(tmp_path, caplog):
    st = MeshSettings(level=0)
    path = tmp_path / f"{fm.cache_key(GEOM, st)}.msh"
    path.write_bytes(b"this is not a mesh")
    mm = build_mesh(GEOM, st, cache_dir=tmp_path)
    assert not mm.stats["cache_hit"]
    assert "regenerating" in caplog.text
    again = build_mesh(GEOM, st, cache_dir=tmp_path)
    assert again.stats["cache_hit"]
    assert again.mesh.t.shape == mm.mesh.t.shape


def test_cached_file_is_second_order(tmp_path):
    import meshio

    mm = build_mesh(GEOM, MeshSettings(level=0), cache_dir=tmp_path)
    m = meshio.read(mm.path)
    assert "tetra10" in m.cells_dict
    # the midside nodes lie at edge midpoints (straight edges of a box)
    c = m.cells_dict["tetra10"][:5]
    x = m.points
    np.testing.assert_allclose(x[c[:, 4]], 0.5 * (x[c[:, 0]] + x[c[:, 1]]), atol=1e-18)


def test_progress_callback_reports_monotone_fractions():
    seen = []
    build_mesh(GEOM, MeshSettings(level=0), progress=lambda f, msg: seen.append(f))
    assert seen[0] == 0.0 and seen[-1] == 1.0
    assert all(b >= a for a, b in zip(seen, seen[1:]))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"length_m": 0.0}, "length_m"),
        ({"width_m": -1e-6}, "width_m"),
        ({"thickness_m": float("nan")}, "thickness_m"),
        ({"thickness_m": "thick"}, "thickness_m"),
    ],
)
def test_bad_geometry_raises_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MembraneGeometry(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"level": -1}, "level"),
        ({"level": 1.5}, "level"),
        ({"ratio": 3.0}, "ratio"),
        ({"centre_size_y_rel": 0.0}, "centre_size_y_rel"),
        ({"clamp_grading": 0.5}, "clamp_grading"),
        ({"face_grading": 4.0}, "face_grading"),
        ({"layers": 0}, "layers"),
        ({"order": 3}, "order"),
    ],
)
def test_bad_settings_raise_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MeshSettings(**kwargs)


def _disposition(sig: int) -> int:
    """The C-level handler address of ``sig`` (sigaction(2); glibc's struct on Linux)."""
    import ctypes

    class Sigaction(ctypes.Structure):
        _fields_ = [
            ("handler", ctypes.c_void_p),
            ("mask", ctypes.c_ulong * 16),
            ("flags", ctypes.c_int),
            ("restorer", ctypes.c_void_p),
        ]

    sa = Sigaction()
    assert ctypes.CDLL(None).sigaction(int(sig), None, ctypes.byref(sa)) == 0
    return sa.handler or 0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="sigaction layout of glibc")
def test_a_mesh_build_never_touches_the_callers_signal_handlers(tmp_path):
    """gmsh's import, initialize and finalize replace SIGTERM, SIGINT and SIGPIPE handlers for
    milliseconds; in the caller's process a SIGTERM then killed a run (status -15: CI
    [meshing-SIGTERM]), even with the signals blocked in the main thread, because another
    thread took it. A thread polls the dispositions during two uncached builds: they must
    never change (and Python still ignores SIGPIPE afterwards: BrokenPipeError, not death)."""
    import signal
    import threading
    import time

    sigs = (signal.SIGTERM, signal.SIGINT, signal.SIGPIPE)
    before = {s: _disposition(s) for s in sigs}
    changed: list = []
    polls = [0]
    stop = threading.Event()

    def watch():
        while not stop.is_set():
            polls[0] += 1
            changed.extend(s for s in sigs if _disposition(s) != before[s])
            time.sleep(1e-4)  # the GIL for the build (a tight loop starves it)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    try:
        for level in (0, 1):
            build_mesh(GEOM, MeshSettings(level=level), cache_dir=tmp_path / str(level))
    finally:
        stop.set()
        t.join()
    assert polls[0] > 100, "the watch must have run during the builds"
    assert not changed, f"{len(changed)} polls saw a replaced handler: {sorted(set(changed))}"
    r, w = os.pipe()
    os.close(r)
    with pytest.raises(BrokenPipeError):
        os.write(w, b"x")
    os.close(w)


def test_a_mesher_error_is_a_runtime_error_naming_gmsh(tmp_path):
    """A failure inside the mesher process (here gmsh cannot write the file: its folder does not
    exist) arrives as RuntimeError with gmsh's message."""
    st = MeshSettings(level=0)
    seen = []
    with pytest.raises(RuntimeError, match="gmsh mesh generation failed .*"):
        fm._generate_msh(
            tmp_path / "no such folder" / "m.msh", GEOM, st, fm.mesh_layout(GEOM, st), 1, lambda f, msg: seen.append(f)
        )
    assert seen and seen[-1] == 0.7  # it got as far as writing (the progress lines arrived)
