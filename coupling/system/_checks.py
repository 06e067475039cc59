"""Argument checks shared by the coupling modules: the message names the argument, the value
and the allowed range (style.md C6)."""

from __future__ import annotations

import math


def positive(name: str, value: float) -> float:
    """``float(value)``, which must be finite and > 0."""
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"`{name}` = {value!r} is outside the allowed range 0 < {name} < inf")
    return v


def nonnegative(name: str, value: float) -> float:
    """``float(value)``, which must be finite and ≥ 0."""
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"`{name}` = {value!r} is outside the allowed range 0 ≤ {name} < inf")
    return v
