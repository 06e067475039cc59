"""The ``pneumact chip`` job: a ParchMint chip's control network built, solved and written.

:func:`run_chip` reads the chip (:func:`coupling.files.parchmint.read_chip`), builds its control
network (:func:`coupling.commands.chip.network_of.network_of`), writes it as a ``pneumact
network`` file with its valve designs, solves the FEM of each distinct valve design not yet in the
cache into the cache (one FEM per design, in parallel on the sweep's Dask engine:
:func:`coupling.commands.sweep.run.solve_membranes`), then loads that file as ``pneumact network``
does (the valve curves now read from the cache) and solves it with the same job
(:func:`coupling.commands.network.job.run_network`). Without a cache the network's loader solves
each distinct design itself, in this process. With neither ``n_workers`` nor ``scheduler_address``
given, a single FEM to solve is solved in this process (a local cluster only for two or more).
The ports are switched by the default schedule (every port on at 0, off at ``[schedule] off_ms``),
a step table or peristaltic pumps (:mod:`coupling.commands.chip.schedules`). Every valve is timed on
its first close event (its port's first switch-on) and its first open event (the switch-off after
it); times are from the solenoid command, so they include its switching delay.

The outputs (:mod:`coupling.commands.chip.outputs`) are written into one folder, each atomically.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from coupling.build import fem_cache_key, fem_state_key
from coupling.commands.network import load_network
from coupling.commands.network.job import run_network
from coupling.commands.sweep.run import solve_membranes
from coupling.design import Design, load_design
from coupling.files.cache import curve_cache_path
from coupling.files.parchmint import Chip, read_chip
from coupling.options import RunOptions

from .config import ChipConfig
from .network_of import ChipNetwork, ValveRecord, network_of
from .outputs import write_chip_outputs
from .schedules import ChipScheduleError, apply_schedules, pump_states, read_step_table

__all__ = ["ValveTiming", "PortTiming", "ChipRun", "run_chip", "NETWORK_FILE"]

#: The network file written into the output folder (its valve designs beside it, in designs/).
NETWORK_FILE = "network.toml"


@dataclass(frozen=True)
class ValveTiming:
    """One valve's row: its :class:`ValveRecord`, its closing pressure ``p_close_pa`` (chamber
    gauge pressure at which it counts as closed) and where that comes from, the first close and
    open times [s] from the solenoid command (``None`` where not reached), ``closes`` (the
    chamber reaches ``p_close_pa`` at the supply), the ``note`` and the time of the command
    that closes it ``t_command_s`` [s] from the start of the run (``None``: never switched on)."""

    record: ValveRecord
    p_close_pa: float | None
    p_close_source: str
    t_close_s: float | None
    t_open_s: float | None
    closes: bool
    note: str
    t_command_s: float | None = None


@dataclass(frozen=True)
class PortTiming:
    """A control port: its ``valves``, the longest on-chip control path to one of them
    ``path_m``, its slowest valve (largest t_close + t_open) and ``f_max_hz`` = 1 / (t_close +
    t_open) of that valve (``None`` if a valve of the port does not close or reopen)."""

    port: str
    valves: tuple[str, ...]
    path_m: float | None
    slowest: str | None
    f_max_hz: float | None


@dataclass
class ChipRun:
    """A ``pneumact chip`` run: the chip, its network, the valve and port rows, the FEM figures
    (``designs`` distinct valve designs, ``fem_keys`` distinct FEM curves, ``fem_cached`` of them
    already in the cache), the solver's figures and the files written."""

    chip: Chip
    network: ChipNetwork
    config: ChipConfig
    valves: list[ValveTiming]
    ports: list[PortTiming]
    fem_keys: int
    fem_cached: int
    load_s: float
    solve_s: float
    stats: dict
    late: tuple[str, ...] = ()
    paths: dict = field(default_factory=dict)


#: A valve is *late* when its t_close exceeds this multiple of the median t_close of the chip.
LATE_FACTOR = 1.5


