"""The ``pneumact`` command line (thin: parse, call the Python API, report).

Every subcommand shares the conventions of design.md: ``--design FILE`` or
``--preset paper|physical``, ``--out DIR``, ``--level N`` where a mesh is used, ``-q``; any
error ends with a one-line message on stderr and the exit status says what kind it was
(:data:`EXIT_USAGE`, :data:`EXIT_ERROR`, :data:`EXIT_INTERRUPTED`, as in the README). Tests call
:func:`main`.
"""

from __future__ import annotations

import dataclasses
import logging
import signal
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import click
from tqdm import tqdm

from coupling.build import system_inputs
from coupling.design import Design, design_toml, load_design, preset, safe_name
from coupling.files.gci import gci_summary
from coupling.files.material_fit import read_material_data, write_material_toml
from coupling.mesh_convergence import closing_estimates, convergence_stage
from coupling.network import load_network, template_text
from coupling.network.job import run_network
from coupling.options import RunOptions
from coupling.pipeline import membrane_stage, mesh_stage, response_stage, run, valve_stage, versions
from coupling.plots.material import MATERIAL_FIGURES, plot_material_fit
from coupling.sweep.run import run_sweep
from coupling.sweep.spec import load_study, study_template
from fem.material_fit import FIT_LAWS, fit_material
from pneumact_common.atomic import atomic_write_text, remove_stale_temporaries

#: Exit status of a command line the CLI cannot parse (unknown option, bad option value, missing
#: argument): click's and the POSIX utilities' convention.
EXIT_USAGE = 2
#: Exit status of an invalid input file or value, or a run that failed.
EXIT_ERROR = 1
#: Exit status when interrupted by Ctrl-C (SIGINT) or `kill` (SIGTERM): 128 + SIGINT.
EXIT_INTERRUPTED = 130


def _version_text() -> str:
    v = versions()
    return f"pneumact {v['pneumact']} (gmsh {v['gmsh']}, scikit-fem {v['scikit-fem']}, Python {v['python']})"


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(message="%(version)s", version=_version_text())
def cli() -> None:
    """pneumact: design tool for PDMS pneumatic membrane microactuators."""


# ---------------------------------------------------------------------------------------------
# shared options


def design_options(with_level: bool = True):
    """``--design/--preset/--out/--level/-q``, the same on every subcommand (design.md)."""

    def decorate(f):
        f = click.option("-q", "--quiet", is_flag=True, help="No progress bars, only errors.")(f)
        if with_level:
            f = click.option(
                "--level", type=click.IntRange(0, 6), default=None, help="Mesh level (default: the design's)."
            )(f)
        f = click.option(
            "--out",
            "out_dir",
            type=click.Path(file_okay=False, path_type=Path),
            default=None,
            help="Output folder (default: results/<design name>/).",
        )(f)
        f = click.option(
            "--preset",
            "preset_name",
            type=click.Choice(["physical", "paper"]),
            default=None,
            help="Built-in design (default: physical).",
        )(f)
        f = click.option(
            "--design",
            "design_file",
            type=click.Path(dir_okay=False, path_type=Path),
            default=None,
            help="A TOML design file (see `pneumact init`).",
        )(f)
        return f

    return decorate


def resolve_design(design_file: Path | None, preset_name: str | None, level: int | None = None) -> Design:
    """The design of a subcommand: a file, or a preset (physical by default)."""
    if design_file is not None and preset_name is not None:
        raise click.UsageError("give either --design or --preset, not both")
    design = load_design(design_file) if design_file is not None else preset(preset_name or "physical")
    if level is not None:
        design = dataclasses.replace(design, fem=dataclasses.replace(design.fem, level=level))
    return design


def resolve_out(design: Design, out_dir: Path | None) -> Path:
    out = out_dir if out_dir is not None else Path("results") / design.name
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # left by a killed run (SIGKILL)
    return out


