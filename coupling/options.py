"""How a run is carried out, as opposed to what is computed (the :class:`~coupling.design.Design`):
:class:`RunOptions` (cache folder, refresh flag, progress callback, figures switch), passed as
one object through the stages, the convergence study and the sweep, and the progress callback
protocol they share with the CLI."""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, ContextManager

__all__ = ["ProgressFactory", "null_progress", "RunOptions"]

#: ``progress_factory(total, description) -> context manager yielding update(n=1, **postfix)``
ProgressFactory = Callable[[int | None, str], ContextManager[Callable[..., None]]]


def null_progress(total: int | None, desc: str) -> ContextManager[Callable[..., None]]:
    """The silent :data:`ProgressFactory`: its ``update`` does nothing."""
    return nullcontext(lambda n=1, **kw: None)


@dataclass(frozen=True)
class RunOptions:
    """How to run a job (nothing here changes a computed number).

    Attributes
    ----------
    cache_dir
        Folder of the mesh, FEM-curve and GCI cache (``None``: no cache). The default
        ``meshes/`` is relative to the working directory; this is the one place it is spelled.
    refresh
        Recompute the FEM curve even if it is cached.
    progress
        A :data:`ProgressFactory` (the CLI's tqdm bars; silent by default).
    figures
        Draw the PNG figures (``False``: tables only). A sweep draws them only if its study
        file asks for them too.
    figure_process
        :func:`coupling.commands.run.pipeline.run` draws the figures of the membrane, valve and response
        stages in a worker process while it computes (:mod:`coupling.plots.pool`), if this
        process may use two or more cores and about one of them is free (1-minute load average
        below n − 0.5); ``pneumact run`` does. The files are the same. (The worker is started
        with ``spawn``: a script that sets this guards its main code with
        ``if __name__ == "__main__":``, else its figures are drawn in its own process.)
    figure_pool
        Set by :func:`coupling.commands.run.pipeline.run` for its stages: the running
        :class:`coupling.plots.pool.FigurePool` (``None``: figures are drawn where they are asked for).
    """

    cache_dir: Path | None = Path("meshes")
    refresh: bool = False
    progress: ProgressFactory = null_progress
    figures: bool = True
    figure_process: bool = False
    figure_pool: object | None = field(default=None, compare=False, repr=False)
