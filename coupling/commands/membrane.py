"""``pneumact membrane``: the membrane FEM sweep, its tables and figures."""

from __future__ import annotations

from pathlib import Path

import click

from coupling.commands._shared import cache_options, design_options, report, resolve_design, resolve_out, run_options
from coupling.stages.membrane import membrane_stage


@click.command("membrane")
@design_options()
@cache_options
def membrane_cmd(design_file, preset_name, out_dir, level, quiet, cache_dir, refresh_cache) -> None:
    """Membrane FEM sweep: membrane.csv, membrane.vtu and the deflection/volume figures."""
    design = resolve_design(design_file, preset_name, level)
    out = resolve_out(design, out_dir)
    st = membrane_stage(design, out, run_options(cache_dir, refresh_cache, quiet))
    if not quiet:
        c = st.curve
        click.echo(
            f"FEM curve to {c.dp_max_pa / 1e3:g} kPa ({c.stop_reason}); "
            f"δmax = {c.delta_max_m[-1] * 1e6:.4g} µm; {'cached' if st.cached else f'{st.seconds:.1f} s'}"
        )
    report(quiet, [p for p in st.paths.values() if isinstance(p, Path)])
