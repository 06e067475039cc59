"""Membrane laws: deflection δmax(ΔP), swept volume V(ΔP) and compliance C(ΔP) = dV/dΔP.

Every law of the system model sits behind one interface,
:class:`MembraneLaw`, so the throttle-blind-capacitor ODE (:mod:`coupling.system.tbc`) does not care
where the membrane came from:

- :class:`FemCurveLaw` -- a tabulated :class:`fem.curve.MembraneCurve` (the project's FEM, or a
  user's ANSYS/COMSOL curve read with :func:`coupling.files.membrane.read_membrane_csv`), interpolated
  with monotone, shape-preserving piecewise-cubic Hermite polynomials (PCHIP; Fritsch & Carlson
  1980);
- :class:`AnalyticLaw` -- the plane-strain bulge law of a long membrane, Liu, Li & Bao 2015,
  eqs 4 and 7-9, with the paper's modulus E' = E/(1 − ν)² or the standard E/(1 − ν²);
- :class:`BulgeFitLaw` -- the bulge-test polynomial, eq 12, with the parabolic volume of eq 5;
- :class:`LinearFitLaw` -- the paper's FEM fit δmax = 1.284 µm/kPa · ΔP, with eq 5.

The closed forms themselves (all SI in and out) are :mod:`coupling.system.closed_forms`,
re-exported here.

Sign convention: the load is ΔP = P2 − Pl ≥ 0. Every law extends itself to ΔP < 0 by point
reflection about its value at 0 (f(−ΔP) = 2 f(0) − f(ΔP) for δ and V, C(−ΔP) = C(ΔP)), so a
venting transient that steps a round-off distance below 0 stays well posed; it is no model of
the membrane under suction (docs/system-model.md).
"""

from __future__ import annotations

import abc
import math
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from coupling.system.closed_forms import (  # noqa: F401 (re-exported: the laws' public face)
    BULGE_FIT_COEFFS_UM_KPA,
    LINEAR_FIT_M_PER_PA,
    PAPER_MEMBRANE_LENGTH_M,
    PAPER_MEMBRANE_THICKNESS_M,
    PAPER_MEMBRANE_WIDTH_M,
    PAPER_POISSON,
    PAPER_YOUNG_PA,
    _nonnegative_array,
    analytic_c0_m3_pa13,
    analytic_compliance_m3_per_pa,
    analytic_delta_max_m,
    analytic_dp_for_delta_max_pa,
    analytic_volume_m3,
    bulge_fit_delta_max_m,
    bulge_fit_slope_m_per_pa,
    linear_fit_delta_max_m,
    parabolic_volume_m3,
    plane_strain_modulus_pa,
)
from pneumact_common.checks import check_positive as _positive

if TYPE_CHECKING:  # pragma: no cover
    from scipy.interpolate import CubicHermiteSpline

    from fem.curve import MembraneCurve

__all__ = [
    "LINEAR_FIT_M_PER_PA",
    "BULGE_FIT_COEFFS_UM_KPA",
    "plane_strain_modulus_pa",
    "analytic_delta_max_m",
    "parabolic_volume_m3",
    "analytic_volume_m3",
    "analytic_c0_m3_pa13",
    "analytic_compliance_m3_per_pa",
    "analytic_dp_for_delta_max_pa",
    "bulge_fit_delta_max_m",
    "bulge_fit_slope_m_per_pa",
    "linear_fit_delta_max_m",
    "MembraneLaw",
    "AnalyticLaw",
    "BulgeFitLaw",
    "LinearFitLaw",
    "FemCurveLaw",
    "dp_for_delta_max_pa",
]

# ---------------------------------------------------------------------------------------------
# the interface


