"""The convergence study of `pneumact converge` (coupling.commands.converge): per-level curves (from the cache
or the FEM) -> common pressures -> Richardson/GCI. Synthetic curves with a known error law
f(h) = f0 (1 + C h^p) must give back p, f0 and the cheapest level, and a level that stops early
limits the common pressures; three FEM levels give an observed order; the closing pressures and the
leak area of a channel that does not seal get their three-grid estimates and GCI."""

from types import SimpleNamespace

import numpy as np
import pytest

from coupling import build
from coupling.commands import converge
from coupling.commands.converge import closing_estimates
from coupling.design import Design, preset, with_changes
from coupling.files.closing import write_closing_csv
from coupling.files.gci import gci_summary, load_gci
from coupling.options import RunOptions
from coupling.stages import membrane
from coupling.system.closing import ClosingPressures
from fem.convergence import MONOTONE, SAFETY_FACTOR_THREE_GRIDS
from fem.curve import MembraneCurve

P_TRUE, C_ERR = 2.0, 4e6


def _fake_stage(h_of_level, stop_of_level):
    def stage(design, out_dir, options=None, **kw):
        lv = design.fem.level
        h = h_of_level[lv]
        dp = np.arange(0.0, stop_of_level.get(lv, 100e3) + 1, 10e3)
        delta = 1.0e-9 * dp * (1 + C_ERR * h**P_TRUE)
        vol = 4.0e-17 * dp * (1 + 0.5 * C_ERR * h**P_TRUE)
        curve = MembraneCurve(dp, delta, vol, provenance={"n_dofs": 1000 * (lv + 1)})
        return membrane.MembraneStage(curve, None, {"n_tets": 100 * 8**lv, "h_rep_m": h}, True, 0.0)

    return stage


def test_recovers_order_limit_and_cheapest_level(monkeypatch, tmp_path):
    h = {0: 2e-5, 1: 1e-5, 2: 5e-6, 3: 2.5e-6}
    monkeypatch.setattr(converge, "membrane_stage", _fake_stage(h, {3: 90e3}))
    result, best, reason, paths = converge.convergence_stage(
        preset(), [0, 1, 2, 3], tmp_path, RunOptions(cache_dir=None, figures=False)
    )
    # level 3 stops at 90 kPa: the common pressures end there
    assert result.dp_pa[-1] == pytest.approx(90e3)
    j = int(np.argmin(abs(result.dp_pa - 80e3)))
    est = result.delta[3]
    assert est.order[j] == pytest.approx(P_TRUE, rel=1e-6)
    assert est.extrapolated[j] == pytest.approx(1e-9 * 80e3, rel=1e-9)
    # Roache's GCI with r = 2, p = 2: a medium grid L (triple L-1, L, L+1) has
    # Fs |f_L - f_{L+1}| / f_L · r^p/(r^p - 1); the finest level Fs |f_L - f_{L-1}| / f_L / (r^p - 1)
    f = {lv: 1 + C_ERR * h[lv] ** 2 for lv in h}
    gci = {
        1: 1.25 * (f[1] - f[2]) / f[1] * 4 / 3,
        2: 1.25 * (f[2] - f[3]) / f[2] * 4 / 3,
        3: 1.25 * (f[2] - f[3]) / f[3] / 3,
    }
    expected = min((lv for lv in (1, 2, 3) if gci[lv] <= 0.005), default=None)
    assert best == expected, reason
    assert paths["convergence_csv"].is_file()
    summary = gci_summary(result)
    # levels 1 and 2 are medium grids of a triple, level 3 the fine grid of the last one
    assert set(summary["by_level"]) == {"1", "2", "3"}
    assert 80e3 in [r["dp_pa"] for r in summary["by_level"]["3"]["pressures"]]
    # the stored table is what a later run of the design's level picks up
    assert load_gci(tmp_path / "cache", build.gci_key(preset()), preset().fem.level) is None
    converge.convergence_stage(preset(), [0, 1, 2, 3], None, RunOptions(cache_dir=tmp_path / "cache", figures=False))
    band = load_gci(tmp_path / "cache", build.gci_key(preset()), preset().fem.level)  # the default design is level 1
    assert band == summary["by_level"]["1"]


def test_needs_three_levels():
    with pytest.raises(ValueError, match="at least 3 levels"):
        converge.convergence_stage(preset(), [0, 1], None)


@pytest.mark.slow
def test_observed_order_on_three_fem_levels(tmp_path):
    """Self-convergence of the real FEM on the default mesh family, levels 0–2, at 5 kPa.

    Band for p: the P2 displacement of a smooth solution converges at O(h³) in point values,
    while the edge singularity where the clamp meets the faces (Williams 1952) limits the
    asymptotic rate to ≈ 2λ ≈ 1 on meshes that are not graded enough. The power-graded family
    must sit between the two: 1 ≤ p ≤ 3.5 (0.5 allowed for pre-asymptotic scatter); the triple
    must converge monotonically, and the finest level's band must be small (GCI < 2 %).
    """
    design = with_changes(preset(), "fem", dp_max_pa=5e3, dp_step_pa=5e3)
    res, _, _, _ = converge.convergence_stage(
        design, (0, 1, 2), None, RunOptions(cache_dir=tmp_path, figures=False), dp_pa=5e3
    )
    np.testing.assert_allclose(res.dp_pa, [0.0, 5e3])
    assert np.all(np.diff(res.n_dofs) > 0) and np.all(np.diff(res.h_rep_m) < 0)
    for name, est in (("delta_max", res.delta[2]), ("volume", res.volume[2])):
        p, kind, gci = float(est.order[1]), est.kind[1], float(est.gci[1])
        assert kind == MONOTONE, f"{name}: {kind}"
        assert 1.0 <= p <= 3.5, f"{name}: observed order p = {p:.3f}"
        assert 0 < gci < 0.02, f"{name}: GCI = {100 * gci:.3f} %"
    # refinement softens the discrete membrane: δmax grows toward the Richardson limit
    d = res.delta_max_m[:, 1]
    assert d[0] < d[1] < d[2] < res.delta[2].extrapolated[1]


