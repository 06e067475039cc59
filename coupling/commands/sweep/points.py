"""Evaluation of one design point of a sweep, and of one membrane shared by several points.

Each point gives one row of ``<out>/sweep.csv`` (:data:`OUTPUT_COLUMNS`): the membrane's δmax
and compliance at the supply pressure, the pressure that gives the target deflection, and
T63/t97 of inflation and deflation at the point's valve opening and supply (physics.md §3; the
metrics of :mod:`coupling.system.response`), and for a design with a liquid side the
valve's closing pressures (touch, seal, hydraulic), the leak area of a channel that does not
seal, and t_close / t_open at the point's opening and supply (:mod:`coupling.stages.closing`, the
same functions as ``pneumact run``'s closing.csv and response.csv). The functions here run on a
Dask worker (or in the process, serially): plain picklable inputs and outputs, and a failure is
returned, not raised.

The operating point of a design is the *first* entry of ``operation.openings`` and of
``operation.supplies_kpa`` (the convenience axes ``operation.opening`` and
``operation.supply_kpa`` set single-entry lists). Deflation is simulated when
``operation.deflate`` is true; the target deflection is ``operation.target_deflection_um``.
With ``system.membrane_law = "fem"`` the FEM curve of the point must reach its supply
(``fem.dp_max_kpa`` ≥ supply); otherwise the row fails with a message saying so (or naming
the limit point the FEM found), keeping what could be computed (ΔP for the target).
"""

from __future__ import annotations

import logging
import math
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

from coupling.build import gci_key, system_inputs
from coupling.commands.sweep.sampling import RECORD_FORMAT
from coupling.design import Design
from coupling.files.gci import closing_gci, gci_at, load_gci
from coupling.options import ProgressFactory, RunOptions, null_progress
from coupling.stages.closing import close_and_open_times, closing_of
from coupling.stages.membrane import membrane_stage
from coupling.system.closing import ClosingPressures
from coupling.system.compliance import dp_for_delta_max_pa
from coupling.system.response import response_times
from coupling.units import fmt
from fem.curve import MembraneCurve

log = logging.getLogger(__name__)

__all__ = [
    "MembraneResult",
    "PointResult",
    "OUTPUT_COLUMNS",
    "compute_membrane",
    "evaluate_point",
    "FemProgress",
    "WorkerEvents",
    "fem_progress_text",
]


# ---------------------------------------------------------------------------------------------
# per-point evaluation (runs on a worker; plain picklable inputs and outputs)


@dataclass(frozen=True, eq=False)
class MembraneResult:
    """The FEM curve of one membrane (shared by the points with its ``fem_key``), or the
    error that stopped it."""

    fem_key: str
    curve: MembraneCurve | None
    cached: bool = False
    seconds: float = 0.0
    error: str | None = None
    gci: dict | None = None  # the level's GCI band from an earlier `pneumact converge`


class FemProgress:
    """A :data:`coupling.options.ProgressFactory` for the FEM of one sweep membrane: each bar's
    state (the mesh, the load steps) goes to ``send({"membrane", "stage", "done", "total"})``,
    at most every ``period_s`` and once at the bar's end. On a Dask worker ``send`` is
    :class:`WorkerEvents` (picklable), which the client receives as events of its topic; in
    the process, any callable.

    A sweep's points take minutes each when their membrane is solved (the push-up valve's
    contact curves: 5-13 min per membrane at level 0); without this its bar did not move."""

    def __init__(self, label: str, send, period_s: float = 1.0) -> None:
        self.label, self.send, self.period_s = label, send, period_s

    @contextmanager
    def __call__(self, total: int | None, desc: str):
        state = {"done": 0, "sent": -math.inf}

        def post(force: bool = False) -> None:
            now = time.monotonic()
            if force or now - state["sent"] >= self.period_s:
                state["sent"] = now
                self.send({"membrane": self.label, "stage": desc, "done": state["done"], "total": total})

        def update(n: int = 1, **postfix) -> None:
            state["done"] += n
            post()

        post(force=True)
        try:
            yield update
        finally:
            post(force=True)


class WorkerEvents:
    """``send(msg)`` of :class:`FemProgress` on a Dask worker: a worker event of ``topic``
    (``distributed.Worker.log_event``; the client subscribes to it). Progress is optional:
    outside a worker, or with the client gone, the message is dropped."""

    def __init__(self, topic: str) -> None:
        self.topic = topic

    def __call__(self, msg: dict) -> None:
        try:
            from distributed import get_worker

            get_worker().log_event(self.topic, msg)
        except Exception:  # noqa: BLE001 - not on a worker, or no scheduler: no progress, no error
            pass