class MembraneLaw(abc.ABC):
    """δmax(ΔP), V(ΔP) and C(ΔP) = dV/dΔP of one membrane (SI; ΔP = P2 − Pl in Pa).

    Subclasses implement the ``_delta``, ``_volume`` and ``_compliance`` kernels for ΔP ≥ 0 on
    float arrays; this base class vectorises, applies the point-reflection extension to ΔP < 0
    (module docstring) and checks the validity range ``dp_max_pa``.

    Attributes
    ----------
    name
        Short identifier used in outputs (``"analytic (E' paper)"``, ``"fem"``, ...).
    dp_max_pa
        Largest load at which the law is defined (``inf`` for the closed forms). Beyond it the
        law raises ``ValueError`` naming the range, unless the law documents an extension.
    """

    name: str = "membrane law"

    @property
    def dp_max_pa(self) -> float:
        return math.inf

    @property
    def description(self) -> str:
        """One line naming the law and its parameters (for the ``model`` column of outputs)."""
        return self.name

    @property
    def range_note(self) -> str:
        """Why the law's range ends at ``dp_max_pa`` (empty for unbounded laws)."""
        return ""

    @property
    def knots_pa(self) -> tuple[float, ...]:
        """Loads where the law's derivatives jump (a tabulated law's knots; none for the closed
        forms): the quadrature of a transient puts panel ends there."""
        return ()

    # kernels, ΔP ≥ 0 ------------------------------------------------------------------------
    @abc.abstractmethod
    def _delta(self, dp: np.ndarray) -> np.ndarray: ...

    @abc.abstractmethod
    def _volume(self, dp: np.ndarray) -> np.ndarray: ...

    @abc.abstractmethod
    def _compliance(self, dp: np.ndarray) -> np.ndarray: ...

    # public ----------------------------------------------------------------------------------
    def _prepare(self, dp_pa) -> tuple[np.ndarray, np.ndarray]:
        dp = np.asarray(dp_pa, dtype=float)
        if not np.all(np.isfinite(dp)):
            raise ValueError(f"`dp_pa` must be finite, got {dp_pa!r}")
        self._check_range(dp)
        return dp, np.abs(dp)

    def _check_range(self, dp: np.ndarray) -> None:
        hi = self.dp_max_pa
        if math.isfinite(hi) and dp.size and float(np.max(np.abs(dp))) > hi * (1 + 1e-12):
            bad = float(np.max(np.abs(dp)))
            raise ValueError(
                f"`dp_pa` = {bad:.6g} Pa is outside the range of membrane law {self.name!r}: |ΔP| ≤ {hi:.6g} Pa"
            )

    @staticmethod
    def _out(arr: np.ndarray):
        return float(arr) if np.ndim(arr) == 0 else arr

    def delta_max_m(self, dp_pa):
        """Centre deflection δmax(ΔP) in m."""
        dp, a = self._prepare(dp_pa)
        f = self._delta(a)
        f0 = self._delta(np.zeros(()))
        return self._out(np.where(dp < 0, 2 * f0 - f, f))

    def volume_m3(self, dp_pa):
        """Swept volume V(ΔP) in m³ (full membrane)."""
        dp, a = self._prepare(dp_pa)
        f = self._volume(a)
        f0 = self._volume(np.zeros(()))
        return self._out(np.where(dp < 0, 2 * f0 - f, f))

    def compliance_m3_per_pa(self, dp_pa):
        """Compliance C(ΔP) = dV/dΔP in m³/Pa (even in ΔP; see the module docstring)."""
        _, a = self._prepare(dp_pa)
        return self._out(self._compliance(a))


# ---------------------------------------------------------------------------------------------
# closed-form laws


