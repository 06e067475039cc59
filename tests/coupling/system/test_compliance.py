"""Membrane laws (coupling/compliance.py): closed forms against independent forms of the same
physics, C = dV/dΔP against finite differences, PCHIP shape preservation, and the inverse."""

from __future__ import annotations

import numpy as np
import pytest

from coupling.system import compliance as cm
from fem.curve import MembraneCurve

L, W, T = 500e-6, 200e-6, 40e-6


def test_plane_strain_modulus_conventions():
    # E/(1-ν)² and E/(1-ν²) written out independently
    assert cm.plane_strain_modulus_pa(0.75e6, 0.5, "paper") == pytest.approx(0.75e6 / 0.25, rel=1e-15)
    assert cm.plane_strain_modulus_pa(0.75e6, 0.499, "correct") == pytest.approx(0.75e6 / (1 - 0.499**2), rel=1e-15)
    with pytest.raises(ValueError, match=r"`poisson` = 0.7 is outside the allowed range"):
        cm.plane_strain_modulus_pa(0.75e6, 0.7)
    with pytest.raises(ValueError, match="convention"):
        cm.plane_strain_modulus_pa(0.75e6, 0.3, "other")


@pytest.mark.parametrize("modulus_pa", [3e6, 1e6])
def test_eq4_is_the_plane_strain_bulge_law(modulus_pa):
    # Vlassak-Nix plane strain: ΔP = (4/3) E' t δ³ / a⁴, a = w/2 -- solved for ΔP from δ
    dp = np.array([1e3, 44.6e3, 80e3, 200e3])
    delta = cm.analytic_delta_max_m(dp, W, T, modulus_pa)
    a = W / 2
    np.testing.assert_allclose(4 / 3 * modulus_pa * T * delta**3 / a**4, dp, rtol=1e-12)
    # the closed-form inverse is the inverse
    back = [cm.analytic_dp_for_delta_max_pa(d, W, T, modulus_pa) for d in delta]
    np.testing.assert_allclose(back, dp, rtol=1e-12)


def test_c0_reference_values():
    # physics.md §6: C0 = 1.900e-14 (E' = 3 MPa; the paper's 0.19e-13) and 2.741e-14 (E' = 1 MPa)
    assert cm.AnalyticLaw(modulus="paper").c0_m3_pa13 == pytest.approx(1.900e-14, rel=1e-3)
    assert cm.analytic_c0_m3_pa13(L, W, T, 1e6) == pytest.approx(2.741e-14, rel=1e-3)
    # δmax(80 kPa) = 36.84 µm (E' = 3) and 53.16 µm (E' = 1)
    assert cm.analytic_delta_max_m(80e3, W, T, 3e6) == pytest.approx(36.84e-6, rel=1e-3)
    assert cm.AnalyticLaw(poisson=0.5, modulus="correct").delta_max_m(80e3) == pytest.approx(53.16e-6, rel=1e-3)


def test_eq7_is_eq4_times_eq5():
    dp = np.linspace(1e3, 2e5, 7)
    v7 = L * W**2 / 6 * np.cbrt(3 * W * dp / (3e6 * T))  # eq 7 written out
    np.testing.assert_allclose(cm.analytic_volume_m3(dp, L, W, T, 3e6), v7, rtol=1e-13)


LAWS = [
    cm.AnalyticLaw(modulus="paper"),
    cm.AnalyticLaw(poisson=0.499, modulus="correct"),
    cm.BulgeFitLaw(),
    cm.LinearFitLaw(),
]


@pytest.mark.parametrize("law", LAWS, ids=lambda l: l.name)
def test_compliance_is_dV_dP(law):
    dp = np.array([500.0, 5e3, 44.6e3, 80e3, 150e3])
    h = 1e-3 * dp
    fd = (law.volume_m3(dp + h) - law.volume_m3(dp - h)) / (2 * h)
    np.testing.assert_allclose(law.compliance_m3_per_pa(dp), fd, rtol=1e-6)


def test_paper_fit_constants():
    # physics.md §2/§6: eq 12 at 80 kPa = 129.06 µm; 100 µm at 61.45 kPa (eq 12), 77.88 kPa (1.284 µm/kPa)
    assert cm.bulge_fit_delta_max_m(80e3) == pytest.approx(129.06e-6, abs=0.01e-6)
    assert cm.dp_for_delta_max_pa(cm.BulgeFitLaw(), 100e-6) == pytest.approx(61.45e3, rel=1e-3)
    assert cm.dp_for_delta_max_pa(cm.LinearFitLaw(), 100e-6) == pytest.approx(100 / 1.284 * 1e3, rel=1e-9)
    # C of the linear fit: (2/3) lm wm · 1.284e-9 = 8.56e-17 m³/Pa
    assert cm.LinearFitLaw().compliance_m3_per_pa(1e4) == pytest.approx(8.56e-17, rel=1e-3)
    # eq 12's slope at 80 kPa gives C = 1.135e-16 via eq 5
    assert cm.BulgeFitLaw().compliance_m3_per_pa(80e3) == pytest.approx(1.135e-16, rel=2e-3)


def test_negative_load_is_point_reflection():
    law = cm.BulgeFitLaw()
    dp = 3e3
    assert law.delta_max_m(-dp) == pytest.approx(2 * law.delta_max_m(0.0) - law.delta_max_m(dp), rel=1e-14)
    assert law.compliance_m3_per_pa(-dp) == law.compliance_m3_per_pa(dp)


