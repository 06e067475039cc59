"""How the chip's texts (summary.md, the command's report) write counts and figures."""

from __future__ import annotations

__all__ = ["counted", "four_digits"]


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and ``noun``, the noun plural unless ``n`` is 1 (``plural`` default: ``noun + "s"``):
    ``counted(1, "valve")`` is ``"1 valve"``, ``counted(3, "valve")`` ``"3 valves"``."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"


def four_digits(x: float) -> str:
    """``x`` to 4 significant digits, trailing zeros kept so a column reads alike
    (``39.70``, ``32.12``, ``7.390``, ``1234``); beyond 10⁴ or below 10⁻⁴ in exponent form."""
    text = f"{x:#.4g}"
    return text.rstrip(".") if "e" not in text else text
