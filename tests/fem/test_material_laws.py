"""Material-point checks of fem.material_laws (no mesh): finite differences of the energy, the
small-strain Hooke limit, incompressible homogeneous tests against their closed forms, and the
reduction of every law to neo-Hookean when its extra coefficients vanish."""

import numpy as np
import pytest

from fem.material import NeoHooke, cofactor, determinant, kappa_from_poisson
from fem.material_fit import nominal_stress_pa
from fem.material_laws import Gent, MooneyRivlin, Ogden, Yeoh, make_material, scaled_material
from tests.fem.test_material import _fd_gradient, _random_F

NU = 0.45  # κ/μ ≈ 10: volumetric and isochoric parts both visible
MU = 0.6e6

LAWS = {
    "mooney_rivlin": MooneyRivlin(0.2e6, 0.1e6, kappa_from_poisson(MU, NU)),
    "yeoh": Yeoh(0.3e6, -0.02e6, 0.004e6, kappa_from_poisson(MU, NU)),
    "gent": Gent(MU, 4.0, kappa_from_poisson(MU, NU)),
    "ogden1": Ogden((MU,), (3.5,), kappa_from_poisson(MU, NU)),
    "ogden2": Ogden((0.5e6, 0.1e6), (1.3, 5.0), kappa_from_poisson(MU, NU)),
    "ogden_neg": Ogden((0.7e6, -0.1e6), (2.5, -2.0), kappa_from_poisson(MU, NU)),
}
IDS = list(LAWS)


def _special_F():
    """F = I, a repeated-eigenvalue stretch and a nearly repeated one (the spectral tangent's hard cases)."""
    Fs = [
        np.eye(3),
        np.diag([1.2, 1.2, 0.8]),
        np.diag([1.1, 1.1 + 1e-7, 0.9]),
        np.array([[1.1, 0.05, 0.0], [0.05, 1.1, 0.0], [0.0, 0.0, 0.85]]),
    ]
    return np.stack(Fs, axis=-1)[:, :, :, None]


@pytest.mark.parametrize("name", IDS)
@pytest.mark.parametrize("seed", [0, 1])
def test_stress_is_central_difference_of_energy(name, seed):
    mat = LAWS[name]
    for F in (_random_F(seed), _special_F()):
        np.testing.assert_allclose(mat.stress(F), _fd_gradient(mat.energy, F, 1e-6), rtol=1e-6, atol=1e-6 * mat.mu_pa)
        np.testing.assert_allclose(
            mat.isochoric_stress(F), _fd_gradient(mat.isochoric_energy, F, 1e-6), rtol=1e-6, atol=1e-6 * mat.mu_pa
        )


@pytest.mark.parametrize("name", IDS)
@pytest.mark.parametrize("seed", [2, 3])
def test_tangent_is_central_difference_of_stress(name, seed):
    mat = LAWS[name]
    for F in (_random_F(seed), _special_F()):
        np.testing.assert_allclose(
            mat.tangent(F), _fd_gradient(mat.stress, F, 1e-6), rtol=1e-6, atol=1e-6 * mat.kappa_pa
        )
        A = mat.isochoric_tangent(F)
        np.testing.assert_allclose(A, _fd_gradient(mat.isochoric_stress, F, 1e-6), rtol=1e-6, atol=1e-6 * mat.mu_pa)
        np.testing.assert_allclose(A, np.einsum("iJkL...->kLiJ...", A), rtol=1e-12, atol=1e-9 * mat.mu_pa)


@pytest.mark.parametrize("name", IDS)
def test_small_strain_limit_is_hooke_with_the_laws_shear_modulus(name):
    mat = LAWS[name]
    F = np.eye(3)[:, :, None]
    d = np.eye(3)
    mu, kappa = mat.mu_pa, mat.kappa_pa
    hooke = mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)) + (kappa - 2 * mu / 3) * np.einsum(
        "ij,kl->ijkl", d, d
    )
    np.testing.assert_allclose(mat.tangent(F)[..., 0], hooke, atol=1e-9 * kappa)
    assert np.allclose(mat.energy(F), 0.0, atol=1e-12 * mu) and np.allclose(mat.stress(F), 0.0, atol=1e-9 * mu)
    assert mat.poisson == pytest.approx(NU, rel=1e-12)


def _params(mat):
    if isinstance(mat, MooneyRivlin):
        return "mooney_rivlin", [mat.c10_pa, mat.c01_pa]
    if isinstance(mat, Yeoh):
        return "yeoh", [mat.c10_pa, mat.c20_pa, mat.c30_pa]
    if isinstance(mat, Gent):
        return "gent", [mat.mu_pa, mat.jm]
    return "ogden", list(mat.mu_terms_pa) + list(mat.alpha)


