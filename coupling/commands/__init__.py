"""The ``pneumact`` command line: the click group :func:`cli` with every command, and :func:`main`,
the entry point (thin: parse, call the Python API, report). Tests call :func:`main`."""

from __future__ import annotations

import logging
import signal

import click

from coupling.commands import converge, fit_material, init, membrane, mesh, respond, valve
from coupling.commands._shared import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_USAGE, INTERRUPTED
from coupling.commands.chip.command import chip_cmd
from coupling.commands.network.command import network_cmd
from coupling.commands.run.command import run_cmd
from coupling.commands.sweep.command import sweep_cmd
from coupling.stages.versions import versions


def _version_text() -> str:
    v = versions()
    return f"pneumact {v['pneumact']} (gmsh {v['gmsh']}, scikit-fem {v['scikit-fem']}, Python {v['python']})"


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(message="%(version)s", version=_version_text())
def cli() -> None:
    """pneumact: design tool for PDMS pneumatic membrane microactuators."""


for _command in (
    init.init_cmd,
    valve.valve_cmd,
    run_cmd,
    respond.respond_cmd,
    converge.converge_cmd,
    membrane.membrane_cmd,
    mesh.mesh_cmd,
    sweep_cmd,
    fit_material.fit_material_cmd,
    network_cmd,
    chip_cmd,
):
    cli.add_command(_command)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    # library warnings are shown once, briefly; the per-case ones of the response study are
    # summarised by the commands themselves and recorded in response.csv
    logging.basicConfig(level=logging.WARNING, format="pneumact: %(levelname)s: %(message)s")
    logging.getLogger("coupling.system.response").setLevel(logging.ERROR)

    received: list[int] = []

    def terminate(signum, frame):  # `kill` ends a run like Ctrl-C: cleanup and run.json happen
        received.append(signum)
        INTERRUPTED.set()
        raise KeyboardInterrupt

    INTERRUPTED.clear()
    previous = {sig: signal.signal(sig, terminate) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        status = _main(argv)
        if (received or INTERRUPTED.is_set()) and status != EXIT_INTERRUPTED:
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
