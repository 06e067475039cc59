"""Study files of design sweeps (``pneumact sweep STUDY.toml``): the study specification,
its parsing and validation, the template, the axes, and the design points they generate.

A *study* is a base design plus parameter axes. Every design point is the base with the axes'
values applied, built through :func:`coupling.design.design_from_mapping` (so a bad value is
reported naming the key, the value and the allowed range); a point whose values are invalid
keeps the message and becomes a failed row, not an error of the study. Every point has a key,
a hash of its whole design (and of :data:`~coupling.commands.sweep.sampling.RECORD_FORMAT`), which names its record
``<out>/points/<key>.json``. What a point computes is in :mod:`coupling.commands.sweep.points`; running
a study and writing its results is :mod:`coupling.commands.sweep.run`.

Study file
----------
TOML; display units in the key names, exactly as in a design file (``pneumact init``)::

    name = "thickness-modulus"      # results/<name>/ (default: the file's stem)
    sampling = "grid"               # "grid" (full factorial) | "list" (i-th value of every
                                    # axis) | "lhs" (Latin hypercube: n points, seed)
    # n = 24                        # lhs only: number of points
    # seed = 1                      # lhs only (default 0): same seed -> same points
    # max_points = 100000           # limit of the study's points (grid size, lhs n, range num),
                                    # checked before anything is allocated (at most 10 000 000)

    [base]                          # the design every point starts from:
    preset = "physical"             #   a preset ...
    # design = "my_valve.toml"      #   ... or a design file (relative to the study file)
    [base.fem]                      # inline overrides, same sections/keys as a design file
    level = 0
    dp_max_kpa = 100                # the FEM curve must reach every supply of the study

    [axes]                          # dotted design keys -> values
    "membrane.thickness_um" = [30, 40, 50]
    "material.young_mpa" = {start = 0.5, stop = 2.0, num = 4}   # linspace
    "valve.calibration" = ["A", "B"]                            # any key, any type
    "operation.opening" = [0.4, 1.0]     # -> operation.openings = [value]
    "operation.supply_kpa" = [80]        # -> operation.supplies_kpa = [value]
    "material.c20_mpa" = [0.0, 0.02]     # a law coefficient of the base's [material] law

    [outputs]
    figures = true                  # PNG figures against each swept parameter

Axis values are a list, or a range ``{start, stop, num}`` (``spacing = "log"`` for geometric
spacing). With ``sampling = "lhs"`` an axis is a range ``{start, stop}`` (optionally
``spacing = "log"``; sampled uniformly within each of the ``n`` strata, Latin hypercube,
McKay, Beckman & Conover 1979) or a list (discrete: the sample u ∈ [0, 1) takes value
number ⌊u·len⌋, so each value is drawn n/len times when len divides n, about that otherwise).
``[axes]`` may also be written as nested tables (``[axes.membrane] thickness_um = [...]``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from coupling.design import (
    LAW_KEYS,
    NAME_RULE,
    Design,
    DesignError,
    design_from_mapping,
    name_ok,
    preset,
    read_toml,
    safe_name,
)

__all__ = [
    "StudyError",
    "Axis",
    "StudySpec",
    "load_study",
    "study_from_mapping",
    "study_template",
]


SAMPLINGS = ("grid", "list", "lhs")
_TOP_KEYS = ("name", "sampling", "n", "seed", "max_points", "base", "axes", "outputs")
_RANGE_KEYS = {"start", "stop", "num", "spacing"}
_OUTPUT_KEYS = ("figures",)
#: Convenience axes: a scalar operating point -> a single-entry list key of [operation].
_SCALAR_LIST_AXES = {
    "operation.opening": "operation.openings",
    "operation.supply_kpa": "operation.supplies_kpa",
    "operation.openings": "operation.openings",
    "operation.supplies_kpa": "operation.supplies_kpa",
}
#: Unit suffix of a design key -> display unit of the CSV header.
_SUFFIX_UNITS = (
    ("_upa_s", "µPa·s"),
    ("_j_kg_k", "J/(kg·K)"),
    ("_kg_m3", "kg/m³"),
    ("_um", "µm"),
    ("_mpa", "MPa"),
    ("_kpa", "kPa"),
    ("_nl", "nL"),
    ("_pa", "Pa"),
    ("_k", "K"),
)
#: Default limit of a study's points (a typo such as num = 1000 on three axes should not start
#: 1e9 points): grid size, LHS ``n`` and range ``num`` are checked against it before anything is
#: allocated. The study key ``max_points`` raises it, up to :data:`MAX_POINTS_CEILING`.
MAX_POINTS = 100_000
MAX_POINTS_CEILING = 10_000_000


class StudyError(ValueError):
    """A study file is invalid; the message names the file, the key and the rule."""


# ---------------------------------------------------------------------------------------------
# study specification


@dataclass(frozen=True)
class Axis:
    """One swept design key.

    Attributes
    ----------
    key
        As written in the study file: ``"membrane.thickness_um"``, ``"operation.opening"``.
    target
        The design key it sets (``"operation.openings"`` for ``"operation.opening"``).
    values
        Explicit values (display units) for grid/list sampling, or the discrete values of an
        LHS axis; ``None`` for an LHS range.
    start, stop
        The LHS range (display units), else ``None``.
    log
        Geometric spacing (range axes).
    wrap_list
        The target is a list key (operation.openings/supplies_kpa): a value ``v`` sets ``[v]``.
    """

    key: str
    target: str
    values: tuple | None = None
    start: float | None = None
    stop: float | None = None
    log: bool = False
    wrap_list: bool = False

    @property
    def label(self) -> str:
        """CSV/axis label, ``"membrane.thickness [µm]"`` (the unit taken from the key's suffix)."""
        name, unit = _split_unit(self.key)
        if unit is None:
            numeric = self.values is None or all(_is_number(v) for v in self.values)
            unit = "-" if numeric else None
        return f"{name} [{unit}]" if unit else name

    @property
    def numeric(self) -> bool:
        return self.values is None or all(_is_number(v) for v in self.values)

    def value_at(self, u: float):
        """LHS: the axis value at the unit coordinate ``u`` ∈ [0, 1)."""
        if self.values is not None:
            return self.values[min(int(math.floor(u * len(self.values))), len(self.values) - 1)]
        lo, hi = float(self.start), float(self.stop)
        if self.log:
            return float(math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))))
        return float(lo + u * (hi - lo))