@dataclass(frozen=True)
class AnalyticLaw(MembraneLaw):
    """Plane-strain bulge law of a long membrane, Liu, Li & Bao 2015 eqs 4, 5 and 7-9.

    Parameters
    ----------
    length_m, width_m, thickness_m
        Membrane length lm (= la), width wm and thickness tm; default Table 1.
    young_pa, poisson
        Young's modulus and Poisson ratio; default Table 2 with the paper's ν = 0.5.
    modulus
        ``"paper"`` for E' = E/(1 − ν)², ``"correct"`` for E' = E/(1 − ν²)
        (:func:`plane_strain_modulus_pa`).
    """

    length_m: float = PAPER_MEMBRANE_LENGTH_M
    width_m: float = PAPER_MEMBRANE_WIDTH_M
    thickness_m: float = PAPER_MEMBRANE_THICKNESS_M
    young_pa: float = PAPER_YOUNG_PA
    poisson: float = PAPER_POISSON
    modulus: str = "paper"
    _modulus_pa: float = field(init=False, repr=False, compare=False)
    _c0: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # validated once, here: the kernels below run on every ODE step and trust these values
        for k in ("length_m", "width_m", "thickness_m"):
            _positive(k, getattr(self, k))
        if self.modulus not in ("paper", "correct"):
            raise ValueError(f"`modulus` = {self.modulus!r}; allowed: 'paper', 'correct'")
        e = plane_strain_modulus_pa(self.young_pa, self.poisson, self.modulus)  # validates E, ν
        object.__setattr__(self, "_modulus_pa", e)
        object.__setattr__(self, "_c0", analytic_c0_m3_pa13(self.length_m, self.width_m, self.thickness_m, e))

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"analytic (eq 4/9, E' {self.modulus})"

    @property
    def modulus_pa(self) -> float:
        """The plane-strain modulus E' in Pa."""
        return self._modulus_pa

    @property
    def c0_m3_pa13(self) -> float:
        """C0 of eq 9 in m³·Pa^(−1/3)."""
        return self._c0

    @property
    def description(self) -> str:
        return f"{self.name}, E' = {self.modulus_pa / 1e6:.4g} MPa, C0 = {self.c0_m3_pa13:.4g} m³·Pa^-1/3"

    def _delta(self, dp):
        return 0.25 * self.width_m * np.cbrt(3.0 * dp * self.width_m / (self.modulus_pa * self.thickness_m))

    def _volume(self, dp):
        return (2.0 / 3.0) * self.length_m * self.width_m * self._delta(dp)

    def _compliance(self, dp):
        with np.errstate(divide="ignore"):
            return self.c0_m3_pa13 * dp ** (-2.0 / 3.0)

    def dp_for_delta_max_pa(self, delta_max_m: float) -> float:
        """Closed-form inverse of eq 4 (Pa)."""
        return analytic_dp_for_delta_max_pa(delta_max_m, self.width_m, self.thickness_m, self.modulus_pa)


@dataclass(frozen=True)
class BulgeFitLaw(MembraneLaw):
    """Bulge-test fit, eq 12, with the parabolic volume of eq 5: V = (2/3) lm wm δmax(ΔP),
    C = (2/3) lm wm dδmax/dΔP. The printed 0.5352 µm offset at ΔP = 0 is kept (so V(0) > 0;
    only C enters the ODE). The data range of the fit is not stated; the paper compares it with
    the FEM on 0-110 kPa."""

    length_m: float = PAPER_MEMBRANE_LENGTH_M
    width_m: float = PAPER_MEMBRANE_WIDTH_M
    name: str = "bulge fit (eq 12 + eq 5)"

    def __post_init__(self) -> None:
        _positive("length_m", self.length_m)
        _positive("width_m", self.width_m)

    def _delta(self, dp):
        return np.polyval(BULGE_FIT_COEFFS_UM_KPA, dp / 1e3) * 1e-6

    def _volume(self, dp):
        return (2.0 / 3.0) * self.length_m * self.width_m * self._delta(dp)

    def _compliance(self, dp):
        return (2.0 / 3.0) * self.length_m * self.width_m * bulge_fit_slope_m_per_pa(dp)


