r"""The elements of a pneumatic control network (SI), as loaded and validated by
:mod:`coupling.commands.network.spec`.

- :class:`Supply` -- a regulated source at a fixed gauge pressure; :class:`Vent` -- atmosphere.
- :class:`Solenoid` -- a 3/2-way valve: its outlet is connected to its supply while energised
  and to its vent otherwise, following the :class:`~coupling.commands.network.schedule.Schedule` after
  a switching delay. Flow law: ISO 6358 (:class:`cfd_surrogate.iso6358.Iso6358Valve`) or the
  project's calibrated poppet surrogate (:class:`cfd_surrogate.valve.PoppetValve` at an opening).
- :class:`Line` -- a tube (round bore, Hagen–Poiseuille R = 8 μ L/(π r⁴)) or an on-chip channel
  (eq 2's rectangular-duct R, :func:`cfd_surrogate.channel.channel_resistance`), with its gas
  volume; distributed into N segments (:func:`segments_for_accuracy`), or ``lumped`` as the TBC
  model lumps its channel (resistance in series with the upstream valve, volume at the downstream
  end: the network's one-node special case reproduces :func:`coupling.system.tbc.simulate_transient`).
- :class:`Actuator` -- a membrane valve of a design (its chamber gas volume and its membrane
  law, built by the system model's own code) at a position along a channel.

Segment count. A distributed line is a chain of N equal segments with nodes at the segment ends
(end nodes carry half a segment's volume). For the blocked line, the slowest diffusion mode's
rate of the chain is (4N²/RC) sin²(π/(4N)) against π²/(4RC) of the continuum, a relative error
ε ≈ π²/(48 N²) (second-order central differences). :func:`segments_for_accuracy` takes the
smallest N with that error ≤ the stated ``accuracy`` (1 % → N = 5); the blocked-line test checks
the order and the 1 % against the exact series solution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cfd_surrogate.channel import channel_resistance

from .schedule import Schedule

__all__ = ["Supply", "Vent", "Solenoid", "Line", "Actuator", "segments_for_accuracy", "mode_rate_error"]


def mode_rate_error(n_segments: int) -> float:
    """Relative error of the slowest blocked-line mode's rate with N segments (module docstring)."""
    x = math.pi / (4.0 * n_segments)
    return 1.0 - (math.sin(x) / x) ** 2


def segments_for_accuracy(accuracy: float) -> int:
    """Smallest N whose slowest-mode rate error :func:`mode_rate_error` is ≤ ``accuracy``."""
    if not (0.0 < accuracy < 0.5):
        raise ValueError(f"`accuracy` = {accuracy!r} is outside the allowed range 0 < accuracy < 0.5")
    n = 1
    while mode_rate_error(n) > accuracy:
        n += 1
    return n


@dataclass(frozen=True)
class Supply:
    name: str
    pressure_pa: float  # gauge


@dataclass(frozen=True)
class Vent:
    name: str


@dataclass(frozen=True, eq=False)
class Solenoid:
    """A 3/2 valve. ``law`` is an :class:`~cfd_surrogate.iso6358.Iso6358Valve` (``flow =
    "iso6358"``) or a :class:`~cfd_surrogate.valve.PoppetValve` used at ``opening`` (``flow =
    "poppet"``)."""

    name: str
    supply: str
    vent: str
    outlet: str
    flow: str
    law: Any
    schedule: Schedule
    opening: float = 1.0
    delay_s: float = 0.0
    dead_volume_m3: float = 0.0

    def actual_switches(self, t_end_s: float) -> list[tuple[float, float, bool]]:
        """``[(t_command, t_switch, state)]``: commands and when the valve follows them."""
        return [(t, t + self.delay_s, s) for t, s in self.schedule.commands(t_end_s)]


@dataclass(frozen=True)
class Line:
    """A tube or channel between two nodes (``end`` = ``None``: blocked end)."""

    kind: str  # "tube" or "channel"
    name: str
    start: str
    end: str | None
    length_m: float
    bore_m: float = 0.0  # tube
    width_m: float = 0.0  # channel
    height_m: float = 0.0  # channel
    segments: int | None = None  # None: from the accuracy
    model: str = "distributed"  # or "lumped"
    inertance: str = "auto"  # tubes: "auto", "on" or "off"

    def resistance_pa_s_per_m3(self, viscosity_pa_s: float, length_m: float | None = None) -> float:
        """Laminar resistance of (a piece of) the line: Hagen–Poiseuille or eq 2 [Pa·s/m³]."""
        L = self.length_m if length_m is None else length_m
        if self.kind == "tube":
            r = 0.5 * self.bore_m
            return 8.0 * viscosity_pa_s * L / (math.pi * r**4)
        return channel_resistance(L, self.width_m, self.height_m, viscosity_pa_s)

    @property
    def area_m2(self) -> float:
        if self.kind == "tube":
            return math.pi * 0.25 * self.bore_m**2
        return self.width_m * self.height_m

    def volume_m3(self, length_m: float | None = None) -> float:
        return self.area_m2 * (self.length_m if length_m is None else length_m)


@dataclass(frozen=True, eq=False)
class Actuator:
    """A membrane valve at ``position_m`` along channel ``channel``.

    ``law`` is a :class:`coupling.system.compliance.MembraneLaw`; ``chamber_volume_m3`` the gas
    chamber under the membrane (la·wa·ha + dead volume of its design); ``closing_pressure_pa``
    the chamber gauge pressure at which the valve counts as closed (``None``: the network's
    ``close_fraction`` of the supply), ``opening_pressure_pa`` likewise for open;
    ``closing_source``/``opening_source`` say where they came from (the actuator's key, or the
    valve design's computed closing, :func:`coupling.commands.network.model.design_closing_level`).
    """

    name: str
    channel: str
    position_m: float
    law: Any
    chamber_volume_m3: float
    design_name: str = ""
    closing_pressure_pa: float | None = None
    opening_pressure_pa: float | None = None
    meta: dict = field(default_factory=dict)
    closing_source: str = "closing_pressure_kpa"  # where closing_pressure_pa came from
    opening_source: str = "opening_pressure_kpa"
