"""The progress bars of the commands: an interrupt whose KeyboardInterrupt Python swallowed is raised again at
the next progress report, once."""

from __future__ import annotations

import pytest

from coupling.commands import _shared


def test_a_lost_interrupt_is_raised_at_the_next_progress_report():
    _shared.INTERRUPTED.set()
    with _shared.progress(3, "steps", quiet=True) as update:
        with pytest.raises(KeyboardInterrupt):
            update()
        update()  # raised once only
    assert not _shared.INTERRUPTED.is_set()