#: Set by the SIGTERM/SIGINT handler of :func:`main`. Signal handlers are process-wide, so this
#: flag is too. A KeyboardInterrupt raised by the handler is lost when the signal lands while
#: Python runs a callback whose exceptions it ignores (seen: an import lock's weakref callback
#: during a lazy import of scipy); the next progress report then raises it again, and a command
#: that finishes with a lost interrupt still exits 130.
_INTERRUPTED = threading.Event()


def _raise_if_interrupted() -> None:
    if _INTERRUPTED.is_set():
        _INTERRUPTED.clear()  # raised once here; :func:`_main` reports it
        raise KeyboardInterrupt


@contextmanager
def progress(total: int | None, desc: str, quiet: bool):
    """A tqdm bar as a callback ``update(n=1, **postfix)``; silent with ``-q``, and when there is
    nothing to do (``total`` 0: e.g. a sweep whose points are all recorded, which printed an
    empty "sweep points: 0step" bar)."""
    bar = tqdm(total=total, desc=desc, disable=quiet or total == 0, unit="step", leave=True, dynamic_ncols=True)

    def update(n: int = 1, **postfix) -> None:
        _raise_if_interrupted()
        if postfix:
            bar.set_postfix(postfix, refresh=False)
        bar.update(n)

    try:
        yield update
    finally:
        bar.close()


def report(quiet: bool, paths) -> None:
    if not quiet:
        for p in paths:
            click.echo(f"wrote {p}")


# ---------------------------------------------------------------------------------------------
# subcommands


@cli.command("init")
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


@cli.command("valve")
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


def _progress_factory(quiet: bool):
    return lambda total, desc: progress(total, desc, quiet)


def run_options(
    cache_dir: Path | None, refresh_cache: bool = False, quiet: bool = False, figures: bool = True
) -> RunOptions:
    """The :class:`RunOptions` of a subcommand's ``--cache/--refresh-cache/-q/--no-figures``."""
    return RunOptions(cache_dir=cache_dir, refresh=refresh_cache, progress=_progress_factory(quiet), figures=figures)


_cache_options = [
    click.option(
        "--cache",
        "cache_dir",
        type=click.Path(file_okay=False, path_type=Path),
        default=RunOptions.cache_dir,
        show_default=True,
        help="Cache folder for meshes and FEM curves.",
    ),
    click.option("--refresh-cache", is_flag=True, help="Recompute the FEM curve even if it is cached."),
]


def cache_options(f):
    for opt in reversed(_cache_options):
        f = opt(f)
    return f


@cli.command("run")
@design_options()
@cache_options
@click.option("--no-figures", is_flag=True, help="Tables only (faster).")
def run_cmd(design_file, preset_name, out_dir, level, quiet, cache_dir, refresh_cache, no_figures) -> None:
    """The main job: membrane FEM, valve map, transients, response times, summary."""
    design = resolve_design(design_file, preset_name, level)
    out = resolve_out(design, out_dir)
    # the figures are drawn in a worker process meanwhile (on 2+ cores; coupling.plots.pool)
    res = run(
        design,
        out,
        dataclasses.replace(run_options(cache_dir, refresh_cache, quiet, not no_figures), figure_process=True),
    )
    _report_cases(res.response, quiet)
    if not quiet:
        for name, st in res.stages.items():
            extra = " (cached)" if st.get("cached") else ""
            click.echo(f"{name:>10}: {st['status']} in {st['seconds']:.2f} s{extra}")
        click.echo(
            f"results in {out}/ (summary.md, run.json, CSV{'' if no_figures else ', PNG'}"
            f"{', VTU' if res.membrane is not None and res.membrane.vtu is not None else ''})"
        )


