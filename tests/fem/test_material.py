"""Material-point checks of fem.material (no mesh): finite differences and analytic limits."""

import numpy as np
import pytest

from fem.material import NeoHooke, cofactor, cofactor_derivative, determinant, inverse_transpose

MAT = NeoHooke.from_young_poisson(0.75e6, 0.45)  # κ/μ ≈ 10: volumetric and isochoric terms both visible


def _random_F(seed: int, n: int = 5, amplitude: float = 0.15) -> np.ndarray:
    """A batch (3, 3, n, 1) of well-conditioned deformation gradients with det F > 0."""
    rng = np.random.default_rng(seed)
    F = np.eye(3)[:, :, None, None] + amplitude * rng.standard_normal((3, 3, n, 1))
    assert np.all(determinant(F) > 0.3)
    return F


def _fd_gradient(fun, F, h):
    """Central-difference derivative of fun(F) (shape S + batch) w.r.t. F: shape S + (3, 3) + batch."""
    cols = []
    for k in range(3):
        for L in range(3):
            dF = np.zeros_like(F)
            dF[k, L] = h
            cols.append((fun(F + dF) - fun(F - dF)) / (2 * h))
    out = np.stack(cols, axis=0)  # (9, *S, *batch)
    nbatch = F.ndim - 2
    nS = out.ndim - 1 - nbatch
    out = np.moveaxis(out, 0, nS)  # (*S, 9, *batch)
    return out.reshape(out.shape[:nS] + (3, 3) + out.shape[nS + 1 :])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stress_is_central_difference_of_energy(seed):
    F = _random_F(seed)
    P_fd = _fd_gradient(MAT.energy, F, 1e-6)
    np.testing.assert_allclose(MAT.stress(F), P_fd, rtol=1e-6, atol=1e-6 * MAT.mu_pa)


@pytest.mark.parametrize("seed", [3, 4])
def test_tangent_is_central_difference_of_stress(seed):
    F = _random_F(seed)
    A_fd = _fd_gradient(MAT.stress, F, 1e-6)
    np.testing.assert_allclose(MAT.tangent(F), A_fd, rtol=1e-6, atol=1e-6 * MAT.kappa_pa)


def test_isochoric_tangent_and_cofactor_derivative_by_fd():
    F = _random_F(5)
    np.testing.assert_allclose(
        MAT.isochoric_tangent(F), _fd_gradient(MAT.isochoric_stress, F, 1e-6), rtol=1e-6, atol=1e-6 * MAT.mu_pa
    )
    np.testing.assert_allclose(cofactor(F), _fd_gradient(determinant, F, 1e-6), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(cofactor_derivative(F), _fd_gradient(cofactor, F, 1e-6), atol=1e-8)
    np.testing.assert_allclose(
        inverse_transpose(F),
        np.moveaxis(np.linalg.inv(np.moveaxis(F, (0, 1), (-2, -1))), (-1, -2), (0, 1)),
        rtol=1e-12,
        atol=1e-12,
    )


def test_tangent_is_major_symmetric():
    A = MAT.tangent(_random_F(6))
    np.testing.assert_allclose(A, np.einsum("iJkL...->kLiJ...", A), rtol=1e-12, atol=1e-6)


def test_stress_free_reference():
    F = np.eye(3)[:, :, None, None]
    assert np.allclose(MAT.energy(F), 0.0, atol=1e-12 * MAT.mu_pa)
    assert np.allclose(MAT.stress(F), 0.0, atol=1e-12 * MAT.mu_pa)


def test_small_strain_hooke_limit():
    """𝔸(I) = μ(δ_ik δ_jl + δ_il δ_jk) + (κ − 2μ/3) δ_ij δ_kl: isotropic Hooke with the same μ, κ."""
    F = np.eye(3)[:, :, None, None]
    d = np.eye(3)
    mu, kappa = MAT.mu_pa, MAT.kappa_pa
    hooke = mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)) + (kappa - 2 * mu / 3) * np.einsum(
        "ij,kl->ijkl", d, d
    )
    np.testing.assert_allclose(MAT.tangent(F)[..., 0, 0], hooke, atol=1e-9 * kappa)
    # and E, ν round-trip through μ, κ
    assert MAT.young_pa == pytest.approx(0.75e6, rel=1e-12)
    assert MAT.poisson == pytest.approx(0.45, rel=1e-12)


def _uniaxial_p11(material: NeoHooke, stretch: float) -> float:
    """P11 in uniaxial tension: solve the lateral stretch for P22 = P33 = 0 (Newton, scalar)."""
    lat = stretch**-0.5
    for _ in range(50):

        def p22(b):
            F = np.diag([stretch, b, b])[:, :, None]
            return material.stress(F)[1, 1, 0]

        h = 1e-7
        step = p22(lat) / ((p22(lat + h) - p22(lat - h)) / (2 * h))
        lat -= step
        if abs(step) < 1e-14:
            break
    return float(material.stress(np.diag([stretch, lat, lat])[:, :, None])[0, 0, 0])


@pytest.mark.parametrize("stretch", [0.7, 1.5, 2.5])
def test_incompressible_uniaxial_limit(stretch):
    """As κ/μ → ∞, P11 → μ (λ − λ⁻²) (incompressible neo-Hooke, Holzapfel 2000, eq. 6.144)."""
    mu = 0.25e6
    exact = mu * (stretch - stretch**-2)
    err = [abs(_uniaxial_p11(NeoHooke(mu, r * mu), stretch) - exact) / abs(exact) for r in (1e2, 1e4)]
    assert err[1] < 1e-3, err
    assert err[1] < err[0]  # converges to the incompressible limit as κ grows


@pytest.mark.parametrize(
    "young, poisson, name",
    [
        (0.75e6, 0.5, "poisson"),
        (0.75e6, 0.0, "poisson"),
        (0.75e6, 0.6, "poisson"),
        (-1.0, 0.3, "young_pa"),
        (0.0, 0.3, "young_pa"),
    ],
)
def test_bad_moduli_are_rejected_with_the_parameter_name(young, poisson, name):
    with pytest.raises(ValueError, match=f"`{name}`.*allowed range"):
        NeoHooke.from_young_poisson(young, poisson)


def test_bad_mu_kappa_rejected():
    with pytest.raises(ValueError, match="`kappa_pa`"):
        NeoHooke(1e5, -1.0)
