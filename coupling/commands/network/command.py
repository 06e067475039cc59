"""``pneumact network``: the click command of a control network."""

from __future__ import annotations

from pathlib import Path

import click

from coupling.commands._shared import cache_options, progress, report, run_options
from coupling.commands.network import load_network, template_text
from coupling.commands.network.job import run_network


@click.command("network")
@click.argument("network_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--template", is_flag=True, help="Print a commented network file (every key, unit, range) and exit.")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Output folder (default: results/<network name>/).",
)
@click.option(
    "--law",
    type=click.Choice(["fem", "analytic", "bulge_fit", "linear_fit"]),
    default=None,
    help="Membrane law of every actuator (default: each design's).",
)
@click.option(
    "--no-studies", is_flag=True, help="Skip the tubing-share run and the highest-frequency search (just the schedule)."
)
@click.option("--no-figures", is_flag=True, help="Tables only.")
@cache_options
@click.option("-q", "--quiet", is_flag=True, help="No progress bars, only errors.")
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
