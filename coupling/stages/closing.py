"""The valve closing of a design with a liquid side: the FEM sweep with contact and the
liquid pressure, R_liquid at every converged step, the closing pressures and the times to close
and to reopen.

- :func:`solve_with_contact` replaces the free sweep of :mod:`coupling.stages.membrane` when the design
  has a liquid side: it builds the :class:`fem.contact.ContactSystem` (ceiling and P_l of
  :func:`coupling.build.liquid_side_of`), sweeps the gas pressure P2 with
  :func:`fem.contact_sweep.sweep_contact`, adds to the curve's diagnostics the contact area, the
  largest contact pressure and penetration, and for a channel the open area at the narrowest
  station and R_liquid (:mod:`coupling.system.closing`), and records the touch pressure
  (:func:`fem.contact_location.touch_pressure`), the crown, seal and hydraulic pressures located between
  the steps (:func:`locate_closing`) and R_open in the provenance. A contact failure is a
  diverged step: the converged steps are kept.
- :func:`closing_of` and :func:`valve_times` read the closing pressures and the times back from
  the curve and the response study.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from coupling.build import LiquidSide, liquid_side_of
from coupling.design import Design
from coupling.stages import closing_worker as cw
from coupling.stages.closing_worker import LocationJob, LocationWorker, SystemInputs, worth_a_location_worker
from coupling.system.closing import (
    DEFINITIONS,
    ChannelSpec,
    ClosingPressures,
    closing_pressures,
    crossing_time,
    liquid_resistance,
    open_resistance,
)

__all__ = [
    "channel_spec_of",
    "solve_with_contact",
    "locate_steps",
    "locate_closing",
    "closing_of",
    "closing_level_pa",
    "close_and_open_times",
    "valve_times",
    "closing_section",
    "with_design_viscosity",
]

#: Liquid pressure drop across the valved length at which summary.md states the leak flow of a
#: channel that does not seal (Stokes flow: the leak is linear in it).
LEAK_DP_PA = 10e3

#: Diagnostics the contact sweep adds to the membrane curve (SI; membrane.csv converts them).
CONTACT_COLUMNS = ("contact_area_m2", "contact_pressure_max_pa", "penetration_max_m")
CHANNEL_COLUMNS = ("open_area_m2", "R_liquid_pa_s_per_m3")

#: Tolerance of the located seal pressure, relative to P2 (:func:`locate_closing`): below the
#: 0.1 % the sampling is held to (ChannelSpec.n_lateral).
SEAL_RTOL = 2e-4

#: The contact formulations of :func:`solve_with_contact` (fem.contact_sweep.ContactOptions): the
#: penalty (default) and the augmented Lagrangian with its soft penalty ζ = 1e-2, ramp δ₀ = 1e-3 h,
#: trial states re-solved down to 1.2 × the fully-active floor δ₀/2 of the penetration, at most 60 times, on the
#: path options of :func:`fem.contact_sweep.augmented_options` (the solver before the penalty
#: became the default, kept to compare with; docs/fem.md, "Contact").
AUGMENTED_PENETRATION_TARGET = 1e-2
AUGMENTED_RAMP_FRACTION = 1e-3
AUGMENTED_TRIAL_FLOOR_MULTIPLE = 1.2
AUGMENTED_TRIAL_MAX_UZAWA = 60

#: Tolerance of the located hydraulic closing pressure, relative to P2: well below the differences
#: between mesh levels (docs/commands.md, "The valve closing").
HYDRAULIC_RTOL = 2e-5
#: Width of the crown contact's final bracket, relative to P2 (bisection, :func:`locate_closing`):
#: the gap at the centre closes tangentially and the penetration after it is nearly 0, so regula
#: falsi's correction estimate says nothing there; the crown pressure moves by far more than 1 %
#: between mesh levels (docs/valve-closing.md).
CROWN_RTOL = 1e-2


def channel_spec_of(side: LiquidSide) -> ChannelSpec | None:
    """The :class:`coupling.system.closing.ChannelSpec` of a channel liquid side (else None)."""
    if side is None or side.kind != "channel":
        return None
    return ChannelSpec(
        width_m=side.width_m,
        depth_m=side.depth_m,
        profile=side.profile,
        viscosity_pa_s=side.viscosity_pa_s,
        top_m=side.top_m,
        valved_length_m=side.valved_length_m,
        seal_area_fraction=side.seal_area_fraction,
    )


def _surface(side: LiquidSide):
    from fem.contact import ChannelCeiling, Plane  # heavy (scikit-fem)

    if side.kind == "plane":
        return Plane(top_m=side.top_m, depth_m=side.depth_m)
    return ChannelCeiling(
        top_m=side.top_m, depth_m=side.depth_m, width_m=side.width_m, direction=side.direction, profile=side.profile
    )


def _crown_excess(system, spec: ChannelSpec, side: LiquidSide, x) -> float:
    """The highest top-face height along the channel's centreline minus the ceiling's crown
    height (m; ≥ 0: the membrane is in contact with the crown)."""
    crown_m = float(spec.ceiling_m(np.zeros(1))[0])
    return float(system.top_profiles(x, spec.stations_m(), np.zeros(1), side.direction)[1].max()) - crown_m


def solve_with_contact(
    design: Design,
    mm,
    material,
    *,
    on_step=None,
    progress=None,
    provenance=None,
    formulation: str = "penalty",
    location_worker: bool | None = None,
):
    """The contact sweep of the design's membrane: ``(curve, sweep_result)``; ``formulation``:
    ``"penalty"`` (default) or ``"augmented"`` (:data:`AUGMENTED_PENETRATION_TARGET`).

    The touch, crown, seal and hydraulic pressures are located from the steps that bracket them
    (:func:`locate_steps`); ``location_worker``: ``True`` locates them in
    a worker process while the sweep goes on from the first step at which all are bracketed (if
    that comes before the end), ``False`` after the sweep in this process, ``None`` (default) in
    a worker where that pays (a channel, the penalty formulation and
    :func:`coupling.stages.closing_worker.worth_a_location_worker`). The pressures are the same
    either way.

    Raises :class:`fem.load_path.LoadStepDidNotConverge` (a :class:`fem.contact.ContactFailure` for
    a penetration beyond the bound) with ``partial_result`` = the :class:`fem.sweep.SweepResult`
    of the converged steps with the same extra columns, or ``None``.
    """
    from fem.contact import ContactSettings, ContactSystem  # heavy (scikit-fem)
    from fem.contact_sweep import ContactOptions, augmented_options, sweep_contact
    from fem.load_path import LoadStepDidNotConverge

    grows = design.fem.dp_step_closed_pa > design.fem.dp_step_pa * (1 + 1e-12)
    closed_step = design.fem.dp_step_closed_pa if grows else None  # else every step is an output step
    options = (
        augmented_options(closed_step_pa=closed_step)
        if formulation == "augmented"
        else ContactOptions(formulation=formulation, closed_step_pa=closed_step)
    )
    settings = (
        ContactSettings(penetration_target=AUGMENTED_PENETRATION_TARGET, ramp_fraction=AUGMENTED_RAMP_FRACTION)
        if formulation == "augmented"
        else None
    )
    side = liquid_side_of(design)
    spec = channel_spec_of(side)
    surface = _surface(side)
    system = ContactSystem(mm, material, surface=surface, liquid_pressure_pa=side.pressure_pa, settings=settings)
    own_threads = system.assembly_threads  # the sweep may set it (ContactOptions.threads)
    r_open = open_resistance(spec) if spec is not None else None
    extra: dict[str, list] = {k: [] for k in CONTACT_COLUMNS + (CHANNEL_COLUMNS if spec else ())}
    if location_worker is None:
        location_worker = spec is not None and formulation == "penalty" and worth_a_location_worker(system.n_free)
    elif location_worker and formulation != "penalty":
        raise ValueError(
            "`location_worker` = True needs the penalty formulation (its trial states depend on the pressure only)"
        )
    if location_worker:  # the worker takes the second core (docs/valve-closing.md)
        options = dataclasses.replace(options, threads=1)
    steps: dict[str, list] = {"dp_pa": [], "states": [], "contact": [], "multipliers": []}
    worker: dict = {"pool": None}

    def job(dp_pa, states, contact, multipliers, n):
        areas = (extra["open_area_m2"], extra["R_liquid_pa_s_per_m3"]) if spec is not None else ((), ())
        steps_of = (dp_pa, states, contact, multipliers, *areas)
        return LocationJob.first(n, steps_of, (spec, side, r_open), (formulation, options.solver, options.precision))

    def record(point):
        st = system.contact_state(point.state, point.dp_pa)
        extra["contact_area_m2"].append(st.contact_area_m2)
        extra["contact_pressure_max_pa"].append(st.contact_pressure_max_pa)
        extra["penetration_max_m"].append(st.penetration_max_m)
        if spec is not None:
            lat, z = system.top_profiles(point.state, spec.stations_m(), spec.lateral_m(), side.direction)
            r, area = liquid_resistance(spec, lat, z)
            extra["R_liquid_pa_s_per_m3"].append(r)
            extra["open_area_m2"].append(area)
        if location_worker and worker["pool"] is None:
            steps["dp_pa"].append(float(point.dp_pa))
            steps["states"].append(point.state)
            steps["contact"].append(st)
            steps["multipliers"].append(system._lam.copy())
            if all_located_passed(point):
                n = len(steps["dp_pa"])
                worker["pool"] = LocationWorker(
                    SystemInputs(mm, material, surface, side.pressure_pa, settings), locate_steps
                )
                worker["pool"].submit(job(steps["dp_pa"], steps["states"], steps["contact"], steps["multipliers"], n))
        if location_worker:  # the element loop on both cores while the worker is not running
            system.assembly_threads = cw.sweep_assembly_threads(worker["pool"], own_threads)
        if on_step is not None:
            on_step(point)
        if progress is not None:
            progress(point.dp_pa)

    prov = {**dict(provenance or {}), "liquid": dataclasses.asdict(side), "R_open_pa_s_per_m3": r_open}

    def all_located_passed(point) -> bool:
        """Whether a channel's seal and hydraulic pressures, and a rounded channel's crown, are
        passed (touch is then too): the rest of the sweep is not needed to locate them."""
        if spec is None or extra["penetration_max_m"][-1] <= 0.0:
            return False
        return (
            (spec.profile != "rounded" or _crown_excess(system, spec, side, point.state) >= 0.0)
            and extra["open_area_m2"][-1] <= spec.seal_area_m2()
            and extra["R_liquid_pa_s_per_m3"][-1] >= side.closed_ratio * r_open
        )

    def bracketed(point) -> bool:
        """Whether every closing pressure located between the steps is passed (the steps may grow):
        touch for a plane and a rectangular channel (whose seal and hydraulic pressures need its
        corners), all of them for a rounded channel."""
        if extra["penetration_max_m"][-1] <= 0.0:
            return False
        return spec is None or spec.profile != "rounded" or all_located_passed(point)

    def finish(result):
        n = len(result.sweep.points)
        diags = {**result.sweep.curve.diagnostics, **{k: v[:n] for k, v in extra.items()}}
        if worker["pool"] is not None:
            located = worker["pool"].result(system)
        else:
            pts = result.sweep.points
            located = locate_steps(
                system,
                job([p.dp_pa for p in pts], [p.state for p in pts], result.states, result.multipliers, n),
            )
        curve = dataclasses.replace(
            result.sweep.curve,
            diagnostics=diags,
            provenance={**result.sweep.curve.provenance, **prov, **located},
        )
        return curve, dataclasses.replace(result.sweep, curve=curve)

    try:
        try:
            result = sweep_contact(
                system, design.fem.dp_max_pa, design.fem.dp_step_pa, options, on_step=record, closed=bracketed
            )
        except LoadStepDidNotConverge as exc:
            part = getattr(exc, "partial_result", None)
            exc.partial_result = finish(part)[1] if part is not None else None
            raise
        return finish(result)
    finally:
        if worker["pool"] is not None:
            worker["pool"].close()


def locate_steps(system, job: LocationJob) -> dict:
    """``{"touch_pa": …, "crown_pa": …, …}``: the touch pressure (``None`` without contact) and,
    for a channel, the pressures :func:`locate_closing` finds, from the steps of ``job``
    (:class:`coupling.stages.closing_worker.LocationJob`) on ``system`` (the sweep's contact
    system, or one built alike in a worker), with a new linear solver of the sweep's kind."""
    from fem.contact_location import touch_pressure  # heavy (scikit-fem)
    from fem.contact_sweep import ContactOptions, new_linear_solver

    lin = new_linear_solver(ContactOptions(solver=job.solver, precision=job.precision))
    result = job.contact_sweep(lin)
    touch = touch_pressure(system, result) if any(s.penetration_max_m > 0 for s in job.contact) else None
    located = {}
    if job.spec is not None and job.multipliers:
        located = locate_closing(
            system,
            result,
            job.spec,
            job.side,
            job.r_open,
            list(job.open_area_m2),
            list(job.r_liquid_pa_s_per_m3),
            formulation=job.formulation,
        )
    return {"touch_pa": touch, **located}


