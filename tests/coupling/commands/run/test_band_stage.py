"""The band stage of `pneumact run` (coupling.commands.run.band_stage) with a liquid side: a channel design on
a contact curve made by hand (P_l = 0, first contact above the penalty floor: the exact scaling
applies): the band stage's closing pressures are the nominal ones × E/E_nom, response.csv keeps
t_close / t_open and gets their bands, a softer membrane closes sooner and reopens later, and a
zero-width band is the point answer exactly."""

from __future__ import annotations

import numpy as np
import pytest

from coupling.build import system_inputs
from coupling.commands.run.band_stage import band_stage
from coupling.commands.run.closing_stage import closing_stage
from coupling.design import design_from_mapping
from coupling.files import tables
from coupling.options import RunOptions
from coupling.paper.material import material_section
from coupling.stages.band import modulus_band
from coupling.stages.response import response_stage
from coupling.stages.valve import valve_stage
from fem.curve import MembraneCurve


def _channel(young):
    return design_from_mapping(
        {
            "name": "hand_channel",
            "membrane": {"length_um": 300, "width_um": 100, "thickness_um": 10, "support": "bonded", "margin_um": 0},
            "material": {"young_mpa": young},
            "chamber": {"length_um": 300, "width_um": 100, "height_um": 15},
            "liquid": {
                "kind": "channel",
                "depth_um": 10,
                "width_um": 100,
                "direction": "y",
                "profile": "rounded",
                "pressure_kpa": 0,
                "closed_ratio": 1000,
            },
            "fem": {"level": 0, "dp_max_kpa": 30, "dp_step_kpa": 2},
            "operation": {
                "openings": [1.0],
                "supplies_kpa": [15, 25],
                "target_deflection_um": 8,
                "release_deflection_um": 1,
            },
        }
    )


def _hand_curve(dp_max_pa):
    """A contact curve at E = 0.75 MPa shaped like the push-up valve's: touch at 3.7 kPa, δ held
    at the 10 µm ceiling, R_liquid/R_open rising through 10^3 near 6 kPa, sealed at 17 kPa."""
    dp = np.linspace(0.0, dp_max_pa, 31)
    d = 10e-6 * (1 - np.exp(-dp / 3e3)) + 1e-12 * dp
    r_open = 1e13
    ratio = np.exp(np.log(1e3) * (dp / 6e3) ** 1.5)
    area = np.clip(200e-12 * (1 - dp / 17e3), 0.0, None)
    r = np.where(area > 0, r_open * ratio, np.inf)
    diags = {
        "contact_area_m2": np.where(dp > 3.7e3, 1e-9 * dp / 1e3, 0.0),
        "contact_pressure_max_pa": np.where(dp > 3.7e3, dp, 0.0),
        "penetration_max_m": np.where(dp > 3.7e3, 1e-9, 0.0),
        "open_area_m2": area,
        "R_liquid_pa_s_per_m3": r,
    }
    return MembraneCurve(
        dp,
        d,
        0.5 * 300e-6 * 100e-6 * d,
        diagnostics=diags,
        provenance={"touch_pa": 3.7e3, "R_open_pa_s_per_m3": r_open},
    )


def _band_run(tmp_path, young):
    design = _channel(young)
    curve = _hand_curve(45e3)  # covers the softest end's 30 kPa
    opts = RunOptions(cache_dir=None, figures=False)
    valve = valve_stage(design, None, opts)
    study, _ = response_stage(design, tmp_path, system_inputs(design, curve, valve), opts)
    closing_stage(design, tmp_path, curve, study)
    result = band_stage(design, tmp_path, curve, valve, study, modulus_band(design.material), opts)
    return design, result, tables.read_csv(tmp_path / "response.csv")


def _col(t, name):
    return np.array([np.nan if c == "" else float(c) for c in t[name][1]])


def test_closing_band_of_a_scaled_contact_curve(tmp_path):
    design, res, t = _band_run(tmp_path, {"low": 0.5, "high": 1.0})
    b = res.band
    assert res.exact and res.fem_solves == 0
    nom = res.closings["nominal"]
    for end in ("low", "high"):
        f = getattr(b, f"{end}_pa") / b.nominal_pa
        c = res.closings[end]
        assert c.touch_pa == pytest.approx(nom.touch_pa * f, rel=1e-12)
        assert c.hydraulic_pa == pytest.approx(nom.hydraulic_pa * f, rel=1e-12)
        assert c.seal_pa == pytest.approx(nom.seal_pa * f, rel=1e-12)
    inflate = np.array([d == "inflate" for d in t["direction"][1]])
    tc, lo, hi = _col(t, "t_close"), _col(t, "t_close_band_low"), _col(t, "t_close_band_high")
    assert np.all(np.isfinite(tc[inflate])) and np.all(np.isnan(tc[~inflate]))
    assert np.all(lo[inflate] < tc[inflate]) and np.all(tc[inflate] < hi[inflate])
    # the softer membrane closes at a lower pressure: sooner; and reopens later
    soft = {r["supply_pa"]: r for r in res.valve_times["low"]}
    stiff = {r["supply_pa"]: r for r in res.valve_times["high"]}
    for p in (15e3, 25e3):
        assert soft[p]["t_close_s"] < stiff[p]["t_close_s"] and soft[p]["t_open_s"] > stiff[p]["t_open_s"]
    to, olo, ohi = _col(t, "t_open"), _col(t, "t_open_band_low"), _col(t, "t_open_band_high")
    assert np.all(olo[~inflate] < to[~inflate]) and np.all(to[~inflate] < ohi[~inflate])
    assert t["t_close_band_low"][0] == "ms" and "T63_band_low" in t
    text = "\n".join(material_section(design, res.curves["nominal"], res))
    assert "| closing pressure (hydraulic), ΔP = P2 − Pl |" in text and "| t_close, opening 1, P1 = 25 kPa |" in text
    assert "The band cost 0 extra FEM solves" in text


def test_zero_width_closing_band_is_the_point_answer(tmp_path):
    _, res, t = _band_run(tmp_path, {"low": 0.75, "high": 0.75})
    for m in ("t_close", "t_open"):
        point = _col(t, m)
        np.testing.assert_array_equal(_col(t, f"{m}_band_low"), point)
        np.testing.assert_array_equal(_col(t, f"{m}_band_high"), point)
    assert res.closings["low"] == res.closings["nominal"] == res.closings["high"]