def _curve_key(design: Design) -> str:
    """The cache key of a design's FEM curve, as the membrane stage files it
    (:func:`coupling.stages.membrane.membrane_stage`)."""
    return fem_state_key(design) if design.liquid.kind != "none" else fem_cache_key(design)


def _distinct_designs(network: ChipNetwork, folder: Path) -> dict[str, Design]:
    """``{curve key: design}``: one valve design (as written into ``folder``) per distinct FEM curve."""
    designs: dict[str, Design] = {}
    for path in network.designs:
        design = load_design(folder / path)
        designs.setdefault(_curve_key(design), design)
    return designs


def _cached(cache_dir: Path | None, key: str) -> bool:
    return cache_dir is not None and curve_cache_path(cache_dir, key).is_file()


def _solve_designs(designs: dict[str, Design], options: RunOptions, engine: dict) -> None:
    """The FEM curves of ``designs`` not yet in ``options.cache_dir`` solved into it
    (:func:`solve_membranes` on ``engine``: ``serial``, ``n_workers``, ``scheduler_address``,
    ``client``); a failed FEM is a :class:`RuntimeError` naming its valve design."""
    todo = {k: d for k, d in designs.items() if options.refresh or not _cached(options.cache_dir, k)}
    if options.cache_dir is None or not todo:
        return
    serial = engine.get("serial", False) or (
        len(todo) == 1 and not any(engine.get(k) for k in ("n_workers", "scheduler_address", "client"))
    )
    with options.progress(len(todo), "valve FEM") as update:
        results = solve_membranes(
            todo,
            cache_dir=Path(options.cache_dir).resolve(),
            refresh_cache=options.refresh,
            client=engine.get("client"),
            scheduler_address=engine.get("scheduler_address"),
            n_workers=engine.get("n_workers"),
            serial=serial,
            progress=update,
        )
    failed = [(todo[k], r.error) for k, r in results.items() if r.error]
    if failed:
        design, error = failed[0]
        more = f" (and {len(failed) - 1} more valve designs)" if len(failed) > 1 else ""
        raise RuntimeError(f"valve design {design.name!r}: its FEM failed: {error}{more}")


def _first(events: list[dict], actuator: str, direction: str) -> dict | None:
    return next((e for e in events if e["actuator"] == actuator and e["direction"] == direction), None)


def _valve_rows(network: ChipNetwork, net, result) -> list[ValveTiming]:
    acts = {a.name: a for a in net.actuators}
    p1 = max(s.pressure_pa for s in net.supplies)
    rows = []
    for rec in network.valves:
        act = acts[rec.actuator]
        if act.closing_pressure_pa is not None:
            p_close, src = act.closing_pressure_pa, act.closing_source
        else:
            p_close, src = net.close_fraction * p1, f"{net.close_fraction:g} × supply"
        close, open_ = _first(result.events, rec.actuator, "close"), _first(result.events, rec.actuator, "open")
        t_close = close["t_close_s"] if close else None
        closes = t_close is not None
        t_open = open_["t_open_s"] if open_ and closes else None
        notes = [rec.note] if rec.note else []
        if close is None:
            notes.append("no close event: its port is never switched on in the run")
        elif not closes:
            notes.append(
                f"never closes: its chamber reaches {close['p_reached_pa'] / 1e3:.4g} kPa of the "
                f"{p_close / 1e3:.4g} kPa it needs"
            )
        elif t_open is None:
            notes.append("does not reopen within the run")
        t_command = close["t_command_s"] if close else None
        rows.append(ValveTiming(rec, p_close, src, t_close, t_open, closes, "; ".join(notes), t_command))
    return rows


def _port_rows(chip: Chip, valves: list[ValveTiming]) -> list[PortTiming]:
    out = []
    for port in chip.control_ports:
        mine = [v for v in valves if v.record.control_port == port]
        paths = [v.record.control_path_m for v in mine if math.isfinite(v.record.control_path_m)]
        cycle = {
            v.record.valve: (v.t_close_s + v.t_open_s if v.t_close_s is not None and v.t_open_s is not None else None)
            for v in mine
        }
        timed = [c for c in cycle.values() if c is not None]
        slowest = max((k for k, c in cycle.items() if c is not None), key=lambda k: cycle[k], default=None)
        f_max = 1.0 / max(timed) if timed and len(timed) == len(cycle) and max(timed) > 0 else None
        out.append(PortTiming(port, tuple(v.record.valve for v in mine), max(paths) if paths else None, slowest, f_max))
    return out