# The GCI of the closing pressures: the three-grid estimates of touch / seal /
# hydraulic over the levels of a `pneumact converge` study, stored with the level's band and
# written as closing.csv's `GCI [%]` column by a later run.
#
# The values per level follow φ(h) = φ₀ (1 + c h^p) exactly (an independent calculation), so the
# observed order must come out as p and the GCI as Fs |φ1 − φ2|/φ1 / (r^p − 1).


def _curve(touch, seal, hyd):
    """A contact curve whose closing pressures are the given ones (P_l = 0)."""
    return SimpleNamespace(
        dp_pa=np.array([0.0, 1.0]),
        provenance={
            "touch_pa": touch,
            "R_open_pa_s_per_m3": 1.0,
            "seal_pa": seal,
            "seal_bracket_pa": [seal, seal],
            "hydraulic_pa": hyd,
            "hydraulic_bracket_pa": [hyd, hyd],
        },
        diagnostics={"R_liquid_pa_s_per_m3": np.array([1.0, np.inf]), "open_area_m2": np.array([1e-9, 0.0])},
    )


def test_closing_estimates_recover_order_and_gci():
    design = with_changes(Design(), "liquid", kind="channel", width_m=100e-6, depth_m=10e-6)
    h = np.array([4.0, 2.0, 1.0]) * 1e-6
    p = {"touch": 1.0, "seal": 2.0, "hydraulic": 1.5}
    base = {"touch": 3e3, "seal": 16e3, "hydraulic": 6e3}
    vals = {name: base[name] * (1 + 0.05 * (h / h[0]) ** p[name]) for name in p}
    curves = {lv: _curve(vals["touch"][i], vals["seal"][i], vals["hydraulic"][i]) for i, lv in enumerate((0, 1, 2))}
    est = closing_estimates(design, [0, 1, 2], h, curves)
    assert set(est) == {1, 2}
    for name in p:
        fine = est[2][name]
        assert fine["order"] == pytest.approx(p[name], rel=1e-6) and fine["kind"] == "monotone"
        phi1, phi2 = vals[name][2], vals[name][1]
        expected = SAFETY_FACTOR_THREE_GRIDS * abs(phi1 - phi2) / phi1 / (2 ** p[name] - 1)
        assert fine["gci"] == pytest.approx(expected, rel=1e-9)
        assert fine["dp_pa"] == pytest.approx(phi1)
        assert est[1][name]["gci"] > fine["gci"]  # the medium grid's band is wider
    assert closing_estimates(with_changes(design, "liquid", kind="none"), [0, 1, 2], h, curves) == {}


def _leaking(area, end_pa=80e3):
    """A contact curve of a rectangular channel that does not seal: ``area`` left at ``end_pa``."""
    return SimpleNamespace(
        dp_pa=np.array([0.0, end_pa]),
        provenance={"touch_pa": 5e3, "R_open_pa_s_per_m3": 1.0},
        diagnostics={"R_liquid_pa_s_per_m3": np.array([1.0, 50.0]), "open_area_m2": np.array([1e-9, area])},
    )


def test_the_leak_area_of_a_channel_that_does_not_seal_gets_its_gci(tmp_path):
    design = with_changes(Design(), "liquid", kind="channel", width_m=100e-6, depth_m=10e-6, profile="rectangular")
    h = np.array([1.44, 1.2, 1.0]) * 1e-6  # refinement ratio 1.2
    areas = 78e-12 * (1 - 0.1 * (h / h[0]) ** 1.5)
    est = closing_estimates(design, [0, 1, 2], h, {lv: _leaking(areas[i]) for i, lv in enumerate((0, 1, 2))})
    fine = est[2]["leak_area"]
    assert fine["order"] == pytest.approx(1.5, rel=1e-6) and fine["kind"] == "monotone"
    expected = SAFETY_FACTOR_THREE_GRIDS * abs(areas[2] - areas[1]) / areas[2] / (1.2**1.5 - 1)
    assert fine["gci"] == pytest.approx(expected, rel=1e-9) and fine["area_m2"] == pytest.approx(areas[2])
    assert "seal" not in est[2] and "hydraulic" not in est[2]
    # leak areas at different largest loads (a level that stopped early) are not one quantity
    short = closing_estimates(
        design, [0, 1, 2], h, {0: _leaking(areas[0]), 1: _leaking(areas[1], 60e3), 2: _leaking(areas[2])}
    )
    assert "leak_area" not in short.get(2, {})
    # closing.csv: the seal row carries the leak area and its GCI, no pressure
    c = ClosingPressures(touch_pa=5e3, seal_pa=None, hydraulic_pa=None, leak_area_m2=float(areas[2]), notes={})
    text = write_closing_csv(tmp_path / "closing.csv", c, 0.0, {"leak_area": fine["gci"]}).read_text(encoding="utf-8")
    row = next(r for r in text.splitlines() if r.startswith("seal,")).split(",")
    assert row[1] == "" and float(row[3]) == pytest.approx(100 * fine["gci"], rel=1e-5)
    assert float(row[4]) == pytest.approx(areas[2] * 1e12, rel=1e-5) and "leak area" in row[5]