@dataclass(frozen=True)
class LinearFitLaw(MembraneLaw):
    """The paper's FEM fit δmax = 1.284 µm/kPa · ΔP with eq 5; constant compliance
    C = (2/3) lm wm · 1.284e-9 m/Pa = 8.56e-17 m³/Pa for Table 1."""

    length_m: float = PAPER_MEMBRANE_LENGTH_M
    width_m: float = PAPER_MEMBRANE_WIDTH_M
    slope_m_per_pa: float = LINEAR_FIT_M_PER_PA
    name: str = "linear fit (1.284 µm/kPa + eq 5)"

    def __post_init__(self) -> None:
        for k in ("length_m", "width_m", "slope_m_per_pa"):
            _positive(k, getattr(self, k))

    def _delta(self, dp):
        return self.slope_m_per_pa * dp

    def _volume(self, dp):
        return (2.0 / 3.0) * self.length_m * self.width_m * self._delta(dp)

    def _compliance(self, dp):
        return np.full_like(dp, (2.0 / 3.0) * self.length_m * self.width_m * self.slope_m_per_pa)


# ---------------------------------------------------------------------------------------------
# tabulated curve


def _pchip_with_positive_ends(x: np.ndarray, y: np.ndarray) -> CubicHermiteSpline:
    """PCHIP (Fritsch-Carlson, as :class:`scipy.interpolate.PchipInterpolator`) of strictly
    increasing data, with end slopes that are never zero.

    Interior knot slopes are PCHIP's (weighted harmonic mean of the neighbouring secants,
    positive for strictly increasing data). scipy's end slope is a one-sided three-point
    estimate that PCHIP sets to 0 when it has the wrong sign (strongly convex or concave data
    near an end); a zero C(0) would make the ODE without gas capacitance infinitely fast. Where
    that happens the end slope is replaced by the end interval's secant; a Hermite cubic whose
    end slopes lie in [0, 3·secant] stays monotone (Fritsch & Carlson 1980), so shape is kept.
    """
    from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

    slopes = PchipInterpolator(x, y).derivative()(x)
    secant = np.diff(y) / np.diff(x)
    if not slopes[0] > 0:
        slopes[0] = secant[0]
    if not slopes[-1] > 0:
        slopes[-1] = secant[-1]
    return CubicHermiteSpline(x, y, slopes, extrapolate=False)


