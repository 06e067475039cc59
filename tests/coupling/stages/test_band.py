"""The material band (coupling.stages.band): its ends and a zero-width band on synthetic curves (no
FEM); with a liquid side, when the contact curve scales exactly with E (two FEM solves compared),
how its pressure columns and touch pressure are mapped, and when the band must solve the FEM at each
end instead."""

from __future__ import annotations

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from coupling.design import design_from_mapping
from coupling.stages.band import (
    CONTACT_PENALTY_FLOOR_PA,
    ModulusBand,
    band_curves,
    end_design,
    envelope,
    modulus_band,
    scale_band_curve,
    scaling_is_exact,
    valve_time_band_columns,
)
from coupling.system.compliance import bulge_fit_delta_max_m
from fem.curve import MembraneCurve
from fem.material import NeoHooke

T = 40e-6


def _contact_curve(touch_pa, **prov):
    dp = np.linspace(0.0, 20e3, 5)
    d = 1e-6 * np.array([0.0, 4.0, 7.0, 7.9, 8.0])
    diags = {
        "contact_pressure_max_pa": np.array([0.0, 0.0, 0.0, 3e3, 9e3]),
        "contact_area_m2": np.array([0.0, 0.0, 0.0, 1e-9, 4e-9]),
        "R_liquid_pa_s_per_m3": np.array([1e12, 2e12, 5e12, 1e14, 1e16]),
        "penetration_max_m": np.array([0.0, 0.0, 0.0, 1e-9, 2e-9]),
    }
    return MembraneCurve(dp, d, 1e-12 * d / d.max(), diagnostics=diags, provenance={"touch_pa": touch_pa, **prov})


def test_the_penalty_floor_is_that_of_the_contact_system():
    from fem.contact import ContactSystem, Plane

    h = 8e-6
    S = ContactSystem(
        quarter_box(4, 3, 2), NeoHooke.from_young_poisson(0.75e6, 0.45), surface=Plane(top_m=T, depth_m=h)
    )
    zh = S.penetration_target * h
    assert S.penalty(0.0) * zh == pytest.approx(CONTACT_PENALTY_FLOOR_PA, rel=1e-12)
    assert S.penalty(0.3 * CONTACT_PENALTY_FLOOR_PA) * zh == pytest.approx(CONTACT_PENALTY_FLOOR_PA, rel=1e-12)
    assert S.penalty(5e3) * zh == pytest.approx(5e3, rel=1e-12)  # above the floor: ∝ ΔP


def test_when_the_scaling_is_exact():
    band = ModulusBand(1.0e6, 0.5e6, 2.0e6, "test")
    free = design_from_mapping({})
    plane = design_from_mapping({"liquid": {"kind": "plane", "depth_um": 8, "pressure_kpa": 0}})
    wet = design_from_mapping({"liquid": {"kind": "plane", "depth_um": 8, "pressure_kpa": 2}})
    assert scaling_is_exact(free, _contact_curve(None), band)[0]
    assert scaling_is_exact(plane, _contact_curve(None), band)[0]  # never touches
    assert scaling_is_exact(plane, _contact_curve(2.01e3), band)[0]  # 2.01 kPa × 0.5 ≥ 1 kPa
    ok, why = scaling_is_exact(plane, _contact_curve(1.9e3), band)  # the softest end touches below 1 kPa
    assert not ok and "floor" in why
    ok, why = scaling_is_exact(wet, _contact_curve(5e3), band)
    assert not ok and "P_l = 2 kPa" in why
    curve = _contact_curve(5e3)
    curve.provenance.pop("touch_pa")
    assert not scaling_is_exact(plane, curve, band)[0]  # cannot be checked: solve


