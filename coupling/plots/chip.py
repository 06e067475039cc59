"""The chip figure ``chip_timing.png``: a ParchMint chip drawn from its own geometry, each valve
coloured by its closing time.

Flow-layer and control-layer channels are drawn along their routed paths (line width the
channel width where that is at least :data:`MIN_LINE_PT` wide at the figure's scale, else
:data:`MIN_LINE_PT`), components as the outlines of their spans, control ports labelled, each
valve as a marker at the centre of its component coloured by t_close [ms] on a colourbar;
valves that never close get their own marker, late valves a ring, valves without a value a
hollow marker. The layout's coordinates are drawn as they are written (y grows downward, as in
the CAD tools that write ParchMint). Everything of one kind is one matplotlib collection, so a
chip of hundreds of valves draws in about the time of one; text per valve or port is left out
above :data:`MAX_VALVE_LABELS` / :data:`MAX_PORT_LABELS`.

Inputs are SI (a :class:`coupling.files.parchmint.Chip`, times in seconds); mm and ms appear
only here, in labels.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Collection, Mapping

import numpy as np

from coupling.plots._figure import pyplot, save
from coupling.plots._labels import write_labels

if TYPE_CHECKING:
    from coupling.files.parchmint import Chip

__all__ = ["CHIP_TIMING_PNG", "ChipDrawing", "draw_chip", "plot_chip_timing"]

CHIP_TIMING_PNG = "chip_timing.png"

FLOW_COLOUR = "#5b9bd5"
CONTROL_COLOUR = "#ed9a3b"
OUTLINE_COLOUR = "#6e6e6e"
NEVER_COLOUR = "#d62728"
LATE_COLOUR = "#d62728"
UNTIMED_COLOUR = "#8c8c8c"
PORT_LABEL_COLOUR = "#8a4b00"
#: the colormap of t_close: its top colour is the slowest valve that closes
CMAP = "viridis"
NEVER_MARKER = "X"
VALVE_MARKER = "o"
PORT_MARKER = "s"

#: thinnest channel line [pt]: a channel narrower than this at the figure's scale is drawn this wide
MIN_LINE_PT = 1.0
#: thickest channel line [pt] (a channel wider than this at the figure's scale is a chip of a few mm)
MAX_LINE_PT = 12.0
#: valve marker diameter [pt]: 0.8 of the nearest two valves' distance, within these bounds
MIN_MARKER_PT = 3.5
MAX_MARKER_PT = 8.0
#: the largest axes box [in] (width, height); the chip's aspect decides which side reaches it
MAX_AXES_IN = (10.0, 7.0)
#: the smallest axes height [in]: a long narrow chip gets room above and below it instead
MIN_AXES_HEIGHT_IN = 2.0
#: at most this many valves are named beside their marker, at most this many control ports labelled
MAX_VALVE_LABELS = 40
MAX_PORT_LABELS = 40
#: free border around the chip's extent, as a fraction of its larger side
MARGIN = 0.03
#: the figure's margins [in] around the chip's axes, and the gap to the colourbar and its width
LEFT_IN, BOTTOM_IN, TOP_IN, RIGHT_IN = 0.9, 0.65, 0.9, 0.95
BAR_GAP_IN, BAR_WIDTH_IN = 0.15, 0.15


@dataclass(frozen=True)
class ChipDrawing:
    """What :func:`draw_chip` drew: the figure, its axes and the collections (``None`` where
    there was nothing of the kind), with the valve ids in the order of each collection's
    offsets.

    Attributes
    ----------
    fig, ax
        The figure and the chip's axes.
    flow, control
        ``LineCollection`` of the flow- and control-layer channels.
    outlines
        ``PatchCollection`` of the component outlines.
    timed, never, untimed
        ``PathCollection`` of the valves with a closing time (coloured by it), of those that
        never close, and of those without a value; ``timed_ids``, ``never_ids``,
        ``untimed_ids`` their valves in offset order.
    late
        ``PathCollection`` of the rings around late valves; ``late_ids`` their valves.
    ports
        ``PathCollection`` of the control ports (the chip's control inlets).
    norm
        The colour scale of t_close [ms] (``None`` if no valve closes).
    colorbar
        The colourbar of t_close (``None`` if no valve closes).
    """

    fig: Any
    ax: Any
    flow: Any
    control: Any
    outlines: Any
    timed: Any
    never: Any
    untimed: Any
    late: Any
    ports: Any
    norm: Any
    colorbar: Any
    timed_ids: tuple[str, ...]
    never_ids: tuple[str, ...]
    untimed_ids: tuple[str, ...]
    late_ids: tuple[str, ...]


def _box(component) -> tuple[float, float, float, float] | None:
    """``(x, y, width, height)`` [m] of a component's span, ``None`` without position or span."""
    if component.position_m is None or component.x_span_m is None or component.y_span_m is None:
        return None
    x, y = component.position_m
    return x, y, component.x_span_m, component.y_span_m


def _valve_points(chip: Chip, extra_m: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float] | None]:
    """Where each valve is drawn [m]: the centre of its component's span, else the middle point
    of the flow connection it closes; ``extra_m`` as given. ``None`` if neither is known."""
    out: dict[str, tuple[float, float] | None] = {}
    for valve in chip.valves:
        box = _box(chip.component(valve.component))
        if box is not None:
            x, y, w, h = box
            out[valve.component] = (x + w / 2, y + h / 2)
            continue
        lines = chip.connection(valve.connection).polylines_m
        out[valve.component] = lines[0][len(lines[0]) // 2] if lines else None
    for vid, xy in extra_m.items():
        out[vid] = (float(xy[0]), float(xy[1]))
    return out


def _check_values(t_close_s: Mapping[str, float | None], drawn: Collection[str], late: Collection[str]) -> None:
    """Refuse keys of ``t_close_s`` or ids in ``late`` that are not among the ``drawn`` valves,
    and a t_close [s] that is not a real number ≥ 0 (``inf``) or ``None``."""
    unknown = sorted((set(t_close_s) | set(late)) - set(drawn))
    if unknown:
        raise ValueError(f"not valves of the chip: {', '.join(unknown[:10])}{' …' if len(unknown) > 10 else ''}")
    for vid, t in t_close_s.items():
        if t is not None and not (isinstance(t, numbers.Real) and not isinstance(t, bool) and t >= 0):
            raise ValueError(f"t_close of valve {vid!r} must be a number ≥ 0 s, inf or None (never closes); got {t!r}")


def _extent(chip: Chip, points) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` [m] around every component span, channel point and valve."""
    xs: list[float] = []
    ys: list[float] = []
    for c in chip.components:
        box = _box(c)
        if box is not None:
            xs += [box[0], box[0] + box[2]]
            ys += [box[1], box[1] + box[3]]
    for conn in chip.connections:
        for line in conn.polylines_m:
            xs += [p[0] for p in line]
            ys += [p[1] for p in line]
    xs += [p[0] for p in points]
    ys += [p[1] for p in points]
    if not xs:
        return 0.0, 1e-3, 0.0, 1e-3
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    pad = MARGIN * max(x1 - x0, y1 - y0, 1e-3)
    return x0 - pad, x1 + pad, y0 - pad, y1 + pad


def _axes_in(width_m: float, height_m: float) -> tuple[float, float]:
    """The axes box [in] of a chip ``width_m`` × ``height_m`` at equal aspect within
    :data:`MAX_AXES_IN`."""
    scale = min(MAX_AXES_IN[0] / width_m, MAX_AXES_IN[1] / height_m)
    return width_m * scale, height_m * scale


def _nearest_spacing(points: np.ndarray, chunk: int = 512) -> float:
    """The smallest distance between two of ``points`` (n × 2), ``inf`` for fewer than two;
    in chunks, so that memory stays ``chunk`` × n."""
    best = math.inf
    for start in range(0, len(points), chunk):
        block = points[start : start + chunk]
        d = np.hypot(block[:, None, 0] - points[None, :, 0], block[:, None, 1] - points[None, :, 1])
        d[np.arange(len(block)), np.arange(start, start + len(block))] = np.inf
        best = min(best, float(d.min())) if d.size else best
    return best


@dataclass(frozen=True)
class _Frame:
    """Where the chip is drawn: the window of the layout ``x0 … x1`` × ``y0 … y1`` [m] shown in
    an axes box ``w_in`` × ``h_in`` [in], inside a figure with the margins ``*_IN`` around it
    and the colourbar to its right."""

    x0: float
    x1: float
    y0: float
    y1: float
    w_in: float
    h_in: float

    @property
    def pt_per_m(self) -> float:
        """The figure's scale: points of the figure per metre of the chip."""
        return self.w_in * 72.0 / (self.x1 - self.x0)

    @property
    def fig_in(self) -> tuple[float, float]:
        """The figure's size [in] (width, height)."""
        return LEFT_IN + self.w_in + BAR_GAP_IN + BAR_WIDTH_IN + RIGHT_IN, BOTTOM_IN + self.h_in + TOP_IN

    def axes_rect(self) -> list[float]:
        """The chip's axes in figure coordinates ``[left, bottom, width, height]``."""
        fig_w, fig_h = self.fig_in
        return [LEFT_IN / fig_w, BOTTOM_IN / fig_h, self.w_in / fig_w, self.h_in / fig_h]

    def colorbar_rect(self) -> list[float]:
        """The colourbar's axes in figure coordinates, beside the chip's axes and as high."""
        fig_w, fig_h = self.fig_in
        return [(LEFT_IN + self.w_in + BAR_GAP_IN) / fig_w, BOTTOM_IN / fig_h, BAR_WIDTH_IN / fig_w, self.h_in / fig_h]


def _frame(chip: Chip, located: Mapping[str, tuple[float, float]]) -> _Frame:
    """The window and axes box that show ``chip`` and its ``located`` valves (id → (x, y) [m])
    at equal aspect: a chip whose axes would be lower than :data:`MIN_AXES_HEIGHT_IN` gets room
    above and below it instead."""
    x0, x1, y0, y1 = _extent(chip, list(located.values()))
    w_in, h_in = _axes_in(x1 - x0, y1 - y0)
    if h_in < MIN_AXES_HEIGHT_IN:
        grow = (MIN_AXES_HEIGHT_IN / h_in - 1) * (y1 - y0) / 2
        y0, y1, h_in = y0 - grow, y1 + grow, MIN_AXES_HEIGHT_IN
    return _Frame(x0, x1, y0, y1, w_in, h_in)


def _axes(frame: _Frame, title: str):
    """A new figure and the chip's axes in it, placed by ``frame``: x and y in mm at equal
    aspect, y downward as in the layout, titled ``title``; returns ``(fig, ax)``."""
    fig = pyplot().figure(figsize=frame.fig_in)
    ax = fig.add_axes(frame.axes_rect())
    ax.set_xlim(frame.x0 * 1e3, frame.x1 * 1e3)
    ax.set_ylim(frame.y1 * 1e3, frame.y0 * 1e3)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title)
    return fig, ax


def _default_title(chip: Chip, has_valves: bool) -> str:
    """The title of a chip's figure: its name (else its file's stem) and what is drawn."""
    name = chip.name or Path(chip.source).stem
    return f"{name}: valve closing time" if has_valves else f"{name}: no membrane valves"


def _draw_outlines(ax, chip: Chip):
    """Draw the outline of every component's span as one ``PatchCollection`` on ``ax``;
    returns it, ``None`` if no component has a span."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    boxes = [b for c in chip.components if (b := _box(c)) is not None]
    if not boxes:
        return None
    outlines = PatchCollection(
        [Rectangle((x * 1e3, y * 1e3), w * 1e3, h * 1e3) for x, y, w, h in boxes],
        facecolors="none",
        edgecolors=OUTLINE_COLOUR,
        linewidths=0.6,
        zorder=3,
    )
    ax.add_collection(outlines)
    return outlines


def _channels(chip: Chip, kind: str, pt_per_m: float, colour: str, zorder: float):
    """The routes of ``chip``'s connections of layer ``kind`` (``"FLOW"`` or ``"CONTROL"``) as
    one ``LineCollection`` in ``colour`` at ``zorder``, each line as wide as its channel at the
    scale ``pt_per_m`` [pt/m] within :data:`MIN_LINE_PT` … :data:`MAX_LINE_PT`
    (:data:`MIN_LINE_PT` without a width); ``None`` if the layer has no route."""
    from matplotlib.collections import LineCollection

    lines, widths = [], []
    for conn in chip.connections:
        if conn.kind != kind:
            continue
        lw = MIN_LINE_PT if conn.width_m is None else min(max(conn.width_m * pt_per_m, MIN_LINE_PT), MAX_LINE_PT)
        for line in conn.polylines_m:
            lines.append(np.asarray(line) * 1e3)
            widths.append(lw)
    if not lines:
        return None
    return LineCollection(lines, linewidths=widths, colors=colour, capstyle="butt", joinstyle="miter", zorder=zorder)


def _draw_channels(ax, chip: Chip, pt_per_m: float):
    """Draw the flow layer's channels, then the control layer's above them, on ``ax`` at the
    scale ``pt_per_m`` [pt/m] (:func:`_channels`); returns ``(flow, control)``, each ``None``
    for a layer without routes."""
    flow = _channels(chip, "FLOW", pt_per_m, FLOW_COLOUR, 1)
    control = _channels(chip, "CONTROL", pt_per_m, CONTROL_COLOUR, 2)
    for lines in (flow, control):
        if lines is not None:
            ax.add_collection(lines)
    return flow, control


def _marker_diameter(located: Mapping[str, tuple[float, float]], pt_per_m: float) -> float:
    """The valve marker's diameter [pt]: 0.8 of the distance of the nearest two ``located``
    valves (id → (x, y) [m]) at the scale ``pt_per_m`` [pt/m], within :data:`MIN_MARKER_PT` …
    :data:`MAX_MARKER_PT`."""
    spacing_pt = _nearest_spacing(np.asarray(list(located.values()), dtype=float).reshape(-1, 2)) * pt_per_m
    return float(np.clip(0.8 * spacing_pt, MIN_MARKER_PT, MAX_MARKER_PT))


def _group_valves(located: Mapping[str, tuple[float, float]], t_close_s: Mapping[str, float | None], late):
    """The ``located`` valves' ids in four groups, each in the order of ``located``: those with
    a finite t_close in ``t_close_s``, those that never close (``None`` or ``inf``), those without
    a value, and those among ``late``; returns ``(timed, never, untimed, late)``."""
    timed = tuple(v for v in located if v in t_close_s and t_close_s[v] is not None and math.isfinite(t_close_s[v]))
    never = tuple(v for v in located if v in t_close_s and v not in timed)
    untimed = tuple(v for v in located if v not in t_close_s)
    late_ids = tuple(v for v in located if v in set(late))
    return timed, never, untimed, late_ids


def _scatter(ax, located: Mapping[str, tuple[float, float]], ids, **style):
    """Markers on ``ax`` at the valves ``ids`` of ``located`` (id → (x, y) [m]), drawn in mm,
    as one ``PathCollection`` of ``style`` (``Axes.scatter`` keywords); ``None`` without ids."""
    if not ids:
        return None
    p = np.asarray([located[v] for v in ids], dtype=float).reshape(-1, 2) * 1e3
    return ax.scatter(p[:, 0], p[:, 1], **style)


def _draw_timed_valves(fig, ax, frame: _Frame, located, ids, t_close_s, diameter: float):
    """Draw the valves ``ids`` (with a finite t_close [s] in ``t_close_s``) at their ``located``
    points as markers of ``diameter`` [pt] coloured by t_close [ms] on :data:`CMAP`, and the
    colourbar of that scale beside the chip's axes (placed by ``frame``). The scale runs from
    the fastest to the slowest valve; with one closing time, from zero to it. Returns
    ``(markers, norm, colorbar)``, all ``None`` without ids."""
    from matplotlib.colors import Normalize

    if not ids:
        return None, None, None
    ms = np.asarray([t_close_s[v] for v in ids], dtype=float) * 1e3
    lo, hi = float(ms.min()), float(ms.max())
    if hi == lo:
        lo, hi = 0.0, hi if hi > 0 else 1.0
    norm = Normalize(vmin=lo, vmax=hi)
    timed = _scatter(
        ax,
        located,
        ids,
        c=ms,
        cmap=CMAP,
        norm=norm,
        s=diameter**2,
        marker=VALVE_MARKER,
        edgecolors="black",
        linewidths=0.5,
        zorder=5,
    )
    bar = fig.colorbar(timed, cax=fig.add_axes(frame.colorbar_rect()), label="t_close [ms]")
    return timed, norm, bar


def _draw_other_valve_marks(ax, located, never_ids, untimed_ids, late_ids, diameter: float):
    """Draw, at their ``located`` points on ``ax``, the valves that never close (the
    :data:`NEVER_MARKER`, 1.25 × ``diameter`` [pt]), the valves without a value (hollow, of
    ``diameter``) and a ring around each late valve (1.7 × ``diameter``), each kind one
    collection; returns ``(never, untimed, rings)``, ``None`` for a kind without ids."""
    never = _scatter(
        ax,
        located,
        never_ids,
        s=(1.25 * diameter) ** 2,
        marker=NEVER_MARKER,
        c=NEVER_COLOUR,
        edgecolors="black",
        linewidths=0.5,
        zorder=6,
    )
    untimed = _scatter(
        ax,
        located,
        untimed_ids,
        s=diameter**2,
        marker=VALVE_MARKER,
        facecolors="none",
        edgecolors=UNTIMED_COLOUR,
        linewidths=1.0,
        zorder=5,
    )
    rings = _scatter(
        ax,
        located,
        late_ids,
        s=(1.7 * diameter) ** 2,
        marker="o",
        facecolors="none",
        edgecolors=LATE_COLOUR,
        linewidths=1.5,
        zorder=7,
    )
    return never, untimed, rings


def _control_ports(chip: Chip) -> list[tuple[str, tuple[float, float]]]:
    """The chip's control ports that have a span: (name, else id; its span's centre (x, y) [m])."""
    inlets = set(chip.control_ports)
    ports = [(c.name or c.id, _box(c)) for c in chip.components if c.id in inlets]
    return [(name, (x + w / 2, y + h / 2)) for name, box in ports if box is not None for x, y, w, h in [box]]


def _draw_ports(ax, ports: list[tuple[str, tuple[float, float]]], diameter: float):
    """Draw the control ``ports`` (name, (x, y) [m]) on ``ax`` as one collection of
    :data:`PORT_MARKER` of 0.8 × the valve marker's ``diameter`` [pt]; returns it, ``None``
    without ports."""
    if not ports:
        return None
    p = np.asarray([xy for _, xy in ports], dtype=float) * 1e3
    return ax.scatter(
        p[:, 0],
        p[:, 1],
        s=(0.8 * diameter) ** 2,
        marker=PORT_MARKER,
        c=CONTROL_COLOUR,
        edgecolors=PORT_LABEL_COLOUR,
        linewidths=0.6,
        zorder=4,
    )


def _name_valves(ax, located, pt_per_m: float, fontsize: float, diameter: float) -> None:
    """Write each ``located`` valve's id above its marker of ``diameter`` [pt] (:func:`write_labels`
    at the scale ``pt_per_m`` [pt/m], ``fontsize`` [pt]); nothing above :data:`MAX_VALVE_LABELS`."""
    if len(located) <= MAX_VALVE_LABELS:
        write_labels(
            ax,
            list(located.items()),
            pt_per_m,
            fontsize=fontsize,
            colour="black",
            below=False,
            clear_pt=0.85 * diameter + 1,
        )


def _name_ports(ax, ports, pt_per_m: float, fontsize: float) -> None:
    """Write each control port's name below its marker (:func:`write_labels` at the scale
    ``pt_per_m`` [pt/m], ``fontsize`` [pt]); nothing above :data:`MAX_PORT_LABELS`."""
    if len(ports) <= MAX_PORT_LABELS:
        write_labels(ax, ports, pt_per_m, fontsize=fontsize, colour=PORT_LABEL_COLOUR, below=True, clear_pt=5)


def _legend(ax, h_in: float, *, flow, control, ports, timed, never, late, untimed, missing: int) -> None:
    """The legend above the chip's axes (of height ``h_in`` [in]), in one row: an entry for each
    kind that was drawn (the collections ``flow`` … ``untimed``, ``None`` where not drawn) and,
    if ``missing`` > 0, the count of valves without position; no legend if there is no entry."""
    from matplotlib.lines import Line2D

    handles = []
    if flow is not None:
        handles.append(Line2D([], [], color=FLOW_COLOUR, lw=2, label="flow channel"))
    if control is not None:
        handles.append(Line2D([], [], color=CONTROL_COLOUR, lw=2, label="control channel"))
    if ports is not None:
        handles.append(
            Line2D([], [], ls="", marker=PORT_MARKER, mfc=CONTROL_COLOUR, mec=PORT_LABEL_COLOUR, label="control port")
        )
    if timed is not None:
        handles.append(
            Line2D([], [], ls="", marker=VALVE_MARKER, mfc=pyplot().get_cmap(CMAP)(0.5), mec="black", label="valve")
        )
    if never is not None:
        handles.append(
            Line2D([], [], ls="", marker=NEVER_MARKER, ms=8, mfc=NEVER_COLOUR, mec="black", label="never closes")
        )
    if late is not None:
        handles.append(Line2D([], [], ls="", marker="o", ms=10, mfc="none", mec=LATE_COLOUR, mew=1.5, label="late"))
    if untimed is not None:
        handles.append(Line2D([], [], ls="", marker=VALVE_MARKER, mfc="none", mec=UNTIMED_COLOUR, label="not timed"))
    if missing:
        handles.append(Line2D([], [], ls="", label=f"{missing} valve(s) without position, not drawn"))
    if handles:
        ax.legend(
            handles=handles,
            loc="lower left",
            bbox_to_anchor=(0.0, 1.0 + 0.32 / h_in),
            ncol=len(handles),
            fontsize=7,
            frameon=False,
            borderaxespad=0.0,
        )


def draw_chip(
    chip: Chip,
    t_close_s: Mapping[str, float | None],
    *,
    late: Collection[str] = (),
    extra_valves_m: Mapping[str, tuple[float, float]] | None = None,
    title: str | None = None,
) -> ChipDrawing:
    """Draw ``chip`` with its valves coloured by closing time (see the module docstring).

    Parameters
    ----------
    chip
        The chip (:func:`coupling.files.parchmint.read_chip`).
    t_close_s
        Valve component id → t_close [s], or ``None`` (or ``inf``) for a valve that never
        closes. A valve of the chip that is not a key is drawn as not timed.
    late
        Ids of valves that close late (ringed).
    extra_valves_m
        Valves that are not among ``chip.valves`` (a composite's membrane valves): id → ``(x, y)``
        [m] in the chip's coordinates.
    title
        Axes title; default the chip's name.

    Raises
    ------
    ValueError
        A key of ``t_close_s`` or ``late`` that is no valve drawn, or a t_close that is negative
        or not a number.
    """
    points = _valve_points(chip, extra_valves_m or {})
    _check_values(t_close_s, points, late)
    located = {vid: xy for vid, xy in points.items() if xy is not None}
    frame = _frame(chip, located)
    fig, ax = _axes(frame, _default_title(chip, bool(points)) if title is None else title)

    outlines = _draw_outlines(ax, chip)
    flow, control = _draw_channels(ax, chip, frame.pt_per_m)
    diameter = _marker_diameter(located, frame.pt_per_m)
    timed_ids, never_ids, untimed_ids, late_ids = _group_valves(located, t_close_s, late)
    timed, norm, bar = _draw_timed_valves(fig, ax, frame, located, timed_ids, t_close_s, diameter)
    never, untimed, rings = _draw_other_valve_marks(ax, located, never_ids, untimed_ids, late_ids, diameter)

    fontsize = 6 if len(located) > 12 else 7  # the names' size [pt]: smaller on a chip of many valves
    _name_valves(ax, located, frame.pt_per_m, fontsize, diameter)
    ports = _control_ports(chip)
    port_marks = _draw_ports(ax, ports, diameter)
    _name_ports(ax, ports, frame.pt_per_m, fontsize)
    _legend(
        ax,
        frame.h_in,
        flow=flow,
        control=control,
        ports=port_marks,
        timed=timed,
        never=never,
        late=rings,
        untimed=untimed,
        missing=len(points) - len(located),
    )
    return ChipDrawing(
        fig=fig,
        ax=ax,
        flow=flow,
        control=control,
        outlines=outlines,
        timed=timed,
        never=never,
        untimed=untimed,
        late=rings,
        ports=port_marks,
        norm=norm,
        colorbar=bar,
        timed_ids=timed_ids,
        never_ids=never_ids,
        untimed_ids=untimed_ids,
        late_ids=late_ids,
    )


def plot_chip_timing(
    chip: Chip,
    t_close_s: Mapping[str, float | None],
    path,
    *,
    late: Collection[str] = (),
    extra_valves_m: Mapping[str, tuple[float, float]] | None = None,
    title: str | None = None,
) -> Path:
    """Draw ``chip`` by :func:`draw_chip` (same parameters) and write it to ``path`` (PNG,
    atomically); returns ``path``."""
    drawing = draw_chip(chip, t_close_s, late=late, extra_valves_m=extra_valves_m, title=title)
    return save(drawing.fig, path)