def _late(valves: list[ValveTiming]) -> tuple[str, ...]:
    times = sorted(v.t_close_s for v in valves if v.t_close_s is not None)
    if len(times) < 2:
        return ()
    n = len(times)
    median = times[n // 2] if n % 2 else 0.5 * (times[n // 2 - 1] + times[n // 2])
    return tuple(v.record.valve for v in valves if v.t_close_s is not None and v.t_close_s > LATE_FACTOR * median)


def _scheduled(network: ChipNetwork, chip: Chip, config: ChipConfig, table: Path | None) -> ChipNetwork:
    """``network`` with the ports of ``[schedule] pumps`` and of the step table ``table`` switched as
    they say (:mod:`coupling.commands.chip.schedules`); a port in both is a :class:`ChipScheduleError`."""
    t_end = config["schedule"]["t_end_ms"]
    states = pump_states(config["schedule"]["pumps"], chip.control_ports, t_end, config.source)
    if table is not None:
        steps = read_step_table(table, chip.control_ports, t_end)
        both = sorted(set(steps) & set(states))
        if both:
            raise ChipScheduleError(
                f"{table}: port `{both[0]}` is both in the table and in a pump (`schedule.pumps` of {config.source})"
            )
        states.update(steps)
    return apply_schedules(network, states) if states else network


def run_chip(
    chip: Chip | str | Path,
    config: ChipConfig,
    out_dir: Path | None,
    *,
    options: RunOptions = RunOptions(),
    figures: bool = True,
    progress=None,
    serial: bool = False,
    n_workers: int | None = None,
    scheduler_address: str | None = None,
    client=None,
    schedule: Path | None = None,
) -> ChipRun:
    """Time every valve of ``chip`` (a :class:`Chip` or its file; module docstring); the outputs
    go into ``out_dir`` (default ``results/<chip name>/``). The valve FEM runs in this process
    (``serial``), on ``client``, on the Dask cluster at ``scheduler_address`` or on a local
    cluster of ``n_workers`` (default one per core), as ``pneumact sweep``'s. ``options.progress``
    shows the valve FEM, ``progress`` the network's solve. ``schedule``: a step table file
    (:func:`coupling.commands.chip.schedules.read_step_table`). Returns the :class:`ChipRun`."""
    if not isinstance(chip, Chip):
        chip = read_chip(chip)
    network = _scheduled(network_of(chip, config), chip, config, schedule)
    out = Path(out_dir) if out_dir is not None else Path("results") / network.name
    out.mkdir(parents=True, exist_ok=True)
    network_path = network.write(out, filename=NETWORK_FILE)
    designs = _distinct_designs(network, out)
    fem_keys, fem_cached = len(designs), sum(_cached(options.cache_dir, k) for k in designs)
    t0 = time.perf_counter()
    engine = {"serial": serial, "n_workers": n_workers, "scheduler_address": scheduler_address, "client": client}
    _solve_designs(designs, options, engine)
    solved = options.cache_dir is not None  # the curves are in the cache now: not solved again
    net = load_network(network_path, options=replace(options, refresh=False) if solved else options)
    t1 = time.perf_counter()
    result, _, _ = run_network(net, None, figures=False, studies=False, progress=progress)
    t2 = time.perf_counter()
    valves = _valve_rows(network, net, result)
    run = ChipRun(
        chip=chip,
        network=network,
        config=config,
        valves=valves,
        ports=_port_rows(chip, valves),
        fem_keys=fem_keys,
        fem_cached=fem_cached,
        load_s=t1 - t0,
        solve_s=t2 - t1,
        stats=dict(result.stats),
        late=_late(valves),
    )
    run.paths = {NETWORK_FILE: network_path, **write_chip_outputs(run, out, figures=figures)}
    return run
