"""The design points of a study (:class:`coupling.commands.sweep.spec.StudySpec`): the grid, the list
or the Latin hypercube of its axes applied to its base design, each point with the key that names
its record ``<out>/points/<key>.json``."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from coupling import build
from coupling.commands.sweep.spec import StudySpec
from coupling.design import DESIGN_KEYS, Design, DesignError, design_from_mapping

__all__ = ["RECORD_FORMAT", "StudyPoint", "latin_hypercube_unit", "generate_points"]

#: Version of the point records; part of every point key, so a change of what a record holds
#: invalidates old records instead of mixing them in.
RECORD_FORMAT = 2


@dataclass(frozen=True, eq=False)
class StudyPoint:
    """One design point of a study.

    Attributes
    ----------
    index
        Position in the study (0-based, the row order of sweep.csv).
    inputs
        ``{axis key: value}`` in display units, as in the study file.
    design
        The point's :class:`~coupling.design.Design`, or ``None`` if its values are invalid.
    error
        The validation message when ``design`` is ``None``.
    key
        Hash of the point's design (its record is ``points/<key>.json``).
    """

    index: int
    inputs: Mapping[str, Any]
    design: Design | None
    error: str | None
    key: str


def latin_hypercube_unit(n: int, d: int, seed: int) -> np.ndarray:
    """A Latin hypercube sample of ``n`` points in [0, 1)^d (McKay, Beckman & Conover 1979).

    Each coordinate has exactly one point in each of the ``n`` strata [k/n, (k+1)/n); the
    strata are matched across coordinates by independent random permutations, and the
    position within a stratum is uniform. ``numpy.random.default_rng(seed)`` makes it
    reproducible.

    References
    ----------
    .. [1] McKay, Beckman & Conover 1979, "A comparison of three methods for selecting values of
       input variables in the analysis of output from a computer code", Technometrics 21(2).
    """
    if n < 1 or d < 1:
        raise ValueError(f"`n` = {n} and `d` = {d} must be ≥ 1")
    rng = np.random.default_rng(seed)
    u = np.empty((n, d))
    for j in range(d):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def _point_key(payload: Mapping) -> str:
    text = json.dumps({"format": RECORD_FORMAT, **payload}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _design_payload(design: Design) -> dict:
    """What a point's record depends on: the design without its name and its plan keys (how a
    study is carried out, :func:`coupling.design.keys.key`'s ``plan``), and the versions of the
    solvers that made it (:data:`coupling.build.FEM_CACHE_VERSION`, and for a design with a
    liquid side :data:`coupling.build.CONTACT_SOLVER_VERSION`), so that a record made by an
    earlier solver is computed again, not reused."""
    d = design.to_dict()
    d.pop("name")
    for sec, keys in DESIGN_KEYS.items():
        for k in keys:
            if k.plan:
                d[sec].pop(k.toml, None)
    solver = {"fem": build.FEM_CACHE_VERSION}
    if design.liquid.kind != "none":
        solver["contact"] = build.CONTACT_SOLVER_VERSION
    return {"design": d, "solver": solver}


def _apply(base: Mapping, spec: StudySpec, inputs: Mapping[str, Any]) -> dict:
    data = copy.deepcopy(dict(base))
    data["name"] = spec.name
    for axis in spec.axes:
        value = inputs[axis.key]
        if isinstance(value, (np.floating, np.integer)):
            value = value.item()
        if axis.wrap_list and not isinstance(value, list):
            value = [value]
        if axis.target == "preset":
            data["preset"] = value
            continue
        sec, _, name = axis.target.partition(".")
        data.setdefault(sec, {})
        data[sec] = {**data[sec], name: value}
    return data


def generate_points(spec: StudySpec) -> list[StudyPoint]:
    """Every design point of the study, in order (grid: the last axis varies fastest).

    A point whose values are invalid keeps the validation message (naming the key, the value
    and the allowed range) and no design; it becomes a failed row, not an error of the study.
    """
    if spec.sampling == "grid":
        combos = [
            dict(zip([a.key for a in spec.axes], vals)) for vals in itertools.product(*[a.values for a in spec.axes])
        ]
    elif spec.sampling == "list":
        n = len(spec.axes[0].values)
        combos = [{a.key: a.values[i] for a in spec.axes} for i in range(n)]
    else:
        u = latin_hypercube_unit(spec.n, len(spec.axes), spec.seed)
        combos = [{a.key: a.value_at(u[i, j]) for j, a in enumerate(spec.axes)} for i in range(spec.n)]
    points = []
    for i, inputs in enumerate(combos):
        data = _apply(spec.base, spec, inputs)
        try:
            design = design_from_mapping(data, source=f"point {i}")
            error, key = None, _point_key(_design_payload(design))
        except DesignError as exc:
            design, error = None, str(exc)
            key = _point_key({"invalid": data})
        points.append(StudyPoint(i, inputs, design, error, key))
    return points
