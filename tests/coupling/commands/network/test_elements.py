"""The elements of a network (coupling.commands.network.elements): the segment count for a stated accuracy."""

from coupling.commands.network.elements import mode_rate_error, segments_for_accuracy


def test_segment_rule():
    assert mode_rate_error(5) < 0.01 < mode_rate_error(4)
    assert segments_for_accuracy(1e-3) > segments_for_accuracy(1e-2)