def test_scale_band_curve_maps_the_pressure_columns_and_the_touch():
    c = _contact_curve(6e3, R_open_pa_s_per_m3=1e12)
    s = scale_band_curve(c, 1.5)
    np.testing.assert_array_equal(s.dp_pa, 1.5 * c.dp_pa)
    np.testing.assert_array_equal(s.delta_max_m, c.delta_max_m)
    np.testing.assert_array_equal(
        s.diagnostics["contact_pressure_max_pa"], 1.5 * c.diagnostics["contact_pressure_max_pa"]
    )
    for k in ("contact_area_m2", "R_liquid_pa_s_per_m3", "penetration_max_m"):  # geometry only
        np.testing.assert_array_equal(s.diagnostics[k], c.diagnostics[k])
    assert s.provenance["touch_pa"] == 9e3 and s.provenance["R_open_pa_s_per_m3"] == 1e12


def test_end_design_scales_every_modulus_of_the_law():
    d = design_from_mapping(
        {
            "material": {
                "law": "yeoh",
                "c10_mpa": 0.4,
                "c20_mpa": 0.02,
                "c30_mpa": 0.001,
                "young_mpa": {"low": 1.0, "high": 3.0},
            }
        }
    )
    e = end_design(d, 1.2e6)
    f = 1.2e6 / d.material.young_pa
    assert e.material.young_band is None and e.material.young_pa == pytest.approx(1.2e6, rel=1e-12)
    for k in ("c10_pa", "c20_pa", "c30_pa"):
        assert getattr(e.material, k) == pytest.approx(f * getattr(d.material, k), rel=1e-12)
    n = end_design(design_from_mapping({"material": {"young_mpa": {"low": 1.3, "high": 3.0}}}), 1.3e6)
    assert n.material.young_pa == 1.3e6 and n.material.young_band is None


def test_valve_time_band_columns():
    from types import SimpleNamespace

    cases = [
        SimpleNamespace(opening=1.0, supply_pa=p, direction=d) for d in ("inflate", "deflate") for p in (20e3, 40e3)
    ]
    study = SimpleNamespace(cases=cases)
    rows = {
        k: [
            {"opening": 1.0, "supply_pa": 20e3, "t_close_s": tc, "t_open_s": to},
            {"opening": 1.0, "supply_pa": 40e3, "t_close_s": None if k == "low" else 1e-3, "t_open_s": 2e-3},
        ]
        for k, tc, to in (("nominal", 2e-3, 4e-3), ("low", 1e-3, 5e-3), ("high", 3e-3, 3e-3))
    }
    cols = valve_time_band_columns(study, rows)
    assert cols["t_close_band_low"] == [1e-3, None, None, None] and cols["t_close_band_high"] == [
        3e-3,
        None,
        None,
        None,
    ]
    assert cols["t_open_band_low"] == [None, None, 3e-3, 2e-3] and cols["t_open_band_high"] == [None, None, 5e-3, 2e-3]


