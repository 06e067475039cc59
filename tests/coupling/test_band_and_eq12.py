"""coupling.paper.eq12_fit and coupling.stages.band on synthetic curves (no FEM): the inverse fit
recovers the modulus of a curve that is eq 12 by construction; a zero-width band is the point."""

import numpy as np
import pytest

from coupling.design import design_from_mapping
from coupling.paper.eq12_fit import eq12_finding, fit_eq12
from coupling.stages.band import band_curves, envelope, modulus_band
from coupling.system.compliance import bulge_fit_delta_max_m
from fem.curve import MembraneCurve


def _eq12_curve(e_true, e0, dp_max):
    """A curve at E0 whose scaling to E_true is eq 12 exactly: δ_E0(q) = eq12(q E_true / E0)."""
    q = np.linspace(0.0, dp_max, 400)
    d = bulge_fit_delta_max_m(q * e_true / e0)
    return MembraneCurve(q, d, 1e-12 * d / d.max())


def test_eq12_fit_recovers_the_modulus_of_a_curve_made_from_eq12():
    c = _eq12_curve(0.42e6, 0.75e6, 250e3)
    fit = fit_eq12(c, 0.75e6)
    assert fit.young_pa == pytest.approx(0.42e6, rel=1e-6) and fit.fit.rms_residual_m < 1e-9
    assert not fit.fit.at_bound
    text = eq12_finding(c, 0.75e6, thickness_m=40e-6)
    assert "E = 0.42 ± " in text and "pinned" not in text and "not the bulge curve" in text


def test_eq12_fit_reports_a_curve_that_cannot_reach_110_kpa():
    c = _eq12_curve(0.42e6, 0.75e6, 150e3)  # at E = 0.42 MPa it would end at 84 kPa
    fit = fit_eq12(c, 0.75e6)
    assert fit.fit.at_bound and fit.young_pa == pytest.approx(0.75e6 * 110 / 150, rel=1e-6)
    assert "pinned" in eq12_finding(c, 0.75e6, thickness_m=40e-6)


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
