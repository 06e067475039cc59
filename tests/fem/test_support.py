"""Bonded support and liquid footprints of the membrane mesh (fem.support via fem.mesh): the
geometry of the split faces, and the margin past the chamber that the bonded δmax needs."""

from __future__ import annotations

import numpy as np
import pytest

from fem import support
from fem.material import NeoHooke
from fem.mesh import MembraneGeometry, MeshSettings, build_mesh
from fem.support import BONDED_TOP_COUNT, BONDED_TOP_MAX_GROWTH, axis_nodes

TM = 40e-6


def _areas(mesh, name):
    f = mesh.boundaries[name]
    p = mesh.p[:, mesh.facets[:, f]]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], axis=0), axis=0), p.mean(axis=1)


@pytest.mark.parametrize(
    "geom",
    [
        MembraneGeometry(support="bonded", margin_m=2 * TM),
        MembraneGeometry(support="bonded", margin_m=2 * TM, liquid="chamber"),
        MembraneGeometry(
            support="bonded", margin_m=2 * TM, liquid="channel", liquid_width_m=120e-6, liquid_direction="x"
        ),
        MembraneGeometry(liquid="channel", liquid_width_m=300e-6, liquid_direction="y"),
    ],
)
def test_faces_split_at_the_footprints(geom, tmp_path):
    m = build_mesh(geom, MeshSettings(level=0)).mesh
    lx, ly, lz = geom.model_extent_m
    hx, hy = geom.length_m / 2, geom.width_m / 2
    vol = (
        np.abs(
            np.linalg.det(np.stack([m.p[:, m.t[k]] - m.p[:, m.t[0]] for k in (1, 2, 3)], 0).transpose(2, 1, 0))
        ).sum()
        / 6
    )
    assert vol == pytest.approx(lx * ly * lz, rel=1e-12)
    a, c = _areas(m, "pressure_face")
    assert a.sum() == pytest.approx(hx * hy, rel=1e-12)
    assert np.all(np.abs(c[2]) < 1e-12) and np.all(c[0] < hx) and np.all(c[1] < hy)
    a, c = _areas(m, "top_face")
    if geom.liquid == "none":
        wet = lx * ly
    elif geom.liquid == "chamber":
        wet = hx * hy
    elif geom.liquid_direction == "x":
        wet = lx * geom.liquid_width_m / 2
    else:
        wet = ly * geom.liquid_width_m / 2
    assert a.sum() == pytest.approx(wet, rel=1e-12)
    assert np.all(np.abs(c[2] - lz) < 1e-12)
    # everything else on z = 0 and z = tm is bonded: in the fixed group
    a, c = _areas(m, "clamped")
    bonded_faces = 2 * lx * ly - hx * hy - wet
    lateral = (lx + ly) * lz  # the outer faces
    assert a.sum() == pytest.approx(bonded_faces + lateral, rel=1e-12)


def test_margin_mirrors_the_graded_edge_elements():
    x = axis_nodes([250e-6], 48e-6, 1.5, 1.0, 80e-6)
    edge = int(np.flatnonzero(np.isclose(x, 250e-6))[0])
    h = np.diff(x)
    assert h[edge] == pytest.approx(h[edge - 1], rel=1e-12)  # the same size on both sides
    assert x[-1] == pytest.approx(330e-6, rel=1e-15) and np.all(h > 0)


@pytest.mark.parametrize("factor", [1.0, 1.2, 1.44, 1.728])
def test_segment_under_the_bonded_top_keeps_the_family_near_the_liquid_edge(factor):
    """Past the liquid edge (50 µm) the node lines within ``keep_m`` are the family's, the rest
    of the segment up to the chamber edge (150 µm) has round(BONDED_TOP_COUNT × factor)
    elements whose sizes grow by one constant ratio from the last kept one; the first segment and
    the chamber edge are untouched."""
    args = ([50e-6, 150e-6], 12e-6, 1.5, factor, 20e-6)
    full, graded = axis_nodes(*args), axis_nodes(*args, keep_m=20e-6)
    near = full[full <= 70e-6 * (1 + 1e-12)]
    assert np.array_equal(graded[: near.size], near)
    tail = graded[near.size - 2 : int(np.flatnonzero(np.isclose(graded, 150e-6))[0]) + 1]
    h = np.diff(tail)
    assert h.size - 1 == round(BONDED_TOP_COUNT * factor)
    q = h[1:] / h[:-1]
    assert np.all(q > 1.0) and np.allclose(q, q[0], rtol=1e-9)
    assert graded[-1] == pytest.approx(170e-6, rel=1e-15) and np.all(np.diff(graded) > 0)
    assert graded.size < full.size


