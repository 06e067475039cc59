"""``pneumact mesh``: the design's mesh, built or reused, as mesh.vtu."""

from __future__ import annotations

import click

from coupling.commands._shared import cache_options, design_options, report, resolve_design, resolve_out, run_options
from coupling.stages.mesh import mesh_stage


@click.command("mesh")
@design_options()
@cache_options
def mesh_cmd(design_file, preset_name, out_dir, level, quiet, cache_dir, refresh_cache) -> None:
    """Build (or reuse) the graded quarter-membrane mesh and write it as mesh.vtu."""
    design = resolve_design(design_file, preset_name, level)
    out = resolve_out(design, out_dir)
    mm, path = mesh_stage(design, out, run_options(cache_dir, quiet=quiet))
    settings = mm.settings
    if not quiet:
        s = mm.stats
        if "n_tets" in s:
            cells = f"{s['n_tets']} tets, {s['n_dofs_p2']} P2 DOFs"
        else:
            cells = f"{s['n_hex']} hexahedra, {s['n_dofs_q2']} Q2 DOFs"
        click.echo(
            f"level {settings.level}: {s['n_nodes']} nodes, {cells}, "
            f"edges {s['min_edge_m'] * 1e6:.3g}–{s['max_edge_m'] * 1e6:.3g} µm"
            + (" (cached)" if s.get("cache_hit") else "")
        )
    report(quiet, [path])
