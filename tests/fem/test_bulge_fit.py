"""fem.bulge_fit: the modulus scaling is exact (against FEM solves at the scaled moduli, for
neo-Hookean and for a non-neo-Hookean law), and the inverse fit recovers a known E."""

import numpy as np
import pytest
from _fem_testmesh import quarter_box

from fem.bulge_fit import fit_modulus, fit_shape_and_modulus, scale_curve
from fem.material import NeoHooke
from fem.material_laws import Yeoh, scaled_material
from fem.sweep import SweepOptions, sweep_membrane

E0, NU = 0.75e6, 0.499
MESH = quarter_box(3, 2, 1)


def _curve(mat, dp_max, step):
    return sweep_membrane(MESH, mat, SweepOptions(dp_max_pa=dp_max, dp_step_pa=step)).curve


@pytest.mark.parametrize(
    "mat", [NeoHooke.from_young_poisson(E0, NU), Yeoh(0.12e6, 0.03e6, 0.002e6, 1.2e8)], ids=["neo_hookean", "yeoh"]
)
def test_scaling_equals_the_fem_solve_at_the_scaled_moduli(mat):
    s = 1.6
    base = _curve(mat, 37.5e3, 12.5e3)
    direct = _curve(scaled_material(mat, s), 60e3, 20e3)
    scaled = scale_curve(base, s)
    np.testing.assert_allclose(scaled.dp_pa, direct.dp_pa, rtol=1e-14)
    np.testing.assert_allclose(scaled.delta_max_m, direct.delta_max_m, rtol=1e-7, atol=1e-13)
    np.testing.assert_allclose(scaled.swept_volume_m3, direct.swept_volume_m3, rtol=1e-7, atol=1e-22)


def test_inverse_fit_recovers_a_known_modulus():
    base = _curve(NeoHooke.from_young_poisson(E0, NU), 80e3, 2.5e3)
    true_E = 1.2e6
    data = _curve(NeoHooke.from_young_poisson(true_E, NU), 100e3, 10e3)
    fit = fit_modulus(base, data.dp_pa, data.delta_max_m)
    assert fit.scale * E0 == pytest.approx(true_E, rel=2e-4)
    assert fit.rms_residual_m < 1e-3 * data.delta_max_m.max()
    assert not fit.at_bound
    # the curve against itself: scale 1, zero residual
    self_fit = fit_modulus(base, base.dp_pa, base.delta_max_m)
    assert self_fit.scale == pytest.approx(1.0, abs=1e-8) and self_fit.rms_residual_m < 1e-8 * base.delta_max_m.max()
    # data beyond the reach of the curve at any allowed scale are an error
    with pytest.raises(ValueError, match="cannot reach"):
        fit_modulus(base, [0, 1e9], [0, 1e-4], scale_bounds=(0.1, 10))


def test_shape_and_modulus_fit_recovers_a_yeoh_shape():
    """Yeoh (c10, c20): the shape c20/c10 by FEM solves, the modulus by scaling."""
    kappa = 1.2e8

    def solve(r):
        return _curve(Yeoh(0.125e6, 0.125e6 * r, 0.0, kappa * (1 + 0 * r)), 60e3, 5e3)

    true = Yeoh(0.2e6, 0.2e6 * 0.3, 0.0, kappa * 1.6)
    data = _curve(true, 80e3, 10e3)
    fit = fit_shape_and_modulus(solve, data.dp_pa, data.delta_max_m, (0.0, 1.0), xatol=2e-3)
    assert fit.shape == pytest.approx(0.3, abs=0.02)
    assert fit.modulus.scale == pytest.approx(1.6, rel=5e-3)
    assert fit.n_solves <= 14
