"""Files of a chip run (``results/<chip>/``), each written atomically.

- ``valves.csv``: per valve ``valve, entity, control_port, flow_connection, type, width [µm],
  length [µm], control_path [mm], P_close [kPa], t_close [ms], t_open [ms], closes, note``
  (width × length the membrane footprint, the shorter side first; P_close the chamber gauge
  pressure at which the valve counts as closed; times from the solenoid command);
- ``ports.csv``: per control port ``control_port, valves, path [mm], f_max [Hz]`` (path: the
  longest on-chip control path to a valve of the port; f_max: 1 / (t_close + t_open) of the
  port's slowest valve, a close and an open window back to back from rest);
- ``chip_timing.png``: the chip drawn from its geometry, valves coloured by t_close
  (:func:`coupling.plots.chip.plot_chip_timing`);
- ``summary.md``: valves, distinct designs, what is not modelled, the slowest valve and each
  port's f_max; a function of the chip and the configuration only (how many FEM curves this run
  solved or read from the cache is in the command's report, :func:`fem_report`);
- ``network.toml`` and ``designs/``: the network the chip became (written by the job), to edit
  and rerun with ``pneumact network``.
"""

from __future__ import annotations

import math
from pathlib import Path

from coupling.files.tables import write_csv
from coupling.plots.chip import CHIP_TIMING_PNG, plot_chip_timing
from pneumact_common.atomic import atomic_write_text

from .config import MIN_AUTO_THICKNESS_UM, THICKNESS_PER_SIDE
from .words import counted, four_digits

__all__ = ["write_chip_outputs", "summary_text", "fem_report", "VALVE_COLUMNS", "PORT_COLUMNS"]

VALVE_COLUMNS = (
    "valve",
    "entity",
    "control_port",
    "flow_connection",
    "type",
    "width [µm]",
    "length [µm]",
    "control_path [mm]",
    "P_close [kPa]",
    "t_close [ms]",
    "t_open [ms]",
    "closes",
    "note",
)
PORT_COLUMNS = ("control_port", "valves", "path [mm]", "f_max [Hz]")


