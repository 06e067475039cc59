"""Figures of the valve-closing stage (issue 11): contact area and open area against ΔP, and the
liquid resistance R_liquid against ΔP on a log axis, with the closing pressures marked.

Inputs are the contact curve's diagnostics (SI, :mod:`coupling.stages.closing`) and the
:class:`coupling.system.closing.ClosingPressures`; display units (kPa, µm², Pa·s/m³) appear only
here, in labels. A sealed step has R_liquid = ∞: it is drawn as a marker at the top of the axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling.plots._figure import pyplot, save

__all__ = ["closing_figures", "plot_closing_areas", "plot_liquid_resistance"]

_MARKS = (
    ("touch", "touch_pa", "#555555", ":"),
    ("crown", "crown_pa", "#9467bd", (0, (1, 3))),
    ("seal", "seal_pa", "#d62728", "--"),
    ("hydraulic", "hydraulic_pa", "#1f77b4", "-."),
)


def _mark(ax, closing, liquid_pressure_pa: float) -> None:
    for label, attr, colour, style in _MARKS:
        v = getattr(closing, attr, None)
        if v is not None:
            ax.axvline(
                (v + liquid_pressure_pa) / 1e3, color=colour, ls=style, lw=1.0, label=f"{label}: ΔP = {v / 1e3:.3g} kPa"
            )


def plot_closing_areas(curve, closing, path, *, liquid_pressure_pa: float = 0.0) -> Path:
    """Contact area (full membrane) and, for a channel, the open area at the narrowest station
    [µm²] against the gas pressure P2 [kPa]; writes ``path``."""
    plt = pyplot()
    d = curve.diagnostics
    p = np.asarray(curve.dp_pa) / 1e3
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(p, np.asarray(d["contact_area_m2"]) * 1e12, "o-", ms=3, color="#2ca02c", label="contact area")
    ax.set_xlabel("gas pressure P2 [kPa]")
    ax.set_ylabel("contact area (full membrane) [µm²]")
    handles = ax.get_legend_handles_labels()
    if "open_area_m2" in d:
        ax2 = ax.twinx()
        ax2.plot(p, np.asarray(d["open_area_m2"]) * 1e12, "s-", ms=3, color="#9467bd", label="open area")
        ax2.set_ylabel("open area, narrowest station [µm²]")
        ax2.set_ylim(bottom=0)
        h2 = ax2.get_legend_handles_labels()
        handles = (handles[0] + h2[0], handles[1] + h2[1])
    _mark(ax, closing, liquid_pressure_pa)
    h3 = ax.get_legend_handles_labels()
    extra = [(h, lab) for h, lab in zip(*h3) if lab not in handles[1]]
    ax.legend(
        handles[0] + [h for h, _ in extra], handles[1] + [lab for _, lab in extra], fontsize=8, loc="center right"
    )
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.set_title("Valve closing: contact and open area")
    return save(fig, path)


def plot_liquid_resistance(
    curve, closing, path, *, r_open: float, closed_ratio: float, liquid_pressure_pa: float = 0.0
) -> Path:
    """R_liquid [Pa·s/m³] against P2 [kPa] (log y), R_open and closed_ratio · R_open as lines,
    sealed steps (R = ∞) as triangles at the top; writes ``path``."""
    plt = pyplot()
    p = np.asarray(curve.dp_pa) / 1e3
    r = np.asarray(curve.diagnostics["R_liquid_pa_s_per_m3"], dtype=float)
    fin = np.isfinite(r)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.semilogy(p[fin], r[fin], "o-", ms=3, color="#1f77b4", label="R_liquid (Stokes, open section)")
    ax.axhline(r_open, color="#7f7f7f", lw=0.8, label=f"R_open = {r_open:.3g} Pa·s/m³")
    ax.axhline(closed_ratio * r_open, color="#7f7f7f", lw=0.8, ls="--", label=f"{closed_ratio:g} × R_open (closed)")
    top = max(float(r[fin].max()) if fin.any() else r_open, closed_ratio * r_open) * 10
    if (~fin).any():
        ax.plot(p[~fin], np.full((~fin).sum(), top), "v", color="#d62728", label="sealed (R = ∞)")
    _mark(ax, closing, liquid_pressure_pa)
    ax.set_xlabel("gas pressure P2 [kPa]")
    ax.set_ylabel("liquid resistance of the valved length [Pa·s/m³]")
    ax.set_ylim(top=top * 3)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Valve closing: liquid resistance")
    return save(fig, path)


def closing_figures(curve, closing, out_dir, *, liquid_pressure_pa: float, closed_ratio: float) -> dict:
    """The closing figures of a contact curve into ``out_dir``: ``closing_areas.png`` and, for a
    channel, ``closing_r_liquid.png``; returns their paths."""
    out_dir = Path(out_dir)
    paths = {
        "closing_areas_png": plot_closing_areas(
            curve, closing, out_dir / "closing_areas.png", liquid_pressure_pa=liquid_pressure_pa
        )
    }
    r_open = curve.provenance.get("R_open_pa_s_per_m3")
    if "R_liquid_pa_s_per_m3" in curve.diagnostics and r_open:
        paths["closing_r_liquid_png"] = plot_liquid_resistance(
            curve,
            closing,
            out_dir / "closing_r_liquid.png",
            r_open=float(r_open),
            closed_ratio=closed_ratio,
            liquid_pressure_pa=liquid_pressure_pa,
        )
    return paths
