"""The :class:`Network` (elements + settings, SI) and :func:`load_network`.

    network = load_network("examples/peristaltic_pump.toml")
    result = network.simulate()            # coupling.commands.network.metrics.NetworkResult
    result.events                          # per actuator and switching event: T63, t97, t_close, ...

Actuators' membrane laws are built by the system model's own code (the design's
``system.membrane_law``: the FEM curve through the cached membrane stage, or a closed form), once
per distinct design, when the network is loaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from cfd_surrogate.calibration import calibrate_valve
from cfd_surrogate.channel import channel_resistance
from cfd_surrogate.gas import Gas
from cfd_surrogate.iso6358 import Iso6358Valve
from coupling.build import membrane_law_of
from coupling.options import RunOptions
from coupling.stages.closing import closing_level_pa, closing_of
from coupling.stages.membrane import membrane_stage

from .assembly import assemble
from .elements import Actuator, Line, Solenoid, Supply, Vent
from .metrics import evaluate
from .schedule import Schedule
from .solve import integrate
from .spec import NetworkError, parse_network, read_network_toml

__all__ = ["Network", "load_network", "network_from_mapping"]


@dataclass(frozen=True, eq=False)
class Network:
    name: str
    gas: Gas
    gas_model: str
    p_atm_pa: float
    supplies: tuple[Supply, ...]
    vents: tuple[Vent, ...]
    solenoids: tuple[Solenoid, ...]
    lines: tuple[Line, ...]
    actuators: tuple[Actuator, ...]
    accuracy: float = 0.01
    close_fraction: float = 0.9
    open_fraction: float = 0.1
    t_end_s: float = 0.0
    cycles: int = 0
    rtol: float = 1e-5
    atol: float = 1e-8
    samples_per_s: float = 500.0
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        sup = {s.name for s in self.supplies}
        ven = {v.name for v in self.vents}
        for sv in self.solenoids:
            if sv.supply not in sup:
                raise NetworkError(
                    f"solenoid {sv.name!r}: `supply` = {sv.supply!r} is not a [[supply]] "
                    f"({', '.join(sorted(sup)) or 'none'})"
                )
            if sv.vent not in ven:
                raise NetworkError(
                    f"solenoid {sv.name!r}: `vent` = {sv.vent!r} is not a [[vent]] ({', '.join(sorted(ven)) or 'none'})"
                )
        if not self.solenoids:
            raise NetworkError("a network needs at least one [[solenoid]]")

    def supply_of(self, sv: Solenoid) -> Supply:
        return next(s for s in self.supplies if s.name == sv.supply)

    @property
    def period_s(self) -> float:
        """Longest period among the periodic schedules (inf if none is periodic)."""
        per = [sv.schedule.period_s for sv in self.solenoids if sv.schedule.periodic]
        return max(per) if per else math.inf

    @property
    def periodic(self) -> bool:
        return all(sv.schedule.periodic for sv in self.solenoids)

    def run_length_s(self, cycles: int | None = None) -> float:
        c = self.cycles if cycles is None else cycles
        if cycles is None and self.t_end_s > 0:
            return self.t_end_s
        if c and math.isfinite(self.period_s):
            return c * self.period_s
        raise NetworkError("`network.t_end_ms` = 0 and no `cycles` of a periodic schedule: give the run length")

    def with_frequency_factor(self, factor: float) -> "Network":
        """Every periodic schedule sped up by ``factor`` (delays and hardware unchanged)."""
        sols = tuple(
            replace(
                sv,
                schedule=sv.schedule.with_frequency(sv.schedule.frequency_hz * factor)
                if sv.schedule.periodic
                else sv.schedule,
            )
            for sv in self.solenoids
        )
        return replace(self, solenoids=sols)

    def with_tube_length(self, length_m: float) -> "Network":
        """The same network with every tube of length ``length_m`` (0: tubes removed)."""
        return replace(
            self, lines=tuple(replace(ln, length_m=length_m) if ln.kind == "tube" else ln for ln in self.lines)
        )

    def simulate(
        self, *, t_end_s: float | None = None, cycles: int | None = None, method: str = "LSODA", progress=None
    ):
        """Integrate from rest and evaluate every actuator's switching events
        (:func:`coupling.commands.network.metrics.evaluate`)."""
        t_end = t_end_s if t_end_s is not None else self.run_length_s(cycles)
        asm = assemble(self)
        sol = integrate(self, asm, t_end, method=method, progress=progress)
        return evaluate(self, sol)


def _law_for(design, override: str, level: int, options: RunOptions, curves: dict):
    """The membrane law of a design through the pipeline's own builders (the FEM curve from
    :func:`coupling.stages.membrane.membrane_stage`, cached; the law from :func:`coupling.build.membrane_law_of`)."""
    if override:
        design = replace(design, system=replace(design.system, membrane_law=override))
    if level >= 0:
        design = replace(design, fem=replace(design.fem, level=level))
    lkey = (design.fem_key(), repr(design.system), repr(design.membrane), repr(design.material))
    if lkey in curves:
        return design, curves[lkey]
    curve = None
    if design.system.membrane_law == "fem":
        key = design.fem_key()
        if key not in curves:
            curves[key] = membrane_stage(design, None, options).curve
        curve = curves[key]
    curves[lkey] = membrane_law_of(design, curve)  # one law object per distinct design
    return design, curves[lkey]


def design_closing_level(design, curve) -> tuple[float | None, str]:
    """The chamber gauge pressure P2 at which a valve design with a liquid side is closed, from
    its own FEM curve with contact: P_l + ΔP_hydraulic (R_liquid/R_open ≥ closed_ratio) for a
    channel, P_l + ΔP_touch over a plane (a seat closes at contact), as in the valve job's
    t_close (:func:`coupling.stages.closing.closing_level_pa`); ``(None, why)`` where it does not
    close within the FEM range. The second item names the source for the output."""
    side = design.liquid
    name = "hydraulic" if side.kind == "channel" else "touch"
    level = closing_level_pa(design, closing_of(design, curve))
    if level is None:
        return None, (f"design {design.name!r} does not close within its FEM range ({name} closing not reached)")
    value = level - side.pressure_pa
    return level, (
        f"design {design.name!r}: {name} closing ΔP = {value / 1e3:.4g} kPa + Pl "
        f"{side.pressure_pa / 1e3:.4g} kPa, FEM level {design.fem.level}"
    )


def _closing_thresholds(t: dict, design, options: RunOptions, curves: dict):
    """(closing P, source, opening P, source) of an actuator: its own keys first, else, for a
    valve design with a liquid side, the design's computed closing (:func:`design_closing_level`;
    the valve reopens when P2 falls back below it), else ``None`` (the network's fractions)."""
    closing = t["closing_pressure_kpa"] or None
    opening = t["opening_pressure_kpa"] or None
    csrc, osrc = "closing_pressure_kpa", "opening_pressure_kpa"
    if design.liquid.kind != "none" and (closing is None or opening is None):
        key = design.fem_key()
        if key not in curves:
            curves[key] = membrane_stage(design, None, options).curve
        level, src = design_closing_level(design, curves[key])
        if level is not None:
            if closing is None:
                closing, csrc = level, src
            if opening is None:
                opening, osrc = level, src
    return closing, csrc, opening, osrc


def network_from_mapping(
    data: dict,
    *,
    source: str = "network",
    base_dir: Path | None = None,
    options: RunOptions = RunOptions(),
    law_override: str | None = None,
) -> Network:
    """A :class:`Network` from parsed TOML (validated by :func:`coupling.commands.network.spec.parse_network`).

    ``options.cache_dir`` is the FEM cache of the actuators' membranes. ``law_override`` replaces every
    actuator's membrane law (tests: ``"linear_fit"`` or
    ``"analytic"`` instead of the FEM)."""
    s = parse_network(data, source=source, base_dir=base_dir)
    nw, sch = s["network"], s["schedule"]
    gas = Gas(
        viscosity_pa_s=nw["viscosity_upa_s"],
        r_specific_j_kg_k=nw["r_specific_j_kg_k"],
        temperature_k=nw["temperature_k"],
        gamma=nw["gamma"],
    )
    supplies = tuple(Supply(t["name"], t["pressure_kpa"]) for t in s["supply"])
    vents = tuple(Vent(t["name"]) for t in s["vent"])
    sols = []
    for i, t in enumerate(s["solenoid"]):
        where = f"solenoid[{i}] ({t['name']})"
        kinds = [bool(t["phase_column"]), bool(t["on_ms"] or t["off_ms"]), t["frequency_hz"] > 0]
        if sum(kinds) != 1:
            raise NetworkError(
                f"{source}: `{where}`: give exactly one schedule: `phase_column`, "
                "`on_ms`/`off_ms`, or `frequency_hz` (with `duty`)"
            )
        try:
            if kinds[0]:
                if not sch["phases"]:
                    raise NetworkError("`phase_column` needs [schedule].phases")
                sched = Schedule(
                    "phases",
                    frequency_hz=sch["frequency_hz"],
                    start_s=sch["start_ms"],
                    phases=tuple(sch["phases"]),
                    column=t["phase_column"] - 1,
                )
            elif kinds[1]:
                sched = Schedule("times", on_s=tuple(t["on_ms"]), off_s=tuple(t["off_ms"]))
            else:
                sched = Schedule("periodic", frequency_hz=t["frequency_hz"], duty=t["duty"], start_s=t["start_ms"])
        except ValueError as exc:
            raise NetworkError(f"{source}: `{where}`: {exc}") from None
        if t["flow"] == "iso6358":
            law = Iso6358Valve(
                t["sonic_conductance_dm3_s_bar"],
                t["critical_ratio"],
                t["subsonic_index"],
                temperature_k=gas.temperature_k,
            )
        else:
            # the surrogate is calibrated to the paper's totals Rw = Ri + Rv with its Table 1 channel
            ri = channel_resistance(3000e-6, 100e-6, 100e-6, gas.viscosity_pa_s)
            law = calibrate_valve(
                t["calibration"], variant="compressible", ri_pa_s_per_m3=ri, gas=gas, p_atm_pa=nw["p_atm_kpa"]
            )
        sols.append(
            Solenoid(
                t["name"],
                t["supply"],
                t["vent"],
                t["outlet"],
                t["flow"],
                law,
                sched,
                opening=t["opening"],
                delay_s=t["delay_ms"],
                dead_volume_m3=t["dead_volume_nl"],
            )
        )
    lines = [
        Line(
            "tube",
            t["name"],
            t["from"],
            t["to"] or None,
            t["length_mm"],
            bore_m=t["bore_mm"],
            segments=t["segments"] or None,
            model=t["model"],
            inertance=t["inertance"],
        )
        for t in s["tube"]
    ]
    lines += [
        Line(
            "channel",
            t["name"],
            t["from"],
            t["to"] or None,
            t["length_um"],
            width_m=t["width_um"],
            height_m=t["height_um"],
            segments=t["segments"] or None,
            model=t["model"],
        )
        for t in s["channel"]
    ]
    curves: dict = {}
    acts = []
    for t in s["actuator"]:
        design, law = _law_for(t["design_obj"], law_override or t["membrane_law"], t["level"], options, curves)
        ch = design.chamber
        closing, csrc, opening, osrc = _closing_thresholds(t, design, options, curves)
        acts.append(
            Actuator(
                t["name"],
                t["channel"],
                t["position_um"],
                law,
                ch.length_m * ch.width_m * ch.height_m + ch.dead_volume_m3,
                design_name=design.name,
                closing_pressure_pa=closing,
                opening_pressure_pa=opening,
                meta={"membrane_law": design.system.membrane_law, "level": design.fem.level},
                closing_source=csrc,
                opening_source=osrc,
            )
        )
    try:
        net = Network(
            nw["name"] or "network",
            gas,
            nw["gas_model"],
            nw["p_atm_kpa"],
            supplies,
            vents,
            tuple(sols),
            tuple(lines),
            tuple(acts),
            accuracy=nw["accuracy"],
            close_fraction=nw["close_fraction"],
            open_fraction=nw["open_fraction"],
            t_end_s=nw["t_end_ms"],
            cycles=nw["cycles"],
            rtol=nw["rtol"],
            atol=nw["atol"],
            samples_per_s=nw["samples_per_ms"] * 1e3,
            source=source,
        )
        assemble(net)  # the graph's cross-references (channels, positions, gas volumes) checked on load
        return net
    except NetworkError as exc:
        raise NetworkError(f"{source}: {exc}") from None


def load_network(path: str | Path, *, options: RunOptions = RunOptions(), law_override: str | None = None) -> Network:
    """Read and validate a network file (errors name the file, the key and the range)."""
    path = Path(path)
    data = read_network_toml(path)
    data.setdefault("network", {})
    if not data["network"].get("name"):
        data["network"]["name"] = path.stem
    return network_from_mapping(
        data, source=str(path), base_dir=path.parent, options=options, law_override=law_override
    )