def _finite(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def _hz(f: float | None) -> str:
    return "" if f is None else f"{f:.6g}"


def write_chip_outputs(run, out_dir: Path, *, figures: bool = True) -> dict:
    """Write valves.csv, ports.csv, chip_timing.png (with ``figures``) and summary.md of a
    :class:`coupling.commands.chip.job.ChipRun` into ``out_dir``; returns ``{name: path}``."""
    out_dir = Path(out_dir)
    v = run.valves
    cols = {
        "valve": ("", [r.record.valve for r in v]),
        "entity": ("", [r.record.entity for r in v]),
        "control_port": ("", [r.record.control_port or "" for r in v]),
        "flow_connection": ("", [r.record.flow_connection for r in v]),
        "type": ("", ["NORMALLY_OPEN" if r.record.normally_open else "NORMALLY_CLOSED" for r in v]),
        "width": ("µm", [r.record.width_m for r in v]),
        "length": ("µm", [r.record.length_m for r in v]),
        "control_path": ("mm", [_finite(r.record.control_path_m) for r in v]),
        "P_close": ("kPa", [r.p_close_pa for r in v]),
        "t_close": ("ms", [r.t_close_s for r in v]),
        "t_open": ("ms", [r.t_open_s for r in v]),
        "closes": ("", ["true" if r.closes else "false" for r in v]),
        "note": ("", [r.note for r in v]),
    }
    name = run.chip.name or run.network.name
    paths = {"valves.csv": write_csv(out_dir / "valves.csv", cols, comment=f"chip {name}: every valve timed")}
    pcols = {
        "control_port": ("", [p.port for p in run.ports]),
        "valves": ("", [" ".join(p.valves) for p in run.ports]),
        "path": ("mm", [p.path_m for p in run.ports]),
        "f_max [Hz]": ("", [_hz(p.f_max_hz) for p in run.ports]),
    }
    paths["ports.csv"] = write_csv(
        out_dir / "ports.csv",
        pcols,
        comment=f"chip {name}: f_max = 1 / (t_close + t_open) of the port's slowest valve",
    )
    if figures:
        extra = {cv.id: cv.position_m for c in run.chip.composites for cv in c.valves if cv.position_m is not None}
        drawn = {x.component for x in run.chip.valves} | set(extra)
        t_close = {r.record.valve: r.t_close_s if r.closes else math.inf for r in v if r.record.valve in drawn}
        paths[CHIP_TIMING_PNG] = plot_chip_timing(
            run.chip,
            t_close,
            out_dir / CHIP_TIMING_PNG,
            late=[x for x in run.late if x in drawn],
            extra_valves_m=extra,
            title=f"{name}: t_close of every valve",
        )
    paths["summary.md"] = atomic_write_text(out_dir / "summary.md", summary_text(run))
    return paths


def _num(x: float | None, scale: float = 1.0) -> str:
    return "—" if x is None else four_digits(x * scale)


def _ms(t: float | None) -> str:
    return _num(t, 1e3)


def fem_report(run) -> str:
    """This run's FEM curves: how many were read from the cache and how many solved (for the
    command's report; summary.md leaves it out, being the same for a cold and a cached run)."""
    solved = run.fem_keys - run.fem_cached
    return f"{counted(run.fem_keys, 'FEM curve')}: {run.fem_cached} read from the cache, {solved} solved"


def summary_text(run) -> str:
    """The run's summary.md: a function of the chip and the configuration (no wall times, no
    cache hits), so the file stays the same when the results are regenerated."""
    chip, nw, cfg = run.chip, run.network, run.config
    mem, liq = cfg["membrane"], cfg["liquid"]
    closed = [r for r in run.valves if r.closes]
    never = [r for r in run.valves if not r.closes]
    slowest = max(closed, key=lambda r: r.t_close_s, default=None)
    name = chip.name or nw.name
    if mem["thickness_um"] == "auto":
        thickness = (
            f"thickness {THICKNESS_PER_SIDE:g} × the valve's shorter side, at least {MIN_AUTO_THICKNESS_UM:g} µm "
            "(the default: the thin spin-coated membrane of multilayer soft lithography, 15 µm for a 100 µm valve, "
            "with which such valves close well below the supply; `[membrane] thickness_um` sets it); "
        )
    else:
        thickness = f"{mem['thickness_um'] * 1e6:g} µm thick (`[membrane] thickness_um`); "
    lines = [
        f"# Chip `{name}`",
        "",
        f"From `{Path(chip.source).name}`: {counted(len(run.valves), 'valve')} timed, "
        f"{counted(nw.distinct_designs, 'distinct valve design')} (by membrane footprint and liquid channel), "
        f"one FEM curve each, {counted(len(chip.control_ports), 'control port')}, "
        f"{counted(len(nw.data.get('channel', [])), 'control channel')}; "
        f"{counted(run.stats['nodes'], 'gas node') if 'nodes' in run.stats else '? gas nodes'}.",
        "",
        f"Membrane: PDMS, E = {mem['young_mpa'] / 1e6:g} MPa, {thickness}"
        + (
            f"flow channels {liq['depth_um'] * 1e6:g} µm deep ({liq['profile']}) under the valves."
            if liq["kind"] != "none"
            else "no liquid side (free membranes)."
        ),
        f"Supply {cfg['supply']['pressure_kpa'] / 1e3:g} kPa; every port switched on at 0 and off at "
        f"{cfg['schedule']['off_ms'] * 1e3:g} ms. t_close: first time the valve's chamber reaches P_close "
        "(its design's hydraulic closing pressure from the FEM with contact, or the configured level); "
        "t_open: first time it falls back below its opening level; both from the solenoid command "
        f"(they include its {cfg['solenoid']['delay_ms'] * 1e3:g} ms switching delay).",
        "",
    ]
    if slowest is not None:
        lines.append(
            f"Slowest valve: `{slowest.record.valve}` (port `{slowest.record.control_port}`, "
            f"control path {_num(slowest.record.control_path_m, 1e3)} mm): t_close {_ms(slowest.t_close_s)} ms, "
            f"t_open {_ms(slowest.t_open_s)} ms."
        )
    if never:
        lines.append(
            f"Never closing at the supply ({len(never)}): " + ", ".join(f"`{r.record.valve}`" for r in never) + "."
        )
    if run.late:
        lines.append(
            "Late (t_close above 1.5 × the chip's median, ringed in chip_timing.png): "
            + ", ".join(f"`{v}`" for v in run.late)
            + "."
        )
    lines += [
        "",
        "## Control ports",
        "",
        "f_max = 1 / (t_close + t_open) of the port's slowest valve: one close and one open window back to "
        "back from rest, each just long enough for that valve. It is an estimate from the single switching "
        "run, not a periodic simulation (rerun network.toml with a periodic schedule in `pneumact network` "
        "for the highest frequency in the periodic regime).",
        "",
        "| control port | valves | path [mm] | slowest valve | f_max [Hz] |",
        "|---|---|---|---|---|",
    ]
    for p in run.ports:
        lines.append(
            f"| {p.port} | {len(p.valves)} | {_num(p.path_m, 1e3)} | {p.slowest or '—'} | {_num(p.f_max_hz)} |"
        )
    lines += [
        "",
        "## Valves",
        "",
        "| valve | port | control path [mm] | P_close [kPa] | t_close [ms] | t_open [ms] | closes |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in run.valves:
        cp = _finite(r.record.control_path_m)
        lines.append(
            f"| {r.record.valve} | {r.record.control_port or '—'} | {_num(cp, 1e3)} | "
            f"{_num(r.p_close_pa, 1e-3)} | {_ms(r.t_close_s)} | "
            f"{_ms(r.t_open_s)} | {'yes' if r.closes else 'no'} |"
        )
    built = nw.summary_text().split("\nnot modelled (")[0].split("\nwarnings (")[0]
    lines += ["", "## The network built", "", "```", built.rstrip(), "```", ""]
    lines += _bullets(
        "Not modelled", [f"`{u.component}` ({u.entity or 'no entity'}): {u.reason}" for u in nw.unmodelled]
    )
    lines += _bullets(f"Building the network ({counted(len(nw.warnings), 'warning')})", nw.warnings)
    lines += _bullets("Read from the chip", chip.notes)
    lines += _bullets(f"Reading the chip ({counted(len(chip.warnings), 'warning')})", chip.warnings)
    return "\n".join(lines)


def _bullets(title: str, items) -> list[str]:
    """A ``## title`` section listing ``items`` as bullets, or nothing when there are none."""
    return ["## " + title, "", *[f"- {x}" for x in items], ""] if items else []
