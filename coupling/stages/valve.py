"""The valve stage: the valve surrogate tabulated as Rv(opening, ΔP), valve_map.csv and its figures."""

from __future__ import annotations

import time
from pathlib import Path

from coupling.build import ValveStage, valve_of, valve_variant
from coupling.design import Design
from coupling.files.valve import write_valve_outputs
from coupling.options import RunOptions
from coupling.plots.valve import draw_valve_figures, valve_curves
from coupling.stages.figures import draw_or_queue

# ---------------------------------------------------------------------------------------------
# valve stage


def valve_stage(design: Design, out_dir: Path | None, options: RunOptions = RunOptions()) -> ValveStage:
    """The valve of :func:`valve_of`, tabulated as Rv(opening, ΔP); writes valve_map.csv + figures."""
    t0 = time.perf_counter()
    stage = valve_of(design)
    if stage.valve_map is None:
        stage.valve_map = stage.valve.table(variant=valve_variant(design), p_atm_pa=design.gas.p_atm_pa)
    if out_dir is not None:
        stage.paths = write_valve_outputs(
            stage.valve_map, out_dir, ri_pa_s_per_m3=stage.ri_pa_s_per_m3, valve=stage.valve
        )
        if options.figures:
            # evaluated here: the worker draws arrays (no scipy to import for the map's interpolant)
            stage.paths.update(
                draw_or_queue(
                    options,
                    draw_valve_figures,
                    valve_curves(stage.valve_map),
                    out_dir,
                    ri_pa_s_per_m3=stage.ri_pa_s_per_m3,
                )
            )
    stage.seconds = time.perf_counter() - t0
    return stage