@dataclass(frozen=True)
class StudySpec:
    """A parsed study file (see the module docstring).

    Attributes
    ----------
    name
        Study name (the default output folder ``results/<name>/``).
    base
        The base design as TOML-like data (display units), ready for per-point overrides.
    axes
        The swept keys, in file order.
    sampling, n, seed
        ``"grid"``, ``"list"`` or ``"lhs"``; ``n`` and ``seed`` for ``"lhs"``.
    figures
        Draw the figures.
    source
        Where the study came from (for messages).
    """

    name: str
    base: Mapping[str, Any]
    axes: tuple[Axis, ...]
    sampling: str = "grid"
    n: int | None = None
    seed: int = 0
    figures: bool = True
    source: str = "study"

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "sampling": self.sampling,
            "n": self.n,
            "seed": self.seed,
            "base": copy.deepcopy(dict(self.base)),
            "figures": self.figures,
            "source": self.source,
            "axes": [dataclasses.asdict(a) for a in self.axes],
        }


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _split_unit(key: str) -> tuple[str, str | None]:
    """``"membrane.thickness_um"`` -> ``("membrane.thickness", "µm")``."""
    alias = {"operation.openings": "operation.opening", "operation.supplies_kpa": "operation.supply_kpa"}
    key = alias.get(key, key)
    for suffix, unit in _SUFFIX_UNITS:
        if key.endswith(suffix):
            return key[: -len(suffix)], unit
    return key, None


def _design_keys() -> dict[str, dict[str, Any]]:
    """Sections and keys of a design file, with the physical preset's values (display units);
    ``material`` also has every law's coefficient keys (:data:`coupling.design.LAW_KEYS`, value
    ``None``: not a key of the neo-Hookean preset)."""
    d = preset("physical").to_dict()
    out = {k: dict(v) for k, v in d.items() if isinstance(v, dict)}
    for keys in LAW_KEYS.values():
        for k in keys:
            out["material"].setdefault(k, None)
    return out