@dataclass(frozen=True, eq=False)
class FemCurveLaw(MembraneLaw):
    """A tabulated membrane curve (:class:`fem.curve.MembraneCurve`) as a membrane law.

    V(ΔP) and δmax(ΔP) are interpolated by PCHIP (monotone, shape-preserving, C¹), and
    C(ΔP) = dV/dΔP is the interpolant's exact derivative: continuous (piecewise quadratic,
    with slope kinks at the knots, which the ODE solver tolerates), positive, and finite at
    ΔP = 0 (end slopes: see :func:`_pchip_with_positive_ends`). PCHIP's interior slopes are
    at most 3× the neighbouring secants, so with the end fix all slopes lie in (0, 3·secant]
    and the interpolant is monotone on every interval.

    Parameters
    ----------
    curve
        The curve; ``swept_volume_m3`` and ``delta_max_m`` must be strictly increasing (else C
        would vanish somewhere and the ODE would be ill-posed).
    beyond
        Behaviour above the curve's last pressure ``curve.dp_max_pa``:
        ``"raise"`` (default) -- a ``ValueError`` naming the range. Justification: a FEM sweep
        usually stops at a limit point or at its ``dp_max``; above it there is no computed
        equilibrium, and beyond a limit point none under pressure control, so any extension
        would be invented. ``"tangent"`` -- continue linearly with the last knot's slopes (C
        constant), a first-order Taylor extension for curves that simply stopped short; the
        choice appears in :attr:`description`.
    name
        Identifier in outputs (default ``"fem"``, or ``"curve <file>"`` for a membrane CSV,
        :func:`coupling.build.membrane_law_of`).
    """

    curve: "MembraneCurve"
    beyond: str = "raise"
    name: str = "fem"
    _v: CubicHermiteSpline = field(init=False, repr=False)
    _d: CubicHermiteSpline = field(init=False, repr=False)
    _c: object = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.beyond not in ("raise", "tangent"):
            raise ValueError(f"`beyond` = {self.beyond!r}; allowed: 'raise', 'tangent'")
        x = np.asarray(self.curve.dp_pa, dtype=float)
        for label, y in (("swept_volume_m3", self.curve.swept_volume_m3), ("delta_max_m", self.curve.delta_max_m)):
            steps = np.diff(y)
            if np.any(steps <= 0):
                i = int(np.flatnonzero(steps <= 0)[0])
                raise ValueError(
                    f"membrane curve `{label}` must be strictly increasing for a compliance law: "
                    f"{label}[{i}] = {y[i]:.6g}, {label}[{i + 1}] = {y[i + 1]:.6g} "
                    f"(dp_pa = {x[i]:.6g}, {x[i + 1]:.6g} Pa)"
                )
        v = _pchip_with_positive_ends(x, np.asarray(self.curve.swept_volume_m3, float))
        d = _pchip_with_positive_ends(x, np.asarray(self.curve.delta_max_m, float))
        object.__setattr__(self, "_v", v)
        object.__setattr__(self, "_d", d)
        object.__setattr__(self, "_c", v.derivative())

    @property
    def dp_max_pa(self) -> float:  # type: ignore[override]
        return math.inf if self.beyond == "tangent" else self.curve.dp_max_pa

    @property
    def description(self) -> str:
        ext = "" if self.beyond == "raise" else f", tangent extension above {self.curve.dp_max_pa / 1e3:.4g} kPa"
        stop = f", stopped: {self.curve.stop_reason}" if self.curve.stop_reason else ""
        return (
            f"{self.name} (PCHIP of {self.curve.dp_pa.size} points, 0-{self.curve.dp_max_pa / 1e3:.4g} kPa{stop}{ext})"
        )

    @property
    def range_note(self) -> str:
        """Why the law ends where it does (for error messages)."""
        c = self.curve
        if c.limit_pressure_pa is not None:
            return (
                f"the FEM found a limit point at {c.limit_pressure_pa / 1e3:.4g} kPa: no equilibrium "
                "above it under pressure control"
            )
        return f"the curve stops at {c.dp_max_pa / 1e3:.4g} kPa" + (f" ({c.stop_reason})" if c.stop_reason else "")

    @property
    def knots_pa(self) -> tuple[float, ...]:
        """The curve's loads: C(ΔP) is piecewise quadratic between them, with slope kinks there."""
        return tuple(float(x) for x in self.curve.dp_pa)

    def _eval(self, spline, dp: np.ndarray, deriv: int) -> np.ndarray:
        x_end = self.curve.dp_max_pa
        inside = np.minimum(dp, x_end)
        base = spline(inside, nu=deriv)
        if self.beyond == "tangent":
            over = dp - inside
            if deriv == 0:
                base = base + spline(x_end, nu=1) * over
            # deriv = 1: constant slope beyond the end, already spline'(x_end)
        return np.asarray(base, dtype=float)

    def _delta(self, dp):
        return self._eval(self._d, dp, 0)

    def _volume(self, dp):
        return self._eval(self._v, dp, 0)

    def _compliance(self, dp):
        return self._eval(self._v, dp, 1)

    # scalar fast path --------------------------------------------------------------------
    # The ODE right-hand side asks for V and C at one pressure at a time; scipy's spline call
    # costs mostly array overhead for that. For a float (a Python or numpy scalar) the same
    # piecewise cubic is evaluated in plain Python with the spline's own coefficients and in
    # the order of scipy's ``PPoly`` evaluation (interval search, local coordinate
    # s = ΔP − x_i, the sum Σ c_k s^k from the constant term up, the derivative's factors k),
    # so both paths give the same floating-point numbers; with the same range check,
    # reflection below 0 and tangent extension. A test compares the two paths.

    def _knots(self, spline) -> tuple[list, list, list, list]:
        cache = self.__dict__.setdefault("_scalar_knots", {})
        key = id(spline)
        if key not in cache:
            x = spline.x
            coeffs = [tuple(col) for col in spline.c[::-1].T.tolist()]  # per interval: c0 + c1 s + ...
            cache[key] = (x.tolist(), coeffs, spline(x).tolist(), spline(x, nu=1).tolist())
        return cache[key]

    def _hermite(self, spline, dp: float, deriv: int) -> float:
        x, coeffs, y, m = self._knots(spline)
        if dp < 0.0:  # point reflection: f(−ΔP) = 2 f(0) − f(ΔP), f'(−ΔP) = f'(ΔP)
            inner = self._hermite(spline, -dp, deriv)
            return inner if deriv else 2.0 * y[0] - inner
        if dp > x[-1]:
            if self.beyond == "raise":
                self._check_range(np.asarray(dp))
                dp = x[-1]  # within the relative tolerance of the range check
            else:
                return m[-1] if deriv else y[-1] + m[-1] * (dp - x[-1])
        i = min(max(bisect_right(x, dp) - 1, 0), len(x) - 2)
        s = dp - x[i]
        c0, c1, c2, c3 = coeffs[i]
        if deriv:
            return c1 + c2 * s * 2.0 + c3 * (s * s) * 3.0
        return c0 + c1 * s + c2 * (s * s) + c3 * (s * s * s)

    def delta_max_m(self, dp_pa):
        if isinstance(dp_pa, float) and math.isfinite(dp_pa):  # also numpy.float64 (the ODE state)
            return self._hermite(self._d, float(dp_pa), 0)
        return super().delta_max_m(dp_pa)

    def volume_m3(self, dp_pa):
        if isinstance(dp_pa, float) and math.isfinite(dp_pa):  # also numpy.float64 (the ODE state)
            return self._hermite(self._v, float(dp_pa), 0)
        return super().volume_m3(dp_pa)

    def compliance_m3_per_pa(self, dp_pa):
        if isinstance(dp_pa, float) and math.isfinite(dp_pa):  # also numpy.float64 (the ODE state)
            return self._hermite(self._v, float(dp_pa), 1)
        return super().compliance_m3_per_pa(dp_pa)


