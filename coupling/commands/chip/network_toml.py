"""Values of a ``pneumact network`` TOML file as the chip command writes them."""

from __future__ import annotations

from typing import Any


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(twelve_digits(v))
    return repr(v)


def rounded(v):
    """``v`` with every float rounded by :func:`twelve_digits` (so the mapping is what its file says)."""
    if isinstance(v, dict):
        return {k: rounded(x) for k, x in v.items()}
    if isinstance(v, list):
        return [rounded(x) for x in v]
    return twelve_digits(v) if isinstance(v, float) else v


def twelve_digits(x: float) -> float:
    """Display value without the binary noise of the SI round trip (12 significant digits)."""
    return float(f"{x:.12g}")
