"""``pneumact init``: a commented design file to start from."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click

from coupling.design import design_toml, preset, safe_name
from pneumact_common.atomic import atomic_write_text


@click.command("init")
@click.argument("path", type=click.Path(dir_okay=False, path_type=Path), default=Path("design.toml"))
@click.option(
    "--preset",
    "preset_name",
    type=click.Choice(["physical", "paper"]),
    default="physical",
    help="Preset the file starts from.",
)
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
def init_cmd(path: Path, preset_name: str, force: bool) -> None:
    """Write a commented design file to start from (every key, its unit and allowed range)."""
    if path.exists() and not force:
        raise click.ClickException(f"{path} exists; use --force to overwrite")
    d = dataclasses.replace(preset(preset_name), name=safe_name(path.stem))
    atomic_write_text(path, design_toml(d))
    click.echo(f"wrote {path} (preset {preset_name})")
