"""System-model variants of designs for comparisons: one design (or a variant of it) ->
(membrane law, flow family, system model) -> response times.

:class:`Scenarios` runs the named variants of physics.md §3.3 built from the two presets
(:data:`VARIANTS`: the paper's model (i), models (ii) and (ii-b), the physical default and a
doubled chamber) and any design, reusing valve calibrations. The paper-vs-physics summary and
the findings of :mod:`coupling.paper.findings` are computed with it.
"""

from __future__ import annotations

from typing import Callable

from coupling.build import ValveStage, system_inputs, valve_of
from coupling.design import Design, with_changes
from coupling.system.response import response_times


class Scenarios:
    """Builds and runs system-model variants of designs, reusing valve calibrations.

    ``respond(label, opening, supply_pa, direction)`` runs the labelled variant of
    :data:`VARIANTS`; the paper-vs-physics summary and the findings use it. ``valves`` and
    ``studies`` are ``(design, valve stage)`` and ``(design, response study)`` pairs the run
    has already computed (:func:`coupling.commands.run.pipeline.run`): their calibrations and the study's
    cases (the same inputs to :func:`coupling.system.response.response_times`, so the same
    numbers) are used instead of being computed again.
    """

    def __init__(
        self,
        physical: Design,
        paper: Design,
        curve=None,
        *,
        valves: tuple[tuple[Design, ValveStage], ...] = (),
        studies: tuple = (),
    ):
        self.physical, self.paper, self.curve = physical, paper, curve
        self._valves: dict = {}
        self._results: dict = {}
        self._runs: dict = {}
        for design, stage in valves:  # calibrations already made (the run's valve stage)
            self._valves[self._valve_key(design)] = stage
        for design, study in studies:  # transients already computed (the run's response study of `design`)
            for c in study.cases:
                if c.times is not None:
                    self._runs[(design, float(c.opening), float(c.supply_pa), c.direction)] = c.times

    @staticmethod
    def _valve_key(design: Design) -> tuple:
        return (design.valve, design.channel, design.gas)

    def valve(self, design: Design) -> ValveStage:
        key = self._valve_key(design)
        if key not in self._valves:
            self._valves[key] = valve_of(design)
        return self._valves[key]

    def build(self, design: Design):
        """(membrane law, flow family, system model) of ``design`` (:func:`coupling.build.system_inputs`)."""
        return system_inputs(design, self.curve, self.valve(design))

    def run(self, design: Design, opening: float, supply_pa: float, direction: str = "inflate"):
        """The response times of ``design`` (computed once per design and case: the summary's
        tables ask for some of them more than once)."""
        key = (design, float(opening), float(supply_pa), direction)
        if key not in self._runs:
            law, family, model = self.build(design)
            _, self._runs[key] = response_times(
                law,
                family(opening),
                model,
                supply_pa=supply_pa,
                direction=direction,
                target_deflection_m=design.operation.target_deflection_m,
                release_deflection_m=design.operation.release_deflection_m,
            )
        return self._runs[key]

    def variant(self, label: str) -> Design:
        return VARIANTS[label](self)

    def respond(self, label: str, opening: float, supply_pa: float, direction: str = "inflate"):
        key = (label, opening, supply_pa, direction)
        if key not in self._results:
            self._results[key] = self.run(self.variant(label), opening, supply_pa, direction)
        return self._results[key]


#: Named model variants of physics.md §3.3 built from the two presets.
VARIANTS: dict[str, Callable[[Scenarios], Design]] = {
    "paper": lambda s: s.paper,
    "ii": lambda s: with_changes(s.paper, "system", frozen_compliance=False),
    "ii-b": lambda s: with_changes(s.paper, "system", frozen_compliance=False, compliance_argument="P1-P2"),
    "physical": lambda s: s.physical,
    "physical-2x-chamber": lambda s: with_changes(s.physical, "chamber", height_m=2 * s.physical.chamber.height_m),
}
