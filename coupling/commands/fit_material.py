"""``pneumact fit-material``: a hyperelastic law fitted to stress–stretch data."""

from __future__ import annotations

from pathlib import Path

import click

from coupling.commands._shared import out_option, quiet_option, report
from coupling.files.material_fit import read_material_data, write_material_toml
from coupling.plots.material import MATERIAL_FIGURES, plot_material_fit
from fem.material_fit import FIT_LAWS, fit_material


@click.command("fit-material")
@click.argument("data_csv", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--law", type=click.Choice(FIT_LAWS), required=True, help="Hyperelastic law to fit.")
@click.option("--terms", type=click.IntRange(1, 6), default=2, show_default=True, help="Ogden terms.")
@click.option(
    "--poisson",
    type=float,
    default=0.499,
    show_default=True,
    help="ν written into the [material] block (the fit itself is incompressible).",
)
@out_option("results/material_fit_<law>/")
@click.option("--no-figures", is_flag=True, help="TOML only.")
@quiet_option("Only errors.")
def fit_material_cmd(data_csv, law, terms, poisson, out_dir, no_figures, quiet) -> None:
    """Fit a law to stress–stretch data (CSV: mode, stretch [-], stress [kPa]); write a [material] block."""
    if not 0.0 < poisson < 0.5:
        raise click.BadParameter(f"{poisson} is outside the allowed range 0 < ν < 0.5", param_hint="--poisson")
    out = out_dir if out_dir is not None else Path("results") / f"material_fit_{law}"
    modes, lam, stress = read_material_data(data_csv)
    fit = fit_material(law, modes, lam, stress, terms=terms)
    paths = {"toml": write_material_toml(fit, out, poisson=poisson, source=Path(data_csv).name)}
    if not no_figures:
        paths["figure"] = plot_material_fit(fit, modes, lam, stress, out / MATERIAL_FIGURES["fit_png"])
    if not quiet:
        for name, value, se in zip(fit.names, fit.values, fit.standard_errors):
            unit, f = ("MPa", 1e-6) if name.endswith("_pa") else ("", 1.0)
            click.echo(f"{name.replace('_pa', ''):>8} = {value * f:.6g} ± {se * f:.2g} {unit}")
        click.echo(
            f"RMS residual {fit.rms_residual_pa / 1e3:.4g} kPa over {fit.n_points} points; "
            f"small-strain μ = {fit.small_strain_shear_modulus_pa / 1e6:.4g} MPa"
        )
    report(quiet, paths.values())
