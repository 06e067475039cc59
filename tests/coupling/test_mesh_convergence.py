"""The convergence stage's glue: per-level curves (from the cache or the FEM) -> common pressures
-> Richardson/GCI. Synthetic curves with a known error law f(h) = f0 (1 + C h^p) must give back
p, f0 and the cheapest level, and a level that stops early limits the common pressures."""

import numpy as np
import pytest

from coupling import build
from coupling.commands import converge
from coupling.design import preset, with_changes
from coupling.files.gci import gci_at, gci_summary, load_gci
from coupling.options import RunOptions
from coupling.stages import membrane
from fem.convergence import MONOTONE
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


def test_gci_at_interpolates_the_stored_band_and_refuses_outside():
    band = {
        "dp_pa": [0, 10e3, 20e3, 30e3],
        "gci_delta": [float("nan"), 0.002, 0.004, 0.008],
        "gci_volume": [0, 0.01, 0.01, 0.01],
    }
    assert gci_at(band, 15e3) == pytest.approx(0.003)
    assert gci_at(band, 30e3) == pytest.approx(0.008)
    assert gci_at(band, 25e3, "volume") == pytest.approx(0.01)
    assert gci_at(band, 35e3) is None and gci_at(band, 5e3) is None
    assert gci_at(None, 15e3) is None


def test_store_is_si_and_formatted_only_at_the_edge(tmp_path):
    """The GCI store holds SI and fractions; the summary's text shows µm, nL and %; a store of the
    old display-unit layout is ignored rather than misread."""
    import json

    from coupling.files.gci import gci_path
    from coupling.paper.summary import gci_band_text

    row = {"dp_pa": 80e3, "delta_max_m": 69.75e-6, "gci_delta": 0.0038, "volume_m3": 3.44e-12, "gci_volume": 0.0081}
    assert gci_band_text(row) == "80 kPa: δmax = 69.75 µm ± 0.38 %, V = 3.44 nL ± 0.81 %"
    # a pressure where the triple does not converge monotonically has no GCI (was "± nan %")
    assert gci_band_text({**row, "gci_volume": float("nan")}) == (
        "80 kPa: δmax = 69.75 µm ± 0.38 %, V = 3.44 nL (no GCI: not monotone over the levels)"
    )
    key = build.gci_key(preset())
    gci_path(tmp_path, key).write_text(json.dumps({"by_level": {"1": {"dP_kPa": [80], "GCI_delta_pct": [0.38]}}}))
    assert load_gci(tmp_path, key, 1) is None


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