def _check_law_axes(axes, base_design: Design, source: str) -> None:
    """A law-coefficient axis (``material.c20_mpa`` …) must be a coefficient of the base's law
    (unless ``material.law`` is swept too), so that a study does not make every point fail."""
    if any(a.target == "material.law" for a in axes):
        return
    law = base_design.material.law
    need = LAW_KEYS[law]
    coefficient_keys = {k for keys in LAW_KEYS.values() for k in keys} - {"young_mpa"}
    for a in axes:
        sec, _, name = a.target.partition(".")
        if sec == "material" and name in coefficient_keys and name not in need:
            raise StudyError(
                f'{source}: axis `{a.key}` is not a coefficient of the base\'s law "{law}" (its keys: '
                f"{', '.join(need)}); set [base.material] law (and its coefficients) or sweep material.law"
            )
        if sec == "material" and name == "young_mpa" and law != "neo_hookean":
            raise StudyError(
                f'{source}: axis `{a.key}`: the base\'s law "{law}" takes its modulus from its '
                f"coefficients ({', '.join(need)}); sweep those instead"
            )


def _flatten_axes(table: Mapping, prefix: str = "") -> Iterator[tuple[str, Any]]:
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and not (set(v) <= _RANGE_KEYS):
            yield from _flatten_axes(v, prefix=f"{key}.")
        else:
            yield key, v


def _finite(v) -> bool:
    """A finite real number (a huge integer is not: it would overflow to inf as a float)."""
    if not _is_number(v):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _short(v, limit: int = 60) -> str:
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 10**30:
        return f"<an integer of about {int(v.bit_length() * 0.30103) + 1} digits>"
    text = repr(v)
    return text if len(text) <= limit else text[: limit - 5] + " …" + text[-3:]


def _parse_axis(key: str, raw, sampling: str, source: str, sections: Mapping, max_points: int = MAX_POINTS) -> Axis:
    where = f"{source}: axis `{key}`"
    target = _SCALAR_LIST_AXES.get(key, key)
    wrap = key in _SCALAR_LIST_AXES
    if target != "preset":
        sec, _, name = target.partition(".")
        if sec not in sections or name not in sections[sec]:
            allowed = ", ".join(f"{s}.{k}" for s, keys in sections.items() for k in keys)
            raise StudyError(
                f"{where} is not a design key; allowed: preset, operation.opening, operation.supply_kpa, {allowed}"
            )
    if isinstance(raw, list):
        if not raw:
            raise StudyError(f"{where}: the list of values is empty")
        return Axis(key, target, values=tuple(raw), wrap_list=wrap)
    if not isinstance(raw, Mapping):
        raise StudyError(f"{where} = {_short(raw)}: give a list of values or a range {{start, stop, num}}")
    unknown = set(raw) - _RANGE_KEYS
    if unknown:
        raise StudyError(f"{where}: unknown range key(s) {sorted(unknown)}; allowed: start, stop, num, spacing")
    for k in ("start", "stop"):
        if k not in raw or not _finite(raw[k]):
            raise StudyError(f"{where}: range needs a finite number `{k}`, got {_short(raw.get(k))}")
    spacing = raw.get("spacing", "linear")
    if not isinstance(spacing, str) or spacing not in ("linear", "log"):
        raise StudyError(f'{where}: `spacing` = {_short(spacing)}; allowed: "linear", "log"')
    start, stop = float(raw["start"]), float(raw["stop"])
    if spacing == "log" and not (start > 0 and stop > 0):
        raise StudyError(f"{where}: log spacing needs start > 0 and stop > 0, got {start}, {stop}")
    if sampling == "lhs":
        if "num" in raw:
            raise StudyError(
                f'{where}: `num` does not apply to sampling = "lhs" (the study\'s `n` sets the number of points)'
            )
        if not start < stop:
            raise StudyError(f"{where}: LHS range needs start < stop, got {start}, {stop}")
        return Axis(key, target, start=start, stop=stop, log=spacing == "log", wrap_list=wrap)
    num = raw.get("num")
    if not (isinstance(num, int) and not isinstance(num, bool) and 1 <= num <= max_points):
        raise StudyError(
            f"{where}: range needs an integer `num`, 1 ≤ num ≤ {max_points} (the study's point limit; "
            f"`max_points` raises it), got {_short(num)}"
        )
    vals = np.geomspace(start, stop, num) if spacing == "log" else np.linspace(start, stop, num)
    # 12 significant digits: 0.5 + k·0.5 prints as 1.0, not 1.0000000000000002
    return Axis(key, target, values=tuple(float(f"{v:.12g}") for v in vals), log=spacing == "log", wrap_list=wrap)


