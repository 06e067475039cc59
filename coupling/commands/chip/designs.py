"""The valve designs of a chip: each valve's membrane footprint from its component params and the
design (membrane, gas chamber, liquid channel, FEM level) built from it and the configuration."""

from __future__ import annotations

import math
from dataclasses import replace

from coupling.design import Design, preset
from coupling.files.parchmint import Component, CompositeValve, normalised_entity

from .config import CIRCLE_SIDE_PER_RADIUS, ChipConfig, membrane_thickness_m

_CIRCULAR = frozenset({"VALVE3D", "CIRCLEVALVE"})

#: How a valve's note says which square a circular membrane is modelled as (``[membrane] circle_as``).
CIRCLE_AS_WORDS = {
    "equal_deflection": "the square of the same centre deflection",
    "equal_area": "the square of the same area",
}


class ChipNetworkError(ValueError):
    """A chip cannot be turned into a control network; the one-line message names the file and the item."""


def _param(comp: Component, *names: str) -> float | None:
    """The first of ``names`` in the component's params that is a positive number [µm] → [m]."""
    for n in names:
        v = comp.params.get(n)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
            return float(v) * 1e-6
    return None


def footprint(comp: Component, config: ChipConfig) -> tuple[float, float, str]:
    """(longer side, shorter side [m], how it was found) of a valve component's membrane."""
    entity = normalised_entity(comp.entity)
    if entity in _CIRCULAR:
        radius = _param(comp, "valveRadius", "radius")
        if radius is not None:
            side = CIRCLE_SIDE_PER_RADIUS[config["membrane"]["circle_as"]] * radius
            return side, side, f"circle r = {radius * 1e6:g} µm as {CIRCLE_AS_WORDS[config['membrane']['circle_as']]}"
    else:
        w, l_ = _param(comp, "width"), _param(comp, "length")
        if w is not None and l_ is not None:
            return max(w, l_), min(w, l_), "params width × length"
    if comp.x_span_m and comp.y_span_m and comp.x_span_m > 0 and comp.y_span_m > 0:
        a, b = comp.x_span_m, comp.y_span_m
        return max(a, b), min(a, b), "no footprint params: the component's x-span × y-span"
    need = "valveRadius" if entity in _CIRCULAR else "width and length"
    raise ChipNetworkError(f"valve `{comp.id}` ({comp.entity}) has no footprint: its params give no {need} (µm)")


def composite_footprint(valve: CompositeValve, config: ChipConfig) -> tuple[float, float, str]:
    """(longer side, shorter side [m], how it was found) of a composite part's membrane valve."""
    if valve.radius_m is not None:
        side = CIRCLE_SIDE_PER_RADIUS[config["membrane"]["circle_as"]] * valve.radius_m
        return (
            side,
            side,
            f"circle r = {valve.radius_m * 1e6:g} µm as {CIRCLE_AS_WORDS[config['membrane']['circle_as']]}",
        )
    w, l_ = valve.width_m, valve.length_m
    return max(w, l_), min(w, l_), "params width × length"


def valve_design(name: str, long_m: float, short_m: float, liquid_w_m: float, config: ChipConfig) -> Design:
    base = preset("physical")
    mem, liq, act = config["membrane"], config["liquid"], config["actuator"]
    return replace(
        base,
        name=name,
        membrane=replace(
            base.membrane, length_m=long_m, width_m=short_m, thickness_m=membrane_thickness_m(config, short_m)
        ),
        material=replace(base.material, young_pa=mem["young_mpa"]),
        chamber=replace(base.chamber, length_m=long_m, width_m=short_m, height_m=config["control"]["height_um"]),
        liquid=replace(
            base.liquid,
            kind=liq["kind"],
            width_m=liquid_w_m,
            depth_m=liq["depth_um"],
            direction="y",
            profile=liq["profile"],
            pressure_pa=liq["pressure_kpa"],
        ),
        fem=replace(base.fem, level=act["level"]),
    )
