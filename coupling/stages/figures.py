"""Figures drawn now or queued to the run's figure worker (``options.figure_pool``)."""

from __future__ import annotations

from coupling.options import RunOptions


def draw_or_queue(options: RunOptions, fn, *args, **kwargs) -> dict:
    """``fn(*args, **kwargs)``'s figures: drawn now, or (a run with a figure worker,
    ``options.figure_pool``) queued to the worker: ``{}`` now, the paths when
    :func:`coupling.commands.run.pipeline.run` collects them."""
    if options.figure_pool is None:
        return fn(*args, **kwargs)
    options.figure_pool.submit(fn, *args, **kwargs)
    return {}


def wait_for_figures(options: RunOptions) -> None:
    """Let the figures queued to the worker finish (a stage that draws over one of them does
    so after it)."""
    if options.figure_pool is not None:
        options.figure_pool.wait()