def _base_mapping(raw, *, source: str, base_dir: Path, sections: Mapping) -> dict:
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise StudyError(f"{source}: `base` must be a table ([base])")
    raw = dict(raw)
    unknown = set(raw) - {"design", "preset", *sections}
    if unknown:
        raise StudyError(
            f"{source}: unknown key(s) in [base]: {sorted(unknown)}; allowed: design, preset, "
            + ", ".join(f"[base.{s}]" for s in sections)
        )
    if "design" in raw and "preset" in raw:
        raise StudyError(
            f"{source}: [base] gives both `design` and `preset`; give one (a design file names its own preset)"
        )
    if "design" in raw:
        path = Path(raw.pop("design"))
        if not path.is_absolute():
            path = base_dir / path
        data = read_toml(path, what=f"{source}: base design file", error=StudyError)
    else:
        data = {"preset": raw.pop("preset", "physical")}
    data = copy.deepcopy(data)
    data.pop("name", None)  # the study names its points
    for sec, table in raw.items():
        if not isinstance(table, Mapping):
            raise StudyError(f"{source}: `base.{sec}` must be a table ([base.{sec}])")
        data.setdefault(sec, {})
        if not isinstance(data[sec], Mapping):
            raise StudyError(f"{source}: base design section `{sec}` must be a table")
        data[sec] = {**data[sec], **table}
    return data


def study_from_mapping(
    data: Mapping[str, Any], *, source: str = "study", base_dir: Path | str = ".", default_name: str = "sweep"
) -> StudySpec:
    """Build a :class:`StudySpec` from parsed TOML data (see the module docstring).

    Raises
    ------
    StudyError
        Unknown keys, a malformed axis or sampling, or an invalid base design (the message
        names the key, the value and the rule). Values that make a single *point* invalid are
        not errors here: they give that point a failed row.
    """
    data = dict(data)
    unknown = set(data) - set(_TOP_KEYS)
    if unknown:
        raise StudyError(f"{source}: unknown key(s) {sorted(unknown)}; allowed: {', '.join(_TOP_KEYS)}")
    sections = _design_keys()
    name = data.get("name", default_name)
    if not name_ok(name):
        raise StudyError(f"{source}: `name` = {_short(name)} must be a safe file name, {NAME_RULE}")
    max_points = data.get("max_points", MAX_POINTS)
    if not (isinstance(max_points, int) and not isinstance(max_points, bool) and 1 <= max_points <= MAX_POINTS_CEILING):
        raise StudyError(f"{source}: `max_points` = {_short(max_points)} must be an integer, 1 … {MAX_POINTS_CEILING}")
    sampling = data.get("sampling", "grid")
    if not isinstance(sampling, str) or sampling not in SAMPLINGS:
        raise StudyError(f"{source}: `sampling` = {_short(sampling)}; allowed: {', '.join(map(repr, SAMPLINGS))}")
    n = data.get("n")
    seed = data.get("seed", 0)
    if sampling == "lhs":
        if not (isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= max_points):
            raise StudyError(
                f'{source}: sampling = "lhs" needs an integer `n` (number of points), 1 ≤ n ≤ '
                f"{max_points} (the study's point limit; `max_points` raises it), got {_short(n)}"
            )
        if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63):
            raise StudyError(f"{source}: `seed` = {_short(seed)} must be an integer, 0 ≤ seed < 2^63")
    elif n is not None or "seed" in data:
        raise StudyError(f'{source}: `n` and `seed` apply to sampling = "lhs" only (sampling = {sampling!r})')
    base = _base_mapping(data.get("base"), source=source, base_dir=Path(base_dir), sections=sections)
    try:
        base_design = design_from_mapping({**base, "name": name}, source=f"{source} [base]")
    except DesignError as exc:
        raise StudyError(str(exc)) from None
    axes_raw = data.get("axes")
    if not isinstance(axes_raw, Mapping) or not axes_raw:
        raise StudyError(
            f"{source}: [axes] is missing or empty; give at least one swept key, e.g. "
            '"membrane.thickness_um" = [30, 40, 50]'
        )
    axes = tuple(_parse_axis(k, v, sampling, source, sections, max_points) for k, v in _flatten_axes(axes_raw))
    _check_law_axes(axes, base_design, source)
    targets = [a.target for a in axes]
    dup = sorted({t for t in targets if targets.count(t) > 1})
    if dup:
        raise StudyError(f"{source}: axes set the same design key more than once: {dup}")
    if sampling == "list":
        lengths = {a.key: len(a.values) for a in axes}
        if len(set(lengths.values())) > 1:
            raise StudyError(f'{source}: sampling = "list" needs axes of equal length, got {lengths}')
    if sampling == "grid":
        total = math.prod(len(a.values) for a in axes)
        if total > max_points:
            raise StudyError(
                f"{source}: the grid has {total} points, more than the limit {max_points} (`max_points` raises it)"
            )
    if sampling == "list" and len(axes[0].values) > max_points:
        raise StudyError(
            f"{source}: the list has {len(axes[0].values)} points, more than the limit {max_points} "
            "(`max_points` raises it)"
        )
    outputs = data.get("outputs", {})
    if not isinstance(outputs, Mapping):
        raise StudyError(f"{source}: `outputs` = {_short(outputs)} must be a table ([outputs])")
    if set(outputs) - set(_OUTPUT_KEYS):
        raise StudyError(f"{source}: [outputs] allows only: {', '.join(_OUTPUT_KEYS)}; got {sorted(outputs)}")
    figures = outputs.get("figures", True)
    if not isinstance(figures, bool):
        raise StudyError(f"{source}: `outputs.figures` = {_short(figures)} must be true or false")
    return StudySpec(
        name=name,
        base=base,
        axes=axes,
        sampling=sampling,
        n=n if sampling == "lhs" else None,
        seed=seed if sampling == "lhs" else 0,
        figures=figures,
        source=source,
    )


