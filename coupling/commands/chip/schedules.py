"""Schedules of a chip's control ports: a CSV step table, peristaltic pumps, or the default.

Default: every port is switched on at 0 and off at ``[schedule] off_ms`` (as
:func:`coupling.commands.chip.network_of.network_of` writes it). A schedule replaces that for the
ports it names; the others keep it.

Step table (``--schedule FILE``)
    A CSV file whose first column is ``t [ms]`` (the time each row starts) or ``dt [ms]`` (how long
    each row lasts; the first row starts at 0), then one column per control port, headed by its
    component id, with 1 (pressurised) or 0 (vented) in each row. Before its first row a port is
    vented; its last row holds to the end of the run (``[schedule] t_end_ms``).
Peristaltic pumps (``[schedule] pumps``)
    ``pumps = [{ports = ["c1", "c2", "c3"], period_ms = 60}]``: the ports follow the network's
    phase macro (:class:`coupling.commands.network.schedule.Schedule`, kind ``phases``): one
    cycle of ``period_ms`` split into equal phases, port k pressurised in phase j when character
    k of ``phases[j]`` is "1". ``phases`` defaults to :data:`PERISTALTIC` for three ports.

A schedule says when a port is pressurised: the solenoid's own polarity (``[port.ID] inverted``)
applies to the default schedule's commands only.
"""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import accumulate
from pathlib import Path
from typing import Any, Mapping, Sequence

from coupling.commands.network.schedule import Schedule
from coupling.files.tables import TableError, column_si, read_csv

from .network_of import ChipNetwork
from .topology import node_name

__all__ = ["ChipScheduleError", "PERISTALTIC", "read_step_table", "pump_states", "apply_schedules"]

#: The three-valve peristaltic sequence (1 = pressurised: the valve is closed).
PERISTALTIC = ("101", "100", "110", "010", "011", "001")

#: ``{port: [(t [s], pressurised), ...]}``: each port's state from each time on, in time order.
States = dict[str, list[tuple[float, bool]]]


class ChipScheduleError(ValueError):
    """A chip schedule (step table or pump) is not usable; the message names where."""


def read_step_table(path: str | Path, ports: Sequence[str], t_end_s: float) -> States:
    """The step table at ``path`` (module docstring) as :data:`States` of the ports it names.
    Every problem is a :class:`~coupling.files.tables.TableError` naming the file, the line and
    the column as written: a first column other than ``t``/``dt`` in ms or s, a column that is no
    control port of the chip (``ports``), a cell other than 0 or 1, times that do not increase, a
    row at or after the run's end ``t_end_s``."""
    table = read_csv(path)
    names = list(table)
    first = names[0]
    if first not in ("t", "dt"):
        raise TableError(f"{table.at(first)}: the first column must be `t [ms]` or `dt [ms]`")
    times = column_si(table, first, allowed_units=("ms", "s"), what="a time")
    if len(times) == 0:
        raise TableError(f"{table.source}: no rows below the header (line {table.header_line})")
    if first == "dt":
        for i, dt in enumerate(times):
            if dt <= 0:
                raise TableError(f"{table.at(first, i)}: `{table[first][1][i]}` is not > 0")
        times = [0.0, *accumulate(float(dt) for dt in times[:-1])]
    else:
        for i, t in enumerate(times):
            if t < 0:
                raise TableError(f"{table.at(first, i)}: `{table[first][1][i]}` is not ≥ 0")
            if i and t <= times[i - 1]:
                raise TableError(f"{table.at(first, i)}: `{table[first][1][i]}` is not after the row above")
    for i, t in enumerate(times):
        if t >= t_end_s:
            raise TableError(
                f"{table.at(first, i)}: the row starts at {t * 1e3:g} ms, at or after the run's end "
                f"{t_end_s * 1e3:g} ms ([schedule] t_end_ms)"
            )
    if len(names) < 2:
        raise TableError(f"{table.at(first)}: no port columns after it")
    out: States = {}
    for name in names[1:]:
        if name not in ports:
            raise TableError(
                f"{table.at(name)}: not a control port of the chip; its ports: {', '.join(ports) or 'none'}"
            )
        cells = table[name][1]
        states = []
        for i, cell in enumerate(cells):
            if cell not in ("0", "1"):
                raise TableError(f"{table.at(name, i)}: `{cell}` is not 0 or 1 (1 = pressurised)")
            states.append((float(times[i]), cell == "1"))
        out[name] = states
    return out


