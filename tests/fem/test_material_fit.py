"""fem.material_fit: the least-squares fit recovers the coefficients of synthetic data generated
from a known law, exactly without noise and within its reported standard errors with noise."""

import numpy as np
import pytest

from fem.material_fit import fit_material, nominal_stress_pa

TRUE = {
    "neo_hookean": [0.6e6],
    "mooney_rivlin": [0.2e6, 0.1e6],
    "yeoh": [0.3e6, -0.015e6, 0.004e6],
    "gent": [0.6e6, 6.0],
    "ogden": [0.55e6, 0.05e6, 1.3, 5.0],
}


def _data(law, params, noise_pa=0.0, seed=0):
    rng = np.random.default_rng(seed)
    modes, lams = [], []
    for mode, top, n in (("uniaxial", 1.9, 18), ("equibiaxial", 1.5, 12), ("pure_shear", 1.7, 12)):
        lam = np.linspace(1.02, top, n)
        modes += [mode] * n
        lams.append(lam)
    lam = np.concatenate(lams)
    modes = np.array(modes)
    P = np.concatenate(
        [nominal_stress_pa(law, params, m, lam[modes == m]) for m in ("uniaxial", "equibiaxial", "pure_shear")]
    )
    return modes, lam, P + noise_pa * rng.standard_normal(P.size)


@pytest.mark.parametrize("law", list(TRUE))
def test_noise_free_data_are_recovered(law):
    fit = fit_material(law, *_data(law, TRUE[law]), terms=2)
    np.testing.assert_allclose(fit.values, TRUE[law], rtol=1e-5)
    assert fit.rms_residual_pa < 1e-4


@pytest.mark.parametrize("law", list(TRUE))
def test_noisy_data_are_recovered_within_three_standard_errors(law):
    fit = fit_material(law, *_data(law, TRUE[law], noise_pa=5e3, seed=1), terms=2)
    err = np.abs(fit.values - TRUE[law])
    assert np.all(err < 3 * fit.standard_errors), (fit.values, fit.standard_errors)
    assert fit.residual_sd_pa == pytest.approx(5e3, rel=0.3)  # s estimates the noise


def test_standard_errors_have_their_nominal_coverage():
    """Over 200 noisy replicates |error| < 1 SE in ≈ 68 % of cases per coefficient (Yeoh: linear
    in its coefficients, so the linearised covariance is exact)."""
    law = "yeoh"
    hits, n = np.zeros(3), 200
    for seed in range(n):
        fit = fit_material(law, *_data(law, TRUE[law], noise_pa=5e3, seed=100 + seed))
        hits += np.abs(fit.values - TRUE[law]) < fit.standard_errors
    assert np.all((hits / n > 0.58) & (hits / n < 0.78)), hits / n


def test_fit_small_strain_modulus_and_bad_input():
    modes, lam, P = _data("mooney_rivlin", TRUE["mooney_rivlin"])
    fit = fit_material("mooney_rivlin", modes, lam, P)
    assert fit.small_strain_shear_modulus_pa == pytest.approx(0.6e6, rel=1e-6)
    assert fit.material_coefficients() == pytest.approx({"c10_pa": 0.2e6, "c01_pa": 0.1e6}, rel=1e-6)
    with pytest.raises(ValueError, match="`mode` = 'shear'"):
        fit_material("yeoh", np.array(["shear"] * 5), lam[:5], P[:5])
    with pytest.raises(ValueError, match="need > 3"):
        fit_material("yeoh", modes[:3], lam[:3], P[:3])
    with pytest.raises(ValueError, match="`law`"):
        fit_material("arruda_boyce", modes, lam, P)