def locate_closing(
    system,
    result,
    spec: ChannelSpec,
    side: LiquidSide,
    r_open: float,
    open_area,
    r_liquid,
    *,
    formulation: str = "penalty",
) -> dict:
    """The crown, seal and hydraulic closing pressures (P2, Pa) located between the sweep's
    steps, not read off the load-step grid (provenance entries ``crown_pa``,
    ``crown_bracket_pa``, ``seal_pa``, ``seal_bracket_pa``, ``hydraulic_pa``,
    ``hydraulic_bracket_pa``; absent where not reached):

    - crown (a rounded channel): the height of the top face along the channel's centreline, its
      highest station, minus the ceiling's crown height, by bisection between the last step
      below and the first in contact (penetration ≥ 0), to a bracket of :data:`CROWN_RTOL` × P2;

    - seal: the first pressure whose open area is ≤ :meth:`ChannelSpec.seal_area_m2` (the
      design's ``seal_area_fraction`` of the undeformed section), by Illinois regula falsi on
      ln(A_seal) − ln(A) between the last open and the first sealed step (ln A of the last
      pocket falls nearly linearly in P2; +∞ where no pocket is left, bisection then), to
      :data:`SEAL_RTOL` × P2;
    - hydraulic: ln(R_liquid/R_open) = ln(closed_ratio), by Illinois regula falsi between the
      steps that bracket it (bisection while an end is sealed, R = ∞), to :data:`HYDRAULIC_RTOL`
      × P2.

    Each trial is a contact solve of :func:`fem.contact_sweep.solve_contact_at` from the lower end of
    the bracket, in the sweep's contact ``formulation``: the penalty (a trial state depends on its
    pressure only, not on the bracket it was reached from), or the augmented Lagrangian with each
    trial re-solved down to :data:`AUGMENTED_TRIAL_FLOOR_MULTIPLE` × δ₀/2; a trial that does not
    converge leaves that definition to the step grid."""
    from fem.contact_location import TransitionOptions, locate_transition  # heavy (scikit-fem)
    from fem.contact_sweep import ContactOptions, augmented_options
    from fem.load_path import LoadStepDidNotConverge

    trial = ContactOptions(formulation=formulation)
    if formulation == "augmented":
        trial = augmented_options(
            uzawa_target=AUGMENTED_TRIAL_FLOOR_MULTIPLE * 0.5 * system.ramp_fraction,
            max_uzawa=AUGMENTED_TRIAL_MAX_UZAWA,
        )

    def measure(x):
        lat, z = system.top_profiles(x, spec.stations_m(), spec.lateral_m(), side.direction)
        return liquid_resistance(spec, lat, z)

    p = np.asarray(result.dp_pa, dtype=float)
    out: dict = {}

    def refine(i, crossing, rtol, method="regula_falsi"):
        """The transition where `crossing` changes sign between load steps i - 1 and i, to `rtol` × the
        pressure of step i; None when a trial does not converge."""
        try:
            return locate_transition(
                system,
                result,
                i,
                crossing,
                TransitionOptions(method=method, tol_pa=rtol * p[i], contact=trial),
            )
        except LoadStepDidNotConverge:
            return None

    def crown_excess(x):  # > 0: the centreline is in contact with the crown (penetrates it)
        return _crown_excess(system, spec, side, x)

    states = [pt.state for pt in result.sweep.points] if spec.profile == "rounded" else []
    first = next((k for k, x in enumerate(states) if crown_excess(x) >= 0.0), None)
    if first is not None and first > 0:
        t = refine(first, crown_excess, CROWN_RTOL, "bisection")
        if t is not None:  # else no crown value (closing_pressures says so)
            out.update(crown_pa=t.dp_pa, crown_bracket_pa=[t.low_pa, t.high_pa])
    area = np.asarray(open_area, dtype=float)
    tol = spec.seal_area_m2()
    closed = np.flatnonzero(area <= tol)
    if closed.size and closed[0] > 0:
        i = int(closed[0])

        def short(x):
            a = measure(x)[1]
            return math.inf if a <= 0.0 else math.log(tol) - math.log(a)

        t = refine(i, short, SEAL_RTOL)
        if t is not None:  # else the step-grid value stands (closing_pressures says so)
            out.update(seal_pa=t.dp_pa, seal_bracket_pa=[t.low_pa, t.high_pa])
    ratio = np.asarray(r_liquid, dtype=float) / float(r_open)
    above = np.flatnonzero(ratio >= side.closed_ratio)
    if above.size and above[0] > 0:
        i = int(above[0])

        def excess(x):
            r = measure(x)[0]
            return math.inf if not math.isfinite(r) else math.log(r / r_open) - math.log(side.closed_ratio)

        t = refine(i, excess, HYDRAULIC_RTOL)
        if t is not None:
            out.update(hydraulic_pa=t.dp_pa, hydraulic_bracket_pa=[t.low_pa, t.high_pa])
    return out


