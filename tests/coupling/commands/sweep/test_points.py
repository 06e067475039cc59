"""The FEM progress of a sweep's points (coupling.commands.sweep.points): each bar is sent at its start and
end and at most once per period, and the text lists the unfinished bars."""

from __future__ import annotations

from coupling.commands.sweep.points import FemProgress, fem_progress_text


def test_fem_progress_sends_each_bar_at_its_start_and_end_and_at_most_once_per_period():
    sent = []
    factory = FemProgress("abc", sent.append, period_s=3600.0)
    with factory(8, "FEM load steps") as update:
        for _ in range(8):
            update(1)
    assert sent == [
        {"membrane": "abc", "stage": "FEM load steps", "done": 0, "total": 8},
        {"membrane": "abc", "stage": "FEM load steps", "done": 8, "total": 8},
    ]
    every = []
    with FemProgress("abc", every.append, period_s=0.0)(3, "mesh") as update:
        update(1)
        update(2)
    assert [m["done"] for m in every] == [0, 1, 3, 3]


def test_fem_progress_text_lists_the_unfinished_bars():
    states = {
        "a": {"stage": "FEM load steps", "done": 7, "total": 16},
        "b": {"stage": "FEM load steps", "done": 3, "total": 16},
        "c": {"stage": "mesh", "done": 100, "total": 100},
    }
    assert fem_progress_text(states) == "FEM load steps 7/16, 3/16"
    assert fem_progress_text({}) == ""