def test_analytic_singular_at_zero():
    assert np.isinf(cm.AnalyticLaw().compliance_m3_per_pa(0.0))


# ---------------------------------------------------------------------------------------------
# tabulated curves


def _curve(f_delta, n=21, dp_max=200e3, shape=2 / 3 * 0.8):
    dp = np.linspace(0.0, dp_max, n)
    d = f_delta(dp)
    return MembraneCurve(dp_pa=dp, delta_max_m=d, swept_volume_m3=shape * L * W * d)


def test_fem_curve_reproduces_linear_data_exactly():
    law = cm.FemCurveLaw(_curve(lambda p: 1.284e-9 * p, n=9))
    p = np.linspace(0, 200e3, 101)
    np.testing.assert_allclose(law.delta_max_m(p), 1.284e-9 * p, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(law.compliance_m3_per_pa(p), 2 / 3 * 0.8 * L * W * 1.284e-9, rtol=1e-12)


def test_fem_curve_nodes_monotone_and_positive_compliance():
    # a stiffening curve (concave) and a softening one (convex at 0: PCHIP's end slope would clip to 0)
    for f in (lambda p: 2e-6 * np.sqrt(p + 1e3) - 2e-6 * np.sqrt(1e3), lambda p: 1e-6 * (p / 1e4) ** 3 + 1e-12 * p):
        c = _curve(f, n=11)
        law = cm.FemCurveLaw(c)
        np.testing.assert_allclose(law.volume_m3(c.dp_pa), c.swept_volume_m3, rtol=1e-12, atol=1e-30)
        p = np.linspace(0, c.dp_max_pa, 2001)
        v = law.volume_m3(p)
        assert np.all(np.diff(v) > 0), "PCHIP interpolant must be strictly increasing"
        cc = law.compliance_m3_per_pa(p)
        assert np.all(np.isfinite(cc)) and np.all(cc > 0), f"C must be positive and finite, min {cc.min()}"


def test_fem_curve_compliance_converges_to_true_derivative():
    # smooth concave data V = k·ln(1 + ΔP/p0): the PCHIP derivative (C) converges to V' at least
    # at first order in the knot spacing (PCHIP's slopes are O(h) accurate at worst), incl. ΔP = 0
    f = lambda p: 1e-6 * np.log1p(p / 2e4)  # noqa: E731
    fprime = lambda p: 1e-6 / (2e4 + p)  # noqa: E731
    p = np.linspace(0.0, 190e3, 400)
    errs = []
    for n in (21, 41, 81):
        law = cm.FemCurveLaw(_curve(f, n=n, shape=1.0))
        errs.append(np.max(np.abs(law.compliance_m3_per_pa(p) / (L * W) - fprime(p)) / fprime(p)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.0), f"observed orders {orders} (errors {errs})"


def test_fem_curve_range_and_extension():
    c = _curve(lambda p: 1.284e-9 * p, dp_max=150e3)
    with pytest.raises(ValueError, match=r"outside the range of membrane law 'fem'.*150000 Pa"):
        cm.FemCurveLaw(c).volume_m3(160e3)
    ext = cm.FemCurveLaw(c, beyond="tangent")
    assert ext.delta_max_m(200e3) == pytest.approx(1.284e-9 * 200e3, rel=1e-12)
    assert "tangent" in ext.description
    assert cm.dp_for_delta_max_pa(cm.FemCurveLaw(c), 250e-6) is None  # beyond 150 kPa · 1.284


def test_fem_curve_rejects_non_increasing():
    dp = np.array([0.0, 1e3, 2e3])
    c = MembraneCurve(dp_pa=dp, delta_max_m=[0, 1e-6, 1e-6], swept_volume_m3=[0, 1e-15, 2e-15])
    with pytest.raises(ValueError, match="delta_max_m.*strictly increasing"):
        cm.FemCurveLaw(c)


@pytest.mark.parametrize("law", LAWS + [cm.FemCurveLaw(_curve(lambda p: 1.284e-9 * p))], ids=lambda l: l.name)
def test_inverse_hits_target(law):
    for target in (10e-6, 50e-6):
        dp = cm.dp_for_delta_max_pa(law, target)
        assert law.delta_max_m(dp) == pytest.approx(target, rel=1e-9)
    assert cm.dp_for_delta_max_pa(law, 1.0, dp_limit_pa=80e3) is None


@pytest.mark.parametrize("beyond", ["raise", "tangent"])
def test_fem_law_scalar_fast_path_equals_the_spline(beyond):
    """The float fast path of FemCurveLaw evaluates the same interpolant as the array path."""
    from coupling.system.compliance import FemCurveLaw
    from fem.curve import MembraneCurve

    dp = np.linspace(0, 1.5e5, 31)
    curve = MembraneCurve(dp, 1.3e-9 * dp / (1 + dp / 2e5), 4e-17 * dp * (1 + dp / 1e5))
    law = FemCurveLaw(curve, beyond=beyond)
    rng = np.random.default_rng(1)
    hi = 1.8e5 if beyond == "tangent" else 1.5e5
    for p in np.r_[rng.uniform(-2e4, hi, 200), dp, -dp[1:4]]:
        for f in ("delta_max_m", "volume_m3", "compliance_m3_per_pa"):
            fast = getattr(law, f)(float(p))
            slow = getattr(law, f)(np.array([p]))[0]
            assert fast == pytest.approx(slow, rel=1e-11, abs=0), (f, p)
    if beyond == "raise":
        with pytest.raises(ValueError, match="outside the range"):
            law.volume_m3(1.6e5)