def with_design_viscosity(curve, design: Design):
    """A cached contact ``curve`` for the design's liquid viscosity.

    The viscosity is not part of the FEM's cache key: it does not move the membrane. The
    channel's resistances (R_liquid at every step, R_open) are Stokes resistances,
    exactly proportional to the viscosity (fully developed flow, White, *Viscous Fluid Flow*,
    §3-3). So they are scaled by μ_design/μ_solved here, instead of being read as they were
    solved. R/R_open, and with it every closing pressure, does not change. Without a channel,
    or at the viscosity the curve was solved with, the curve is returned as it is."""
    side = liquid_side_of(design)
    liq = dict(curve.provenance.get("liquid") or {})
    mu_solved = liq.get("viscosity_pa_s")
    if side is None or side.kind != "channel" or mu_solved is None or float(mu_solved) == side.viscosity_pa_s:
        return curve
    f = side.viscosity_pa_s / float(mu_solved)
    diags = dict(curve.diagnostics)
    if "R_liquid_pa_s_per_m3" in diags:
        diags["R_liquid_pa_s_per_m3"] = np.asarray(diags["R_liquid_pa_s_per_m3"], dtype=float) * f
    prov = {**curve.provenance, "liquid": {**liq, "viscosity_pa_s": side.viscosity_pa_s}}
    if prov.get("R_open_pa_s_per_m3") is not None:
        prov["R_open_pa_s_per_m3"] = float(prov["R_open_pa_s_per_m3"]) * f
    return dataclasses.replace(curve, diagnostics=diags, provenance=prov)


