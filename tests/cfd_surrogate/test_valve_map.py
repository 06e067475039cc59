"""ValveMap: validation, exact nodes, exact log-linear interpolation, no extrapolation."""

import numpy as np
import pytest

from cfd_surrogate.valve_map import ValveMap

OPENING = np.array([0.2, 0.4, 0.7, 1.0])
DP = np.array([5e3, 20e3, 80e3, 200e3])


def law(s, dp):
    """log Rv bilinear in (s, log ΔP): the interpolant must reproduce it everywhere."""
    return 3e13 * np.exp(-2.5 * (s - 1.0)) * (dp / 80e3) ** 0.4


@pytest.fixture
def vm():
    return ValveMap(OPENING, DP, law(OPENING[:, None], DP[None, :]), provenance={"source": "test"})


def test_nodes_round_trip_exactly(vm):
    for i, s in enumerate(OPENING):
        for j, dp in enumerate(DP):
            assert vm.rv(s, dp) == vm.rv_pa_s_per_m3[i, j]
    grid = vm.rv(OPENING[:, None], DP[None, :])
    assert np.array_equal(grid, vm.rv_pa_s_per_m3)


def test_log_linear_law_is_exact_between_nodes(vm):
    rng = np.random.default_rng(1)
    s = rng.uniform(0.2, 1.0, 50)
    dp = np.exp(rng.uniform(np.log(5e3), np.log(200e3), 50))
    np.testing.assert_allclose(vm.rv(s, dp), law(s, dp), rtol=1e-12)


def test_scalar_path_equals_array_path(vm):
    """Scalar queries take a plain-Python path; it must be the same interpolant."""
    rng = np.random.default_rng(3)
    s = rng.uniform(0.2, 1.0, 200)
    dp = np.exp(rng.uniform(np.log(5e3), np.log(200e3), 200))
    scalar = np.array([vm.rv(float(a), float(b)) for a, b in zip(s, dp)])
    np.testing.assert_allclose(scalar, vm.rv(s, dp), rtol=1e-13)
    np.testing.assert_allclose(scalar, law(s, dp), rtol=1e-12)
    assert isinstance(vm.rv(0.3, 30e3), float)


def test_interpolation_stays_between_neighbours():
    """Any positive table: values between nodes lie within the surrounding node values."""
    rng = np.random.default_rng(2)
    rv = np.exp(rng.uniform(28, 34, (OPENING.size, DP.size)))
    vm = ValveMap(OPENING, DP, rv)
    s, dp = 0.55, 40e3
    box = rv[1:3, 1:3]
    assert box.min() <= vm.rv(s, dp) <= box.max()


@pytest.mark.parametrize(
    "s, dp, match",
    [
        (1.2, 80e3, r"opening = 1\.2 outside the table range \[0\.2, 1\]"),
        (0.1, 80e3, r"opening = 0\.1 outside the table range \[0\.2, 1\]"),
        (0.5, 300e3, r"dP = 300 kPa outside the table range \[5, 200\] kPa"),
        (0.5, 1e3, r"dP = 1 kPa outside the table range \[5, 200\] kPa"),
        (float("nan"), 80e3, r"opening = nan"),
        (0.5, float("nan"), r"dP = nan"),
    ],
)
def test_refuses_to_extrapolate(vm, s, dp, match):
    with pytest.raises(ValueError, match=match):
        vm.rv(s, dp)


def test_array_query_outside_is_refused(vm):
    with pytest.raises(ValueError, match="opening = 0.1"):
        vm.rv(np.array([0.5, 0.1]), 80e3)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(opening=[0.2, 0.2, 0.7, 1.0]), r"`opening` must be strictly ascending"),
        (dict(opening=[0.0, 0.4, 0.7, 1.0]), r"`opening` value 0 is outside the allowed range 0 < opening ≤ 1"),
        (dict(opening=[0.2, 0.4, 0.7, 1.1]), r"`opening` value 1.1 is outside"),
        (dict(dp_pa=[5e3, 20e3, 10e3, 200e3]), r"`dp_pa` must be strictly ascending"),
        (dict(dp_pa=[0.0, 20e3, 80e3, 200e3]), r"`dp_pa` value 0 Pa is outside the allowed range"),
        (dict(rv_pa_s_per_m3=np.ones((3, 4))), r"shape \(3, 4\), expected"),
    ],
)
def test_construction_is_validated(kwargs, match):
    args = dict(opening=OPENING, dp_pa=DP, rv_pa_s_per_m3=np.ones((4, 4)))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ValveMap(**args)


@pytest.mark.parametrize("bad", [-1.0, 0.0, np.nan, np.inf])
def test_values_must_be_finite_and_positive(bad):
    rv = np.ones((4, 4))
    rv[2, 1] = bad
    with pytest.raises(ValueError, match=r"rv_pa_s_per_m3`\[2, 1\]"):
        ValveMap(OPENING, DP, rv)


def test_arrays_are_read_only(vm):
    with pytest.raises(ValueError):
        vm.rv_pa_s_per_m3[0, 0] = 1.0
    assert vm.shape == (4, 4)
