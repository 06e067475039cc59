"""The response stage: transients and response times of every opening × supply."""

from __future__ import annotations

from pathlib import Path

from coupling.design import Design
from coupling.files.response import write_response_outputs
from coupling.options import RunOptions
from coupling.plots.pool import named_figure
from coupling.plots.response import FIGURES as RESPONSE_FIGURES
from coupling.plots.response import (
    REFERENCE_SUPPLY_FIGURES,
    compliance_curves,
    draw_compliance,
    reference_supply,
    response_figure_jobs,
    response_figures,
)
from coupling.system.response import merge_studies, run_response_study

# ---------------------------------------------------------------------------------------------
# response stage and the whole run


def response_stage(design: Design, out_dir: Path | None, inputs: tuple, options: RunOptions = RunOptions()):
    """Transients and response times for every opening × supply (× deflation) of the system
    ``inputs`` = (law, flow family, model) of :func:`coupling.build.system_inputs`, written as
    transients.csv, response.csv and figures. Returns (:class:`coupling.system.response.ResponseStudy`, paths).

    With a figure worker (``options.figure_pool``) the figures are queued as soon as what they
    show is computed: the compliance figure before the transients, the four figures of the
    reference supply (:data:`coupling.plots.response.REFERENCE_SUPPLY_FIGURES`) once its cases,
    computed first, are done, the supply figure at the end."""
    law, family, model = inputs
    op = design.operation
    directions = ("inflate", "deflate") if op.deflate else ("inflate",)
    n = len(op.openings) * len(op.supplies_pa) * len(directions)
    pool = options.figure_pool if out_dir is not None and options.figures else None
    submitted: set[str] = set()

    def submit(study, names) -> None:
        """The figures ``names`` of ``study`` to the worker, one job each (arrays and labels
        only: coupling.plots.response.response_figure_jobs)."""
        for name, fn, args, kwargs in response_figure_jobs(study, out_dir):
            if name in names and name not in submitted:
                pool.submit(named_figure, name, fn, *args, **kwargs)
                submitted.add(name)

    def study_of(supplies, update):
        return run_response_study(
            law,
            family,
            model,
            op.openings,
            supplies,
            directions=directions,
            target_deflection_m=op.target_deflection_m,
            release_deflection_m=op.release_deflection_m,
            progress=update,
        )

    with options.progress(n, "transients") as update:
        if pool is None or len(set(op.supplies_pa)) != len(op.supplies_pa):
            study = study_of(op.supplies_pa, update)
        else:
            # the worker draws while the transients run: the compliance figure needs the law
            # only, four more the reference supply's cases only, computed first (each case is
            # computed on its own: the same study as one pass over all supplies)
            pool.submit(
                named_figure,
                "compliance_png",
                draw_compliance,
                compliance_curves(law, model),
                Path(out_dir) / RESPONSE_FIGURES["compliance_png"],
            )
            submitted.add("compliance_png")
            ref = reference_supply(op.supplies_pa)
            first = study_of([ref], update)
            submit(first, REFERENCE_SUPPLY_FIGURES)
            rest = [p for p in op.supplies_pa if p != ref]
            parts = [first, study_of(rest, update)] if rest else [first]
            study = merge_studies(parts, op.openings, op.supplies_pa, directions)
    paths = {}
    if out_dir is not None:
        paths = write_response_outputs(study, out_dir)
        if options.figures:
            if pool is None:
                paths.update(response_figures(study, out_dir))
            else:
                submit(study, RESPONSE_FIGURES)  # those not drawn yet
    return study, paths
