"""What every figure module shares: a headless pyplot, a fixed layout and an atomic PNG save."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pneumact_common.atomic import atomic_open

DPI = 150

_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
#: matplotlib's log-axis tick labels: ``$\mathdefault{10^{-3}}$`` or ``$\mathdefault{2\times10^{1}}$``
_MATHTEXT_POWER = re.compile(r"\$\\mathdefault\{(-?)(?:([0-9.]+)\\times)?([0-9]+)\^\{(-?[0-9]+)\}\}\$")


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def unicode_power_label(label: str) -> str:
    """A log-axis tick label of matplotlib's mathtext form as plain text with Unicode
    superscripts (``10⁻³``, ``2×10¹``); any other label unchanged."""
    m = _MATHTEXT_POWER.fullmatch(label)
    if m is None:
        return label
    sign, coeff, base, exponent = m.groups()
    return f"{'−' if sign else ''}{coeff + '×' if coeff else ''}{base}{exponent.translate(_SUPERSCRIPT)}"


def _plain_log_labels(fig) -> None:
    """Log axes label their ticks in plain text (:func:`unicode_power_label`), the same ticks
    as matplotlib's own formatter chooses: its mathtext labels cost a pyparsing parse each in a
    fresh process, and the figure worker is a fresh process every run (docs/performance.md)."""
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLogFormatter(LogFormatterSciNotation):
        def __call__(self, x, pos=None):
            return unicode_power_label(super().__call__(x, pos))

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for get, put in (
                (axis.get_major_formatter, axis.set_major_formatter),
                (axis.get_minor_formatter, axis.set_minor_formatter),
            ):
                f = get()
                if type(f) is LogFormatterSciNotation:  # matplotlib's default on a log axis, not a user's choice
                    plain = PlainLogFormatter.__new__(PlainLogFormatter)
                    plain.__dict__.update(f.__dict__)  # its settings (base, which minor ticks get labels)
                    put(plain)


def _one_two_five_minor_ticks(fig) -> None:
    """Log axes spanning more than a decade get their minor ticks at 2 and 5 of each decade
    (the 1-2-5 series) where matplotlib's default would put them at 2, 3, …, 9: the same rule
    decides whether a decade gets minor ticks at all (none over many decades), and those of 2
    and 5 are kept. (Over a decade or less matplotlib labels minor ticks, the only labels there
    may be: that axis keeps them all.) Each tick is an object of its own with two marks, a grid
    line and two labels, created anew for every figure, and a log grid at 2 and 5 reads as well
    as one with eight lines per decade."""
    from matplotlib.ticker import LogLocator

    class OneTwoFive(LogLocator):
        def tick_values(self, vmin, vmax):
            ticks = super().tick_values(vmin, vmax)
            lo, hi = sorted((vmin, vmax))
            if not (lo > 0 and np.log10(hi / lo) > 1.0):
                return ticks
            with np.errstate(divide="ignore", invalid="ignore"):
                mantissa = ticks / 10.0 ** np.floor(np.log10(ticks) + 1e-9)
            keep = (np.abs(mantissa - 2.0) < 1e-6) | (np.abs(mantissa - 5.0) < 1e-6)
            return ticks[keep]

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            loc = axis.get_minor_locator()
            if type(loc) is LogLocator and loc._subs == "auto" and loc._base == 10.0:  # matplotlib's default
                axis.set_minor_locator(OneTwoFive(base=10.0, subs="auto", numticks=loc.numticks))


#: room [in] beside an axes box for its tick labels and axis label (left, bottom) and for the
#: overhang of the last tick label (right, top), in :func:`fixed_layout`
TICK_MARGINS_IN = {"left": 0.85, "right": 0.25, "bottom": 0.6, "top": 0.15}
#: zlib level of the PNG files (Pillow's default is 6): the same pixels, slightly larger files,
#: faster to encode
PNG_COMPRESS_LEVEL = 3
#: free border [in] around the outermost text, as ``bbox_inches="tight"``'s ``pad_inches`` (0.1) gave
PAD_IN = 0.1


def fixed_layout(fig, axes_in: tuple[float, float], *, gap_in: float = 0.45, dpi: float = DPI) -> None:
    """Size ``fig`` around its axes, stacked in one column, each ``axes_in`` = (width, height)
    inches, ``gap_in`` apart, and place them there, so that :func:`save` draws the figure once
    instead of twice (``bbox_inches="tight"`` lays out every tick and text in a first pass to
    find the bounding box). Laid out without drawing, at the ``dpi`` the figure is
    saved with (text extents do not scale exactly with the dpi: font hinting):

    - the tick side of each axes gets :data:`TICK_MARGINS_IN`, room for tick labels of up to
      about six characters and the axis label;
    - the texts whose size the data decide are measured (their text layout only; no tick is
      computed): the titles above the axes (the first one sets the top margin, the others
      widen the gap above their axes; a title or x label wider than its axes widens both side
      margins) and
      legends that reach beyond the right edge of their axes (``bbox_to_anchor``), which widen
      the right margin; :data:`PAD_IN` is left around them.
    """
    fig.set_dpi(dpi)
    renderer = fig.canvas.get_renderer()
    axes = fig.axes
    w, h = axes_in
    left, right = TICK_MARGINS_IN["left"], TICK_MARGINS_IN["right"]
    title_h = []
    for ax in axes:
        t = ax.title
        if t.get_text():
            ext = t.get_window_extent(renderer)
            title_h.append((ext.height + ax.titleOffsetTrans.get_matrix()[1, 2]) / dpi)  # + axes.titlepad
            beyond = ext.width / dpi / 2 - w / 2 + PAD_IN  # the title's overhang on each side of its axes
            left, right = max(left, beyond), max(right, beyond)
        else:
            title_h.append(0.0)
        label = ax.xaxis.label
        if label.get_text():  # an x label wider than its axes, centred under it
            beyond = label.get_window_extent(renderer).width / dpi / 2 - w / 2 + PAD_IN
            left, right = max(left, beyond), max(right, beyond)
    top = max(TICK_MARGINS_IN["top"], title_h[0] + PAD_IN)
    gaps = [max(gap_in, th + PAD_IN) for th in title_h[1:]] + [0.0]
    height = TICK_MARGINS_IN["bottom"] + len(axes) * h + sum(gaps) + top

    def place(right: float) -> None:
        width = left + w + right
        fig.set_size_inches(width, height)
        y = height - top
        for ax, gap in zip(axes, gaps):
            ax.set_position([left / width, (y - h) / height, w / width, h / height])
            y -= h + gap

    place(right)
    # a legend beside its axes: its extent relative to the axes does not depend on the right margin
    overhang = [
        (leg.get_window_extent(renderer).x1 - ax.bbox.x1) / dpi for ax in axes if (leg := ax.get_legend()) is not None
    ]
    wanted = max([right] + [o + PAD_IN for o in overhang])
    if wanted > right:
        place(wanted)


def save(fig, path, *, dpi: int = DPI, axes_in: tuple[float, float] | None = None, gap_in: float = 0.45) -> Path:
    """Write ``fig`` to ``path`` atomically (format from the suffix, PNG by default), then close
    it: laid out by :func:`fixed_layout` around axes of ``axes_in`` inches (``gap_in`` apart) and
    drawn once, or without ``axes_in`` cropped to its content (``bbox_inches="tight"``, two
    layout passes)."""
    path = Path(path)
    tight = axes_in is None
    if not tight:
        fixed_layout(fig, axes_in, gap_in=gap_in, dpi=dpi)
    _plain_log_labels(fig)
    _one_two_five_minor_ticks(fig)
    with atomic_open(path, "wb") as fh:
        fmt = path.suffix.lstrip(".") or "png"
        fig.savefig(
            fh,
            format=fmt,
            dpi=dpi,
            bbox_inches="tight" if tight else None,
            **({"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}),
        )
    pyplot().close(fig)
    return path
