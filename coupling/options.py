"""How a run is carried out, as opposed to what is computed (the :class:`~coupling.design.Design`):
the progress callback protocol shared by every stage, the CLI and the sweep."""

from __future__ import annotations

from contextlib import nullcontext
from typing import Callable, ContextManager

__all__ = ["ProgressFactory", "null_progress"]

#: ``progress_factory(total, description) -> context manager yielding update(n=1, **postfix)``
ProgressFactory = Callable[[int | None, str], ContextManager[Callable[..., None]]]


def null_progress(total: int | None, desc: str) -> ContextManager[Callable[..., None]]:
    """The silent :data:`ProgressFactory`: its ``update`` does nothing."""
    return nullcontext(lambda n=1, **kw: None)