def fem_progress_text(states: Mapping[str, Mapping]) -> str:
    """The sweep bar's note of the membranes being solved: ``"FEM load steps 7/16, 3/16"`` (the
    latest :class:`FemProgress` message per membrane; finished bars left out)."""
    parts: dict[str, list[str]] = {}
    for msg in states.values():
        total = msg.get("total")
        if total is not None and msg.get("done", 0) >= total:
            continue
        parts.setdefault(str(msg.get("stage")), []).append(
            f"{msg.get('done', 0)}/{total if total is not None else '?'}"
        )
    return "; ".join(f"{stage} {', '.join(v)}" for stage, v in parts.items())


def compute_membrane(
    design: Design,
    *,
    cache_dir: Path | str | None,
    refresh_cache: bool = False,
    progress: ProgressFactory = null_progress,
) -> MembraneResult:
    """Mesh + FEM sweep of the design's membrane through :func:`coupling.stages.membrane.membrane_stage`
    (the curve cache first); a failure is returned, not raised, so that the points depending
    on this membrane record it. ``progress``: the FEM's bars (:class:`FemProgress` in a sweep)."""
    t0 = time.perf_counter()
    try:
        options = RunOptions(
            cache_dir=Path(cache_dir) if cache_dir is not None else None,
            refresh=refresh_cache,
            figures=False,
            progress=progress,
        )
        st = membrane_stage(design, None, options)
    except Exception as exc:  # recorded in every dependent row
        log.warning("membrane %s failed: %s", design.fem_key(), exc)
        return MembraneResult(design.fem_key(), None, False, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
    return MembraneResult(
        design.fem_key(),
        st.curve,
        st.cached,
        time.perf_counter() - t0,
        gci=load_gci(cache_dir, gci_key(design), design.fem.level),
    )


def compute_membrane_after(first: MembraneResult, design: Design, *, cache_dir: Path | str) -> MembraneResult:
    """:func:`compute_membrane` once ``first`` (a membrane of the same dimensionless FEM problem,
    :func:`coupling.build.fem_cache_key`) is done: the curve is then read from the cache and
    mapped to this design's E and size, not solved again (``first`` only orders the tasks)."""
    del first
    return compute_membrane(design, cache_dir=cache_dir, refresh_cache=False)


#: Output columns of sweep.csv: (record field (SI, unit in the name), CSV name, display unit).
OUTPUT_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("supply_pa", "supply", "kPa"),
    ("opening", "opening", "-"),
    ("delta_max_at_supply_m", "delta_max_at_supply", "µm"),
    ("compliance_at_supply_m3_per_pa", "C_membrane_at_supply", "m³/Pa"),
    ("target_deflection_m", "target_deflection", "µm"),
    ("dp_for_target_pa", "dP_for_target", "kPa"),
    ("t63_inflate_s", "T63_inflate", "ms"),
    ("t97_inflate_s", "t97_inflate", "ms"),
    ("t_target_inflate_s", "t_target_inflate", "ms"),
    ("t63_deflate_s", "T63_deflate", "ms"),
    ("t97_deflate_s", "t97_deflate", "ms"),
    ("dp_touch_pa", "dP_touch", "kPa"),
    ("dp_seal_pa", "dP_seal", "kPa"),
    ("dp_hydraulic_pa", "dP_hydraulic", "kPa"),
    ("leak_area_m2", "leak_area", "µm²"),
    ("t_close_s", "t_close", "ms"),
    ("t_open_s", "t_open", "ms"),
    ("fem_level", "fem_level", "-"),
    ("fem_gci", "fem_GCI_delta_max", "%"),
    ("fem_gci_hydraulic", "fem_GCI_dP_hydraulic", "%"),
    ("fem_dp_max_pa", "fem_dp_max_reached", "kPa"),
    ("fem_limit_pressure_pa", "fem_limit_pressure", "kPa"),
)
_METRIC_FIELDS = {
    ("inflate", "T63"): "t63_inflate_s",
    ("inflate", "t97"): "t97_inflate_s",
    ("inflate", "t_target"): "t_target_inflate_s",
    ("deflate", "T63"): "t63_deflate_s",
    ("deflate", "t97"): "t97_deflate_s",
}
_CSV_NAME = {f: name for f, name, _ in OUTPUT_COLUMNS}
#: The closing definitions reported per point (``crown``, where a rounded channel's membrane
#: conforms fully, is left to closing.csv: it is not when the valve closes).
_CLOSING_FIELDS = {"touch": "dp_touch_pa", "seal": "dp_seal_pa", "hydraulic": "dp_hydraulic_pa"}