def closing_of(design: Design, curve) -> ClosingPressures | None:
    """The closing pressures of a contact curve (``None`` without a liquid side)."""
    side = liquid_side_of(design)
    if side is None:
        return None
    d = curve.diagnostics
    chan = "R_liquid_pa_s_per_m3" in d
    prov = curve.provenance
    return closing_pressures(
        curve.dp_pa,
        d["R_liquid_pa_s_per_m3"] if chan else None,
        d["open_area_m2"] if chan else None,
        prov.get("R_open_pa_s_per_m3"),
        side.closed_ratio,
        prov.get("touch_pa"),
        side.pressure_pa,
        side.profile if side.kind == "channel" else None,
        seal=_located(prov, "seal"),
        hydraulic=_located(prov, "hydraulic"),
        crown=_located(prov, "crown"),
        seal_area_m2=channel_spec_of(side).seal_area_m2() if chan else 0.0,
        seal_fraction=side.seal_area_fraction if chan else None,
    )


def _located(prov: dict, name: str):
    """``(P2, (low, high))`` of a located closing pressure in the curve's provenance, or None."""
    v, b = prov.get(f"{name}_pa"), prov.get(f"{name}_bracket_pa")
    return None if v is None or b is None else (float(v), (float(b[0]), float(b[1])))


