"""The load steps after a valve has closed (fem.curve.grown_targets): doubling from the output
step to the largest step, then the coarse grid of that size, shared by runs that switch at
different pressures, ending on dp_max; and its refusals."""

from __future__ import annotations

import numpy as np
import pytest

from fem.curve import grown_targets, pressure_targets


def test_steps_double_to_the_coarse_grid_then_follow_it():
    t = grown_targets(10e3, 80e3, 2.5e3, 10e3)
    np.testing.assert_allclose(t, [15e3, 20e3, 30e3, 40e3, 50e3, 60e3, 70e3, 80e3])
    steps = np.diff(np.concatenate(([10e3], t)))
    assert steps.max() <= 10e3 * (1 + 1e-12)
    assert np.all(np.diff(steps[:2]) >= 0)  # no step shrinks before the coarse grid


@pytest.mark.parametrize("start", [0.0, 2.5e3, 7.5e3, 9.375e3, 12.5e3, 19e3, 33.75e3])
def test_every_start_ends_on_dp_max_on_the_shared_coarse_grid(start):
    t = grown_targets(start, 80e3, 2.5e3, 10e3)
    coarse = pressure_targets(80e3, 10e3)
    assert t[0] > start and np.all(np.diff(t) > 0) and t[-1] == 80e3
    steps = np.diff(np.concatenate(([start], t)))
    assert steps.min() >= 2.5e3 * (1 - 1e-12) and steps.max() <= 10e3 * (1 + 1e-12)
    # above the first coarse point at least one step away, every target is a coarse point
    first = coarse[coarse >= start + 2.5e3][0]
    np.testing.assert_allclose(t[t >= first], coarse[coarse >= first])


def test_a_largest_step_equal_to_the_step_keeps_the_output_grid():
    np.testing.assert_allclose(grown_targets(10e3, 30e3, 5e3, 5e3), [15e3, 20e3, 25e3, 30e3])


def test_a_start_just_below_dp_max_ends_there():
    np.testing.assert_allclose(grown_targets(79e3, 80e3, 2.5e3, 10e3), [80e3])


@pytest.mark.parametrize(
    "args, match",
    [
        ((80e3, 80e3, 2.5e3, 10e3), "`p_start_pa` = 80000.0 is outside the allowed range"),
        ((-1.0, 80e3, 2.5e3, 10e3), "`p_start_pa` = -1.0 is outside the allowed range"),
        ((0.0, 80e3, 2.5e3, 1e3), "`dp_step_max_pa` = 1000.0 is outside the allowed range: ≥ dp_step_pa"),
        ((0.0, 80e3, 0.0, 1e3), "`dp_step_max_pa` = 1000.0 is outside the allowed range"),
    ],
)
def test_bad_arguments_are_refused(args, match):
    with pytest.raises(ValueError, match=match):
        grown_targets(*args)
