"""The valve closes: liquid-channel resistance of the deformed membrane, closing pressures by
definition, and the times to close and to reopen.

At every converged load the deformed top face is sampled along lateral lines at stations along
the channel axis (:meth:`fem.contact.ContactSystem.top_profiles`); each station's open section is
solved for Stokes flow (:func:`cfd_surrogate.liquid_section.section_flow`) and the resistance of
the valved length L is R_liquid = 2 ∫₀^{L/2} R'(s) ds. R_open is the same integral for the
undeformed section, so R/R_open = 1 at zero load.

Closing pressures (``closing.csv``), ΔP = P2 − P_l:

- ``touch``: first contact anywhere (:func:`fem.contact_location.touch_pressure`); over a rounded channel
  a mesh artefact at the side-wall corner;
- ``crown`` (a rounded channel): the top face reaches the ceiling on the centreline (the
  membrane's crest meets the channel's crown; the pockets at the side walls close after it);
  mesh-sensitive, it says where the membrane conforms, not when the valve closes;
- ``seal``: the narrowest station's open area is at most ``[liquid] seal_area_fraction`` of the
  undeformed section (:meth:`ChannelSpec.seal_area_m2`); a rectangular channel does not seal and
  reports its leak area instead;
- ``hydraulic``: R_liquid / R_open reaches ``closed_ratio``.

Seal and hydraulic are located between the load steps by regula falsi (on ln A and on
ln(R/R_open)). The valve is closed while P2 ≥ P2_close = P_l + ΔP_hydraulic: ``t_close`` is the
first time an inflation transient reaches it, ``t_open`` the first time a deflation transient
falls below it (``None``, with the reason, where that does not happen).

The definitions, their accuracy and the examples' values are in docs/valve-closing.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfd_surrogate.liquid_section import ceiling_profile, line_resistance, section_flow, undeformed_area

__all__ = [
    "ChannelSpec",
    "ClosingPressures",
    "DEFINITIONS",
    "liquid_resistance",
    "open_resistance",
    "closing_pressures",
    "crossing_time",
]

#: The closing definitions, in the order of closing.csv (a plane has ``touch`` only).
DEFINITIONS = ("touch", "crown", "seal", "hydraulic")


@dataclass(frozen=True)
class ChannelSpec:
    """The liquid channel over the membrane (SI): width, depth, ``"rectangular"|"rounded"``,
    viscosity, the membrane's top face height tm and the valved length L (the membrane's extent
    along the channel axis)."""

    width_m: float
    depth_m: float
    profile: str
    viscosity_pa_s: float
    top_m: float
    valved_length_m: float
    seal_area_fraction: float = 1e-2
    n_stations: int = 9
    #: Lateral samples over the half width (interval w/160: 0.625 µm on a 100 µm channel). The seal's
    #: last pocket is a few µm wide; on the push-up example (level 0) the located seal at a fraction of
    #: 1e-3 moves by 0.12 % from 21 to 41 samples, 0.094 % from 41 to 81, 0.034 % from 81 to 161 and
    #: 0.003 % from 161 to 321 (at 1e-2: 0.046, 0.020, 0.001, 0.001 %): 81 keeps the change on
    #: doubling below 0.1 % (tests/coupling/system/test_closing.py).
    n_lateral: int = 81

    def stations_m(self) -> np.ndarray:
        """Reference stations 0 … L/2 along the axis (quarter model)."""
        return np.linspace(0.0, 0.5 * self.valved_length_m, self.n_stations)

    def lateral_m(self) -> np.ndarray:
        """Reference lateral samples 0 … w/2 (the symmetry plane to the side wall)."""
        return np.linspace(0.0, 0.5 * self.width_m, self.n_lateral)

    def undeformed_area_m2(self) -> float:
        """Open area of the undeformed cross-section (full width) [m²], in closed form."""
        return undeformed_area(self.width_m, self.depth_m, self.profile)

    def seal_area_m2(self) -> float:
        """The open area at or below which a station counts as sealed [m²]: ``seal_area_fraction``
        × the undeformed section (a criterion of the design, not of the sampling or the mesh)."""
        return self.seal_area_fraction * self.undeformed_area_m2()

    def ceiling_m(self, lateral_m: np.ndarray) -> np.ndarray:
        return ceiling_profile(lateral_m, self.width_m, self.depth_m, self.profile, base_m=self.top_m)


def liquid_resistance(spec: ChannelSpec, lateral_m: np.ndarray, height_m: np.ndarray) -> tuple[float, float]:
    """(R_liquid [Pa·s/m³], open area at the narrowest station [m²]) of the deformed top
    surface sampled as ``lateral_m``, ``height_m`` of shape (stations, lateral)."""
    rp, areas = [], []
    for lat, z in zip(np.asarray(lateral_m), np.asarray(height_m)):
        lat = lat - lat[0]  # the symmetry plane stays at 0 (u_y = 0 there); remove round-off
        lat, z = _inside_the_walls(lat, z, 0.5 * spec.width_m)
        top = spec.ceiling_m(lat)
        sec = section_flow(lat, z, top, symmetric=True, ny=2, nz=6)
        rp.append(sec.resistance_per_length(spec.viscosity_pa_s))
        areas.append(sec.open_area_m2)
    r_half = line_resistance(spec.stations_m(), np.array(rp))
    return 2.0 * r_half, float(min(areas))


def _inside_the_walls(lat: np.ndarray, z: np.ndarray, half_width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The sampled membrane surface of one station bounded by the channel's side wall at
    ``half_width_m``: a point that moved past the wall is put on it, and a sample that is then not
    to the right of the one before is dropped (the wall point below it: the open region's boundary
    at the wall starts at the higher point). A rectangular channel's vertical side wall is no
    contact surface of the FEM (its ceiling is a height function), so the membrane near the bond
    edge can cross it slightly: rect_channel_valve, level 0, at 47.5 kPa the sample 0.625 µm from
    the wall moved 0.648 µm outward, 23 nm into the wall, at 1 µm height."""
    lat = np.minimum(np.asarray(lat, dtype=float), half_width_m)
    z = np.asarray(z, dtype=float)
    keep = np.ones(lat.size, dtype=bool)
    last = lat[0]
    for i in range(1, lat.size):
        if lat[i] <= last:
            keep[i] = False
        else:
            last = lat[i]
    return lat[keep], z[keep]


