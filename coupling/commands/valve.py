"""``pneumact valve``: the valve surrogate's map and figures."""

from __future__ import annotations

import click

from coupling.commands._shared import design_options, report, resolve_design, resolve_out
from coupling.stages.valve import valve_stage


@click.command("valve")
@design_options(with_level=False)
def valve_cmd(design_file, preset_name, out_dir, quiet) -> None:
    """Valve surrogate: calibrate, tabulate Rv(opening, ΔP), write valve_map.csv and figures."""
    design = resolve_design(design_file, preset_name)
    out = resolve_out(design, out_dir)
    stage = valve_stage(design, out)
    if not quiet:
        v = stage.valve
        if v is not None:
            click.echo(
                f"valve calibration {design.valve.calibration} ({design.valve.flow}): port diameter "
                f"{v.port_diameter_m * 1e6:.3f} µm, stroke {v.stroke_max_m * 1e6:.3f} µm; "
                f"Ri = {stage.ri_pa_s_per_m3:.4g} Pa·s/m³"
            )
    report(quiet, stage.paths.values())