def _csv_floats(text: str | None, name: str, factor: float = 1.0):
    if text is None:
        return None
    try:
        return tuple(float(v) * factor for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(f"{text!r}: expected comma-separated numbers", param_hint=name) from None


def _csv_levels(text: str, name: str = "--levels") -> list[int]:
    """Comma-separated mesh levels: integers 0 … 6 written as such (``1.5`` is an error, not 1)."""
    cells = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in cells if not (v.isascii() and v.isdigit() and int(v) <= 6)]
    if bad or not cells:
        raise click.BadParameter(f"{text!r}: expected comma-separated integers 0 … 6 (e.g. 0,1,2)", param_hint=name)
    return [int(v) for v in cells]


@cli.command("respond")
@design_options()
@cache_options
@click.option(
    "--membrane-csv",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="A membrane curve CSV (dP [kPa], delta_max [µm], V [nL]; e.g. ANSYS/COMSOL) as the law.",
)
@click.option(
    "--law",
    type=click.Choice(["fem", "analytic", "bulge_fit", "linear_fit"]),
    default=None,
    help="Membrane law (default: the design's).",
)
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
    _report_cases(study, quiet)
    report(quiet, paths.values())


def _report_cases(study, quiet: bool) -> None:
    """Say how many cases could not be computed; if none could, that is an error (exit 1)."""
    failed = [c for c in study.cases if c.error]
    if failed and len(failed) == len(study.cases):
        raise RuntimeError(
            f"none of the {len(failed)} transients could be computed (files written; reasons in "
            f"response.csv), e.g.: {failed[0].error}"
        )
    if failed and not quiet:
        click.echo(
            f"{len(failed)} of {len(study.cases)} cases could not be computed (reason in the `note` "
            f"column of response.csv), e.g.: {failed[0].error}"
        )


@cli.command("converge")
@design_options(with_level=False)
@cache_options
@click.option("--levels", default="0,1,2", show_default=True, help="Comma-separated mesh levels (≥ 3).")
@click.option("--no-figures", is_flag=True, help="Tables only.")
def converge_cmd(design_file, preset_name, out_dir, quiet, cache_dir, refresh_cache, levels, no_figures) -> None:
    """Mesh-convergence study: Richardson extrapolation, observed order and GCI per pressure."""
    design = resolve_design(design_file, preset_name)
    out = resolve_out(design, out_dir)
    lv = _csv_levels(levels)
    result, best, reason, paths = convergence_stage(
        design, lv, out, run_options(cache_dir, refresh_cache, quiet, not no_figures)
    )
    if not quiet:
        for level, band in gci_summary(result)["by_level"].items():
            click.echo(f"level {level} ({band['source']}):")
            for row in band["pressures"]:
                click.echo(
                    f"  {row['dp_pa'] / 1e3:>4g} kPa: δmax = {row['delta_max_m'] * 1e6:.4g} µm "
                    f"(GCI {100 * row['gci_delta']:.2g} %, p = {row['p_delta']:.2f}), "
                    f"V = {row['volume_m3'] * 1e12:.4g} nL (GCI {100 * row['gci_volume']:.2g} %)"
                )
        for level, rows in closing_estimates(design, result.levels, result.h_rep_m, result.curves).items():
            click.echo(
                f"level {level} closing (ΔP = P2 − Pl): "
                + "; ".join(
                    (
                        f"{name} {row['dp_pa'] / 1e3:.4g} kPa"
                        if "dp_pa" in row
                        else f"{name} {row['area_m2'] * 1e12:.4g} µm²"
                    )
                    + f" (GCI {100 * row['gci']:.2g} %, p = {row['order']:.2f}, {row['kind']})"
                    for name, row in rows.items()
                )
            )
        click.echo(reason)
    report(quiet, paths.values())


@cli.command("membrane")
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


@cli.command("mesh")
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
        click.echo(
            f"level {settings.level}: {s['n_nodes']} nodes, {s['n_tets']} tets, {s['n_dofs_p2']} P2 DOFs, "
            f"edges {s['min_edge_m'] * 1e6:.3g}–{s['max_edge_m'] * 1e6:.3g} µm"
            + (" (cached)" if s.get("cache_hit") else "")
        )
    report(quiet, [path])


