"""Switching schedules of the network's solenoid valves (times, periodic, or a phase sequence).

A schedule gives the *commanded* state of one 3/2 valve over time: ``True`` = energised
(outlet connected to the supply), ``False`` = de-energised (outlet vented). The valve itself
follows its command after its switching delay (:mod:`coupling.commands.network.elements`).

Kinds
-----
``times``
    Explicit command times: switch on at each of ``on_s``, off at each of ``off_s``.
``periodic``
    On at ``start_s + k/f``, off ``duty/f`` later (k = 0, 1, ...).
``phases``
    A phase sequence shared by several valves (a peristaltic pump: 101/100/110/010/011/001):
    the cycle 1/f is split into equal phases; in phase j the valve is on when character
    ``column`` of ``phases[j]`` is "1". The pump's frequency is the cycle frequency f.

All times SI (s). The valve is off before its first command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

__all__ = ["Schedule"]

_KINDS = ("times", "periodic", "phases")


@dataclass(frozen=True)
class Schedule:
    """Commanded state of one valve over time (module docstring)."""

    kind: str
    on_s: tuple[float, ...] = ()
    off_s: tuple[float, ...] = ()
    frequency_hz: float = 0.0
    duty: float = 0.5
    start_s: float = 0.0
    phases: tuple[str, ...] = ()
    column: int = 0

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"schedule `kind` = {self.kind!r}; allowed: {', '.join(map(repr, _KINDS))}")
        if self.kind == "times":
            for name in ("on_s", "off_s"):
                for t in getattr(self, name):
                    if not (math.isfinite(t) and t >= 0):
                        raise ValueError(f"schedule `{name}` value {t!r} is outside the allowed range ≥ 0")
            if set(self.on_s) & set(self.off_s):
                raise ValueError("schedule: a time is both an on and an off command")
        else:
            if not (math.isfinite(self.frequency_hz) and self.frequency_hz > 0):
                raise ValueError(f"schedule `frequency_hz` = {self.frequency_hz!r} is outside the allowed range > 0")
            if not (math.isfinite(self.start_s) and self.start_s >= 0):
                raise ValueError(f"schedule `start_s` = {self.start_s!r} is outside the allowed range ≥ 0")
        if self.kind == "periodic" and not (0.0 < self.duty < 1.0):
            raise ValueError(f"schedule `duty` = {self.duty!r} is outside the allowed range 0 < duty < 1")
        if self.kind == "phases":
            if (
                not self.phases
                or len({len(p) for p in self.phases}) != 1
                or any(set(p) - {"0", "1"} for p in self.phases)
            ):
                raise ValueError(
                    f"schedule `phases` = {list(self.phases)!r}: a non-empty list of equal-length strings of 0 and 1"
                )
            if not (0 <= self.column < len(self.phases[0])):
                raise ValueError(
                    f"`phase_column` = {self.column + 1} is outside the allowed range 1 … {len(self.phases[0])}"
                )

    @property
    def periodic(self) -> bool:
        return self.kind in ("periodic", "phases")

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz if self.periodic else math.inf

    def with_frequency(self, frequency_hz: float) -> "Schedule":
        """The same periodic schedule at another frequency (phases and duty kept)."""
        if not self.periodic:
            raise ValueError("only a periodic or phase schedule has a frequency")
        return replace(self, frequency_hz=float(frequency_hz))

    def commands(self, t_end_s: float) -> list[tuple[float, bool]]:
        """``[(t, new_state), ...]`` of the command changes in [0, t_end), in time order."""
        out: list[tuple[float, bool]] = []
        if self.kind == "times":
            raw = sorted([(t, True) for t in self.on_s] + [(t, False) for t in self.off_s])
        elif self.kind == "periodic":
            T = self.period_s
            n = int(math.ceil((t_end_s - self.start_s) / T)) + 1
            raw = []
            for k in range(max(n, 0)):
                t0 = self.start_s + k * T
                raw += [(t0, True), (t0 + self.duty * T, False)]
        else:
            T = self.period_s
            n_ph = len(self.phases)
            n = int(math.ceil((t_end_s - self.start_s) / T)) + 1
            raw = []
            for k in range(max(n, 0)):
                for j, ph in enumerate(self.phases):
                    raw.append((self.start_s + (k + j / n_ph) * T, ph[self.column] == "1"))
        state = False
        for t, s in raw:
            if t >= t_end_s:
                break
            if s != state:
                out.append((float(t), s))
                state = s
        return out
