"""cfd_surrogate.valve_kernel: the set-up-once series flow and its vectorised root find give
the numbers of the valve's per-call scalar path (which tests/cfd_surrogate/test_valve.py checks
against independent root finds and textbook limits)."""

import itertools

import numpy as np
import pytest

from cfd_surrogate.channel import channel_resistance
from cfd_surrogate.gas import P_ATM_PA, Gas
from cfd_surrogate.valve import PoppetValve

RI_EQ2 = channel_resistance(3e-3, 1e-4, 1e-4, Gas().viscosity_pa_s)


@pytest.mark.parametrize(
    "slip,channel_after,ri", list(itertools.product([False, True], [True, False], [0.0, RI_EQ2, 1.57e12]))
)
def test_array_and_scalar_kernels_equal_the_valve_scalar_path(slip, channel_after, ri):
    valve = PoppetValve(4e-6, 1.8e-6, slip=slip)
    # forward and reverse, choked (p_up > 1.9 p_down) and not, near equal pressures, equal pressures
    p = np.concatenate([np.linspace(0.3 * P_ATM_PA, 5e5, 60), [P_ATM_PA, P_ATM_PA * (1 + 1e-9), 1e6]])
    for s in (0.01, 0.2, 1.0):
        k = valve.flow_kernel(s, ri_pa_s_per_m3=ri, channel_after=channel_after)
        for p_up, p_down in ((p, np.full(p.shape, P_ATM_PA)), (np.full(p.shape, P_ATM_PA), p), (2e5, p)):
            p_up, p_down = np.broadcast_arrays(p_up, p_down)
            ref = np.array(
                [
                    valve.mass_flow_kg_s(float(a), float(b), s, ri_pa_s_per_m3=ri, channel_after=channel_after)
                    for a, b in zip(p_up, p_down)
                ]
            )
            got = k.array(p_up, p_down)
            assert np.all(np.sign(got) == np.sign(ref))
            np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0.0)
            assert [k.scalar(float(a), float(b)) for a, b in zip(p_up, p_down)] == ref.tolist()
            assert valve.mass_flow_kg_s(
                p_up, p_down, s, ri_pa_s_per_m3=ri, channel_after=channel_after
            ) == pytest.approx(got, rel=1e-12, abs=0.0)


def test_kernel_rejects_what_the_valve_rejects():
    k = PoppetValve(4e-6, 1.8e-6).flow_kernel(0.5)
    with pytest.raises(ValueError, match="`p_down_pa` = 0.0"):
        k.scalar(2e5, 0.0)
    with pytest.raises(ValueError, match="`p_up_pa` = nan"):
        k.array(np.array([2e5, np.nan]), P_ATM_PA)
    with pytest.raises(ValueError, match="`opening` = 1.5"):
        PoppetValve(4e-6, 1.8e-6).flow_kernel(1.5)
