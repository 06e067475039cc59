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


def _labels_fit(points_pt: np.ndarray, texts, fontsize: float, rotation: float) -> bool:
    """Whether labels of ``texts`` at ``points_pt`` [pt] (written from the point, horizontally
    or at ``rotation`` 90°) stay clear of each other; widths estimated at 0.6 em a character."""
    extent = [(0.6 * fontsize * len(t) + 2, fontsize + 2) for t in texts]
    if rotation:
        extent = [(h, w) for w, h in extent]
    boxes = [(x, y, x + w, y + h) for (x, y), (w, h) in zip(points_pt, extent)]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                return False
    return True


def _label(ax, items, pt_per_m: float, *, fontsize: float, colour: str, below: bool, clear_pt: float) -> None:
    """Write ``items`` (text, (x, y) [m]) beside their points: horizontally if they stay clear of
    each other, else at 90°, else not at all (too dense to read); ``clear_pt`` [pt] above or below
    the point, clear of its marker."""
    if not items:
        return
    pts = np.asarray([xy for _, xy in items], dtype=float) * pt_per_m
    if not below:  # the boxes grow from their points along +y: upward on the figure is −y of the layout
        pts[:, 1] *= -1.0
    texts = [t for t, _ in items]
    for rotation in (0, 90):
        if _labels_fit(pts, texts, fontsize, rotation):
            break
    else:
        return
    dy = -clear_pt if below else clear_pt
    for text, (x, y) in items:
        ax.annotate(
            text,
            (x * 1e3, y * 1e3),
            xytext=(0 if rotation else 4, dy),
            textcoords="offset points",
            ha="center" if rotation else "left",
            va="top" if below else "bottom",
            rotation=rotation,
            fontsize=fontsize,
            color=colour,
            zorder=8,
        )