def closing_level_pa(design: Design, closing: ClosingPressures | None) -> float | None:
    """P2_close = P_l + ΔP_close, the gauge chamber pressure at which the valve counts as closed:
    ΔP_hydraulic over a channel (R_liquid/R_open ≥ closed_ratio), ΔP_touch over a plane (a
    doormat seat has no channel resistance: it closes where the membrane touches it); ``None``
    without a liquid side or when the valve does not close within the FEM range."""
    side = liquid_side_of(design)
    if side is None or closing is None:
        return None
    dp_close = closing.hydraulic_pa if side.kind == "channel" else closing.touch_pa
    return None if dp_close is None else side.pressure_pa + dp_close


def close_and_open_times(design: Design, closing: ClosingPressures | None, supply_pa: float, up, down=None) -> dict:
    """t_close and t_open of one opening and supply: the first time the inflation transient
    ``up`` reaches P2_close (:func:`closing_level_pa`), and the first time the deflation transient
    ``down`` (``None``: not simulated) falls back below it (:func:`coupling.system.closing.crossing_time`).
    ``{t_close_s, t_open_s, note}``; the times ``None``, with the note, where the valve does not close."""
    row = {"t_close_s": None, "t_open_s": None, "note": ""}
    side = liquid_side_of(design)
    if side is None or closing is None:
        row["note"] = "no liquid side"
        return row
    level = closing_level_pa(design, closing)
    if level is None:
        if side.kind == "channel" and side.profile == "rectangular" and closing.leak_area_m2 is not None:
            row["note"] = (
                "never closes: a rectangular channel does not seal (its corners stay open) and R/R_open "
                "stays below the closed ratio; see the leak area"
            )
        else:
            why = closing.notes.get("hydraulic" if side.kind == "channel" else "touch", "")
            row["note"] = "does not close within the FEM range" + (f": {why}" if why else "")
    elif supply_pa <= level:
        row["note"] = f"does not close: supply {supply_pa / 1e3:.4g} kPa ≤ P2_close {level / 1e3:.4g} kPa" + (
            " (Pl ≥ supply)" if side.pressure_pa >= supply_pa else ""
        )
    elif up is None:
        row["note"] = "no inflation transient (the case failed: see its error)"
    else:
        row["t_close_s"] = crossing_time(up.t_s, up.p2_gauge_pa, level, "inflate")
        if down is not None:
            row["t_open_s"] = crossing_time(down.t_s, down.p2_gauge_pa, level, "deflate")
        if row["t_close_s"] is None:
            row["note"] = "not closed within the simulated time"
    return row


