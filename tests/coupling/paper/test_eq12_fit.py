"""The eq 12 fit of the paper's bulge formula to an FEM curve: the modulus it recovers and the curves it cannot fit."""

import numpy as np
import pytest

from coupling.paper.eq12_fit import eq12_finding, fit_eq12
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
