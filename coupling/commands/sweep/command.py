"""``pneumact sweep``: the click command of a design sweep (:func:`coupling.commands.sweep.run.run_sweep`)."""

from __future__ import annotations

from pathlib import Path

import click

from coupling.commands._shared import (
    cache_options,
    check_dask_options,
    dask_options,
    file_or_template,
    out_option,
    quiet_option,
    report,
    run_options,
)
from coupling.commands.sweep.run import quiet_dask_logs, run_sweep
from coupling.commands.sweep.spec import load_study, study_template


@click.command("sweep")
@file_or_template("study_file", "Print an example study file and exit.")
@out_option("results/<study name>/")
@dask_options(
    "Run on the existing Dask cluster at ADDRESS (e.g. tcp://host:8786), unchanged.",
    "Workers of the local cluster (default: one per core).",
    "Run in this process without Dask.",
)
@click.option("--retry-failed", is_flag=True, help="Recompute points recorded as failed.")
@click.option("--no-figures", is_flag=True, help="Tables only.")
@cache_options
@quiet_option()
def sweep_cmd(
    study_file,
    template,
    out_dir,
    scheduler_address,
    n_workers,
    serial,
    retry_failed,
    no_figures,
    cache_dir,
    refresh_cache,
    quiet,
) -> None:
    """Design sweep: a base design plus parameter axes -> sweep.csv and figures (resumable)."""
    if template:
        click.echo(study_template(), nl=False)
        return
    if study_file is None:
        raise click.UsageError("give a study file (see `pneumact sweep --template`)")
    check_dask_options(serial, scheduler_address, n_workers)
    spec = load_study(study_file)
    out = out_dir if out_dir is not None else Path("results") / spec.name
    if not serial:
        quiet_dask_logs()
    res = run_sweep(
        spec,
        out,
        scheduler_address=scheduler_address,
        n_workers=n_workers,
        serial=serial,
        retry_failed=retry_failed,
        options=run_options(cache_dir, refresh_cache, quiet, not no_figures),
    )
    if not quiet:
        click.echo(
            f"{len(res.points)} points: {res.n_ok} ok, {res.n_failed} failed "
            f"({len(res.computed)} computed, {len(res.skipped)} from earlier runs) in {res.seconds:.1f} s"
        )
    report(quiet, res.paths.values())