@dataclass(frozen=True, eq=False)
class PointResult:
    """What one design point produced (SI; the record of ``points/<key>.json``).

    Attributes
    ----------
    key
        The point's key (hash of its design).
    status
        ``"ok"`` or ``"failed"`` (an error occurred; what was computed before it is kept).
    outputs
        ``{field: value or None}`` for the fields of :data:`OUTPUT_COLUMNS`.
    notes
        ``{csv column: reason}`` for outputs that are empty without an error (a target not
        reached, deflation not simulated, GCI unknown).
    error
        The error message(s) of a failed point.
    info
        Membrane law, FEM key, cache hit, FEM stop reason, seconds of the FEM and of the point.
    """

    key: str
    status: str
    outputs: Mapping[str, float | None] = field(default_factory=dict)
    notes: Mapping[str, str] = field(default_factory=dict)
    error: str = ""
    info: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def failed(cls, key: str, error: str, **info) -> "PointResult":
        return cls(key, "failed", {f: None for f, _, _ in OUTPUT_COLUMNS}, {}, error, info)

    def to_record(self, *, inputs: Mapping[str, Any], run_id: str) -> dict:
        return {
            "format": RECORD_FORMAT,
            "key": self.key,
            "status": self.status,
            "error": self.error,
            "inputs": dict(inputs),
            "outputs": dict(self.outputs),
            "notes": dict(self.notes),
            "info": dict(self.info),
            "run_id": run_id,
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }

    @classmethod
    def from_record(cls, rec: Mapping) -> "PointResult":
        return cls(
            rec["key"],
            rec["status"],
            dict(rec["outputs"]),
            dict(rec.get("notes", {})),
            rec.get("error", ""),
            dict(rec.get("info", {})),
        )


def _beyond_range_message(law, supply_pa: float, curve) -> str:
    if curve is not None and curve.limit_pressure_pa is not None:
        return (
            f"supply {fmt(supply_pa, 'kPa')} is above the membrane's limit point at "
            f"{fmt(curve.limit_pressure_pa, 'kPa')} "
            f"(FEM: {curve.stop_reason}): the membrane cannot hold it"
        )
    end = f" ({curve.stop_reason})" if curve is not None and curve.stop_reason else ""
    return (
        f"supply {fmt(supply_pa, 'kPa')} is beyond the membrane curve, which ends at {fmt(law.dp_max_pa, 'kPa')}{end}; "
        "set `fem.dp_max_kpa` ≥ the supply"
    )


def _closing_outputs(
    design: Design, curve: MembraneCurve | None, membrane: MembraneResult | None, out: dict, notes: dict
) -> ClosingPressures | None:
    """The closing pressures ΔP = P2 − P_l of a design with a liquid side into ``out`` (with a
    note for each one not reached, and for the rounded channel's touch, a mesh artefact), the
    leak area of a channel that never seals, the GCI of the hydraulic pressure when a
    ``pneumact converge`` study of the level exists; returns the :class:`ClosingPressures`
    (``None`` without a liquid side)."""
    if design.liquid.kind == "none":
        return None
    if curve is None:
        notes[_CSV_NAME["dp_touch_pa"]] = (
            'the closing pressures need the FEM contact curve (system.membrane_law = "fem")'
        )
        return None
    closing = closing_of(design, curve)
    for name, fld in _CLOSING_FIELDS.items():
        out[fld] = closing.value(name)
        if out[fld] is None and name in closing.notes:
            notes[_CSV_NAME[fld]] = closing.notes[name]
    if closing.touch_pa is not None and design.liquid.kind == "channel" and design.liquid.profile == "rounded":
        notes[_CSV_NAME["dp_touch_pa"]] = (
            "rounded channel: first contact at the side-wall corner, a mesh artefact; "
            "dP_seal and dP_hydraulic are the closing pressures"
        )
    out["leak_area_m2"] = closing.leak_area_m2
    gci = closing_gci(getattr(membrane, "gci", None), "hydraulic")
    if gci is not None and not math.isfinite(gci):
        notes[_CSV_NAME["fem_gci_hydraulic"]] = "no GCI: the levels of the study do not converge monotonically"
        gci = None
    out["fem_gci_hydraulic"] = gci
    return closing


