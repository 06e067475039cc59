"""The CPU cores this process may run on (shared by the FEM's thread counts and the figure pool).

A module of its own so that importing it costs nothing (``pneumact --help`` must not load scipy,
tests/test_layering.py).
"""

from __future__ import annotations

import os

__all__ = ["usable_cores"]


def usable_cores() -> int:
    """CPU cores this process may run on (its affinity mask, where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
