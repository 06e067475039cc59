"""Argument checks shared by every package, with one wording.

A failed check raises :class:`ValueError` whose message names the argument, the value and the
allowed range, e.g. "`thickness_m` = -1.0 m is outside the allowed range: a finite number > 0".
:func:`check_integer` is for counts, :func:`check_open_unit_interval` for ratios and tolerances.
The predicates (:func:`is_number`, :func:`is_positive`, :func:`is_nonnegative`) are for
validators that build their own message (the design keys, the network file).
"""

from __future__ import annotations

import math
from numbers import Integral

__all__ = [
    "HUGE",
    "is_number",
    "is_positive",
    "is_nonnegative",
    "check_positive",
    "check_nonnegative",
    "check_integer",
    "check_open_unit_interval",
]

#: Largest magnitude a number may have (a 401-digit integer is refused, not turned into inf).
HUGE = 1e300


def is_number(value) -> bool:
    """A finite real number (not a bool) that a float can hold."""
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return abs(value) <= HUGE
    try:
        return math.isfinite(value) and not isinstance(value, complex)
    except TypeError:
        return False


def is_positive(value) -> bool:
    """:func:`is_number` and > 0."""
    return is_number(value) and value > 0


def is_nonnegative(value) -> bool:
    """:func:`is_number` and ≥ 0."""
    return is_number(value) and value >= 0


def _shown(value, unit: str) -> str:
    return f"{value!r} {unit}" if unit else f"{value!r}"


def _as_float(name: str, value, unit: str, rule: str) -> float:
    if isinstance(value, bool):
        raise ValueError(f"`{name}` = {value!r} is outside the allowed range: {rule}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"`{name}` = {_shown(value, unit)} is outside the allowed range: {rule}") from None


def check_positive(name: str, value, unit: str = "") -> float:
    """``float(value)``, which must be finite and > 0; ``unit`` is shown after the value."""
    rule = "a finite number > 0"
    v = _as_float(name, value, unit, rule)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"`{name}` = {_shown(value, unit)} is outside the allowed range: {rule}")
    return v


def check_nonnegative(name: str, value, unit: str = "") -> float:
    """``float(value)``, which must be finite and ≥ 0; ``unit`` is shown after the value."""
    rule = "a finite number ≥ 0"
    v = _as_float(name, value, unit, rule)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"`{name}` = {_shown(value, unit)} is outside the allowed range: {rule}")
    return v


def check_integer(name: str, value, minimum: int) -> int:
    """``int(value)``, which must be an integer (not a bool; NumPy integers pass) ≥ ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < minimum:
        raise ValueError(f"`{name}` = {value!r} is outside the allowed range: an integer ≥ {minimum}")
    return int(value)


def check_open_unit_interval(name: str, value) -> float:
    """``float(value)``, which must be a finite number with 0 < value < 1 (a ratio, a tolerance)."""
    if not (is_number(value) and 0 < value < 1):
        raise ValueError(f"`{name}` = {value!r} is outside the allowed range: a number in (0, 1)")
    return float(value)
