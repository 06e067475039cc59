"""Response metrics of the TBC model, and the study over valve openings and supply pressures.

Definitions (physics.md §3.1, with the paper's gauge pressures):

- **T63**: inflation, P2 reaches (1 − e^(−1)) P1 = 63.2 % of P1; deflation, P2 falls to
  e^(−1) = 36.8 % of P2(0). For the exponential of eq 6 this is the time constant T.
- **t90**: 90 % of the step (deflation: down to 10 %).
- **t97**: 1 − e^(−3.5) = 96.98 % of the step (deflation: down to 3.02 %), which equals the
  paper's "t = 3.5 T" (eq 11) for an exponential only; in model (ii) t97/T63 = 1.85.
- **t_target**: inflation, the first time δmax(P2) reaches ``target_deflection_m``
  (100 µm by default); deflation, the first time δmax falls below ``release_deflection_m``
  (10 µm by default). The threshold pressure is found by inverting the membrane law
  (:func:`coupling.system.compliance.dp_for_delta_max_pa`).

Each time is a number (s) or ``None`` with the reason in :attr:`ResponseTimes.reasons`, e.g.
``"target 100 µm needs ΔP = 1600 kPa > supply 80 kPa"`` or ``"not reached within t_max = 10 s"``.
Crossing times are computed at the thresholds themselves (the quadrature's integral there, or the
time stepper's events), not read off a sampled curve.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Sequence

from coupling.system.compliance import MembraneLaw, dp_for_delta_max_pa
from coupling.system.model import SystemModel
from coupling.system.tbc import Transient, TransientError, simulate_transient
from coupling.units import fmt

log = logging.getLogger(__name__)

__all__ = [
    "LEVEL_FRACTIONS",
    "ResponseTimes",
    "response_levels",
    "response_times",
    "ResponseCase",
    "ResponseStudy",
    "run_response_study",
    "effective_rw_pa_s_per_m3",
    "DEFAULT_OPENINGS",
    "DEFAULT_SUPPLIES_PA",
]

#: Fraction of the step at each metric: inflation P2 = f·P1, deflation P2 = (1 − f)·P2(0).
LEVEL_FRACTIONS: Mapping[str, float] = {
    "T63": 1.0 - math.exp(-1.0),
    "t90": 0.9,
    "t97": 1.0 - math.exp(-3.5),
}
METRICS = ("T63", "t90", "t97", "t_target")

DEFAULT_OPENINGS = (0.2, 0.4, 0.6, 0.8, 1.0)
DEFAULT_SUPPLIES_PA = (20e3, 50e3, 80e3, 110e3, 150e3, 200e3)


@dataclass(frozen=True)
class ResponseTimes:
    """T63, t90, t97 and t_target of one transient (s), ``None`` when not reached.

    Attributes
    ----------
    direction, supply_pa
        ``"inflate"``/``"deflate"`` and the supply P1 (deflation: vented from P1).
    t63_s, t90_s, t97_s, t_target_s
        The times, or ``None``.
    reasons
        ``{metric: reason}`` for every ``None`` (metric names ``T63``, ``t90``, ``t97``,
        ``t_target``).
    target_deflection_m
        The deflection threshold of ``t_target`` (inflation target or deflation release).
    target_dp_pa
        The membrane load at that deflection (``None`` if the law never reaches it).
    levels_pa
        The gauge pressure of each metric's threshold.
    model
        One line: system model, membrane law and flow law.
    """

    direction: str
    supply_pa: float
    t63_s: float | None
    t90_s: float | None
    t97_s: float | None
    t_target_s: float | None
    reasons: Mapping[str, str] = field(default_factory=dict)
    target_deflection_m: float = 100e-6
    target_dp_pa: float | None = None
    levels_pa: Mapping[str, float] = field(default_factory=dict)
    model: str = ""

    def get(self, metric: str) -> float | None:
        """The time of ``metric`` (``"T63"``, ``"t90"``, ``"t97"``, ``"t_target"``)."""
        return {"T63": self.t63_s, "t90": self.t90_s, "t97": self.t97_s, "t_target": self.t_target_s}[metric]


def response_levels(
    law: MembraneLaw,
    supply_pa: float,
    direction: str,
    *,
    target_deflection_m: float = 100e-6,
    release_deflection_m: float = 10e-6,
) -> tuple[dict[str, float], dict[str, str], float | None]:
    """Threshold pressures of the metrics, and reasons for thresholds that cannot be reached.

    Returns
    -------
    levels_pa
        ``{metric: gauge P2}`` for the metrics that can be reached in principle.
    reasons
        ``{metric: reason}`` for those that cannot (the target needs more than the supply,
        or lies beyond the membrane law's range).
    target_dp_pa
        ΔP at the target (or release) deflection, ``None`` if the law never reaches it.
    """
    p1 = float(supply_pa)
    levels: dict[str, float] = {}
    reasons: dict[str, str] = {}
    if direction == "inflate":
        for k, f in LEVEL_FRACTIONS.items():
            levels[k] = f * p1
        target = float(target_deflection_m)
        dp_t = dp_for_delta_max_pa(law, target)
        if dp_t is None:
            rng = (
                f"δmax ≤ {fmt(law.delta_max_m(law.dp_max_pa), 'µm')} for ΔP ≤ {fmt(law.dp_max_pa, 'kPa')}"
                if math.isfinite(law.dp_max_pa)
                else "at any ΔP"
            )
            reasons["t_target"] = f"target {fmt(target, 'µm')} is never reached by membrane law {law.name!r} ({rng})"
        elif dp_t >= p1:
            reasons["t_target"] = f"target {fmt(target, 'µm')} needs ΔP = {fmt(dp_t, 'kPa')} ≥ supply {fmt(p1, 'kPa')}"
        else:
            levels["t_target"] = dp_t
    elif direction == "deflate":
        for k, f in LEVEL_FRACTIONS.items():
            levels[k] = (1.0 - f) * p1
        target = float(release_deflection_m)
        dp_t = dp_for_delta_max_pa(law, target)
        if dp_t is None:
            dp_t = math.inf  # the law stays below the threshold over its whole range
        if dp_t <= 0.0:
            reasons["t_target"] = (
                f"membrane law {law.name!r} has δmax(0) = {fmt(law.delta_max_m(0.0), 'µm')} ≥ "
                f"release threshold {fmt(target, 'µm')}"
            )
        else:
            levels["t_target"] = min(dp_t, p1)  # at or below P2(0): already released at t = 0
        dp_t = None if math.isinf(dp_t) else dp_t
    else:
        raise ValueError(f"`direction` = {direction!r}; allowed: 'inflate', 'deflate'")
    return levels, reasons, dp_t


def response_times(
    law: MembraneLaw,
    flow,
    model: SystemModel,
    *,
    supply_pa: float,
    direction: str = "inflate",
    target_deflection_m: float = 100e-6,
    release_deflection_m: float = 10e-6,
) -> tuple[Transient, ResponseTimes]:
    """Simulate one transient and read its response times.

    Parameters
    ----------
    law, flow, model, supply_pa, direction
        As :func:`coupling.system.tbc.simulate_transient`.
    target_deflection_m
        Inflation target of ``t_target`` (100 µm).
    release_deflection_m
        Deflation: δmax below this counts as released (10 µm).

    Returns
    -------
    (Transient, ResponseTimes)
    """
    levels, reasons, dp_t = response_levels(
        law, supply_pa, direction, target_deflection_m=target_deflection_m, release_deflection_m=release_deflection_m
    )
    # a threshold the start state already satisfies is crossed at t = 0 (e.g. a membrane that
    # is below the release deflection even when inflated); an ODE event placed exactly at the
    # initial value has no sign change to find
    p_start = float(supply_pa) if direction == "deflate" else float(model.start_pressure_pa)
    at_start = {m for m, lv in levels.items() if (lv >= p_start if direction == "deflate" else lv <= p_start)}
    tr = simulate_transient(
        law,
        flow,
        model,
        supply_pa=supply_pa,
        direction=direction,
        levels_pa={m: lv for m, lv in levels.items() if m not in at_start},
    )
    out: dict[str, float | None] = {}
    reasons = dict(reasons)
    for m in METRICS:
        if m in reasons:
            out[m] = None
            continue
        if m in at_start:
            out[m] = 0.0
            continue
        t = tr.crossings_s.get(m)
        if t is None:
            reasons[m] = (
                f"not reached within t_max = {model.t_max_s:g} s (P2 = {tr.p2_gauge_pa[-1] / 1e3:.4g} kPa at the end)"
            )
        out[m] = t
    rt = ResponseTimes(
        direction=direction,
        supply_pa=float(supply_pa),
        t63_s=out["T63"],
        t90_s=out["t90"],
        t97_s=out["t97"],
        t_target_s=out["t_target"],
        reasons=reasons,
        target_deflection_m=float(target_deflection_m if direction == "inflate" else release_deflection_m),
        target_dp_pa=dp_t,
        levels_pa=levels,
        model=f"{tr.model}; {tr.membrane}; {tr.flow}",
    )
    return tr, rt


# ---------------------------------------------------------------------------------------------
# the study


def effective_rw_pa_s_per_m3(flow, model: SystemModel, dp_pa: float) -> float:
    """Total resistance Rw = ΔP/Q of a flow law at ΔP (the flow family's ``rw_eval_pa``) with
    the downstream at p_atm (eq 1; Q of a mass-flow law referred to ρ_ref, the paper's
    convention). Used as the abscissa of "response time against RwC0" (Fig 8c)."""
    dp = float(dp_pa)
    p_to = model.p_atm_pa
    if flow.kind == "volume":
        q = flow.volume_flow_m3_s(p_to + dp, p_to)
    else:
        q = flow.mass_flow_kg_s(p_to + dp, p_to) / model.gas.density_ref_kg_m3
    return dp / q


@dataclass(frozen=True, eq=False)
class ResponseCase:
    """One (opening, supply, direction) of a study: the transient and its times, or the
    error that stopped it (``transient`` and ``times`` are then ``None``)."""

    opening: float
    supply_pa: float
    direction: str
    transient: Transient | None
    times: ResponseTimes | None
    error: str | None = None


@dataclass(frozen=True)
class LawLabel:
    """What the response figures read of a membrane law besides its curves: its name,
    description, range and, for a law that has one (the analytic law), C0."""

    name: str
    description: str
    dp_max_pa: float
    c0_m3_pa13: float | None = None

    @classmethod
    def of(cls, law) -> "LawLabel":
        c0 = getattr(law, "c0_m3_pa13", None)
        return cls(law.name, law.description, float(law.dp_max_pa), None if c0 is None else float(c0))


@dataclass(frozen=True, eq=False)
class ResponseStudy:
    """Every case of :func:`run_response_study`, with what the outputs need to label them.

    Attributes
    ----------
    cases
        In the order opening → supply → direction.
    law, model
        The membrane law and the system model used.
    flow_label
        Description of the flow family; per-opening descriptions are in each transient.
    rw_pa_s_per_m3
        Effective Rw(opening) at ``rw_eval_pa`` (:func:`effective_rw_pa_s_per_m3`).
    target_deflection_m, release_deflection_m
        The thresholds of t_target.
    rw_eval_pa
        ΔP of ``rw_pa_s_per_m3``.
    """

    cases: tuple[ResponseCase, ...]
    law: MembraneLaw
    model: SystemModel
    flow_label: str
    rw_pa_s_per_m3: Mapping[float, float]
    target_deflection_m: float
    release_deflection_m: float
    rw_eval_pa: float = 80e3

    @property
    def openings(self) -> tuple[float, ...]:
        return tuple(sorted({c.opening for c in self.cases}))

    @property
    def supplies_pa(self) -> tuple[float, ...]:
        return tuple(sorted({c.supply_pa for c in self.cases}))

    def case(self, opening: float, supply_pa: float, direction: str = "inflate") -> ResponseCase:
        for c in self.cases:
            if c.opening == opening and c.supply_pa == supply_pa and c.direction == direction:
                return c
        raise KeyError(f"no case opening = {opening}, P1 = {supply_pa} Pa, {direction}")

    @property
    def description(self) -> str:
        return f"{self.model.description}; {self.law.description}; {self.flow_label}"

    def for_figures(self) -> "ResponseStudy":
        """:meth:`without_dense_output`, with the law replaced by its :class:`LawLabel`: what
        the figures of :mod:`coupling.plots.response` read besides the curves that
        :func:`coupling.plots.response.compliance_curves` evaluates, picklable without scipy (a
        FEM law's splines are scipy objects; a figure worker spent 0.45 s CPU importing scipy
        to unpickle them)."""
        return replace(self.without_dense_output(), law=LawLabel.of(self.law))

    def without_dense_output(self) -> "ResponseStudy":
        """The same study whose transients keep their samples but not the solver's dense output
        (``Transient.p2_at``): what a figure needs, a tenth of the pickle (sent to a worker)."""
        cases = tuple(
            c if c.transient is None else replace(c, transient=replace(c.transient, _sol=None)) for c in self.cases
        )
        return replace(self, cases=cases)


def run_response_study(
    law: MembraneLaw,
    flow_family: Callable[[float], object],
    model: SystemModel,
    openings: Sequence[float] = DEFAULT_OPENINGS,
    supplies_pa: Sequence[float] = DEFAULT_SUPPLIES_PA,
    *,
    directions: Sequence[str] = ("inflate", "deflate"),
    target_deflection_m: float = 100e-6,
    release_deflection_m: float = 10e-6,
    progress: Callable[..., None] | None = None,
) -> ResponseStudy:
    """Transients and response times for every opening × supply × direction.

    Parameters
    ----------
    law
        The membrane law.
    flow_family
        ``opening -> FlowLaw`` (e.g. :class:`coupling.system.flow.FlowFamily`); its
        ``rw_eval_pa``, if it has one, is where Rw(opening) is reported (default 80 kPa).
    model
        The system model.
    openings, supplies_pa
        Valve openings (0 < s ≤ 1) and supply gauge pressures (Pa); defaults 0.2 … 1.0 and
        20 … 200 kPa.
    directions
        Any of ``"inflate"``, ``"deflate"``.
    target_deflection_m, release_deflection_m
        Thresholds of t_target.
    progress
        Called as ``progress(1, case="s=0.8 P1=80kPa inflate")`` after every case.

    Returns
    -------
    ResponseStudy
        A case that cannot be computed (the supply exceeds the membrane curve's range, a
        solver failure) keeps its error message; the others are unaffected.
    """
    openings = [float(s) for s in openings]
    supplies = [float(p) for p in supplies_pa]
    if not openings or not supplies:
        raise ValueError("`openings` and `supplies_pa` must not be empty")
    for s in openings:
        if not 0.0 < s <= 1.0:
            raise ValueError(f"`openings` value {s} is outside the allowed range 0 < opening ≤ 1")
    for p in supplies:
        if not (math.isfinite(p) and p > 0):
            raise ValueError(f"`supplies_pa` value {p} is outside the allowed range P1 > 0")
    for d in directions:
        if d not in ("inflate", "deflate"):
            raise ValueError(f"`directions` value {d!r}; allowed: 'inflate', 'deflate'")
    cases: list[ResponseCase] = []
    rw: dict[float, float] = {}
    rw_eval_pa = float(getattr(flow_family, "rw_eval_pa", 80e3))
    for s in openings:
        flow = flow_family(s)
        try:
            rw[s] = effective_rw_pa_s_per_m3(flow, model, rw_eval_pa)
        except ValueError as exc:  # pragma: no cover - a flow law that refuses the eval point
            log.warning("Rw(%g) at %g Pa not available: %s", s, rw_eval_pa, exc)
        for p in supplies:
            for d in directions:
                try:
                    tr, rt = response_times(
                        law,
                        flow,
                        model,
                        supply_pa=p,
                        direction=d,
                        target_deflection_m=target_deflection_m,
                        release_deflection_m=release_deflection_m,
                    )
                    cases.append(ResponseCase(s, p, d, tr, rt))
                except (ValueError, TransientError) as exc:
                    log.warning("opening %g, P1 = %g kPa, %s: %s", s, p / 1e3, d, exc)
                    cases.append(ResponseCase(s, p, d, None, None, error=str(exc)))
                if progress is not None:
                    progress(1, case=f"s={s:g} P1={p / 1e3:g}kPa {d}")
    label = getattr(flow_family, "label", "") or getattr(flow, "description", "")
    return ResponseStudy(
        tuple(cases), law, model, label, rw, float(target_deflection_m), float(release_deflection_m), rw_eval_pa
    )


def merge_studies(
    parts: Sequence[ResponseStudy],
    openings: Sequence[float],
    supplies_pa: Sequence[float],
    directions: Sequence[str] = ("inflate", "deflate"),
) -> ResponseStudy:
    """One study of the cases of ``parts`` (studies of the same law, flow family and model on
    disjoint supplies, e.g. one supply computed first), in the order of
    :func:`run_response_study` over ``openings`` → ``supplies_pa`` → ``directions``: the study
    that one call over all supplies gives (every case is computed on its own)."""
    by_key = {(c.opening, c.supply_pa, c.direction): c for part in parts for c in part.cases}
    keys = [(float(o), float(p), d) for o in openings for p in supplies_pa for d in directions]
    if sorted(by_key) != sorted(keys):
        raise ValueError("the parts do not hold each (opening, supply, direction) exactly once")
    first = parts[0]
    rw = {}
    for part in parts:
        rw.update(part.rw_pa_s_per_m3)
    return replace(first, cases=tuple(by_key[k] for k in keys), rw_pa_s_per_m3=rw)
