"""Helpers shared by the tests of several coupling modules."""

import numpy as np

from fem.curve import MembraneCurve


def contact_curve(dp_max_pa=40e3, contact=True):
    """A 9-point membrane curve to `dp_max_pa` whose δmax plateaus at a ceiling at 10 µm (with a dip
    within the penetration bound); a contact curve by its provenance unless `contact` is False."""
    dp = np.linspace(0.0, dp_max_pa, 9)
    delta = np.minimum(10e-6, 3e-9 * dp)  # held by the ceiling at 10 µm
    delta[-2] += 1e-9  # a dip within the penetration bound
    vol = 1e-15 * np.sqrt(dp / 1e3)
    prov = {"contact": "ChannelCeiling"} if contact else {}
    return MembraneCurve(dp_pa=dp, delta_max_m=delta, swept_volume_m3=vol, provenance=prov)


def same_cases(a, b):
    """Assert that two response studies have the same cases, transients, times and channel resistance."""
    assert [(c.opening, c.supply_pa, c.direction) for c in a.cases] == [
        (c.opening, c.supply_pa, c.direction) for c in b.cases
    ]
    for x, y in zip(a.cases, b.cases):
        assert x.error == y.error and x.times == y.times
        if x.transient is not None:
            np.testing.assert_array_equal(x.transient.p2_gauge_pa, y.transient.p2_gauge_pa)
            np.testing.assert_array_equal(x.transient.t_s, y.transient.t_s)
    assert a.rw_pa_s_per_m3 == b.rw_pa_s_per_m3