def evaluate_point(design: Design, membrane: MembraneResult | None = None, *, point_key: str = "") -> PointResult:
    """All outputs of one design point at its operating point (first opening and supply).

    δmax and the membrane compliance C = dV/dΔP at the supply (the membrane law of
    :func:`coupling.build.membrane_law_of`), the load ΔP for the target deflection
    (:func:`coupling.system.compliance.dp_for_delta_max_pa`), and the response times of inflation and
    deflation (:func:`coupling.system.response.response_times`; T63, t97 = "3.5 T", t_target);
    with a liquid side, the closing pressures of the FEM contact curve, the leak area, and
    t_close / t_open, the times the transients pass P2_close
    (:func:`coupling.stages.closing.close_and_open_times`).

    Never raises: an exception becomes a failed result whose message names it, keeping the
    outputs computed before it.

    Parameters
    ----------
    design
        A valid design; its operating point is ``operation.openings[0]``,
        ``operation.supplies_pa[0]``.
    membrane
        The FEM result of the design's membrane (``system.membrane_law = "fem"`` only).
    point_key
        The point's key, copied into the result.

    Returns
    -------
    PointResult

    References
    ----------
    .. [1] Liu, Li & Bao 2015: eqs 4-9 (analytic membrane, δmax and C = C0·ΔP^-2/3), eq 11
       (t = 3.5 T, here t97 of the simulated transient), Fig 5 (the 1.284 µm/kPa fit).
    """
    t0 = time.perf_counter()
    out: dict[str, float | None] = {f: None for f, _, _ in OUTPUT_COLUMNS}
    notes: dict[str, str] = {}
    errors: list[str] = []
    info: dict[str, Any] = {"membrane_law": design.system.membrane_law}
    op = design.operation
    supply, opening = float(op.supplies_pa[0]), float(op.openings[0])
    out.update(supply_pa=supply, opening=opening, target_deflection_m=float(op.target_deflection_m))
    curve = closing = None
    try:
        if design.system.membrane_law == "fem":
            out["fem_level"] = design.fem.level  # GCI: when `pneumact converge` ran for this membrane
            if membrane is None:
                raise ValueError('`system.membrane_law` = "fem" needs the membrane\'s FEM result')
            info.update(fem_key=membrane.fem_key, fem_cached=membrane.cached, fem_seconds=membrane.seconds)
            if membrane.error is not None:
                raise RuntimeError(f"membrane FEM failed: {membrane.error}")
            curve = membrane.curve
            info["fem_stop_reason"] = curve.stop_reason
            out["fem_dp_max_pa"] = curve.dp_max_pa
            out["fem_limit_pressure_pa"] = curve.limit_pressure_pa
            out["fem_gci"] = gci_at(getattr(membrane, "gci", None), supply)
        closing = _closing_outputs(design, curve, membrane, out, notes)
        law, family, model = system_inputs(design, curve)
        dp_t = dp_for_delta_max_pa(law, op.target_deflection_m)
        if dp_t is None:
            rng = f"ΔP ≤ {fmt(law.dp_max_pa, 'kPa')}" if math.isfinite(law.dp_max_pa) else "any ΔP ≤ 1e10 Pa"
            notes[_CSV_NAME["dp_for_target_pa"]] = (
                f"target {op.target_deflection_m * 1e6:.4g} µm is not reached by membrane law {law.name!r} at {rng}"
            )
        out["dp_for_target_pa"] = dp_t
        if supply > law.dp_max_pa * (1 + 1e-12):
            raise ValueError(_beyond_range_message(law, supply, curve))
        out["delta_max_at_supply_m"] = float(law.delta_max_m(supply))
        out["compliance_at_supply_m3_per_pa"] = float(law.compliance_m3_per_pa(supply))
        flow = family(opening)
        directions = ("inflate", "deflate") if op.deflate else ("inflate",)
        if not op.deflate:
            for m in ("T63", "t97"):
                notes[_CSV_NAME[_METRIC_FIELDS[("deflate", m)]]] = "deflation not simulated (operation.deflate = false)"
        transients = {}
        for direction in directions:
            try:
                transients[direction], rt = response_times(
                    law,
                    flow,
                    model,
                    supply_pa=supply,
                    direction=direction,
                    target_deflection_m=op.target_deflection_m,
                    release_deflection_m=op.release_deflection_m,
                )
            except Exception as exc:  # keep the other direction
                errors.append(f"{direction}: {type(exc).__name__}: {exc}")
                info[f"traceback_{direction}"] = traceback.format_exc(limit=8)
                continue
            for (d, metric), fld in _METRIC_FIELDS.items():
                if d != direction:
                    continue
                out[fld] = rt.get(metric)
                if out[fld] is None and metric in rt.reasons:
                    notes[_CSV_NAME[fld]] = rt.reasons[metric]
        if closing is not None and "inflate" in transients:
            times = close_and_open_times(design, closing, supply, transients["inflate"], transients.get("deflate"))
            out["t_close_s"], out["t_open_s"] = times["t_close_s"], times["t_open_s"]
            if times["t_close_s"] is None:
                notes[_CSV_NAME["t_close_s"]] = times["note"]
            if times["t_open_s"] is None and times["t_close_s"] is not None:
                notes[_CSV_NAME["t_open_s"]] = (
                    "deflation not simulated (operation.deflate = false)"
                    if not op.deflate
                    else "not reopened within the simulated time"
                )
    except Exception as exc:
        log.debug("point %s failed", point_key, exc_info=True)
        errors.append(f"{type(exc).__name__}: {exc}")
        info["traceback"] = traceback.format_exc(limit=8)
    info["seconds"] = time.perf_counter() - t0
    return PointResult(point_key, "failed" if errors else "ok", out, notes, "; ".join(errors), info)
