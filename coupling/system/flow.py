"""Flow laws of the supply path (valve + channel) for the throttle-blind-capacitor model.

A flow law gives the flow from one absolute pressure to another through the valve and the
gas channel in series (Liu, Li & Bao 2015, eq 1: Rw = Ri + Rv). Two kinds exist, and
:mod:`coupling.system.tbc` treats them as physics.md §3.1 does:

- ``kind = "volume"``: a volume flow Q [m³/s] from the pressure difference, the paper's
  convention (eqs 1-3). In the ODE, Q is the volume flow delivered into the chamber, i.e.
  ṁ = ρ(p2)·Q; this is how physics.md §3.3 computes models (ii) and (iii-a).
- ``kind = "mass"``: a mass flow ṁ [kg/s] from the two absolute pressures (the compressible
  valve of :mod:`cfd_surrogate.valve`); the ODE uses Q2 = ṁ/ρ(p2).

Every law is signed: positive from ``p_from_pa`` to ``p_to_pa``, negative for reverse flow
(venting), exactly 0 at equal pressures.

Concrete laws: :class:`LinearFlow` (constant Rw, the paper), :class:`IncompressibleValveFlow`
(Ri·Q + eq 3's quadratic loss with the laminar seat gap, solved for Q by the valve model),
:class:`CompressibleValveFlow` (isentropic orifice with choking + laminar gap + channel, the
valve model's one root find), and :class:`ValveMapFlow` (a user's Rv(opening, ΔP) table).
This module does not model the valve: it adapts :class:`cfd_surrogate.valve.PoppetValve` and
:class:`cfd_surrogate.valve_map.ValveMap`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, ClassVar, Mapping, Protocol, runtime_checkable

import numpy as np

from cfd_surrogate.calibration import total_resistance_pa_s_per_m3
from pneumact_common.checks import check_nonnegative as _nonnegative
from pneumact_common.checks import check_positive as _positive

if TYPE_CHECKING:  # pragma: no cover
    from cfd_surrogate.valve import PoppetValve
    from cfd_surrogate.valve_map import ValveMap

__all__ = [
    "FlowLaw",
    "LinearFlow",
    "IncompressibleValveFlow",
    "CompressibleValveFlow",
    "ValveMapFlow",
    "linear_flow_from_valve",
    "linear_flow_from_valve_map",
    "FlowFamily",
]


@runtime_checkable
class FlowLaw(Protocol):
    """The supply path as seen by the chamber.

    Attributes
    ----------
    kind
        ``"volume"`` (implements :meth:`volume_flow_m3_s`) or ``"mass"`` (implements
        :meth:`mass_flow_kg_s`).
    flow_model
        ``"linear"``, ``"incompressible"``, ``"compressible"`` or ``"valve map"``.
    description
        One line for the ``model`` column of the outputs.
    """

    kind: str
    flow_model: str

    @property
    def description(self) -> str: ...


def _opening(value: float) -> float:
    s = float(value)
    if not (0.0 < s <= 1.0):
        raise ValueError(f"`opening` = {value!r} is outside the allowed range 0 < opening ≤ 1")
    return s


@dataclass(frozen=True)
class LinearFlow:
    """Q = (p_from − p_to)/Rw with a constant total resistance Rw = Ri + Rv (eq 1; the paper's
    response-time model, eqs 10-11, with Rw frozen at one operating point)."""

    rw_pa_s_per_m3: float
    label: str = ""
    kind: str = "volume"
    flow_model: str = "linear"
    #: volume_flow_m3_s takes arrays of pressures (numpy arithmetic)
    accepts_arrays: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _positive("rw_pa_s_per_m3", self.rw_pa_s_per_m3)

    @property
    def description(self) -> str:
        extra = f", {self.label}" if self.label else ""
        return f"linear flow, Rw = {self.rw_pa_s_per_m3:.4g} Pa·s/m³{extra}"

    def volume_flow_m3_s(self, p_from_pa: float, p_to_pa: float) -> float:
        return (p_from_pa - p_to_pa) / self.rw_pa_s_per_m3


@dataclass(frozen=True, eq=False)
class IncompressibleValveFlow:
    """Incompressible series flow, ΔP = (Ri + R_gap) Q + ρ Q²/(2 (C_dA)²) (eqs 1-3), solved
    for Q by :meth:`cfd_surrogate.valve.PoppetValve.volume_flow_incompressible_m3_s`."""

    valve: "PoppetValve"
    opening: float
    ri_pa_s_per_m3: float = 0.0
    rho_kg_m3: float | None = None
    kind: str = "volume"
    flow_model: str = "incompressible"
    #: volume_flow_m3_s takes arrays of pressures (the closed form is vectorised)
    accepts_arrays: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _opening(self.opening)
        _nonnegative("ri_pa_s_per_m3", self.ri_pa_s_per_m3)
        if self.rho_kg_m3 is not None:
            _positive("rho_kg_m3", self.rho_kg_m3)

    @property
    def description(self) -> str:
        rho = self.valve.gas.density_ref_kg_m3 if self.rho_kg_m3 is None else self.rho_kg_m3
        cal = self.valve.provenance.get("preset", "?") if self.valve.provenance else "?"
        return (
            f"incompressible valve {cal} (eq 1-3, ρ = {rho:.4g} kg/m³), s = {self.opening:g}, "
            f"Ri = {self.ri_pa_s_per_m3:.4g} Pa·s/m³"
        )

    def volume_flow_m3_s(self, p_from_pa, p_to_pa):
        """Q [m³/s]; a float for floats, else an array of the broadcast shape."""
        dp = np.asarray(p_from_pa, dtype=float) - np.asarray(p_to_pa, dtype=float)
        return self.valve.volume_flow_incompressible_m3_s(
            float(dp) if dp.ndim == 0 else dp,
            self.opening,
            ri_pa_s_per_m3=self.ri_pa_s_per_m3,
            rho_kg_m3=self.rho_kg_m3,
        )


@dataclass(frozen=True, eq=False)
class CompressibleValveFlow:
    """Compressible series flow: isentropic orifice with choking, laminar seat gap and the
    channel's "(p_a² − p_b²)" law (physics.md §3.1), by
    :meth:`cfd_surrogate.valve.PoppetValve.mass_flow_kg_s` (one monotone root find on ṁ)."""

    valve: "PoppetValve"
    opening: float
    ri_pa_s_per_m3: float = 0.0
    channel_after: bool = True
    kind: str = "mass"
    flow_model: str = "compressible"
    #: mass_flow_kg_s takes arrays of pressures (coupling.system.tbc samples a transient at once)
    accepts_arrays: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _opening(self.opening)
        _nonnegative("ri_pa_s_per_m3", self.ri_pa_s_per_m3)
        # the opening's elements set up once (the transient's right-hand side calls this law
        # hundreds of times); the same root find as valve.mass_flow_kg_s, to the bit
        object.__setattr__(
            self,
            "_kernel",
            self.valve.flow_kernel(self.opening, ri_pa_s_per_m3=self.ri_pa_s_per_m3, channel_after=self.channel_after),
        )

    @property
    def description(self) -> str:
        cal = self.valve.provenance.get("preset", "?") if self.valve.provenance else "?"
        return (
            f"compressible valve {cal} (orifice + gap + channel), s = {self.opening:g}, "
            f"Ri = {self.ri_pa_s_per_m3:.4g} Pa·s/m³"
        )

    def mass_flow_kg_s(self, p_from_pa, p_to_pa):
        """ṁ [kg/s] from ``p_from_pa`` to ``p_to_pa`` (absolute); a float for floats, else an
        array of the broadcast shape (the root find vectorised, :mod:`cfd_surrogate.valve_kernel`)."""
        if isinstance(p_from_pa, float | int) and isinstance(p_to_pa, float | int):  # also numpy.float64
            return self._kernel.scalar(float(p_from_pa), float(p_to_pa))
        if np.ndim(p_from_pa) == 0 and np.ndim(p_to_pa) == 0:
            return self._kernel.scalar(float(p_from_pa), float(p_to_pa))
        return self._kernel.array(p_from_pa, p_to_pa)


@dataclass(frozen=True, eq=False)
class ValveMapFlow:
    """Flow through a tabulated valve (a user's Rv(opening, ΔP), e.g. a Fluent export) and
    the channel in series: Q solves Ri·Q + Rv(s, ΔPv)·Q = ΔP with ΔPv = Rv·Q the valve's
    share, i.e. the 1-D root find g(ΔPv) = ΔPv (1 + Ri/Rv(s, ΔPv)) − ΔP = 0 on [0, ΔP]
    (Brent). Then Q = ΔPv/Rv(s, ΔPv) (volume flow referred to the map's reference density).

    A map covers ΔP_min ≤ ΔPv ≤ ΔP_max only, but a transient passes ΔPv → 0 at its end.
    Below the table's ΔP range Rv is **held at its value at ΔP_min** (the table cannot say
    more; for an inertia-dominated valve, whose Rv falls towards 0 as ΔPv → 0, this
    overestimates Rv near equilibrium and lengthens the tail). Above ΔP_max the map is not
    extrapolated: a valve pressure drop beyond the table raises ``ValueError`` naming the
    range (a query outside the grid is an error). The opening must lie inside the
    table (no extrapolation in s).
    """

    valve_map: "ValveMap"
    opening: float
    ri_pa_s_per_m3: float = 0.0
    kind: str = "volume"
    flow_model: str = "valve map"
    #: volume_flow_m3_s takes arrays of pressures (the root find vectorised: scipy's elementwise
    #: Chandrupatla bracketing, the scalar path's Brent one pressure at a time)
    accepts_arrays: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _opening(self.opening)
        _nonnegative("ri_pa_s_per_m3", self.ri_pa_s_per_m3)
        self.valve_map.rv(self.opening, self.valve_map.dp_pa[0])  # raises if s is outside

    @property
    def description(self) -> str:
        m = self.valve_map
        return (
            f"valve map (Q = ΔPv/Rv(s, ΔPv), table {m.dp_pa[0] / 1e3:g}-{m.dp_pa[-1] / 1e3:g} kPa, "
            f"Rv held below {m.dp_pa[0] / 1e3:g} kPa), s = {self.opening:g}, "
            f"Ri = {self.ri_pa_s_per_m3:.4g} Pa·s/m³"
        )

    def _rv(self, dpv: float) -> float:
        m = self.valve_map
        if dpv > m.dp_pa[-1] * (1 + 1e-9):
            raise ValueError(
                f"valve pressure drop ΔP = {dpv / 1e3:.4g} kPa is outside the valve table's range "
                f"[{m.dp_pa[0] / 1e3:g}, {m.dp_pa[-1] / 1e3:g}] kPa (the table is not extrapolated)"
            )
        return float(m.rv(self.opening, max(dpv, m.dp_pa[0])))

    def volume_flow_m3_s(self, p_from_pa, p_to_pa):
        """Q [m³/s]; a float for floats, else an array of the broadcast shape."""
        if np.ndim(p_from_pa) or np.ndim(p_to_pa):
            return self._volume_flow_array(
                *np.broadcast_arrays(np.asarray(p_from_pa, dtype=float), np.asarray(p_to_pa, dtype=float))
            )
        from scipy.optimize import brentq

        dp = float(p_from_pa - p_to_pa)
        if dp == 0.0:
            return 0.0
        a = abs(dp)
        ri = self.ri_pa_s_per_m3
        if ri == 0.0:
            dpv = a
        else:
            g = lambda x: x * (1.0 + ri / self._rv(x)) - a  # noqa: E731
            dpv = brentq(g, 0.0, a, xtol=1e-12 * a, rtol=1e-13)
        return math.copysign(dpv / self._rv(dpv), dp)

    def _rv_array(self, dpv: np.ndarray) -> np.ndarray:
        m = self.valve_map
        if dpv.size and float(np.max(dpv)) > m.dp_pa[-1] * (1 + 1e-9):
            self._rv(float(np.max(dpv)))  # the scalar path's error message
        return np.asarray(m.rv(self.opening, np.maximum(dpv, m.dp_pa[0])), dtype=float)

    def _volume_flow_array(self, p_from: np.ndarray, p_to: np.ndarray) -> np.ndarray:
        """:meth:`volume_flow_m3_s` on arrays: the same root g(ΔPv) = ΔPv (1 + Ri/Rv) − |ΔP| on
        [0, |ΔP|], for all pressures at once (``scipy.optimize.elementwise.find_root``)."""
        dp = p_from - p_to
        a = np.abs(dp)
        out = np.zeros(dp.shape)
        live = a > 0.0
        if not np.any(live):
            return out
        a_live = a[live]
        ri = self.ri_pa_s_per_m3
        if ri == 0.0:
            dpv = a_live
        else:
            from scipy.optimize import elementwise

            res = elementwise.find_root(
                lambda x, target: x * (1.0 + ri / self._rv_array(x)) - target,
                (np.zeros_like(a_live), a_live),
                args=(a_live,),
                tolerances={"xrtol": 1e-13, "xatol": 0.0},
            )
            if not np.all(res.success):
                i = int(np.flatnonzero(~res.success)[0])
                raise RuntimeError(
                    f"valve map flow: the root find failed at ΔP = {a_live[i]:.6g} Pa (status {int(res.status[i])})"
                )
            dpv = res.x
        out[live] = np.copysign(dpv / self._rv_array(dpv), dp[live])
        return out


def linear_flow_from_valve(
    valve: "PoppetValve", opening: float, *, ri_pa_s_per_m3: float, dp_eval_pa: float = 80e3, variant: str | None = None
) -> LinearFlow:
    """The paper's constant Rw(opening) = Ri + Rv(opening, ΔP_eval) (eq 1) from a valve model,
    with the valve's own Rv convention (``variant``: default the variant the valve was
    calibrated in, else ``"compressible"``). With calibration A at 80 kPa this returns the
    calibration targets Rw(1.0) = 2.87e13 and Rw(0.8) = 3.158e13."""
    if variant is None:
        variant = (valve.provenance or {}).get("variant", "compressible")
    rw = total_resistance_pa_s_per_m3(
        valve,
        _opening(opening),
        _positive("dp_eval_pa", dp_eval_pa),
        ri_pa_s_per_m3=_nonnegative("ri_pa_s_per_m3", ri_pa_s_per_m3),
        variant=variant,
    )
    cal = (valve.provenance or {}).get("preset", "?")
    return LinearFlow(rw, label=f"Ri + Rv({opening:g}, {dp_eval_pa / 1e3:g} kPa), valve {cal} {variant}")


def linear_flow_from_valve_map(
    valve_map: "ValveMap", opening: float, *, ri_pa_s_per_m3: float, dp_eval_pa: float = 80e3
) -> LinearFlow:
    """Constant Rw(opening) = Ri + Rv(opening, ΔP_eval) from a tabulated valve (eq 1)."""
    rw = _nonnegative("ri_pa_s_per_m3", ri_pa_s_per_m3) + float(
        valve_map.rv(_opening(opening), _positive("dp_eval_pa", dp_eval_pa))
    )
    return LinearFlow(rw, label=f"Ri + Rv({opening:g}, {dp_eval_pa / 1e3:g} kPa) from a valve map")


@dataclass(frozen=True, eq=False)
class FlowFamily:
    """The flow law for each valve opening: ``family(opening) -> FlowLaw``.

    Build it with :meth:`linear` (a table or function Rw(opening)), :meth:`from_valve` or
    :meth:`from_valve_map`; or wrap any callable ``opening -> FlowLaw``. ``rw_eval_pa`` is the
    ΔP at which the family's total resistance Rw(opening) is reported (and frozen, for linear
    flow): 80 kPa, the paper's.
    """

    make: Callable[[float], object]
    label: str = ""
    rw_eval_pa: float = 80e3

    def __call__(self, opening: float):
        return self.make(_opening(opening))

    @classmethod
    def linear(cls, rw_pa_s_per_m3: Mapping[float, float] | Callable[[float], float]) -> "FlowFamily":
        """Constant Rw per opening, from ``{opening: Rw}`` (exact keys) or a function."""
        if callable(rw_pa_s_per_m3):
            return cls(lambda s: LinearFlow(float(rw_pa_s_per_m3(s))), "linear flow, Rw(opening) given")
        table = {float(k): float(v) for k, v in dict(rw_pa_s_per_m3).items()}

        def make(s: float) -> LinearFlow:
            if s not in table:
                raise ValueError(f"`opening` = {s:g} has no Rw; given openings: {sorted(table)}")
            return LinearFlow(table[s])

        return cls(make, "linear flow, Rw(opening) table")

    @classmethod
    def from_valve(
        cls, valve: "PoppetValve", flow: str, *, ri_pa_s_per_m3: float, rw_eval_pa: float = 80e3
    ) -> "FlowFamily":
        """``flow`` = ``"linear"`` (Rw frozen at ``rw_eval_pa``), ``"incompressible"`` or
        ``"compressible"`` through a :class:`cfd_surrogate.valve.PoppetValve`."""
        if flow == "linear":
            return cls(
                lambda s: linear_flow_from_valve(valve, s, ri_pa_s_per_m3=ri_pa_s_per_m3, dp_eval_pa=rw_eval_pa),
                "linear from valve",
                rw_eval_pa,
            )
        if flow == "incompressible":
            return cls(lambda s: IncompressibleValveFlow(valve, s, ri_pa_s_per_m3), "incompressible valve", rw_eval_pa)
        if flow == "compressible":
            return cls(lambda s: CompressibleValveFlow(valve, s, ri_pa_s_per_m3), "compressible valve", rw_eval_pa)
        raise ValueError(f"`flow` = {flow!r}; allowed: 'linear', 'incompressible', 'compressible'")

    @classmethod
    def from_valve_map(
        cls, valve_map: "ValveMap", flow: str, *, ri_pa_s_per_m3: float, rw_eval_pa: float = 80e3
    ) -> "FlowFamily":
        """``flow`` = ``"linear"`` (Rw = Ri + Rv(s, ``rw_eval_pa``)) or anything else: the
        tabulated series flow :class:`ValveMapFlow` (a map cannot model compressibility
        beyond what its Rv(ΔP) already contains)."""
        if flow == "linear":
            return cls(
                lambda s: linear_flow_from_valve_map(
                    valve_map, s, ri_pa_s_per_m3=ri_pa_s_per_m3, dp_eval_pa=rw_eval_pa
                ),
                "linear from valve map",
                rw_eval_pa,
            )
        return cls(lambda s: ValveMapFlow(valve_map, s, ri_pa_s_per_m3), "valve map", rw_eval_pa)