def valve_times(design: Design, closing: ClosingPressures | None, study) -> list[dict]:
    """t_close (inflation) and t_open (deflation) of every opening × supply of the response
    study (:func:`close_and_open_times`). Rows ``{opening, supply_pa, t_close_s, t_open_s, note}``;
    times ``None`` with the note where the valve does not close; no rows without a liquid side."""
    if liquid_side_of(design) is None or closing is None:
        return []
    rows = []
    for case in study.cases:
        if case.direction != "inflate":
            continue
        try:
            down = study.case(case.opening, case.supply_pa, "deflate").transient
        except (KeyError, ValueError):
            down = None
        times = close_and_open_times(design, closing, case.supply_pa, case.transient, down)
        rows.append({"opening": case.opening, "supply_pa": case.supply_pa, **times})
    return rows


def _kpa(x) -> str:
    return "—" if x is None else f"{x / 1e3:.4g} kPa"


def closing_section(
    design: Design,
    curve,
    closing: ClosingPressures,
    rows: list[dict],
    gci: dict | None = None,
    kinds: dict | None = None,
) -> str:
    """The "Valve closing" section of summary.md (Markdown); ``gci``: ``{definition: GCI}`` of
    this level from a convergence study (``None``: no study), ``kinds`` how each converges."""
    side = liquid_side_of(design)
    d = curve.diagnostics
    lines = [
        "## Valve closing",
        "",
        f"Liquid side: {side.kind}"
        + (
            f" {side.profile} channel {side.width_m * 1e6:.4g} µm wide along {side.direction}"
            if side.kind == "channel"
            else ""
        )
        + f", depth {side.depth_m * 1e6:.4g} µm, Pl = {side.pressure_pa / 1e3:.4g} kPa; support "
        f"{design.membrane.support}; mesh level {design.fem.level}. ΔP = P2 − Pl.",
        "",
        "| definition | ΔP | GCI | note |",
        "|---|---|---|---|",
    ]
    for name in DEFINITIONS:
        v = closing.value(name)
        if v is None and side.kind != "channel" and name != "touch":
            continue  # a plane has touch only
        g = (gci or {}).get(name)
        gtxt = "—" if v is None or g is None else ("not monotone" if not math.isfinite(g) else f"{100 * g:.2g} %")
        if v is not None and g is not None and math.isfinite(g) and (kinds or {}).get(name) == "oscillatory":
            gtxt += " (oscillatory: indicative only)"
        lines.append(f"| {name} | {_kpa(v)} | {gtxt} | {closing.notes.get(name, '')} |")
    if closing.leak_area_m2 is not None:
        g = (gci or {}).get("leak_area")
        gtxt = (
            ""
            if g is None
            else (
                ", GCI not monotone"
                if not math.isfinite(g)
                else f", GCI {100 * g:.2g} %"
                + (" (oscillatory: indicative only)" if (kinds or {}).get("leak_area") == "oscillatory" else "")
            )
        )
        text = (
            f"The valve does not seal: leak area at the largest load (P2 = {curve.dp_max_pa / 1e3:.4g} kPa) "
            f"{closing.leak_area_m2 * 1e12:.4g} µm² (open area at the narrowest station{gtxt})"
        )
        r = d.get("R_liquid_pa_s_per_m3")
        r_open = curve.provenance.get("R_open_pa_s_per_m3")
        if r is not None and len(r) and r_open:
            r_end = float(r[-1])
            q = LEAK_DP_PA / r_end  # Stokes flow: Q = Δp_l / R
            text += (
                f"; the liquid resistance left is R_liquid = {r_end:.4g} Pa·s/m³ ({r_end / r_open:.4g} × R_open), "
                f"so a liquid pressure drop of {LEAK_DP_PA / 1e3:g} kPa across the valved length drives a leak "
                f"of Q = Δp/R_liquid = {q * 1e12 * 60:.4g} nL/min ({q * 1e15:.4g} pL/s; linear in Δp)"
            )
        lines += ["", text + "."]
    pen = float(max(d["penetration_max_m"])) if "penetration_max_m" in d else 0.0
    lines += [
        "",
        f"Largest penetration of the ceiling over the sweep: {pen * 1e6:.3g} µm "
        f"({100 * pen / side.depth_m:.2g} % of the depth; bound 0.5 %). "
        + (
            "GCI of the closing pressures from `pneumact converge` (Celik et al. 2008)."
            if gci is not None
            else "No GCI of the closing pressures: run `pneumact converge` on this design."
        ),
    ]
    if rows:
        lines += ["", "| opening | P1 | t_close | t_open | note |", "|---|---|---|---|---|"]
        for r in rows:
            tc = "—" if r["t_close_s"] is None else f"{r['t_close_s'] * 1e3:.4g} ms"
            to = "—" if r["t_open_s"] is None else f"{r['t_open_s'] * 1e3:.4g} ms"
            lines.append(f"| {r['opening']:g} | {r['supply_pa'] / 1e3:.4g} kPa | {tc} | {to} | {r['note']} |")
    return "\n".join(lines) + "\n"
