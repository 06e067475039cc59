"""main() of the command line (coupling.commands): a SIGTERM/SIGINT whose KeyboardInterrupt Python swallowed
(raised inside a callback whose exceptions it ignores, e.g. an import lock's weakref callback) still
ends the command with 130; an uninterrupted command keeps its status."""

from __future__ import annotations

from coupling import commands as cli
from coupling.commands import _shared


def test_a_command_that_finishes_after_a_lost_interrupt_exits_130(monkeypatch, capsys):
    def finishes_after_a_lost_interrupt(argv):
        _shared.INTERRUPTED.set()
        return 0

    monkeypatch.setattr(cli, "_main", finishes_after_a_lost_interrupt)
    assert cli.main(["run"]) == cli.EXIT_INTERRUPTED
    assert "interrupted" in capsys.readouterr().err


def test_an_uninterrupted_command_keeps_its_status(monkeypatch):
    monkeypatch.setattr(cli, "_main", lambda argv: 0)
    _shared.INTERRUPTED.set()  # left over from an earlier in-process call: cleared on entry
    assert cli.main(["run"]) == 0


def test_a_signalled_command_that_ends_in_another_error_exits_130(monkeypatch, capsys):
    """A SIGTERM whose KeyboardInterrupt a library turned into another error (the command then
    reports an error, status 1) still exits 130: the run was interrupted."""
    import os
    import signal
    import time

    def error_after_the_signal(argv):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except KeyboardInterrupt:
            _shared.INTERRUPTED.clear()  # raised once, then lost in the library's own error
            return cli.EXIT_ERROR
        return 0

    monkeypatch.setattr(cli, "_main", error_after_the_signal)
    assert cli.main(["run"]) == cli.EXIT_INTERRUPTED
    assert "interrupted" in capsys.readouterr().err
