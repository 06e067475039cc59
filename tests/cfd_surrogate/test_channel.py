"""Eq 2 (rectangular-channel resistance) against closed forms and limits."""

import functools
import math

import pytest
from scipy.special import zeta

from cfd_surrogate.channel import RI_PAPER_PA_S_PER_M3, channel_resistance, series_bracket

# pytest.approx has a default absolute tolerance of 1e-12, which would make every comparison of
# a mass flow (1e-13..1e-8 kg/s) vacuous: compare relatively only.
approx = functools.partial(pytest.approx, abs=0.0)

MU = 17.544e-6  # N2, Pa·s (Liu, Li & Bao 2015)


def test_square_duct_closed_form():
    """Square duct: R = 28.454 μ L / h⁴ (Poiseuille number f·Re = 56.91, White)."""
    for h in (1e-4, 3.3e-5, 2e-3):
        length = 3e-3
        r = channel_resistance(length, h, h, MU)
        assert r == approx(28.454 * MU * length / h**4, rel=2e-5)


def test_paper_channel_and_the_printed_value():
    """The paper's 100 × 100 × 3000 µm channel; the printed 1.57e12 is ~105× the eq-2 value."""
    r = channel_resistance(3000e-6, 100e-6, 100e-6, MU)
    assert r == approx(28.454 * MU * 3e-3 / 1e-16, rel=2e-5)
    assert 100 < RI_PAPER_PA_S_PER_M3 / r < 110


@pytest.mark.parametrize("ratio", [10.0, 100.0, 1e3, 1e4])
def test_wide_channel_limit(ratio):
    """w ≫ h: tanh → 1, so the bracket is 1 − (192/π⁵)(31/32) ζ(5) h/w (= 1 − 0.630 h/w)."""
    h, length = 1e-5, 1e-2
    w = ratio * h
    base = 12 * MU * length / (w * h**3)
    c = 192 / math.pi**5 * (1 - 2.0**-5) * zeta(5)
    assert c == approx(0.630, abs=5e-4)
    assert channel_resistance(length, w, h, MU) == approx(base / (1 - c * h / w), rel=1e-12)
    # the textbook one-term form with 0.630
    assert channel_resistance(length, w, h, MU) == approx(base / (1 - 0.630 * h / w), rel=1e-4)


def test_parallel_plate_limit():
    """w/h → ∞: R → 12 μ L/(w h³), the infinite parallel-plate result."""
    h, length = 1e-6, 1e-3
    errors = []
    for ratio in (1e2, 1e4, 1e6):
        w = ratio * h
        errors.append(channel_resistance(length, w, h, MU) / (12 * MU * length / (w * h**3)) - 1)
    assert errors[0] > errors[1] > errors[2] > 0
    assert errors[2] < 1e-6


def test_smaller_side_plays_h():
    """Swapping width and height gives the same resistance."""
    a = channel_resistance(1e-3, 200e-6, 30e-6, MU)
    b = channel_resistance(1e-3, 30e-6, 200e-6, MU)
    assert a == b


def test_one_term_equals_first_series_term():
    w, h, length = 1e-4, 1e-4, 3e-3
    one = 12 * MU * length / (w * h**3) / (1 - 192 * h / (math.pi**5 * w) * math.tanh(math.pi * w / (2 * h)))
    assert channel_resistance(length, w, h, MU, terms=1) == approx(one, rel=1e-14)


@pytest.mark.parametrize("aspect", [1.0, 0.5, 0.1])
def test_series_converges_to_tolerance(aspect):
    """Truncation error falls with the number of terms and stays below the tail bound
    (192/π⁵)(h/w) Σ_{n > 2N−1, odd} 1/n⁵ (tanh ≤ 1)."""
    full = series_bracket(aspect)
    errs = []
    for n_terms in range(1, 8):
        err = abs(series_bracket(aspect, terms=n_terms) - full)
        tail = 192 * aspect / math.pi**5 * sum(1.0 / (2 * k + 1) ** 5 for k in range(n_terms, 20000))
        assert err <= tail * (1 + 1e-9) + 1e-16
        errs.append(err)
    assert all(a > b for a, b in zip(errs, errs[1:]))
    assert abs(series_bracket(aspect, tol=1e-6) - full) < 1e-6


def test_square_bracket_value():
    """The bracket for a square is 0.421731 (physics.md §2, an independent calculation)."""
    assert series_bracket(1.0) == approx(0.421731, abs=1e-6)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(length_m=-1e-3, width_m=1e-4, height_m=1e-4, viscosity_pa_s=MU), "length_m"),
        (dict(length_m=1e-3, width_m=0.0, height_m=1e-4, viscosity_pa_s=MU), "width_m"),
        (dict(length_m=1e-3, width_m=1e-4, height_m=float("nan"), viscosity_pa_s=MU), "height_m"),
        (dict(length_m=1e-3, width_m=1e-4, height_m=1e-4, viscosity_pa_s=-MU), "viscosity_pa_s"),
    ],
)
def test_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        channel_resistance(**kwargs)


def test_bad_series_options():
    with pytest.raises(ValueError, match="terms"):
        channel_resistance(1e-3, 1e-4, 1e-4, MU, terms=0)
    with pytest.raises(ValueError, match="tol"):
        channel_resistance(1e-3, 1e-4, 1e-4, MU, tol=-1.0)
