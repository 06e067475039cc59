"""Figures of the material: a law fitted to stress–stretch data (``pneumact fit-material``), and
the material band (:mod:`coupling.stages.band`): shaded bands of δmax(ΔP), V(ΔP) and of the response
times against the supply, between the band's two moduli."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling.plots._figure import pyplot, save
from fem.material_fit import MODES

__all__ = ["plot_material_fit", "plot_membrane_band", "plot_response_band", "MATERIAL_FIGURES"]

MATERIAL_FIGURES = {
    "fit_png": "material_fit.png",
    "membrane_band_png": "membrane_band.png",
    "response_band_png": "response_band.png",
}


def plot_material_fit(fit, modes, stretch, stress_pa, path) -> Path:
    """Nominal stress data (points) and the fitted law (lines) for each test mode."""
    plt = pyplot()
    modes, lam, P = np.asarray(modes, dtype=str), np.asarray(stretch), np.asarray(stress_pa)
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for i, mode in enumerate(MODES):
        sel = modes == mode
        if not np.any(sel):
            continue
        ax.plot(lam[sel], P[sel] / 1e3, "o", color=f"C{i}", ms=4, label=f"{mode} (data)")
        grid = np.linspace(min(1.0, lam[sel].min()), lam[sel].max(), 200)
        ax.plot(grid, fit.predict_pa(mode, grid) / 1e3, "-", color=f"C{i}", label=f"{mode} ({fit.law} fit)")
    ax.set_xlabel("stretch λ [-]")
    ax.set_ylabel("nominal stress [kPa]")
    ax.set_title(f"{fit.law} fit, RMS residual {fit.rms_residual_pa / 1e3:.3g} kPa")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def plot_membrane_band(nominal, ends: dict, band, path, *, exact: bool = True) -> Path:
    """δmax and V against ΔP at the nominal E, shaded between the curves at E_low and E_high
    (``exact``: the ends by exact scaling of the nominal curve, else their own FEM solves)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
    how = "exact scaling" if exact else "own FEM solve"
    top = nominal.dp_max_pa
    grid = np.linspace(0.0, top, 300)
    for ax, attr, scale, label in (
        (axes[0], "delta_max_m", 1e6, "δmax [µm]"),
        (axes[1], "swept_volume_m3", 1e12, "V [nL]"),
    ):
        ys = []
        for c in (ends["low"], ends["high"]):
            # beyond a curve's last point (its limit point, at low E) there is no equilibrium: NaN
            y = np.interp(grid, c.dp_pa, getattr(c, attr) * scale, right=np.nan)
            ys.append(y)
        lo, hi = np.minimum(ys[0], ys[1]), np.maximum(ys[0], ys[1])  # NaN where a curve has ended
        ax.fill_between(grid / 1e3, lo, hi, color="C0", alpha=0.25, lw=0, label=f"{band.description}")
        ax.plot(
            nominal.dp_pa / 1e3,
            getattr(nominal, attr) * scale,
            "-",
            color="C0",
            label=f"nominal E = {band.nominal_pa / 1e6:.4g} MPa",
        )
        for end, ls in (("low", "--"), ("high", ":")):
            c = ends[end]
            ax.plot(
                c.dp_pa / 1e3,
                getattr(c, attr) * scale,
                ls,
                color="C0",
                lw=1,
                label=f"E = {getattr(band, end + '_pa') / 1e6:.4g} MPa ({how})",
            )
        ax.set_xlim(0, top / 1e3)
        ax.set_xlabel("ΔP [kPa]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(
        "membrane with the material band (" + ("one FEM solve, scaled" if exact else "an FEM solve per E") + ")",
        fontsize=10,
    )
    return save(fig, path)


def plot_response_band(studies: dict, band, path, *, metrics=("T63", "t97"), direction: str = "inflate") -> Path:
    """Response times against the supply, one line per opening, shaded between E_low and E_high."""
    plt = pyplot()
    nominal = studies["nominal"]
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.0 * len(metrics), 4.0), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        for i, s in enumerate(nominal.openings):
            ps, mid, lo, hi = [], [], [], []
            for p in nominal.supplies_pa:
                vals = []
                for key in ("nominal", "low", "high"):
                    c = studies[key].case(s, p, direction)
                    vals.append(np.nan if c.times is None or c.times.get(metric) is None else c.times.get(metric))
                ps.append(p)
                mid.append(vals[0])
                lo.append(np.nanmin(vals) if np.any(np.isfinite(vals)) else np.nan)
                hi.append(np.nanmax(vals) if np.any(np.isfinite(vals)) else np.nan)
            ps = np.array(ps) / 1e3
            ax.fill_between(ps, np.array(lo) * 1e3, np.array(hi) * 1e3, color=f"C{i}", alpha=0.2, lw=0)
            ax.plot(ps, np.array(mid) * 1e3, "o-", color=f"C{i}", ms=3, label=f"opening {s:g}")
        ax.set_xlabel("supply P1 [kPa]")
        ax.set_ylabel(f"{metric} [ms]")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.set_title(f"{metric} ({direction}); band: {band.description}", fontsize=8)
    axes[0][0].legend(fontsize=8)
    return save(fig, path)
