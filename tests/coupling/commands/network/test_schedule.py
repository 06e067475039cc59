"""Switching schedules (coupling.commands.network.schedule): the commands of a phase sequence."""

import pytest

from coupling.commands.network.schedule import Schedule


def test_phase_schedule_commands():
    s = Schedule("phases", frequency_hz=1.0, phases=("101", "100", "110", "010", "011", "001"), column=0)
    cmds = s.commands(2.0)
    assert cmds == [(0.0, True), (pytest.approx(3 / 6), False), (1.0, True), (pytest.approx(1.5), False)]
    s2 = Schedule("periodic", frequency_hz=10.0, duty=0.25)
    assert [c[1] for c in s2.commands(0.2)] == [True, False, True, False]
    assert s2.commands(0.2)[1][0] == pytest.approx(0.025)
