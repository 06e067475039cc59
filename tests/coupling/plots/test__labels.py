"""Names beside points (coupling.plots._labels): horizontal where they stay clear of each other,
else at 90°, else left out."""

from __future__ import annotations

import numpy as np
import pytest

from coupling.plots._figure import pyplot
from coupling.plots._labels import labels_fit, write_labels


@pytest.fixture
def ax():
    fig = pyplot().figure()
    yield fig.add_subplot()
    pyplot().close(fig)


def test_labels_far_apart_fit_close_ones_do_not():
    texts = ["valve_1", "valve_2"]
    assert labels_fit(np.array([[0.0, 0.0], [100.0, 0.0]]), texts, 7, 0)
    assert not labels_fit(np.array([[0.0, 0.0], [10.0, 0.0]]), texts, 7, 0)
    assert labels_fit(np.array([[0.0, 0.0], [10.0, 0.0]]), texts, 7, 90)  # side by side when upright
    assert not labels_fit(np.array([[0.0, 0.0], [0.0, 10.0]]), texts, 7, 90)


@pytest.mark.parametrize(
    ("spacing_m", "rotation"),
    [(0.1, 0.0), (0.02, 90.0), (0.005, None)],  # at 1 pt/mm: 100, 20 and 5 pt apart; a name is 31 × 9 pt
)
def test_written_horizontally_else_upright_else_not_at_all(ax, spacing_m, rotation):
    items = [("valve_1", (0.0, 0.0)), ("valve_2", (spacing_m, 0.0))]
    write_labels(ax, items, 1000.0, fontsize=7, colour="black", below=False, clear_pt=3)
    if rotation is None:
        assert not ax.texts
    else:
        assert [t.get_text() for t in ax.texts] == ["valve_1", "valve_2"]
        assert {t.get_rotation() for t in ax.texts} == {rotation}
        assert ax.texts[1].xy == pytest.approx((spacing_m * 1e3, 0.0))  # drawn in mm
