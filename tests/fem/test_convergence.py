"""Verification of the three-grid procedure (fem.convergence).

References: exact power laws f(h) = f0 + C h^p (Richardson extrapolation is exact for them) and
the published worked example of Celik et al. 2008 (J. Fluids Eng. 130, 078001), Table 1,
column φ1..φ3 = 6.063, 5.972, 5.863 on N = 18000, 8000, 4500 cells (2-D):
p = 1.53, φ_ext^21 = 6.1685, e_a^21 = 1.5 %, e_ext^21 = 1.7 %, GCI_fine^21 = 2.2 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from fem import convergence as fc


def _power_law(h, f0, c, p):
    return f0 + c * np.asarray(h, dtype=float) ** p


@pytest.mark.parametrize("p_true", [1.0, 2.0, 3.3])
def test_constant_ratio_recovers_order_and_limit_exactly(p_true):
    r = 2**0.5
    h = np.array([1.0, r, r * r]) * 0.1
    f1, f2, f3 = _power_law(h, 7.5, 3.0, p_true)
    p = fc.observed_order(f1, f2, f3, r)
    # the textbook form ln((f3 − f2)/(f2 − f1))/ln r, written out independently
    assert p == pytest.approx(np.log((f3 - f2) / (f2 - f1)) / np.log(r), rel=1e-12)
    assert p == pytest.approx(p_true, rel=1e-10)
    assert fc.richardson_extrapolate(f1, f2, r, p) == pytest.approx(7.5, rel=1e-12)


def test_unequal_ratios_recover_order_and_limit():
    # r21 ≠ r32: Celik's fixed-point iteration for q(p)
    h1, r21, r32 = 0.02, 1.5, 1.3
    h = np.array([h1, h1 * r21, h1 * r21 * r32])
    f1, f2, f3 = _power_law(h, -2.0, 40.0, 1.7)
    est = fc.three_grid_estimate(f1, f2, f3, r21, r32)
    assert est.order == pytest.approx(1.7, rel=1e-9)
    assert est.extrapolated == pytest.approx(-2.0, rel=1e-9)
    assert est.kind == fc.MONOTONE


def test_arrays_per_pressure_and_gci_is_fs_times_true_error():
    # one quantity at 5 "pressures", each with its own limit, constant and order
    f0 = np.array([0.0, 1e-5, 3e-5, 6e-5, 1e-4])
    c = np.array([0.0, 2e-3, -5e-3, 1e-2, 2e-2])
    p_true = np.array([2.0, 2.0, 1.5, 2.5, 3.0])
    r = 1.5
    h = np.array([0.1, 0.15, 0.225])[:, None]
    f1, f2, f3 = _power_law(h, f0, c, p_true)
    est = fc.three_grid_estimate(f1, f2, f3, r)
    assert est.kind[0] == fc.EXACT and est.gci[0] == 0.0 and est.extrapolated[0] == 0.0
    np.testing.assert_allclose(est.order[1:], p_true[1:], rtol=1e-9)
    np.testing.assert_allclose(est.extrapolated[1:], f0[1:], rtol=1e-9)
    # for an exact power law the GCI is Fs × the true relative error of the fine grid
    true_rel = np.abs((f1[1:] - f0[1:]) / f1[1:])
    np.testing.assert_allclose(est.gci[1:], 1.25 * true_rel, rtol=1e-9)
    np.testing.assert_allclose(est.rel_error_extrap[1:], np.abs((f0[1:] - f1[1:]) / f0[1:]), rtol=1e-9)
    # and the medium-grid GCI is Fs × the true relative error of the medium grid
    np.testing.assert_allclose(est.gci_medium[1:], 1.25 * np.abs((f2[1:] - f0[1:]) / f2[1:]), rtol=1e-9)


def test_celik_2008_table1_worked_example():
    n1, n2, n3 = 18000, 8000, 4500  # cells of the 2-D grids
    r21, r32 = (n1 / n2) ** 0.5, (n2 / n3) ** 0.5  # h = (A/N)^(1/2), Celik eq 1 in 2-D
    est = fc.three_grid_estimate(6.063, 5.972, 5.863, r21, r32)
    # published values, to the digits printed in Celik et al. 2008, Table 1
    assert round(r21, 3) == 1.5 and round(r32, 3) == 1.333
    assert round(float(est.order), 2) == 1.53
    assert round(float(est.extrapolated), 4) == 6.1685
    assert round(100 * float(est.rel_error_approx), 1) == 1.5
    assert round(100 * float(est.rel_error_extrap), 1) == 1.7
    assert round(100 * float(est.gci), 1) == 2.2


def test_oscillatory_and_divergent_are_flagged():
    # oscillatory: the medium grid under both neighbours
    kind = fc.convergence_kind(6.0042, 5.9624, 6.0909)
    assert kind == fc.OSCILLATORY
    est = fc.three_grid_estimate(6.0042, 5.9624, 6.0909, 1.5)
    assert est.kind == fc.OSCILLATORY and np.isfinite(est.order)
    # divergent: differences grow with refinement
    assert fc.convergence_kind(1.0, 1.2, 1.3) == fc.DIVERGENT
    assert np.isnan(fc.observed_order(1.0, 1.2, 1.3, 1.5))
    est = fc.three_grid_estimate(1.0, 1.2, 1.3, 1.5)
    assert np.isnan(est.gci) and np.isnan(est.extrapolated)
    # medium and coarse equal but fine different: divergent, not a division by zero
    assert fc.convergence_kind(1.0, 1.2, 1.2) == fc.DIVERGENT


def test_bad_ratios_raise():
    with pytest.raises(ValueError, match="r21"):
        fc.observed_order(1.0, 1.1, 1.3, 1.0)
    with pytest.raises(ValueError, match="r32"):
        fc.three_grid_estimate(1.0, 1.1, 1.3, 1.5, 0.9)
    with pytest.raises(ValueError, match="safety_factor"):
        fc.gci_fine(1.0, 1.1, 1.5, 2.0, safety_factor=0.5)


def _synthetic_study(p=2.0, c=-0.05, levels=(0, 1, 2, 3, 4), oscillate_level=None):
    r = 2**0.5
    h = 1e-5 / r ** np.asarray(levels, dtype=float)
    dp = np.array([0.0, 20e3, 50e3, 80e3])
    delta0 = np.array([0.0, 30e-6, 60e-6, 90e-6])
    delta = delta0 * (1 + c * (h[:, None] / h[0]) ** p)
    vol = 2 * delta * 1e-7 * 0.4
    if oscillate_level is not None:
        i = list(levels).index(oscillate_level)
        delta[i] = delta[i - 1] - 0.5 * (delta[i - 1] - delta[i - 2])  # step back: R < 0
    return fc.study_from_values(
        levels, n_tets=6 * (2 ** np.arange(len(levels))), h_rep_m=h, dp_pa=dp, delta_max_m=delta, volume_m3=vol
    )


def test_cheapest_level_meets_tolerance_and_is_the_coarsest():
    res = _synthetic_study()
    level, why = fc.cheapest_level(res, dp_pa=80e3, tolerance=0.005)
    # independent: for an exact power law the band of level ℓ (fine or medium grid of a triple)
    # is 1.25 × its true relative error, |c|·(h_ℓ/h_0)^p/|1 + c (h_ℓ/h_0)^p|
    r = 2**0.5
    expect = [l for l in (1, 2, 3, 4) if 1.25 * 0.05 * r ** (-2 * l) / (1 - 0.05 * r ** (-2 * l)) <= 0.005]
    assert level == expect[0], why
    assert "GCI" in why
    bands = fc.level_gci(res)
    assert 0 not in bands and set(bands) == {1, 2, 3, 4}
    assert "medium grid of levels 0-1-2" in bands[1][3]
    j = res.index_of_pressure(80e3)
    assert bands[level][0][j] <= 0.005
    assert bands[level - 1][0][j] > 0.005 if level - 1 in bands else True


def test_cheapest_level_skips_oscillatory_triples_and_reports_none():
    res = _synthetic_study(c=-0.5, levels=(0, 1, 2, 3))
    level, why = fc.cheapest_level(res, tolerance=0.005)
    assert level is None and "no level" in why
    res = _synthetic_study(c=-0.001, levels=(0, 1, 2, 3), oscillate_level=2)
    assert res.delta[2].kind[3] == fc.OSCILLATORY
    level, why = fc.cheapest_level(res, tolerance=0.5)
    assert level not in (1, 2), why  # their bands come from the oscillating triple 0-1-2
    assert level is None or fc.level_gci(res)[level][1][3] == fc.MONOTONE, why
    with pytest.raises(ValueError, match="dp_pa"):
        fc.cheapest_level(res, dp_pa=81e3)


def test_study_needs_three_levels_and_refining_sizes():
    with pytest.raises(ValueError, match="levels"):
        fc.study_from_values((0, 1), [1, 2], [2.0, 1.0], [0.0], [[0.0], [0.0]], [[0.0], [0.0]])
    with pytest.raises(ValueError, match="h_rep_m"):
        fc.study_from_values((0, 1, 2), [1, 2, 3], [1.0, 2.0, 0.5], [0.0], np.zeros((3, 1)), np.zeros((3, 1)))
