"""Names written beside points on a figure: horizontally where they stay clear of each other,
else at 90°, else not at all."""

from __future__ import annotations

import numpy as np

__all__ = ["labels_fit", "write_labels"]


def labels_fit(points_pt: np.ndarray, texts, fontsize: float, rotation: float) -> bool:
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


def write_labels(ax, items, pt_per_m: float, *, fontsize: float, colour: str, below: bool, clear_pt: float) -> None:
    """Write ``items`` (text, (x, y) [m]) on ``ax`` (whose data are in mm, y downward) beside
    their points: horizontally if they stay clear of each other at the figure's scale
    ``pt_per_m`` [pt/m], else at 90°, else not at all (too dense to read).

    ``fontsize`` [pt] and ``colour`` are the text's; ``below`` writes them below their points,
    else above; ``clear_pt`` [pt] is the offset from the point that keeps them clear of its
    marker."""
    if not items:
        return
    pts = np.asarray([xy for _, xy in items], dtype=float) * pt_per_m
    if not below:  # the boxes grow from their points along +y: upward on the figure is −y of the layout
        pts[:, 1] *= -1.0
    texts = [t for t, _ in items]
    for rotation in (0, 90):
        if labels_fit(pts, texts, fontsize, rotation):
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