def test_the_contact_curve_scales_exactly_with_the_modulus():
    """Two FEM solves with contact (P_l = 0, first contact above the penalty floor at both E),
    at E and 2E on load grids scaled by 2: the same δmax, V, contact pressures / 2 and touch / 2
    to round-off, so the band may map the nominal contact curve (module notes of coupling.stages.band).
    With a double-precision factor the two paths are the same to round-off; with the default
    single-precision factor (the factor's rounding does not scale) they agree to the Newton
    tolerance at the pressures both reach."""
    from fem.contact import ContactSystem, Plane
    from fem.contact_location import touch_pressure
    from fem.contact_sweep import ContactOptions, sweep_contact

    m = quarter_box(5, 3, 2)
    out = []
    for k in (1.0, 2.0):
        S = ContactSystem(m, NeoHooke.from_young_poisson(0.75e6 * k, 0.499), surface=Plane(top_m=T, depth_m=6e-6))
        r = sweep_contact(S, 8e3 * k, 2e3 * k, ContactOptions(precision="double"))
        out.append((r.sweep.curve, touch_pressure(S, r), np.array([s.contact_pressure_max_pa for s in r.states])))
    (c1, t1, p1), (c2, t2, p2) = out
    assert t1 is not None and t1 > 2 * CONTACT_PENALTY_FLOOR_PA and np.count_nonzero(p1) >= 2
    np.testing.assert_allclose(c2.dp_pa, 2 * c1.dp_pa, rtol=1e-14)
    np.testing.assert_allclose(c2.delta_max_m, c1.delta_max_m, rtol=1e-11, atol=1e-11 * c1.delta_max_m.max())
    np.testing.assert_allclose(
        c2.swept_volume_m3, c1.swept_volume_m3, rtol=1e-11, atol=1e-11 * c1.swept_volume_m3.max()
    )
    np.testing.assert_allclose(p2, 2 * p1, rtol=1e-10, atol=1e-10 * p1.max())
    assert t2 == pytest.approx(2 * t1, rel=1e-12)
    single = []
    for k in (1.0, 2.0):
        S = ContactSystem(m, NeoHooke.from_young_poisson(0.75e6 * k, 0.499), surface=Plane(top_m=T, depth_m=6e-6))
        single.append(sweep_contact(S, 8e3 * k, 2e3 * k).sweep.curve)
    s1, s2 = single
    common = [p for p in s1.dp_pa if np.min(np.abs(s2.dp_pa - 2 * p)) < 1e-6]
    assert len(common) >= 4
    for name in ("delta_max_m", "swept_volume_m3"):
        a = np.interp(common, s1.dp_pa, getattr(s1, name))
        b = np.interp(2 * np.asarray(common), s2.dp_pa, getattr(s2, name))
        np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-9 * np.abs(a).max())


def test_a_band_must_contain_the_law_coefficients_modulus():
    from coupling.design import DesignError

    yeoh = {"law": "yeoh", "c10_mpa": 0.1, "c20_mpa": 0.0, "c30_mpa": 0.0}  # E = 2·2c10·1.499 = 0.5996 MPa
    with pytest.raises(DesignError, match=r"band 1.3–3 MPa does not contain the small-strain E = 0.5996 MPa"):
        design_from_mapping({"material": {**yeoh, "young_mpa": {"low": 1.3, "high": 3.0}}})
    with pytest.raises(DesignError, match=r"does not contain"):
        design_from_mapping({"material": {**yeoh, "young_mpa": {"mean": 1.0, "sd": 0.1}}})
    ok = design_from_mapping({"material": {**yeoh, "young_mpa": {"low": 0.5, "high": 0.7}}})
    assert ok.material.young_pa == pytest.approx(0.5996e6)


def _eq12_curve(e_true, e0, dp_max):
    """A curve at E0 whose scaling to E_true is eq 12 exactly: δ_E0(q) = eq12(q E_true / E0)."""
    q = np.linspace(0.0, dp_max, 400)
    d = bulge_fit_delta_max_m(q * e_true / e0)
    return MembraneCurve(q, d, 1e-12 * d / d.max())


def test_band_ends_and_zero_width_band():
    d = design_from_mapping({"material": {"young_mpa": {"low": 1.3, "high": 3.0}}})
    b = modulus_band(d.material)
    assert (b.nominal_pa, b.low_pa, b.high_pa) == (2.15e6, 1.3e6, 3.0e6)
    n = modulus_band(design_from_mapping({"material": {"young_mpa": {"mean": 1.8, "sd": 0.2}}}).material)
    assert n.low_pa == pytest.approx(1.8e6 - 1.96 * 0.2e6, rel=1e-4) and n.high_pa == pytest.approx(
        1.8e6 + 0.392e6, rel=1e-4
    )
    assert modulus_band(design_from_mapping({}).material) is None
    zero = modulus_band(design_from_mapping({"material": {"young_mpa": {"low": 0.75, "high": 0.75}}}).material)
    c = _eq12_curve(0.42e6, 0.75e6, 200e3)
    for end in band_curves(c, zero).values():
        np.testing.assert_array_equal(end.dp_pa, c.dp_pa)
        np.testing.assert_array_equal(end.delta_max_m, c.delta_max_m)
    assert envelope([3.0, 1.0, 2.0]) == (1.0, 3.0) and envelope([1.0, None, 2.0]) == (None, None)
