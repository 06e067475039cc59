"""``pneumact run``: the main job (:func:`coupling.commands.run.pipeline.run`)."""

from __future__ import annotations

import dataclasses

import click

from coupling.commands._shared import (
    cache_options,
    design_options,
    report_cases,
    resolve_design,
    resolve_out,
    run_options,
)
from coupling.commands.run.pipeline import run


@click.command("run")
@design_options()
@cache_options
@click.option("--no-figures", is_flag=True, help="Tables only (faster).")
def run_cmd(design_file, preset_name, out_dir, level, quiet, cache_dir, refresh_cache, no_figures) -> None:
    """The main job: membrane FEM, valve map, transients, response times, summary."""
    design = resolve_design(design_file, preset_name, level)
    out = resolve_out(design, out_dir)
    # the figures are drawn in a worker process meanwhile (on 2+ cores; coupling.plots.pool)
    res = run(
        design,
        out,
        dataclasses.replace(run_options(cache_dir, refresh_cache, quiet, not no_figures), figure_process=True),
    )
    report_cases(res.response, quiet)
    if not quiet:
        for name, st in res.stages.items():
            extra = " (cached)" if st.get("cached") else ""
            click.echo(f"{name:>10}: {st['status']} in {st['seconds']:.2f} s{extra}")
        click.echo(
            f"results in {out}/ (summary.md, run.json, CSV{'' if no_figures else ', PNG'}"
            f"{', VTU' if res.membrane is not None and res.membrane.vtu is not None else ''})"
        )
