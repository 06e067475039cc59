"""FEM-level checks of the extra laws: with their extra coefficients zero every law gives the
neo-Hookean curve (coarse box mesh, a few load steps), and a stiffening law deflects less."""

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem.material import NeoHooke
from fem.material_laws import Gent, MooneyRivlin, Ogden, Yeoh
from fem.sweep import SweepOptions, sweep_membrane

NH = NeoHooke.from_young_poisson(0.75e6, 0.499)
MU, K = NH.mu_pa, NH.kappa_pa


def _curve(mat):
    return sweep_membrane(quarter_box(3, 2, 1), mat, SweepOptions(dp_max_pa=60e3, dp_step_pa=20e3)).curve


@pytest.fixture(scope="module")
def nh_curve():
    return _curve(NH)


@pytest.mark.parametrize(
    "mat",
    [MooneyRivlin(MU / 2, 0.0, K), Yeoh(MU / 2, 0.0, 0.0, K), Ogden((MU,), (2.0,), K)],
    ids=["mooney_rivlin", "yeoh", "ogden"],
)
def test_law_with_zero_extra_coefficients_gives_the_neo_hookean_curve(mat, nh_curve):
    c = _curve(mat)
    np.testing.assert_array_equal(c.dp_pa, nh_curve.dp_pa)
    np.testing.assert_allclose(c.delta_max_m, nh_curve.delta_max_m, rtol=1e-9, atol=0)
    np.testing.assert_allclose(c.swept_volume_m3, nh_curve.swept_volume_m3, rtol=1e-9, atol=0)
    assert nh_curve.delta_max_m[-1] > 10e-6  # the test is at large deflection, not in the linear range


def test_stiffening_laws_deflect_less(nh_curve):
    """Yeoh with c20 > 0 and Gent with a small Jm stiffen with Ī₁: same small-load slope, less δ at 60 kPa."""
    for mat in (Yeoh(MU / 2, MU / 2, 0.0, K), Gent(MU, 1.0, K)):
        c = _curve(mat)
        assert c.delta_max_m[-1] < 0.98 * nh_curve.delta_max_m[-1]