def open_resistance(spec: ChannelSpec) -> float:
    """R_open: the undeformed section over the valved length, by the same solver [Pa·s/m³]."""
    lat = spec.lateral_m()
    flat = np.full((spec.n_stations, lat.size), spec.top_m)
    return liquid_resistance(spec, np.tile(lat, (spec.n_stations, 1)), flat)[0]


@dataclass(frozen=True)
class ClosingPressures:
    """ΔP = P2 − P_l of each closing definition [Pa] (``None``: not reached), with notes."""

    touch_pa: float | None
    seal_pa: float | None
    hydraulic_pa: float | None
    leak_area_m2: float | None
    notes: dict
    crown_pa: float | None = None

    def value(self, name: str) -> float | None:
        """ΔP of the definition ``name`` (one of :data:`DEFINITIONS`) [Pa]."""
        if name not in DEFINITIONS:
            raise ValueError(f"`name` = {name!r} is not one of {DEFINITIONS}")
        return getattr(self, f"{name}_pa")


def closing_pressures(
    dp_pa: np.ndarray,
    r_liquid: np.ndarray | None,
    open_area_m2: np.ndarray | None,
    r_open: float | None,
    closed_ratio: float,
    touch_pa: float | None,
    liquid_pressure_pa: float,
    profile: str | None,
    *,
    seal=None,
    hydraulic=None,
    seal_area_m2: float = 0.0,
    seal_fraction: float | None = None,
    crown=None,
) -> ClosingPressures:
    """The three closing definitions from the curve's columns (gas pressures ``dp_pa``, P2).

    Reported as ΔP = P2 − P_l. ``r_liquid``/``open_area_m2`` are ``None`` for a plane (no
    channel): then only ``touch`` is defined. ``seal``/``hydraulic``: ``(P2, (low, high))`` of
    the pressure located between the steps (:func:`coupling.stages.closing.locate_closing`);
    ``crown`` the same of the crown contact (``None``: not located, or not reached);
    without them the seal is the first sealed step (an upper bound) and the hydraulic pressure
    log-interpolated between the steps. A station counts as sealed when its open area is ≤
    ``seal_area_m2`` (:meth:`ChannelSpec.seal_area_m2`, the fraction ``seal_fraction`` of the
    undeformed section; the notes quote both).
    """
    located_seal, located_hydraulic = seal, hydraulic
    p = np.asarray(dp_pa, dtype=float)
    notes: dict = {}
    touch = None if touch_pa is None else float(touch_pa) - liquid_pressure_pa
    if touch is None:
        notes["touch"] = f"no contact up to P2 = {p[-1] / 1e3:.4g} kPa"
    elif profile == "rounded":
        notes["touch"] = (
            "first contact at the side-wall corner, where the rounded ceiling meets the bonded face "
            "with no gap: a mesh artefact that falls like h^1/2 with the mesh (the membrane rises "
            "like √ρ from the bond edge); use seal or hydraulic"
        )
    if r_liquid is None:
        notes["crown"] = notes["seal"] = notes["hydraulic"] = "defined for a channel only"
        return ClosingPressures(touch, None, None, None, notes)
    crown_dp = None
    if crown is not None:
        crown_dp = float(crown[0]) - liquid_pressure_pa
        lo, hi = crown[1]
        notes["crown"] = (
            f"the membrane reaches the channel's crown (centreline; the pockets at the side walls close after "
            f"it); located between the load steps by bisection on its gap (last bracket P2 = "
            f"{lo / 1e3:.5g} … {hi / 1e3:.5g} kPa); the gap closes tangentially, so this pressure is "
            f"sensitive to the mesh (see its GCI): where the membrane conforms, not when the valve closes"
        )
    elif profile == "rectangular":
        notes["crown"] = "a rectangular channel's ceiling is flat: its first contact (touch) is with the ceiling itself"
    else:
        notes["crown"] = f"the crown not reached (or not located) up to P2 = {p[-1] / 1e3:.4g} kPa"
    area = np.asarray(open_area_m2, dtype=float)
    seal = leak = None
    closed = np.flatnonzero(area <= seal_area_m2)
    if closed.size and located_seal is not None:
        seal, (lo, hi) = float(located_seal[0]) - liquid_pressure_pa, located_seal[1]
        frac = "" if seal_fraction is None else f" (seal_area_fraction {seal_fraction:g} of the undeformed section)"
        notes["seal"] = (
            f"open area ≤ {seal_area_m2 * 1e12:.3g} µm²{frac}, located between the load steps by "
            f"regula falsi on ln(open area) to 0.02 % of P2 (last bracket P2 = {lo / 1e3:.5g} … "
            f"{hi / 1e3:.5g} kPa)"
        )
    elif closed.size:
        i = int(closed[0])
        seal = float(p[i]) - liquid_pressure_pa
        if i > 0:
            notes["seal"] = (
                f"the first load step with open area ≤ {seal_area_m2 * 1e12:.3g} µm²: an upper bound, within "
                f"{(p[i] - p[i - 1]) / 1e3:.3g} kPa of the seal"
            )
    else:
        leak = float(area[-1])
        notes["seal"] = f"does not seal up to P2 = {p[-1] / 1e3:.4g} kPa: leak area {leak * 1e12:.4g} µm²" + (
            " (the corners of a rectangular channel stay open)" if profile == "rectangular" else ""
        )
    ratio = np.asarray(r_liquid, dtype=float) / float(r_open)
    hyd = None
    above = np.flatnonzero(ratio >= closed_ratio)
    if above.size and located_hydraulic is not None:
        hyd, (lo, hi) = float(located_hydraulic[0]), located_hydraulic[1]
        notes["hydraulic"] = (
            f"located between the load steps (regula falsi on ln R/R_open): within "
            f"P2 = {lo / 1e3:.5g} … {hi / 1e3:.5g} kPa"
        )
        hyd -= liquid_pressure_pa
    elif above.size:
        i = int(above[0])
        if i == 0:
            hyd = float(p[0])
        elif not math.isfinite(ratio[i]):
            hyd = float(p[i])
            notes["hydraulic"] = "reached at a sealed step (R = ∞): the step's pressure, an upper bound"
        else:
            l0, l1 = math.log(ratio[i - 1]), math.log(ratio[i])
            hyd = float(p[i - 1] + (p[i] - p[i - 1]) * (math.log(closed_ratio) - l0) / (l1 - l0))
        hyd -= liquid_pressure_pa
    else:
        notes["hydraulic"] = (
            f"R/R_open reaches {np.nanmax(ratio[np.isfinite(ratio)]):.4g} < {closed_ratio:g} "
            f"up to P2 = {p[-1] / 1e3:.4g} kPa"
        )
    return ClosingPressures(touch, seal, hyd, leak, notes, crown_dp)


def crossing_time(t_s: np.ndarray, p2_pa: np.ndarray, level_pa: float, direction: str) -> float | None:
    """First time P2(t) reaches ``level_pa`` (inflation: from below; deflation: from above),
    linear between samples; ``None`` if it does not."""
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(p2_pa, dtype=float)
    hit = p >= level_pa if direction == "inflate" else p <= level_pa
    idx = np.flatnonzero(hit)
    if not idx.size:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level_pa - p[i - 1]) / (p[i] - p[i - 1]))
