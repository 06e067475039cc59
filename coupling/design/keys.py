"""How a design key is declared: :func:`key` makes a dataclass field whose metadata (a :class:`Key`)
holds the TOML name, the display→SI factor, the check, the rule, the doc and whether the FEM
reads it; :func:`keys_of` lists a section's keys. The checks are built on
:mod:`pneumact_common.checks`; they take the *display* value (what the file holds)."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from functools import cache
from typing import Any, Callable

from pneumact_common.checks import is_nonnegative, is_number, is_positive

__all__ = [
    "DesignError",
    "Key",
    "key",
    "keys_of",
    "Within",
    "Choice",
    "Values",
    "Integer",
    "within",
    "choice",
    "values",
    "integer",
    "flag",
    "optional",
    "number_list",
    "positive_below",
    "greater_than",
    "positive",
    "nonnegative",
    "finite",
    "NAME_RULE",
    "name_ok",
    "safe_name",
    "round_display",
    "to_si",
    "to_display",
    "from_display",
    "short",
    "cut",
]


class DesignError(ValueError):
    """A design file or value is invalid; the message names the key, the value and the rule."""


@dataclass(frozen=True)
class Key:
    """One design key: the metadata of its section field (see :func:`key`)."""

    attr: str  # SI attribute of the section dataclass (the field name)
    toml: str  # key in the TOML file (unit in the name)
    factor: float | None  # display -> SI factor; None for non-numeric values
    check: Callable[[Any], bool]  # on the display value
    rule: str  # human-readable allowed range / choices
    doc: str
    none_as: Any = None  # the file's spelling of the SI value None ("not set"), if the key has one
    fem_input: bool | Callable[[Any], bool] = False  # read by the FEM (a predicate of the Design: when)
    file: bool = False  # a path, taken relative to the design file
    plan: bool = False  # says how a study is carried out, not what a design computes (left out of sweep point keys)

    def in_fem(self, design) -> bool:
        """Whether this key is an input of ``design``'s FEM solve."""
        return self.fem_input(design) if callable(self.fem_input) else bool(self.fem_input)


_METADATA = "pneumact_key"


def key(
    default,
    toml: str,
    factor: float | None,
    check: Callable[[Any], bool],
    rule: str,
    doc: str,
    *,
    none_as: Any = None,
    fem_input: bool | Callable[[Any], bool] = False,
    file: bool = False,
    plan: bool = False,
):
    """A section field declared as a design key: its SI ``default``, the TOML name ``toml``
    (display unit in the name), the display→SI ``factor`` (``None``: not a number), the
    ``check`` of a display value and its human ``rule``, the ``doc`` of the template, the
    file's spelling ``none_as`` of the value ``None``, ``fem_input`` (``True``, or a predicate
    of the :class:`~coupling.design.Design` saying when the FEM reads it), ``file`` (a path
    resolved against the design file) and ``plan`` (the key says how a study of the design is
    carried out, e.g. which mesh levels ``pneumact converge`` solves, not what the design
    computes: a sweep's point key leaves it out)."""
    meta = Key("", toml, factor, check, rule, doc, none_as, fem_input, file, plan)
    return dataclasses.field(default=default, metadata={_METADATA: meta})


@cache
def keys_of(section: type) -> tuple[Key, ...]:
    """The declared keys of a section dataclass, in declaration order."""
    return tuple(
        dataclasses.replace(f.metadata[_METADATA], attr=f.name)
        for f in dataclasses.fields(section)
        if _METADATA in f.metadata
    )


# ---------------------------------------------------------------------------------------------
# checks of display values


@dataclass(frozen=True)
class Within:
    """``lo ≤ v ≤ hi`` (``lo < v`` with ``lo_open``): the sane physical range of a size."""

    lo: float
    hi: float
    lo_open: bool = False

    def __call__(self, v) -> bool:
        return is_number(v) and (v > self.lo if self.lo_open else v >= self.lo) and v <= self.hi


@dataclass(frozen=True)
class Choice:
    """One of the strings ``options``."""

    options: tuple[str, ...]

    def __call__(self, v) -> bool:
        return isinstance(v, str) and v in self.options


