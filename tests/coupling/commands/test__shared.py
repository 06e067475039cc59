"""What the commands share (coupling.commands._shared): an interrupt whose KeyboardInterrupt Python swallowed
is raised again at the next progress report, once; the option decorators give every command the same
``--out``, ``-q``, ``--law`` and file-or-``--template`` parameters."""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from coupling.commands import _shared


def test_a_lost_interrupt_is_raised_at_the_next_progress_report():
    _shared.INTERRUPTED.set()
    with _shared.progress(3, "steps", quiet=True) as update:
        with pytest.raises(KeyboardInterrupt):
            update()
        update()  # raised once only
    assert not _shared.INTERRUPTED.is_set()


@click.command()
@_shared.file_or_template("spec_file", "Print an example and exit.")
@_shared.out_option("results/<spec name>/")
@_shared.law_option("Membrane law.")
@_shared.quiet_option("Only errors.")
def _echo_cmd(spec_file, template, out_dir, law, quiet):
    click.echo(repr((spec_file and spec_file.name, template, out_dir and out_dir.name, law, quiet)))


def test_option_decorators_parse_and_default_to_none():
    run = CliRunner().invoke
    assert run(_echo_cmd, []).output.strip() == "(None, False, None, None, False)"
    r = run(_echo_cmd, ["s.toml", "--template", "--out", "o", "--law", "bulge_fit", "-q"])
    assert r.output.strip() == "('s.toml', True, 'o', 'bulge_fit', True)"
    bad = run(_echo_cmd, ["--law", "spline"])
    assert bad.exit_code == 2 and "'spline' is not one of" in bad.output
    assert all(law in bad.output for law in _shared.MEMBRANE_LAWS)


def test_option_decorators_help_names_the_default_folder():
    text = CliRunner().invoke(_echo_cmd, ["--help"]).output
    assert "Output folder (default: results/<spec name>/)." in text
    assert "Only errors." in text and "Print an example and exit." in text
    assert text.index("--template") < text.index("--out") < text.index("--law") < text.index("--quiet")


def test_dask_options_parse_and_serial_excludes_the_others():
    """``--scheduler/--workers/--serial`` parse to their parameters; ``--serial`` with either of the
    others is a usage error (exit 2) naming both."""
    import click
    from click.testing import CliRunner

    from coupling.commands._shared import check_dask_options, dask_options

    @click.command()
    @dask_options("s", "w", "x")
    def cmd(scheduler_address, n_workers, serial):
        check_dask_options(serial, scheduler_address, n_workers)
        click.echo(f"{scheduler_address} {n_workers} {serial}")

    runner = CliRunner()
    assert runner.invoke(cmd, ["--scheduler", "tcp://h:1", "--workers", "3"]).output.strip() == "tcp://h:1 3 False"
    assert runner.invoke(cmd, ["--serial"]).output.strip() == "None None True"
    bad = runner.invoke(cmd, ["--serial", "--workers", "2"])
    assert bad.exit_code == 2 and "--serial runs without Dask" in bad.output
    assert runner.invoke(cmd, ["--workers", "0"]).exit_code == 2
