"""The ``ValveMap`` type: valve resistance Rv on a grid of opening and pressure drop.

This is the data contract between the valve stage and the system model (docs/architecture.md):
the same type whether it was built by :mod:`cfd_surrogate.valve` or read from a user's table
(a Fluent export or bench measurements; the CSV reader lives in :mod:`coupling.files.valve`,
because this package never imports :mod:`coupling`).
It depends on numpy and scipy only.

Interpolation is linear in (opening, log ΔP) on log Rv, as the :class:`RegularGridInterpolator`
docstring advises when values span orders of magnitude (Rv spans ~4 decades from opening 0.05
to 1): it is exact at the nodes, and a power law Rv ∝ ΔP^k is reproduced exactly along ΔP.
Queries outside the grid are refused, never extrapolated.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from scipy.interpolate import RegularGridInterpolator


def _axis(name: str, values, *, unit: str) -> np.ndarray:
    arr = np.array(values, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"`{name}` must be one-dimensional, got shape {arr.shape}")
    if arr.size < 2:
        raise ValueError(f"`{name}` needs at least 2 values to interpolate, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"`{name}`[{bad}] = {arr[bad]} is not a finite number")
    steps = np.diff(arr)
    if np.any(steps <= 0):
        bad = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(
            f"`{name}` must be strictly ascending: [{bad}] = {arr[bad]:g} {unit}, [{bad + 1}] = {arr[bad + 1]:g} {unit}"
        )
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)  # eq=False: a generated __eq__ would compare arrays ambiguously
class ValveMap:
    """Valve-only resistance Rv(opening, ΔP) on a rectangular grid (SI; suffix = unit).

    Parameters
    ----------
    opening
        Opening degrees s = x/x_max [-], strictly ascending, 0 < s ≤ 1.
    dp_pa
        Pressure drops ΔP across the valve [Pa], strictly ascending, > 0.
    rv_pa_s_per_m3
        Rv[i, j] = ΔP_j / Q at opening_i [Pa·s/m³], shape (len(opening), len(dp_pa)), finite
        and > 0. Q is the volume flow referred to the reference density (ρ = 1.160 kg/m³ for
        the paper's N2), as a flow sensor venting to atmosphere reports it.
    provenance
        Where the table came from (model and its parameters, or the file it was read from).

    Raises
    ------
    ValueError
        An axis is not strictly ascending, out of range, or a value is not finite and > 0;
        the message names the field and the offending index.
    """

    opening: np.ndarray
    dp_pa: np.ndarray
    rv_pa_s_per_m3: np.ndarray
    provenance: Mapping[str, object] = field(default_factory=dict)
    _interp: RegularGridInterpolator = field(init=False, repr=False)
    _s_list: list = field(init=False, repr=False)
    _dp_list: list = field(init=False, repr=False)
    _logdp_list: list = field(init=False, repr=False)
    _rv_list: list = field(init=False, repr=False)
    _logrv_list: list = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import RegularGridInterpolator

        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        opening = _axis("opening", self.opening, unit="")
        dp = _axis("dp_pa", self.dp_pa, unit="Pa")
        if not (opening[0] > 0.0 and opening[-1] <= 1.0):
            bad = opening[0] if opening[0] <= 0.0 else opening[-1]
            raise ValueError(f"`opening` value {bad:g} is outside the allowed range 0 < opening ≤ 1")
        if dp[0] <= 0.0:
            raise ValueError(f"`dp_pa` value {dp[0]:g} Pa is outside the allowed range ΔP > 0")
        rv = np.array(self.rv_pa_s_per_m3, dtype=float)
        if rv.shape != (opening.size, dp.size):
            raise ValueError(
                f"`rv_pa_s_per_m3` has shape {rv.shape}, expected (len(opening), len(dp_pa)) = "
                f"({opening.size}, {dp.size})"
            )
        bad = ~(np.isfinite(rv) & (rv > 0.0))
        if np.any(bad):
            i, j = (int(k) for k in np.argwhere(bad)[0])
            raise ValueError(
                f"`rv_pa_s_per_m3`[{i}, {j}] = {rv[i, j]} (opening {opening[i]:g}, "
                f"ΔP {dp[j]:g} Pa) is outside the allowed range: a finite number > 0"
            )
        rv.setflags(write=False)
        set_("opening", opening)
        set_("dp_pa", dp)
        set_("rv_pa_s_per_m3", rv)
        set_("provenance", dict(self.provenance))
        set_(
            "_interp",
            RegularGridInterpolator((opening, np.log(dp)), np.log(rv), method="linear", bounds_error=True),
        )
        # plain-Python copies for the scalar path (an ODE right-hand side queries one point)
        set_("_s_list", opening.tolist())
        set_("_dp_list", dp.tolist())
        set_("_logdp_list", [math.log(v) for v in dp.tolist()])
        set_("_rv_list", rv.tolist())
        set_("_logrv_list", [[math.log(v) for v in row] for row in rv.tolist()])

    @property
    def shape(self) -> tuple[int, int]:
        """(number of openings, number of pressure drops)."""
        return self.rv_pa_s_per_m3.shape

    def _check_query(self, name: str, values: np.ndarray, axis: np.ndarray, unit: str, scale: float):
        if np.any(np.isnan(values)):
            raise ValueError(
                f"{name} = nan is not a valid query (table range [{axis[0] / scale:g}, {axis[-1] / scale:g}]{unit})"
            )
        # a tolerance of a few ulps so that nodes read back from CSV still count as inside
        tol = 4 * np.finfo(float).eps * max(abs(axis[0]), abs(axis[-1]))
        outside = (values < axis[0] - tol) | (values > axis[-1] + tol)
        if np.any(outside):
            v = values[outside].flat[0]
            raise ValueError(
                f"{name} = {v / scale:g}{unit} outside the table range "
                f"[{axis[0] / scale:g}, {axis[-1] / scale:g}]{unit}"
            )
        return np.clip(values, axis[0], axis[-1])

    def rv(self, opening, dp_pa):
        """Interpolated valve resistance Rv [Pa·s/m³] at ``opening`` [-] and ``dp_pa`` [Pa].

        Arguments broadcast against each other; a float is returned for scalar arguments.
        Linear in (opening, log ΔP) on log Rv; exact at the nodes.

        Raises
        ------
        ValueError
            A query is NaN or outside the table; the message names the axis, the value and
            the range, e.g. ``opening = 1.2 outside the table range [0.2, 1]``.
        """
        if isinstance(opening, float | int) and isinstance(dp_pa, float | int):
            return self._rv_scalar(float(opening), float(dp_pa))
        s, dp = np.broadcast_arrays(np.asarray(opening, dtype=float), np.asarray(dp_pa, dtype=float))
        s = self._check_query("opening", s, self.opening, "", 1.0)
        dp = self._check_query("dP", dp, self.dp_pa, " kPa", 1e3)
        out = np.exp(self._interp(np.stack([s.ravel(), np.log(dp.ravel())], axis=-1)))
        out = out.reshape(s.shape)
        # exact at the nodes (exp(log(x)) may differ from x in the last ulp)
        i = np.searchsorted(self.opening, s)
        j = np.searchsorted(self.dp_pa, dp)
        i = np.minimum(i, self.opening.size - 1)
        j = np.minimum(j, self.dp_pa.size - 1)
        at_node = (self.opening[i] == s) & (self.dp_pa[j] == dp)
        out = np.where(at_node, self.rv_pa_s_per_m3[i, j], out)
        return float(out) if out.ndim == 0 else out

    def _rv_scalar(self, s: float, dp: float) -> float:
        """Scalar path of :meth:`rv`: the same bilinear interpolation in (s, log ΔP) on
        log Rv, in plain Python (≈ 50× faster than a RegularGridInterpolator call)."""
        sv = (
            self._check_query("opening", np.array(s), self.opening, "", 1.0)
            if not (self._s_list[0] <= s <= self._s_list[-1])
            else s
        )
        dv = (
            self._check_query("dP", np.array(dp), self.dp_pa, " kPa", 1e3)
            if not (self._dp_list[0] <= dp <= self._dp_list[-1])
            else dp
        )
        s, dp = float(sv), float(dv)
        xs, xd = self._s_list, self._dp_list
        i0, j0 = bisect_left(xs, s), bisect_left(xd, dp)
        if i0 < len(xs) and xs[i0] == s and j0 < len(xd) and xd[j0] == dp:
            return self._rv_list[i0][j0]  # exact at the nodes
        i = min(max(bisect_right(xs, s) - 1, 0), len(xs) - 2)
        j = min(max(bisect_right(xd, dp) - 1, 0), len(xd) - 2)
        ld = self._logdp_list
        ts = (s - xs[i]) / (xs[i + 1] - xs[i])
        tp = (math.log(dp) - ld[j]) / (ld[j + 1] - ld[j])
        lr = self._logrv_list
        value = (1.0 - ts) * ((1.0 - tp) * lr[i][j] + tp * lr[i][j + 1]) + ts * (
            (1.0 - tp) * lr[i + 1][j] + tp * lr[i + 1][j + 1]
        )
        return math.exp(value)