def _pump_error(source: str, where: str, what: str) -> ChipScheduleError:
    return ChipScheduleError(f"{source}: `schedule.pumps{where}` {what}")


def pump_states(pumps: Sequence[Mapping[str, Any]], ports: Sequence[str], t_end_s: float, source: str) -> States:
    """The :data:`States` of ``pumps`` (``[schedule] pumps`` as read, ``period_ms`` in ms;
    module docstring) over a run of ``t_end_s``. A pump that names no control port of the chip,
    a port in two pumps, a period that is not > 0 or phases that do not fit its ports is a
    :class:`ChipScheduleError` naming ``source`` and the item."""
    out: States = {}
    for n, pump in enumerate(pumps):
        at = f"[{n}]"
        if not isinstance(pump, Mapping):
            raise _pump_error(source, at, "must be a table {ports = [...], period_ms = ...}")
        unknown = set(pump) - {"ports", "period_ms", "phases"}
        if unknown:
            raise _pump_error(
                source, f"{at}.{sorted(unknown)[0]}", "is not a known key; allowed: ports, period_ms, phases"
            )
        names = pump.get("ports")
        if not isinstance(names, list) or not names or not all(isinstance(p, str) for p in names):
            raise _pump_error(source, f"{at}.ports", f"= {names!r} must be a non-empty list of control port ids")
        for k, p in enumerate(names):
            if p not in ports:
                raise _pump_error(
                    source,
                    f"{at}.ports[{k}]",
                    f"= {p!r} is not a control port of the chip; its ports: {', '.join(ports)}",
                )
            if p in out or names.count(p) > 1:
                raise _pump_error(source, f"{at}.ports[{k}]", f"= {p!r}: a port follows one pump only")
        period = pump.get("period_ms")
        if isinstance(period, bool) or not isinstance(period, (int, float)) or not (0 < period < math.inf):
            raise _pump_error(source, f"{at}.period_ms", f"= {period!r} is outside the allowed range > 0")
        phases = pump.get("phases", list(PERISTALTIC) if len(names) == 3 else None)
        if (
            not isinstance(phases, list)
            or not phases
            or not all(isinstance(p, str) and len(p) == len(names) and set(p) <= {"0", "1"} for p in phases)
        ):
            raise _pump_error(
                source,
                f"{at}.phases",
                f"= {phases!r} must be a list of strings of 0 and 1, one character per port ({len(names)})"
                + ("" if len(names) == 3 else "; it has no default for other than three ports"),
            )
        for k, p in enumerate(names):
            macro = Schedule("phases", frequency_hz=1e3 / period, phases=tuple(phases), column=k)
            out[p] = macro.commands(t_end_s)
    return out


def _solenoid_of(network: ChipNetwork, port: str) -> dict:
    """The ``[[solenoid]]`` table of the network that feeds ``port`` (through its tube)."""
    tube = next(t for t in network.data["tube"] if t["to"] == node_name(port))
    return next(s for s in network.data["solenoid"] if s["outlet"] == tube["from"])


def apply_schedules(network: ChipNetwork, states: States) -> ChipNetwork:
    """``network`` with the solenoids of the ports in ``states`` switched as their states say
    (``on_ms``/``off_ms`` at each change, from vented before the first); the others unchanged."""
    data = {k: ([dict(item) for item in v] if isinstance(v, list) else v) for k, v in network.data.items()}
    changed = replace(network, data=data)
    for port, steps in states.items():
        sol = _solenoid_of(changed, port)
        on, off, state = [], [], False
        for t, s in steps:
            if s != state:
                (on if s else off).append(round(t * 1e3, 9))
                state = s
        sol["on_ms"], sol["off_ms"] = on, off
    return changed