def _quiet_dask() -> None:
    """Keep the terminal to the progress bar: the in-process Dask scheduler and nannies log every
    worker at INFO. Importing ``distributed`` sets its loggers from Dask's configuration
    (``distributed: info``), so the level is set after that import, not before (before, it was
    undone and a study printed some twenty INFO lines)."""
    import distributed  # noqa: F401 (its import configures the loggers set below)

    logging.getLogger("distributed").setLevel(logging.WARNING)


@cli.command("sweep")
@click.argument("study_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--template", is_flag=True, help="Print an example study file and exit.")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Output folder (default: results/<study name>/).",
)
@click.option(
    "--scheduler",
    "scheduler_address",
    default=None,
    metavar="ADDRESS",
    help="Run on the existing Dask cluster at ADDRESS (e.g. tcp://host:8786), unchanged.",
)
@click.option(
    "--workers",
    "n_workers",
    type=click.IntRange(min=1),
    default=None,
    help="Workers of the local cluster (default: one per core).",
)
@click.option("--serial", is_flag=True, help="Run in this process without Dask.")
@click.option("--retry-failed", is_flag=True, help="Recompute points recorded as failed.")
@click.option("--no-figures", is_flag=True, help="Tables only.")
@cache_options
@click.option("-q", "--quiet", is_flag=True, help="No progress bars, only errors.")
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
    if serial and (scheduler_address or n_workers):
        raise click.UsageError("--serial runs without Dask: do not combine it with --scheduler/--workers")
    spec = load_study(study_file)
    out = out_dir if out_dir is not None else Path("results") / spec.name
    if not serial:
        _quiet_dask()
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


@cli.command("fit-material")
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
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Output folder (default: results/material_fit_<law>/).",
)
@click.option("--no-figures", is_flag=True, help="TOML only.")
@click.option("-q", "--quiet", is_flag=True, help="Only errors.")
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


@cli.command("network")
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


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    # library warnings are shown once, briefly; the per-case ones of the response study are
    # summarised by the commands themselves and recorded in response.csv
    logging.basicConfig(level=logging.WARNING, format="pneumact: %(levelname)s: %(message)s")
    logging.getLogger("coupling.system.response").setLevel(logging.ERROR)

    received: list[int] = []

    def terminate(signum, frame):  # `kill` ends a run like Ctrl-C: cleanup and run.json happen
        received.append(signum)
        _INTERRUPTED.set()
        raise KeyboardInterrupt

    _INTERRUPTED.clear()
    previous = {sig: signal.signal(sig, terminate) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        status = _main(argv)
        if (received or _INTERRUPTED.is_set()) and status != EXIT_INTERRUPTED:
            # the interrupt was lost and never raised again (the command finished), or a library
            # turned it into another error: a signalled command still exits 130
            click.echo("pneumact: interrupted (files already written are complete)", err=True)
            status = EXIT_INTERRUPTED
        return status
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _main(argv: list[str] | None) -> int:
    try:
        cli.main(args=argv, prog_name="pneumact", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code or 0)
    except click.UsageError as exc:
        # one line, the command's help named (click's own block is three lines)
        where = exc.ctx.command_path if exc.ctx is not None else "pneumact"
        click.echo(f"pneumact: usage error: {_one_line(exc.format_message())} (see `{where} --help`)", err=True)
        return EXIT_USAGE
    except click.ClickException as exc:
        click.echo(f"pneumact: error: {_one_line(exc.format_message())}", err=True)
        return EXIT_ERROR
    except (click.exceptions.Abort, KeyboardInterrupt):  # click turns Ctrl-C at a prompt into Abort
        click.echo("pneumact: interrupted (files already written are complete)", err=True)
        return EXIT_INTERRUPTED
    except (ValueError, RuntimeError, OSError) as exc:
        click.echo(f"pneumact: error: {_one_line(exc)}", err=True)
        return EXIT_ERROR
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
