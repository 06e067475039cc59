"""``pneumact respond``: the system model's transients and response times."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click

from coupling.build import system_inputs
from coupling.commands._shared import (
    cache_options,
    design_options,
    law_option,
    report,
    report_cases,
    resolve_design,
    resolve_out,
    run_options,
)
from coupling.stages.membrane import membrane_stage
from coupling.stages.response import response_stage


def _csv_floats(text: str | None, name: str, factor: float = 1.0):
    if text is None:
        return None
    try:
        return tuple(float(v) * factor for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(f"{text!r}: expected comma-separated numbers", param_hint=name) from None


@click.command("respond")
@design_options()
@cache_options
@click.option(
    "--membrane-csv",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="A membrane curve CSV (dP [kPa], delta_max [µm], V [nL]; e.g. ANSYS/COMSOL) as the law.",
)
@law_option("Membrane law (default: the design's).")
@click.option(
    "--valve-csv",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="A valve table CSV (opening [-], dP [kPa], Rv [Pa·s/m³]) instead of the surrogate.",
)
@click.option("--openings", default=None, help="Comma-separated valve openings (0 < s ≤ 1).")
@click.option("--supplies-kpa", default=None, help="Comma-separated supply pressures in kPa.")
@click.option("--no-figures", is_flag=True, help="Tables only.")
def respond_cmd(
    design_file,
    preset_name,
    out_dir,
    level,
    quiet,
    cache_dir,
    refresh_cache,
    membrane_csv,
    law,
    valve_csv,
    openings,
    supplies_kpa,
    no_figures,
) -> None:
    """System model: chamber transients and response times -> transients.csv, response.csv, figures."""
    design = resolve_design(design_file, preset_name, level)
    changes = {}
    if membrane_csv is not None:
        changes["system"] = dataclasses.replace(design.system, membrane_law=str(membrane_csv))
    elif law is not None:
        changes["system"] = dataclasses.replace(design.system, membrane_law=law)
    if valve_csv is not None:
        changes["valve"] = dataclasses.replace(design.valve, map_csv=str(valve_csv))
    op = {}
    if openings is not None:
        op["openings"] = _csv_floats(openings, "--openings")
    if supplies_kpa is not None:
        op["supplies_pa"] = _csv_floats(supplies_kpa, "--supplies-kpa", 1e3)
    if op:
        changes["operation"] = dataclasses.replace(design.operation, **op)
    design = dataclasses.replace(design, **changes)  # validated again
    out = resolve_out(design, out_dir)
    options = run_options(cache_dir, refresh_cache, quiet, not no_figures)
    curve = None
    if design.system.membrane_law == "fem":
        curve = membrane_stage(design, None, options).curve
    study, paths = response_stage(design, out, system_inputs(design, curve), options)
    report_cases(study, quiet)
    report(quiet, paths.values())