@dataclass(frozen=True)
class Values:
    """A non-empty list of at most ``max_len`` values that each pass ``item``."""

    item: Callable[[Any], bool]
    max_len: int

    def __call__(self, v) -> bool:
        return isinstance(v, list) and 0 < len(v) <= self.max_len and all(self.item(x) for x in v)


@dataclass(frozen=True)
class Integer:
    """An integer (not a bool) with ``lo ≤ v ≤ hi``."""

    lo: int
    hi: int

    def __call__(self, v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and self.lo <= v <= self.hi


def within(lo: float, hi: float, *, lo_open: bool = False) -> Within:
    return Within(lo, hi, lo_open)


def choice(*options: str) -> Choice:
    return Choice(options)


def values(item: Callable[[Any], bool], max_len: int) -> Values:
    return Values(item, max_len)


def integer(lo: int, hi: int) -> Integer:
    return Integer(lo, hi)


def flag(v) -> bool:
    """``true`` or ``false``."""
    return isinstance(v, bool)


def optional(check: Callable[[Any], bool]) -> Callable[[Any], bool]:
    """``check``, or the value ``None`` (a coefficient the law does not use)."""
    return lambda v: v is None or check(v)


def number_list(v) -> bool:
    """A non-empty list of finite numbers."""
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(is_number(x) for x in v)


def positive_below(hi: float, *, inclusive: bool) -> Callable[[Any], bool]:
    """``0 < v < hi`` (``≤ hi`` if ``inclusive``)."""
    return lambda v: is_positive(v) and (v <= hi if inclusive else v < hi)


def greater_than(lo: float) -> Callable[[Any], bool]:
    """A finite number ``> lo``."""
    return lambda v: is_number(v) and v > lo


positive = is_positive
nonnegative = is_nonnegative
finite = is_number


# ---------------------------------------------------------------------------------------------
# names

#: A design's name is its output folder ``results/<name>/`` and part of file names, so it must be
#: a safe file name on every system (no separators, no ``..``, no control or invisible characters).
NAME_RULE = "1–64 characters from A–Z a–z 0–9 . _ + -, not starting with . or -"
_NAME_RE = re.compile(r"[A-Za-z0-9_+][A-Za-z0-9._+-]{0,63}")


def name_ok(name) -> bool:
    """True if ``name`` is a safe design/study name (:data:`NAME_RULE`)."""
    return isinstance(name, str) and _NAME_RE.fullmatch(name) is not None


def safe_name(text: str) -> str:
    """A valid name made from ``text`` (a file's stem): other characters become ``_``."""
    out = re.sub(r"[^A-Za-z0-9._+-]", "_", text)[:64].lstrip(".-")
    return out if name_ok(out) else "design"


# ---------------------------------------------------------------------------------------------
# display values


def round_display(x: float) -> float:
    """Undo floating noise of the unit conversion (40e-6 / 1e-6 = 40.00000000000001)."""
    r = float(f"{x:.12g}")
    return int(r) if r.is_integer() and abs(r) < 1e15 else r


def to_si(value, factor: float) -> float:
    """Display value -> SI, rounded to 12 significant digits (40 µm is exactly 40e-6 m)."""
    return float(f"{float(value) * factor:.12g}")


def to_display(value, k: Key):
    """The SI ``value`` of key ``k`` in its display unit (a tuple stays a tuple)."""
    if value is None and k.none_as is not None:
        return k.none_as
    if k.factor is None or value is None:
        return value
    if isinstance(value, (tuple, list)):
        return tuple(round_display(v / k.factor) for v in value)
    return round_display(value / k.factor)


def from_display(value, k: Key):
    """The display ``value`` of key ``k`` in SI (a list becomes a tuple; ``none_as`` becomes None)."""
    if k.none_as is not None and value == k.none_as and not isinstance(value, bool):
        return None
    if k.factor is None:
        return tuple(value) if isinstance(value, list) else value
    if isinstance(value, (list, tuple)):
        return tuple(to_si(v, k.factor) for v in value)
    return to_si(value, k.factor)


def short(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a 5000-character name stays one short line)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # nested too deeply
        return f"<a {type(value).__name__}>"
    return cut(text, limit)


def cut(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters, its end kept."""
    return text if len(text) <= limit else text[: limit - 5] + " …" + text[-3:]