def load_study(path: str | Path) -> StudySpec:
    """Read a study file (TOML); ``name`` defaults to the file's stem, a base design file is
    found relative to the study file."""
    path = Path(path)
    data = read_toml(path, what="study file", error=StudyError)
    return study_from_mapping(data, source=str(path), base_dir=path.parent, default_name=safe_name(path.stem))


def study_template() -> str:
    """An example study file (what ``pneumact sweep --template`` prints): 24 points on 12 FEM
    membranes (level 0), a few minutes on two cores."""
    return """\
# pneumact study file: a base design plus parameter axes -> one row per design point in
# results/<name>/sweep.csv (+ figures). Keys carry their unit in the name, as in a design file
# (`pneumact init` writes one with every key and its allowed range).
name = "thickness-modulus"
sampling = "grid"            # "grid": every combination | "list": i-th value of every axis |
                             # "lhs": Latin hypercube of n points (axes are ranges {start, stop})
# n = 24                     # lhs only
# seed = 1                   # lhs only: the same seed gives the same points
# max_points = 100000        # limit of the points (grid size, lhs n, range num), up to 10 000 000

[base]
preset = "physical"          # or: design = "my_design.toml" (relative to this file); a design with
                             # a [liquid] side (e.g. examples/pushup_valve.toml) adds the valve's
                             # closing pressures (dP_touch, dP_seal, dP_hydraulic [kPa]), the leak
                             # area of a channel that never seals [µm²], t_close and t_open [ms]

[base.fem]
level = 0                    # coarse mesh: quick; use `pneumact converge` to choose the level
dp_max_kpa = 60              # the FEM curve must reach the largest supply of the study

[base.operation]
target_deflection_um = 40    # ΔP for this centre deflection and its arrival time are reported
deflate = true

[axes]
"membrane.thickness_um" = [40, 50, 60]
"material.young_mpa" = {start = 0.75, stop = 2.25, num = 4}  # or spacing = "log"
"operation.opening" = [0.4, 1.0]                            # valve opening of the point
"operation.supply_kpa" = [50]                               # supply pressure of the point
# "system.membrane_law" = ["fem", "analytic"]               # any design key can be an axis
# "material.c20_mpa" = [0.0, 0.01, 0.02]   # a law coefficient: with [base.material] law = "yeoh",
#                                          # c10_mpa, c20_mpa, c30_mpa (a coefficient of the base's law)

[outputs]
figures = true               # response time and required pressure (and, with a liquid side,
                             # the closing pressures) against each swept parameter
"""