def test_long_segment_under_the_bonded_top_bounds_the_growth():
    """A control channel 20 times the flow channel's width: more tail elements than the count,
    no neighbouring sizes in a ratio above BONDED_TOP_MAX_GROWTH."""
    x = axis_nodes([50e-6, 1000e-6], 12e-6, 1.5, 1.0, 20e-6, keep_m=20e-6)
    h = np.diff(x[(x >= 50e-6 - 1e-12) & (x <= 1000e-6 + 1e-12)])
    assert np.all(h[1:] / h[:-1] <= BONDED_TOP_MAX_GROWTH * (1 + 1e-9))
    assert np.count_nonzero(x > 70e-6 + 1e-12) > BONDED_TOP_COUNT + 1


def test_short_segment_under_the_bonded_top_is_not_coarsened():
    """A segment shorter than the kept distance keeps every node line of the family."""
    args = ([50e-6, 65e-6], 12e-6, 1.5, 1.0, 20e-6)
    assert np.array_equal(axis_nodes(*args, keep_m=20e-6), axis_nodes(*args))


def test_coarse_tail_under_the_bonded_top_keeps_the_deflection(tmp_path, monkeypatch):
    """δmax(20 kPa) of a bonded layer under a flow channel (level 0): the coarse, geometric tail
    under the bonded top changes it by < 0.1 % against the family's node lines everywhere, with
    fewer unknowns (the layer is held within about a thickness of the channel's edge)."""
    from fem.sweep import SweepOptions, sweep_membrane

    mat = NeoHooke.from_young_poisson(0.75e6, 0.499)
    t = 10e-6  # the push-up valve's layer: 10 µm over a 100 µm control channel, flow channel 100 µm wide
    g = MembraneGeometry(
        length_m=300e-6,
        width_m=100e-6,
        thickness_m=t,
        support="bonded",
        margin_m=2 * t,
        liquid="channel",
        liquid_width_m=100e-6,
        liquid_direction="y",
    )
    d, n = {}, {}
    graded = support.BONDED_TOP_KEEP_THICKNESSES
    for keep in (graded, np.inf):
        monkeypatch.setattr(support, "BONDED_TOP_KEEP_THICKNESSES", keep)
        mesh = build_mesh(g, MeshSettings(level=0, centre_size_x_rel=1.2, centre_size_y_rel=2.0, layers=3))
        r = sweep_membrane(mesh, mat, SweepOptions(dp_max_pa=20e3, dp_step_pa=20e3))
        d[keep], n[keep] = r.curve.delta_max_m[-1], mesh.mesh.p.shape[1]
    assert abs(d[graded] / d[np.inf] - 1.0) < 1e-3
    assert n[graded] < 0.8 * n[np.inf]


def test_bad_support_input():
    with pytest.raises(ValueError, match="support"):
        MembraneGeometry(support="glued")
    with pytest.raises(ValueError, match="margin_m"):
        MembraneGeometry(support="bonded", margin_m=0.0)
    with pytest.raises(ValueError, match="margin_m"):
        MembraneGeometry(margin_m=10e-6)
    with pytest.raises(ValueError, match="liquid_width_m"):
        MembraneGeometry(liquid="channel", liquid_width_m=250e-6, liquid_direction="x")  # > wm = 200 µm
    with pytest.raises(ValueError, match="liquid_width_m"):
        MembraneGeometry(liquid="chamber", liquid_width_m=100e-6)
    with pytest.raises(ValueError, match="liquid_direction"):
        MembraneGeometry(liquid="channel", liquid_width_m=100e-6, liquid_direction="z")
    with pytest.raises(ValueError, match="liquid"):
        MembraneGeometry(liquid="lake")


def test_bonded_margin_of_two_thicknesses_is_converged(tmp_path):
    """δmax(20 kPa) of the bonded layer: margin 2 tm against 4 tm changes < 0.2 % (the layer
    bonded on both faces outside the chamber is held within about a thickness of the edge); the
    bonded membrane is softer than the clamped box (no rigid clamp at the top corner)."""
    from fem.sweep import SweepOptions, sweep_membrane

    mat = NeoHooke.from_young_poisson(0.75e6, 0.499)
    d = {}
    for margin in (0.0, 2 * TM, 4 * TM):
        g = MembraneGeometry(support="bonded", margin_m=margin) if margin else MembraneGeometry()
        r = sweep_membrane(
            build_mesh(g, MeshSettings(level=0), cache_dir=tmp_path), mat, SweepOptions(dp_max_pa=20e3, dp_step_pa=20e3)
        )
        d[margin] = r.curve.delta_max_m[-1]
    assert abs(d[2 * TM] / d[4 * TM] - 1.0) < 2e-3
    assert d[2 * TM] > 1.02 * d[0.0]
