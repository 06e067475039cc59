"""Figures of the valve stage, in the spirit of Liu, Li & Bao 2015, Fig 6.

- Rv against opening at several ΔP (log y): the valve map's columns;
- Rv against ΔP at several openings (log–log): its rows;
- the total Rw = Ri + Rv against opening at one ΔP (80 kPa by default) with the paper's
  Rw(1.0) = 2.87e13 Pa·s/m³ (Fig 6c) and Rw(0.8) = 3.158e13 (from RwC0 = 0.6) marked, and Ri.

Table nodes are drawn as markers, the :class:`~cfd_surrogate.valve_map.ValveMap` interpolant
between them as lines. Display units (kPa, Pa·s/m³) appear only here, in labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from coupling.files.valve import PAPER_RW_DP_PA, PAPER_RW_PA_S_PER_M3
from coupling.plots._figure import pyplot as _pyplot
from coupling.plots._figure import save as _save

RV_VS_OPENING_PNG = "valve_rv_vs_opening.png"
RV_VS_DP_PNG = "valve_rv_vs_dp.png"
RW_VS_OPENING_PNG = "valve_rw_vs_opening.png"
#: the axes box [in] of every valve figure (:func:`coupling.plots._figure.fixed_layout`)
AXES_IN = (4.65, 3.23)


def _pick(values: np.ndarray, wanted, k: int = 5) -> list[int]:
    """Indices of the table values nearest to ``wanted`` (or ≤ k spread ones if None)."""
    if wanted is None:
        if values.size <= k:
            return list(range(values.size))
        return sorted({int(round(i)) for i in np.linspace(0, values.size - 1, k)})
    return sorted({int(np.argmin(np.abs(values - w))) for w in wanted})


def _title(ax, text: str, title: str | None) -> None:
    ax.set_title(text if not title else f"{text}\n{title}", fontsize=9)


@dataclass(frozen=True)
class ValveCurves:
    """What the valve figures draw, evaluated from a :class:`~cfd_surrogate.valve_map.ValveMap`:
    numpy arrays only, so that a figure worker (:mod:`coupling.plots.pool`) unpickles them
    without scipy (the map's interpolant is a ``RegularGridInterpolator``; importing scipy was
    0.45 s CPU of the worker's start).

    Attributes
    ----------
    opening, dp_pa, rv_pa_s_per_m3
        The table: its axes and Rv at the nodes (drawn as markers).
    s_fine, by_dp
        A fine opening grid and, per table column picked, ``(ΔP, Rv(s_fine, ΔP))``.
    dp_fine, by_opening
        A fine ΔP grid and, per table row picked, ``(s, Rv(s, dp_fine))``.
    rw_dp_pa, rv_at_rw_dp, rv_nodes_at_rw_dp
        The ΔP of the Rw figure (clipped into the table) and Rv(s_fine, ·), Rv(opening, ·) there.
    """

    opening: np.ndarray
    dp_pa: np.ndarray
    rv_pa_s_per_m3: np.ndarray
    s_fine: np.ndarray
    by_dp: tuple
    dp_fine: np.ndarray
    by_opening: tuple
    rw_dp_pa: float
    rv_at_rw_dp: np.ndarray
    rv_nodes_at_rw_dp: np.ndarray


def _finish(plt, fig, ax, path, default_title: str, title: str | None) -> Path:
    """Add a grid (major and minor ticks), the legend and the title (:func:`_title`); write ``path`` and
    close the figure."""
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    _title(ax, default_title, title)
    out = _save(fig, path, axes_in=AXES_IN)
    plt.close(fig)
    return out


def valve_curves(
    valve_map, *, dps_pa=(5e3, 20e3, 80e3, 200e3), openings=(0.2, 0.5, 0.8, 1.0), rw_dp_pa: float = PAPER_RW_DP_PA
) -> ValveCurves:
    """The curves of the valve figures: Rv(opening) at the table columns nearest to ``dps_pa``,
    Rv(ΔP) at the rows nearest to ``openings``, and Rv at ``rw_dp_pa`` (the nearest table end
    if it lies outside the table), each on 200 points."""
    s_fine = np.linspace(valve_map.opening[0], valve_map.opening[-1], 200)
    dp_fine = np.geomspace(valve_map.dp_pa[0], valve_map.dp_pa[-1], 200)
    lo, hi = valve_map.dp_pa[0], valve_map.dp_pa[-1]
    dp = float(min(max(rw_dp_pa, lo), hi))
    return ValveCurves(
        opening=np.asarray(valve_map.opening),
        dp_pa=np.asarray(valve_map.dp_pa),
        rv_pa_s_per_m3=np.asarray(valve_map.rv_pa_s_per_m3),
        s_fine=s_fine,
        by_dp=tuple(
            (valve_map.dp_pa[j], valve_map.rv(s_fine, valve_map.dp_pa[j])) for j in _pick(valve_map.dp_pa, dps_pa)
        ),
        dp_fine=dp_fine,
        by_opening=tuple(
            (valve_map.opening[i], valve_map.rv(valve_map.opening[i], dp_fine))
            for i in _pick(valve_map.opening, openings)
        ),
        rw_dp_pa=dp,
        rv_at_rw_dp=valve_map.rv(s_fine, dp),
        rv_nodes_at_rw_dp=valve_map.rv(valve_map.opening, dp),
    )


def plot_rv_vs_opening(valve_map, path, *, dps_pa=(5e3, 20e3, 80e3, 200e3), title: str | None = None) -> Path:
    """Rv against opening at the table columns nearest to ``dps_pa``; writes ``path``."""
    return draw_rv_vs_opening(valve_curves(valve_map, dps_pa=dps_pa), path, title=title)


def draw_rv_vs_opening(curves: ValveCurves, path, *, title: str | None = None) -> Path:
    """:func:`plot_rv_vs_opening` from the evaluated :class:`ValveCurves`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for dp, rv in curves.by_dp:
        j = int(np.flatnonzero(curves.dp_pa == dp)[0])
        (line,) = ax.semilogy(curves.s_fine, rv, lw=1.2)
        ax.semilogy(
            curves.opening,
            curves.rv_pa_s_per_m3[:, j],
            "o",
            ms=3.5,
            color=line.get_color(),
            label=f"ΔP = {dp / 1e3:g} kPa",
        )
    ax.set(xlabel="opening s = x/x_max [-]", ylabel="valve resistance Rv [Pa·s/m³]")
    return _finish(plt, fig, ax, path, "Valve resistance vs opening (cf. paper Fig 6a)", title)


def plot_rv_vs_dp(valve_map, path, *, openings=(0.2, 0.5, 0.8, 1.0), title: str | None = None) -> Path:
    """Rv against ΔP at the table rows nearest to ``openings``; writes ``path``."""
    return draw_rv_vs_dp(valve_curves(valve_map, openings=openings), path, title=title)


def draw_rv_vs_dp(curves: ValveCurves, path, *, title: str | None = None) -> Path:
    """:func:`plot_rv_vs_dp` from the evaluated :class:`ValveCurves`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for s, rv in curves.by_opening:
        i = int(np.flatnonzero(curves.opening == s)[0])
        (line,) = ax.loglog(curves.dp_fine / 1e3, rv, lw=1.2)
        ax.loglog(
            curves.dp_pa / 1e3, curves.rv_pa_s_per_m3[i], "o", ms=3.5, color=line.get_color(), label=f"opening {s:g}"
        )
    ax.set(xlabel="valve pressure drop ΔP [kPa]", ylabel="valve resistance Rv [Pa·s/m³]")
    return _finish(plt, fig, ax, path, "Valve resistance vs pressure drop (cf. paper Fig 6b)", title)


def plot_rw_vs_opening(
    valve_map,
    path,
    *,
    ri_pa_s_per_m3: float,
    dp_pa: float = 80e3,
    paper_rw: Mapping[float, float] | None = None,
    title: str | None = None,
) -> Path:
    """Total Rw = Ri + Rv against opening at ``dp_pa`` with the paper's points; writes ``path``.

    If ``dp_pa`` lies outside the table the nearest column is used (and named in the legend).
    """
    return draw_rw_vs_opening(
        valve_curves(valve_map, rw_dp_pa=dp_pa), path, ri_pa_s_per_m3=ri_pa_s_per_m3, paper_rw=paper_rw, title=title
    )


def draw_rw_vs_opening(
    curves: ValveCurves,
    path,
    *,
    ri_pa_s_per_m3: float,
    paper_rw: Mapping[float, float] | None = None,
    title: str | None = None,
) -> Path:
    """:func:`plot_rw_vs_opening` from the evaluated :class:`ValveCurves`."""
    plt = _pyplot()
    dp = curves.rw_dp_pa
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    ax.semilogy(
        curves.s_fine,
        ri_pa_s_per_m3 + curves.rv_at_rw_dp,
        lw=1.4,
        color="C0",
        label=f"Rw = Ri + Rv, ΔP = {dp / 1e3:g} kPa",
    )
    ax.semilogy(curves.opening, ri_pa_s_per_m3 + curves.rv_nodes_at_rw_dp, "o", ms=3.5, color="C0")
    if ri_pa_s_per_m3 > 0:
        ax.axhline(ri_pa_s_per_m3, color="0.4", ls="--", lw=1.0, label=f"Ri (channel) = {ri_pa_s_per_m3:.3g} Pa·s/m³")
    for s, rw in sorted((paper_rw or {}).items()):
        full = s == 1.0
        ax.semilogy(
            [s],
            [rw],
            marker="*" if full else "D",
            ms=11 if full else 7,
            ls="none",
            color="C3" if full else "C1",
            markeredgecolor="k",
            label=f"paper Rw({s:g}) = {rw:.4g} Pa·s/m³",
        )
    ax.set(xlabel="opening s = x/x_max [-]", ylabel="total resistance Rw [Pa·s/m³]")
    return _finish(plt, fig, ax, path, "Total resistance vs opening (cf. paper Fig 6c)", title)


def valve_figures(
    valve_map,
    out_dir,
    *,
    ri_pa_s_per_m3: float,
    rw_dp_pa: float = PAPER_RW_DP_PA,
    paper_rw: Mapping[float, float] = PAPER_RW_PA_S_PER_M3,
    title: str | None = None,
) -> dict[str, Path]:
    """The valve stage's figures in ``out_dir`` (``valve_rv_vs_opening.png``,
    ``valve_rv_vs_dp.png``, ``valve_rw_vs_opening.png`` at ``rw_dp_pa`` with ``paper_rw``
    marked); returns ``{kind: path}``."""
    return draw_valve_figures(
        valve_curves(valve_map, rw_dp_pa=rw_dp_pa),
        out_dir,
        ri_pa_s_per_m3=ri_pa_s_per_m3,
        paper_rw=paper_rw,
        title=title,
    )


def draw_valve_figures(
    curves: ValveCurves,
    out_dir,
    *,
    ri_pa_s_per_m3: float,
    paper_rw: Mapping[float, float] = PAPER_RW_PA_S_PER_M3,
    title: str | None = None,
) -> dict[str, Path]:
    """:func:`valve_figures` from the evaluated :class:`ValveCurves` (what a figure worker gets)."""
    out = Path(out_dir)
    return {
        "rv_vs_opening_png": draw_rv_vs_opening(curves, out / RV_VS_OPENING_PNG, title=title),
        "rv_vs_dp_png": draw_rv_vs_dp(curves, out / RV_VS_DP_PNG, title=title),
        "rw_vs_opening_png": draw_rw_vs_opening(
            curves, out / RW_VS_OPENING_PNG, ri_pa_s_per_m3=ri_pa_s_per_m3, paper_rw=paper_rw, title=title
        ),
    }
