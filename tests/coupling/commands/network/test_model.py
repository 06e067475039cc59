"""An actuator whose valve design has a liquid side takes its closing level from the design's
computed closing: P_l + the hydraulic ΔP for a channel, P_l + touch over a plane;
its own `closing_pressure_kpa` wins; the actuators.csv note names the source."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from coupling.commands.network.model import _closing_thresholds, design_closing_level
from coupling.design import Design, with_changes


def _channel_curve(dp, ratio, area, touch):
    return SimpleNamespace(
        dp_pa=np.asarray(dp, float),
        provenance={"touch_pa": touch, "R_open_pa_s_per_m3": 2.0},
        diagnostics={"R_liquid_pa_s_per_m3": 2.0 * np.asarray(ratio, float), "open_area_m2": np.asarray(area, float)},
    )


def test_channel_design_closes_at_its_hydraulic_pressure():
    d = with_changes(
        Design(name="v"), "liquid", kind="channel", width_m=100e-6, depth_m=10e-6, pressure_pa=2e3, closed_ratio=100.0
    )
    # R/R_open 1 → 10 → 1000 between P2 = 4 and 6 kPa: log-linear crossing of 100 at 5 kPa
    curve = _channel_curve([0, 4e3, 6e3], [1, 10, 1000], [5e-10, 2e-10, 1e-10], 3e3)
    level, src = design_closing_level(d, curve)
    assert level == pytest.approx(5e3)  # P2 = P_l + ΔP_hydraulic (ΔP = 3 kPa)
    assert "hydraulic" in src and "'v'" in src
    t = {"closing_pressure_kpa": 0.0, "opening_pressure_kpa": 0.0}
    closing, csrc, opening, osrc = _closing_thresholds(t, d, None, {d.fem_key(): curve})
    assert closing == opening == pytest.approx(5e3) and csrc == osrc == src
    t = {"closing_pressure_kpa": 7e3, "opening_pressure_kpa": 0.0}  # the actuator's own key wins
    closing, csrc, opening, _ = _closing_thresholds(t, d, None, {d.fem_key(): curve})
    assert closing == 7e3 and csrc == "closing_pressure_kpa" and opening == pytest.approx(5e3)


def test_a_design_that_never_closes_falls_back_and_says_why():
    d = with_changes(Design(name="r"), "liquid", kind="channel", width_m=100e-6, depth_m=10e-6, profile="rectangular")
    curve = _channel_curve([0, 4e3, 6e3], [1, 10, 78], [5e-10, 2e-10, 1e-10], 3e3)
    level, why = design_closing_level(d, curve)
    assert level is None and "does not close" in why
    closing, _, opening, _ = _closing_thresholds(
        {"closing_pressure_kpa": 0.0, "opening_pressure_kpa": 0.0}, d, None, {d.fem_key(): curve}
    )
    assert closing is None and opening is None  # the network's fractions


def test_plane_design_closes_at_touch():
    d = with_changes(Design(name="p"), "liquid", kind="plane", depth_m=8e-6, pressure_pa=1e3)
    curve = SimpleNamespace(dp_pa=np.array([0, 10e3]), provenance={"touch_pa": 6e3}, diagnostics={})
    level, src = design_closing_level(d, curve)
    assert level == pytest.approx(6e3) and "touch" in src  # P2 at touch (ΔP 5 kPa + P_l)