@pytest.mark.parametrize("name", IDS)
@pytest.mark.parametrize("mode", ["uniaxial", "equibiaxial", "pure_shear"])
def test_incompressible_homogeneous_stress_matches_closed_form(name, mode):
    """Isochoric tensor stress + the Lagrange pressure that frees the lateral face, at J = 1,
    against the hand-derived closed forms of fem.material_fit."""
    mat = LAWS[name]
    lams = np.array([0.8, 1.05, 1.3, 1.6]) if mode != "equibiaxial" else np.array([0.9, 1.1, 1.25])
    diag = {
        "uniaxial": lambda l: (l, l**-0.5, l**-0.5),
        "equibiaxial": lambda l: (l, l, l**-2),
        "pure_shear": lambda l: (l, 1.0, 1.0 / l),
    }[mode]
    F = np.stack([np.diag(diag(l)) for l in lams], axis=-1)
    assert np.allclose(determinant(F), 1.0)
    P_iso, cof = mat.isochoric_stress(F), cofactor(F)
    p = -P_iso[2, 2] / cof[2, 2]  # traction-free thickness direction
    P11 = P_iso[0, 0] + p * cof[0, 0]
    law, params = _params(mat)
    np.testing.assert_allclose(P11, nominal_stress_pa(law, params, mode, lams), rtol=1e-10, atol=1e-6)


def test_every_law_reduces_to_neo_hookean():
    nh = NeoHooke(MU, kappa_from_poisson(MU, NU))
    k = nh.kappa_pa
    reduced = [
        MooneyRivlin(MU / 2, 0.0, k),
        Yeoh(MU / 2, 0.0, 0.0, k),
        Ogden((MU,), (2.0,), k),
        Ogden((0.4 * MU, 0.6 * MU), (2.0, 2.0), k),
    ]
    F = _random_F(7)
    for mat in reduced:
        assert mat.mu_pa == pytest.approx(MU, rel=1e-15)
        np.testing.assert_allclose(mat.energy(F), nh.energy(F), rtol=1e-12)
        np.testing.assert_allclose(mat.stress(F), nh.stress(F), rtol=1e-11, atol=1e-9 * MU)
        np.testing.assert_allclose(mat.tangent(F), nh.tangent(F), rtol=1e-11, atol=1e-9 * MU)
    gent = Gent(MU, 1e9, k)  # Jm → ∞: neo-Hookean to O((Ī₁ − 3)/Jm)
    np.testing.assert_allclose(gent.tangent(F), nh.tangent(F), rtol=1e-8, atol=1e-8 * MU)


def test_make_material_and_scaling():
    m = make_material("yeoh", NU, c10_pa=0.3e6, c20_pa=-1e4, c30_pa=1e3)
    assert m.mu_pa == 0.6e6 and m.poisson == pytest.approx(NU, rel=1e-12)
    nh = make_material("neo_hookean", 0.499, mu_pa=0.25e6)
    ref = NeoHooke.from_young_poisson(2 * 0.25e6 * 1.499, 0.499)
    assert isinstance(nh, NeoHooke) and nh.mu_pa == pytest.approx(ref.mu_pa, rel=1e-14)
    assert nh.kappa_pa == pytest.approx(ref.kappa_pa, rel=1e-14)
    s = scaled_material(LAWS["ogden2"], 2.0)
    F = _random_F(8)
    np.testing.assert_allclose(s.stress(F), 2.0 * LAWS["ogden2"].stress(F), rtol=1e-13)
    with pytest.raises(ValueError, match="c30_pa"):
        make_material("yeoh", NU, c10_pa=1.0, c20_pa=0.0)
    with pytest.raises(ValueError, match="`c02_pa` is not a coefficient"):
        make_material("mooney_rivlin", NU, c10_pa=1.0, c01_pa=0.0, c02_pa=0.0)
    with pytest.raises(ValueError, match="law"):
        make_material("arruda_boyce", NU, mu_pa=1.0)
    with pytest.raises(ValueError, match="μ·α > 0"):
        Ogden((1.0, 1.0), (2.0, -2.0), 1.0)
    with pytest.raises(ValueError, match="jm"):
        Gent(1.0, 0.0, 1.0)


def test_gent_beyond_its_limit_is_nan_not_an_error():
    g = Gent(MU, 0.5, kappa_from_poisson(MU, NU))
    F = np.diag([2.0, 0.7, 0.7])[:, :, None]
    assert np.isnan(g.energy(F)).all() and np.isnan(g.stress(F)).all()
