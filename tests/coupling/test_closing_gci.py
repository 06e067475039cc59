"""The GCI of the closing pressures (issue 11): the three-grid estimates of touch / seal /
hydraulic over the levels of a `pneumact converge` study, stored with the level's band and
written as closing.csv's `GCI [%]` column by a later run.

The values per level follow φ(h) = φ₀ (1 + c h^p) exactly (an independent calculation), so the
observed order must come out as p and the GCI as Fs |φ1 − φ2|/φ1 / (r^p − 1)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from coupling.commands.converge import closing_estimates
from coupling.design import Design, with_changes
from coupling.files.closing import write_closing_csv
from coupling.files.gci import closing_gci, closing_kind
from coupling.system.closing import ClosingPressures
from fem.convergence import SAFETY_FACTOR_THREE_GRIDS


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


def test_closing_csv_carries_the_gci(tmp_path):
    band = {"closing": {"touch": {"dp_pa": 3e3, "gci": 0.0123, "order": 1.0, "kind": "monotone", "source": "x"}}}
    gci = {k: closing_gci(band, k) for k in ("touch", "seal", "hydraulic")}
    assert gci == {"touch": 0.0123, "seal": None, "hydraulic": None}
    c = ClosingPressures(touch_pa=3e3, seal_pa=16e3, hydraulic_pa=None, leak_area_m2=None, notes={})
    text = (
        write_closing_csv(tmp_path / "closing.csv", c, 0.0, {k: v for k, v in gci.items() if v is not None})
        .read_text(encoding="utf-8")
        .splitlines()
    )
    assert text[1] == "definition,dP [kPa],P2 [kPa],GCI [%],leak_area [µm²],note"
    rows = {r.split(",")[0]: r.split(",") for r in text[2:]}
    assert rows["touch"][3] == "1.23" and rows["seal"][3] == "" and rows["hydraulic"][3] == ""
    text = write_closing_csv(tmp_path / "c2.csv", c, 0.0, {"seal": float("nan")}).read_text(encoding="utf-8")
    seal_row = next(r for r in text.splitlines() if r.startswith("seal,"))
    assert "do not converge monotonically" in seal_row
    # an oscillatory triple keeps its (Celik) GCI, flagged as indicative; a monotone one is not flagged
    band["closing"]["seal"] = {"dp_pa": 16e3, "gci": 0.37, "order": 1.0, "kind": "oscillatory", "source": "x"}
    kinds = {k: closing_kind(band, k) for k in ("touch", "seal")}
    assert kinds == {"touch": "monotone", "seal": "oscillatory"} and closing_kind(band, "hydraulic") is None
    lines = (
        write_closing_csv(tmp_path / "c3.csv", c, 0.0, {"touch": 0.0123, "seal": 0.37}, kinds)
        .read_text(encoding="utf-8")
        .splitlines()
    )
    by_name = {r.split(",")[0]: r for r in lines[2:]}
    assert (
        "oscillate" in by_name["seal"] and "only indicative" in by_name["seal"] and "oscillate" not in by_name["touch"]
    )


def test_the_store_keeps_the_closing_bands(tmp_path):
    """save_gci → load_gci round trip of a level's closing bands (what a later run reads)."""
    from coupling.files.gci import load_gci, save_gci
    from fem.convergence import study_from_values

    dp = np.array([0.0, 20e3])
    d = np.array([[0, 1.0], [0, 1.1], [0, 1.12]]) * 1e-5
    result = study_from_values([0, 1, 2], [10, 30, 100], [3e-6, 2e-6, 1.3e-6], dp, d, d * 1e-7)
    closing = {1: {"seal": {"dp_pa": 16e3, "gci": 0.02, "order": 1.5, "kind": "monotone", "source": "m"}}}
    save_gci(tmp_path, "k", result, cheapest_level=None, reason="r", closing=closing)
    assert closing_gci(load_gci(tmp_path, "k", 1), "seal") == pytest.approx(0.02)
    assert closing_gci(load_gci(tmp_path, "k", 2), "seal") is None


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