# ---------------------------------------------------------------------------------------------
# inverse


def dp_for_delta_max_pa(
    law: MembraneLaw, delta_max_m: float, *, dp_limit_pa: float | None = None, xtol_pa: float = 1e-9
) -> float | None:
    """The load ΔP at which ``law`` reaches the deflection ``delta_max_m`` (Pa), or ``None``.

    Solved by Brent's method on [0, ΔP_hi] (δmax is increasing in every law). ``ΔP_hi`` is the
    smaller of the law's range ``law.dp_max_pa`` and ``dp_limit_pa``; for unbounded laws
    without a limit the bracket is doubled up to 1e10 Pa. Returns ``None`` when the target is
    not reached within that bracket ("not reached" -- the caller names the reason), and 0 when
    the law already exceeds the target at ΔP = 0 (eq 12's offset).
    """
    from scipy.optimize import brentq

    target = float(_nonnegative_array("delta_max_m", delta_max_m))
    if law.delta_max_m(0.0) >= target:
        return 0.0
    hi = law.dp_max_pa
    if dp_limit_pa is not None:
        hi = min(hi, _positive("dp_limit_pa", dp_limit_pa))
    if not math.isfinite(hi):
        hi = 1e3
        while law.delta_max_m(hi) < target:
            hi *= 2.0
            if hi > 1e10:
                return None
    elif law.delta_max_m(hi) < target:
        return None
    g = lambda p: law.delta_max_m(p) - target  # noqa: E731
    return float(brentq(g, 0.0, hi, xtol=xtol_pa, rtol=4 * np.finfo(float).eps, maxiter=200))