def _channels(chip: Chip, kind: str, pt_per_m: float, colour: str, zorder: float):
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
    from matplotlib.collections import PatchCollection
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    plt = pyplot()
    points = _valve_points(chip, extra_valves_m or {})
    _check_values(t_close_s, points, late)
    located = {vid: xy for vid, xy in points.items() if xy is not None}
    x0, x1, y0, y1 = _extent(chip, list(located.values()))
    w_in, h_in = _axes_in(x1 - x0, y1 - y0)
    if h_in < MIN_AXES_HEIGHT_IN:  # a long narrow chip: room above and below it
        grow = (MIN_AXES_HEIGHT_IN / h_in - 1) * (y1 - y0) / 2
        y0, y1, h_in = y0 - grow, y1 + grow, MIN_AXES_HEIGHT_IN
    pt_per_m = w_in * 72.0 / (x1 - x0)

    left, bottom, top, bar_gap, bar_w, right = 0.9, 0.65, 0.9, 0.15, 0.15, 0.95
    fig_w, fig_h = left + w_in + bar_gap + bar_w + right, bottom + h_in + top
    fig = plt.figure(figsize=(fig_w, fig_h))
    ax = fig.add_axes([left / fig_w, bottom / fig_h, w_in / fig_w, h_in / fig_h])
    ax.set_xlim(x0 * 1e3, x1 * 1e3)
    ax.set_ylim(y1 * 1e3, y0 * 1e3)  # y grows downward, as in the layout
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    if title is None:
        name = chip.name or Path(chip.source).stem
        title = f"{name}: valve closing time" if points else f"{name}: no membrane valves"
    ax.set_title(title)

    boxes = [b for c in chip.components if (b := _box(c)) is not None]
    outlines = None
    if boxes:
        outlines = PatchCollection(
            [Rectangle((x * 1e3, y * 1e3), w * 1e3, h * 1e3) for x, y, w, h in boxes],
            facecolors="none",
            edgecolors=OUTLINE_COLOUR,
            linewidths=0.6,
            zorder=3,
        )
        ax.add_collection(outlines)
    flow = _channels(chip, "FLOW", pt_per_m, FLOW_COLOUR, 1)
    control = _channels(chip, "CONTROL", pt_per_m, CONTROL_COLOUR, 2)
    for lines in (flow, control):
        if lines is not None:
            ax.add_collection(lines)

    n = len(located)
    spacing_pt = _nearest_spacing(np.asarray(list(located.values()), dtype=float).reshape(-1, 2)) * pt_per_m
    diameter = float(np.clip(0.8 * spacing_pt, MIN_MARKER_PT, MAX_MARKER_PT))
    size = diameter**2  # marker area [pt²]
    timed_ids = tuple(v for v in located if v in t_close_s and t_close_s[v] is not None and math.isfinite(t_close_s[v]))
    never_ids = tuple(v for v in located if v in t_close_s and v not in timed_ids)
    untimed_ids = tuple(v for v in located if v not in t_close_s)
    late_ids = tuple(v for v in located if v in set(late))

    def xy(ids) -> np.ndarray:
        return np.asarray([located[v] for v in ids], dtype=float).reshape(-1, 2) * 1e3

    timed = never = untimed = ring = norm = bar = None
    if timed_ids:
        ms = np.asarray([t_close_s[v] for v in timed_ids], dtype=float) * 1e3
        lo, hi = float(ms.min()), float(ms.max())
        if hi == lo:  # one closing time: its scale starts at zero
            lo, hi = 0.0, hi if hi > 0 else 1.0
        norm = Normalize(vmin=lo, vmax=hi)
        p = xy(timed_ids)
        timed = ax.scatter(
            p[:, 0],
            p[:, 1],
            c=ms,
            cmap=CMAP,
            norm=norm,
            s=size,
            marker=VALVE_MARKER,
            edgecolors="black",
            linewidths=0.5,
            zorder=5,
        )
        cax = fig.add_axes([(left + w_in + bar_gap) / fig_w, bottom / fig_h, bar_w / fig_w, h_in / fig_h])
        bar = fig.colorbar(timed, cax=cax, label="t_close [ms]")
    if never_ids:
        p = xy(never_ids)
        never = ax.scatter(
            p[:, 0],
            p[:, 1],
            s=(1.25 * diameter) ** 2,
            marker=NEVER_MARKER,
            c=NEVER_COLOUR,
            edgecolors="black",
            linewidths=0.5,
            zorder=6,
        )
    if untimed_ids:
        p = xy(untimed_ids)
        untimed = ax.scatter(
            p[:, 0],
            p[:, 1],
            s=size,
            marker=VALVE_MARKER,
            facecolors="none",
            edgecolors=UNTIMED_COLOUR,
            linewidths=1.0,
            zorder=5,
        )
    if late_ids:
        p = xy(late_ids)
        ring = ax.scatter(
            p[:, 0],
            p[:, 1],
            s=(1.7 * diameter) ** 2,
            marker="o",
            facecolors="none",
            edgecolors=LATE_COLOUR,
            linewidths=1.5,
            zorder=7,
        )

    fontsize = 6 if n > 12 else 7
    if n <= MAX_VALVE_LABELS:
        _label(
            ax,
            list(located.items()),
            pt_per_m,
            fontsize=fontsize,
            colour="black",
            below=False,
            clear_pt=0.85 * diameter + 1,
        )
    inlets = set(chip.control_ports)
    ports = [(c.name or c.id, _box(c)) for c in chip.components if c.id in inlets]
    ports = [(name, (x + w / 2, y + h / 2)) for name, box in ports if box is not None for x, y, w, h in [box]]
    port_marks = None
    if ports:
        p = np.asarray([xy for _, xy in ports], dtype=float) * 1e3
        port_marks = ax.scatter(
            p[:, 0],
            p[:, 1],
            s=(0.8 * diameter) ** 2,
            marker=PORT_MARKER,
            c=CONTROL_COLOUR,
            edgecolors=PORT_LABEL_COLOUR,
            linewidths=0.6,
            zorder=4,
        )
    if len(ports) <= MAX_PORT_LABELS:
        _label(ax, ports, pt_per_m, fontsize=fontsize, colour=PORT_LABEL_COLOUR, below=True, clear_pt=5)

    handles = []
    if flow is not None:
        handles.append(Line2D([], [], color=FLOW_COLOUR, lw=2, label="flow channel"))
    if control is not None:
        handles.append(Line2D([], [], color=CONTROL_COLOUR, lw=2, label="control channel"))
    if port_marks is not None:
        handles.append(
            Line2D([], [], ls="", marker=PORT_MARKER, mfc=CONTROL_COLOUR, mec=PORT_LABEL_COLOUR, label="control port")
        )
    if timed is not None:
        handles.append(
            Line2D([], [], ls="", marker=VALVE_MARKER, mfc=plt.get_cmap(CMAP)(0.5), mec="black", label="valve")
        )
    if never is not None:
        handles.append(
            Line2D([], [], ls="", marker=NEVER_MARKER, ms=8, mfc=NEVER_COLOUR, mec="black", label="never closes")
        )
    if ring is not None:
        handles.append(Line2D([], [], ls="", marker="o", ms=10, mfc="none", mec=LATE_COLOUR, mew=1.5, label="late"))
    if untimed is not None:
        handles.append(Line2D([], [], ls="", marker=VALVE_MARKER, mfc="none", mec=UNTIMED_COLOUR, label="not timed"))
    missing = len(points) - n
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
    return ChipDrawing(
        fig=fig,
        ax=ax,
        flow=flow,
        control=control,
        outlines=outlines,
        timed=timed,
        never=never,
        untimed=untimed,
        late=ring,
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
