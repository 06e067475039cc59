"""What every ``pneumact`` command shares: the design and cache options, the progress bars, the
"wrote …" report and the exit statuses (docs/architecture.md).

Every command takes ``--design FILE`` or ``--preset paper|physical``, ``--out DIR``, ``--level N``
where a mesh is used, and ``-q``; any error ends with a one-line message on stderr and the exit
status says what kind it was (:data:`EXIT_USAGE`, :data:`EXIT_ERROR`, :data:`EXIT_INTERRUPTED`).
"""

from __future__ import annotations

import dataclasses
import threading
from contextlib import contextmanager
from pathlib import Path

import click
from tqdm import tqdm

from coupling.design import Design, load_design, preset
from coupling.options import RunOptions
from pneumact_common.atomic import remove_stale_temporaries

#: Exit status of a command line the CLI cannot parse (unknown option, bad option value, missing
#: argument): click's and the POSIX utilities' convention.
EXIT_USAGE = 2
#: Exit status of an invalid input file or value, or a run that failed.
EXIT_ERROR = 1
#: Exit status when interrupted by Ctrl-C (SIGINT) or `kill` (SIGTERM): 128 + SIGINT.
EXIT_INTERRUPTED = 130


# ---------------------------------------------------------------------------------------------
# shared options


#: The membrane laws a command's ``--law`` can choose.
MEMBRANE_LAWS = ["fem", "analytic", "bulge_fit", "linear_fit"]


def out_option(default: str):
    """``--out DIR`` (the parameter ``out_dir``, None when not given); `default` says in the help
    which folder is used then, e.g. ``results/<design name>/``."""
    return click.option(
        "--out",
        "out_dir",
        type=click.Path(file_okay=False, path_type=Path),
        default=None,
        help=f"Output folder (default: {default}).",
    )


def quiet_option(help: str = "No progress bars, only errors."):
    """``-q/--quiet``."""
    return click.option("-q", "--quiet", is_flag=True, help=help)


def law_option(help: str):
    """``--law`` (one of :data:`MEMBRANE_LAWS`, None when not given)."""
    return click.option("--law", type=click.Choice(MEMBRANE_LAWS), default=None, help=help)


def file_or_template(argument: str, template_help: str):
    """An optional file argument `argument` and the flag ``--template`` (print an example file and exit)."""

    def decorate(f):
        f = click.option("--template", is_flag=True, help=template_help)(f)
        return click.argument(argument, required=False, type=click.Path(dir_okay=False, path_type=Path))(f)

    return decorate


def dask_options(scheduler_help: str, workers_help: str, serial_help: str):
    """``--scheduler ADDRESS``, ``--workers N`` and ``--serial``: where a command's independent
    solves run (an existing Dask cluster, a local one, or this process); the helps say what runs
    there. :func:`check_dask_options` refuses ``--serial`` with either of the others."""

    def decorate(f):
        f = click.option("--serial", is_flag=True, help=serial_help)(f)
        f = click.option("--workers", "n_workers", type=click.IntRange(min=1), default=None, help=workers_help)(f)
        return click.option("--scheduler", "scheduler_address", default=None, metavar="ADDRESS", help=scheduler_help)(f)

    return decorate


def check_dask_options(serial: bool, scheduler_address: str | None, n_workers: int | None) -> None:
    """A usage error for ``--serial`` combined with ``--scheduler`` or ``--workers``."""
    if serial and (scheduler_address or n_workers):
        raise click.UsageError("--serial runs without Dask: do not combine it with --scheduler/--workers")


def design_options(with_level: bool = True):
    """``--design/--preset/--out/--level/-q``, the same on every subcommand (docs/architecture.md)."""

    def decorate(f):
        f = quiet_option()(f)
        if with_level:
            f = click.option(
                "--level", type=click.IntRange(0, 6), default=None, help="Mesh level (default: the design's)."
            )(f)
        f = out_option("results/<design name>/")(f)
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


#: Set by the SIGTERM/SIGINT handler of :func:`coupling.commands.main`. Signal handlers are process-wide, so this
#: flag is too. A KeyboardInterrupt raised by the handler is lost when the signal lands while
#: Python runs a callback whose exceptions it ignores (e.g. an import lock's weakref callback
#: during a lazy import of scipy); the next progress report then raises it again, and a command
#: that finishes with a lost interrupt still exits 130.
INTERRUPTED = threading.Event()


def raise_if_interrupted() -> None:
    if INTERRUPTED.is_set():
        INTERRUPTED.clear()  # raised once here; :func:`coupling.commands.main` reports it
        raise KeyboardInterrupt


@contextmanager
def progress(total: int | None, desc: str, quiet: bool):
    """A tqdm bar as a callback ``update(n=1, **postfix)``; silent with ``-q``, and when there is
    nothing to do (``total`` 0: e.g. a sweep whose points are all recorded)."""
    bar = tqdm(total=total, desc=desc, disable=quiet or total == 0, unit="step", leave=True, dynamic_ncols=True)

    def update(n: int = 1, **postfix) -> None:
        raise_if_interrupted()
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


def report_cases(study, quiet: bool) -> None:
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
