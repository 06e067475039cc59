"""The band stage of ``pneumact run``: the material band on the headline numbers (:mod:`coupling.stages.band`)."""

from __future__ import annotations

from pathlib import Path

from coupling.build import ValveStage, fem_inputs
from coupling.commands.run.closing_stage import valve_time_columns
from coupling.design import Design
from coupling.files.response import RESPONSE_CSV, write_response_csv
from coupling.options import RunOptions
from coupling.plots.material import MATERIAL_FIGURES, plot_membrane_band, plot_response_band
from coupling.plots.membrane import membrane_figures
from coupling.plots.response import FIGURES as RESPONSE_FIGURES
from coupling.plots.response import plot_response_vs_supply
from coupling.stages.band import BandResult, ModulusBand, band_columns, band_studies, valve_time_band_columns
from coupling.stages.closing import closing_of, valve_times
from coupling.stages.figures import wait_for_figures
from coupling.stages.membrane import membrane_stage
from coupling.system.response import ResponseStudy
from fem.curve import MembraneCurve


def band_stage(
    design: Design,
    out_dir: Path | None,
    curve: MembraneCurve,
    valve: ValveStage,
    study: ResponseStudy,
    band: ModulusBand,
    options: RunOptions = RunOptions(),
) -> BandResult:
    """The material band (:mod:`coupling.stages.band`): the curves at both ends of ``band`` by exact
    scaling of ``curve`` where that is exact (no FEM solve), else one FEM sweep per end (the
    membrane stage of each end's design, cached under its own key); the response study on each;
    with a liquid side the closing pressures and t_close / t_open of each end; response.csv
    rewritten with the band columns (and, with a liquid side, t_close / t_open and their bands);
    the shaded-band figures."""
    n = 2 * len(study.cases)
    wait_for_figures(options)  # it redraws the membrane and response-vs-supply figures with the band

    def solve_curve(end):
        st = membrane_stage(end, None, options)
        return st.curve, st.cached

    with options.progress(n, "material band") as update:
        result = band_studies(design, curve, valve, study, band, progress=update, solve_curve=solve_curve)
    extra = {}
    if design.liquid.kind != "none":
        result.closings = {k: closing_of(design, c) for k, c in result.curves.items()}
        result.valve_times = {k: valve_times(design, result.closings[k], result.studies[k]) for k in result.curves}
        extra.update(valve_time_columns(study, result.valve_times["nominal"]))
    extra.update({k: ("ms", v) for k, v in band_columns(result.studies).items()})
    if result.valve_times:
        extra.update({k: ("ms", v) for k, v in valve_time_band_columns(study, result.valve_times).items()})
    if out_dir is not None:
        result.paths = {"response_csv": write_response_csv(study, Path(out_dir) / RESPONSE_CSV, extra)}
        if options.figures:
            result.paths["membrane_band_png"] = plot_membrane_band(
                curve,
                {k: result.curves[k] for k in ("low", "high")},
                band,
                Path(out_dir) / MATERIAL_FIGURES["membrane_band_png"],
                exact=result.exact,
            )
            result.paths["response_band_png"] = plot_response_band(
                result.studies, band, Path(out_dir) / MATERIAL_FIGURES["response_band_png"]
            )
            # the band where people look: shaded in the membrane and response-vs-supply figures
            geometry, _, _ = fem_inputs(design)
            result.paths.update(
                membrane_figures(
                    curve,
                    out_dir,
                    geometry=geometry,
                    young_pa=design.material.young_pa,
                    poisson=design.material.poisson,
                    band=({k: result.curves[k] for k in ("low", "high")}, band.description),
                )
            )
            if any(c.direction == "inflate" and c.times is not None for c in study.cases):
                result.paths["supply_png"] = plot_response_vs_supply(
                    study,
                    Path(out_dir) / RESPONSE_FIGURES["supply_png"],
                    band=({k: result.studies[k] for k in ("low", "high")}, band.description),
                )
    return result
