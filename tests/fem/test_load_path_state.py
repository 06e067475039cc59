"""Limit-pressure estimates of a load path (fem.load_path_state)."""

import numpy as np
import pytest

from fem.load_path_state import extrapolated_limit_pressure, fold_pressure


def test_extrapolated_limit_pressure_of_a_known_curve():
    """p(V) = 2V − V² (maximum p = 1 at V = 1): the estimate from points before the peak is close."""
    V = np.linspace(0.0, 0.9, 10)
    p = 2 * V - V**2
    est = extrapolated_limit_pressure(p, V)
    assert est == pytest.approx(1.0, abs=0.01)
    assert extrapolated_limit_pressure(V, V) is None  # linear: no limit in sight


def test_fold_pressure_of_a_quadratic_turning_point():
    """V(p) = V* − √(c (p* − p)) has dV/dp = √c / (2 √(p* − p)): the fold extrapolated from two
    rates is p* exactly; a stiffening path (rates falling) has no fold."""
    p_star, c = 169.4e3, 3e-12

    def rate(p):
        return np.sqrt(c) / (2.0 * np.sqrt(p_star - p))

    assert fold_pressure(150e3, rate(150e3), 160e3, rate(160e3)) == pytest.approx(p_star, rel=1e-12)
    assert fold_pressure(100e3, rate(100e3), 168e3, rate(168e3)) == pytest.approx(p_star, rel=1e-12)
    assert fold_pressure(10e3, 2.0, 20e3, 1.0) is None  # stiffening: no limit in sight
    assert fold_pressure(10e3, 1.0, 10e3, 2.0) is None  # no pressure increment
