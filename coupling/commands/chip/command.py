"""``pneumact chip``: the click command of a ParchMint chip."""

from __future__ import annotations

from pathlib import Path

import click

from coupling.commands._shared import (
    cache_options,
    check_dask_options,
    dask_options,
    out_option,
    progress,
    quiet_option,
    report,
    run_options,
)
from coupling.commands.sweep.run import quiet_dask_logs
from coupling.files.parchmint import read_chip

from .config import ChipConfig, load_chip_config, template_text
from .job import run_chip
from .outputs import fem_report
from .words import counted


@click.command("chip")
@click.argument("chip_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--config",
    "config_file",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Chip configuration TOML (supply, solenoids, tubing, heights, membrane; see --template).",
)
@click.option(
    "--template", is_flag=True, help="Print a commented chip configuration (every key, unit, range) and exit."
)
@out_option("results/<chip name>/")
@dask_options(
    "Solve the valve FEM on the existing Dask cluster at ADDRESS (e.g. tcp://host:8786), unchanged.",
    "Workers of the local cluster for the valve FEM (default: one per core; one FEM runs in this process).",
    "Solve the valve FEM in this process without Dask.",
)
@click.option(
    "--schedule",
    "schedule_file",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Step table CSV: `t [ms]` or `dt [ms]`, then one column per control port (1 = pressurised).",
)
@click.option("--no-figures", is_flag=True, help="Tables only (no chip_timing.png).")
@cache_options
@quiet_option()
def chip_cmd(
    chip_file,
    config_file,
    template,
    out_dir,
    scheduler_address,
    n_workers,
    serial,
    schedule_file,
    no_figures,
    cache_dir,
    refresh_cache,
    quiet,
) -> None:
    """ParchMint chip: every valve timed -> valves.csv, ports.csv, chip_timing.png, network.toml."""
    if template:
        click.echo(template_text(), nl=False)
        return
    if chip_file is None:
        raise click.UsageError("give a ParchMint chip file (.json)")
    check_dask_options(serial, scheduler_address, n_workers)
    config = load_chip_config(config_file) if config_file is not None else ChipConfig()
    chip = read_chip(chip_file)
    options = run_options(cache_dir, refresh_cache, quiet)
    if not serial:
        quiet_dask_logs()
    with progress(None, f"chip {chip_file.stem}", quiet) as update:
        run = run_chip(
            chip,
            config,
            out_dir,
            options=options,
            figures=not no_figures,
            progress=update,
            serial=serial,
            n_workers=n_workers,
            scheduler_address=scheduler_address,
            schedule=schedule_file,
        )
    if not quiet:
        closes = sum(r.closes for r in run.valves)
        click.echo(
            f"{counted(len(run.valves), 'valve')} ({closes} close at the supply), "
            f"{counted(run.network.distinct_designs, 'distinct design')}, {fem_report(run)}; "
            f"network solved in {run.solve_s:.2f} s"
        )
    report(quiet, run.paths.values())
