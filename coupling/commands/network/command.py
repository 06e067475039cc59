"""``pneumact network``: the click command of a control network."""

from __future__ import annotations

from pathlib import Path

import click

from coupling.commands._shared import (
    cache_options,
    file_or_template,
    law_option,
    out_option,
    progress,
    quiet_option,
    report,
    run_options,
)
from coupling.commands.network import load_network, template_text
from coupling.commands.network.job import run_network


@click.command("network")
@file_or_template("network_file", "Print a commented network file (every key, unit, range) and exit.")
@out_option("results/<network name>/")
@law_option("Membrane law of every actuator (default: each design's).")
@click.option(
    "--no-studies", is_flag=True, help="Skip the tubing-share run and the highest-frequency search (just the schedule)."
)
@click.option("--no-figures", is_flag=True, help="Tables only.")
@cache_options
@quiet_option()
def network_cmd(network_file, template, out_dir, law, no_studies, no_figures, cache_dir, refresh_cache, quiet) -> None:
    """Control network: supplies, solenoids, tubing, channels and actuators -> network.csv, actuators.csv."""
    if template:
        click.echo(template_text(), nl=False)
        return
    if network_file is None:
        raise click.UsageError("give a network file (see `pneumact network --template`)")
    net = load_network(network_file, options=run_options(cache_dir, refresh_cache, quiet), law_override=law)
    out = out_dir if out_dir is not None else Path("results") / net.name
    with progress(None, f"network {net.name}", quiet) as update:
        result, studies, paths = run_network(net, out, figures=not no_figures, studies=not no_studies, progress=update)
    if not quiet:
        st = result.stats
        click.echo(
            f"{st['nodes']} nodes, {st['steps']} steps, {st['njev']} Jacobians, {st['wall_s']:.2f} s; "
            f"mass balance {result.mass_balance['relative_error']:.1e}"
        )
        if "max_frequency" in studies:
            click.echo(
                f"highest frequency with every valve closing and opening: "
                f"{studies['max_frequency']['frequency_hz']:.4g} Hz"
            )
    report(quiet, paths.values())
