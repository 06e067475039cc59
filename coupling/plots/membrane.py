"""Figures of the membrane stage: δmax(ΔP), V(ΔP) against the paper's laws, and mesh convergence.

Comparison curves (all from :mod:`coupling.system.compliance`):

- the paper's FEM fit δmax = 1.284 µm/kPa · ΔP (Liu, Li & Bao 2015, Fig 5);
- the bulge-test fit, eq 12 (ref. 13 of the paper);
- the plane-strain bulge law, eq 4, with the paper's E' = E/(1 − ν)² (3 MPa for E = 0.75 MPa,
  ν = 0.5) and with the standard plane-strain modulus E' = E/(1 − ν²);
- for the volume, eq 5 V = (2/3) lm wm δmax applied to the FEM δmax, and eq 7 (eqs 4 + 5).

The paper's design point, δmax = 100 µm at ΔP = 77.9 kPa, is marked. Display units (kPa, µm,
nL) appear only here, in labels.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from coupling.plots._figure import pyplot as _pyplot
from coupling.plots._figure import save
from coupling.reference import PAPER
from coupling.system import compliance as cc
from fem.convergence import level_gci

logger = logging.getLogger(__name__)

#: The paper's design point: 100 µm centre deflection at 77.9 kPa (Liu, Li & Bao 2015, §3).
PAPER_POINT_DP_PA = PAPER["design_dp"].value
PAPER_POINT_DELTA_M = PAPER["design_delta"].value
#: Pressure range over which the paper compares eq 12 with its FEM (0–110 kPa); not drawn beyond.
EQ12_RANGE_MAX_PA = 110e3


#: the axes box [in] of the δmax(ΔP) and V(ΔP) figures (:func:`coupling.plots._figure.fixed_layout`)
CURVE_AXES_IN = (4.96, 3.54)


def _save(fig, path: Path, *, axes_in=None) -> Path:
    return save(fig, path, dpi=160, axes_in=axes_in)


def _dp_grid(curve) -> np.ndarray:
    return np.linspace(0.0, curve.dp_max_pa, 301)


def shade_band(ax, grid_pa, ends: dict, attr: str, scale: float, label: str, color: str = "C0") -> None:
    """Shade ``attr`` × ``scale`` between the curves ``ends["low"]`` and ``ends["high"]`` (the
    material band, :mod:`coupling.stages.band`) on the pressure grid; NaN where a curve has ended."""
    ys = [np.interp(grid_pa, c.dp_pa, getattr(c, attr) * scale, right=np.nan) for c in (ends["low"], ends["high"])]
    ax.fill_between(grid_pa / 1e3, np.minimum(*ys), np.maximum(*ys), color=color, alpha=0.2, lw=0, label=label)


def plot_deflection(
    curve,
    path,
    *,
    length_m: float,
    width_m: float,
    thickness_m: float,
    young_pa: float,
    poisson: float,
    paper_poisson: float = 0.5,
    band=None,
) -> Path:
    """δmax against ΔP: FEM beside the 1.284·ΔP fit, eq 12 and eq 4 (both E'); writes ``path``.

    Parameters
    ----------
    curve
        :class:`fem.curve.MembraneCurve` (SI).
    length_m, width_m, thickness_m
        Full-membrane dimensions, m.
    young_pa, poisson
        E and ν of the material; the *correct* E' = E/(1 − ν²) uses this ν.
    paper_poisson
        ν of the paper's E' = E/(1 − ν)² (the paper's own number, 3 MPa, uses 0.5).
    band
        ``(ends, label)``: the material band's curves ``{"low", "high"}`` (:mod:`coupling.stages.band`),
        shaded around the FEM curve, or ``None``.
    """
    plt = _pyplot()
    dp = _dp_grid(curve)
    e_paper = cc.plane_strain_modulus_pa(young_pa, paper_poisson, "paper")
    e_correct = cc.plane_strain_modulus_pa(young_pa, poisson, "correct")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    if band is not None:
        shade_band(ax, dp, band[0], "delta_max_m", 1e6, f"FEM, material band {band[1]}")
    ax.plot(curve.dp_pa / 1e3, curve.delta_max_m * 1e6, "-", color="C0", lw=2.2, label="FEM (this work), chamber face")
    if curve.delta_max_top_m is not None:
        ax.plot(
            curve.dp_pa / 1e3, curve.delta_max_top_m * 1e6, "--", color="C0", lw=1.2, label="FEM (this work), top face"
        )
    ax.plot(dp / 1e3, cc.linear_fit_delta_max_m(dp) * 1e6, "-.", color="C3", label="paper FEM fit 1.284 µm/kPa · ΔP")
    dp12 = dp[dp <= EQ12_RANGE_MAX_PA]
    ax.plot(
        dp12 / 1e3,
        cc.bulge_fit_delta_max_m(dp12) * 1e6,
        ":",
        color="C2",
        lw=2,
        label=f"bulge-test fit (eq 12), 0–{EQ12_RANGE_MAX_PA / 1e3:g} kPa",
    )
    ax.plot(
        dp / 1e3,
        cc.analytic_delta_max_m(dp, width_m, thickness_m, e_paper) * 1e6,
        "--",
        color="C1",
        label=f"eq 4, E' = E/(1−ν)² = {e_paper / 1e6:.2f} MPa (paper)",
    )
    ax.plot(
        dp / 1e3,
        cc.analytic_delta_max_m(dp, width_m, thickness_m, e_correct) * 1e6,
        "--",
        color="C4",
        label=f"eq 4, E' = E/(1−ν²) = {e_correct / 1e6:.2f} MPa",
    )
    ax.plot([PAPER_POINT_DP_PA / 1e3], [PAPER_POINT_DELTA_M * 1e6], "k*", ms=12, label="paper: 100 µm at 77.9 kPa")
    _finish_curve_axes(ax, curve, "centre deflection δmax [µm]")
    ax.set_title(
        f"Membrane {length_m * 1e6:.0f} × {width_m * 1e6:.0f} × {thickness_m * 1e6:.0f} µm, "
        f"E = {young_pa / 1e6:.2f} MPa, ν = {poisson:g}",
        fontsize=9,
    )
    try:
        return _save(fig, path, axes_in=CURVE_AXES_IN)
    finally:
        plt.close(fig)


def _finish_curve_axes(ax, curve, ylabel: str) -> None:
    """The limit-pressure line (when the curve has one), the ΔP axis from 0 to the curve's end, the
    `ylabel` axis from 0, a grid and the legend."""
    if curve.limit_pressure_pa is not None:
        ax.axvline(
            curve.limit_pressure_pa / 1e3,
            color="0.5",
            lw=1,
            ls=":",
            label=f"limit pressure {curve.limit_pressure_pa / 1e3:.1f} kPa",
        )
    ax.set_xlabel("membrane load ΔP [kPa]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0, curve.dp_max_pa / 1e3)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")


def plot_volume(
    curve,
    path,
    *,
    length_m: float,
    width_m: float,
    thickness_m: float,
    young_pa: float,
    poisson: float,
    paper_poisson: float = 0.5,
    band=None,
) -> Path:
    """V against ΔP: FEM beside eq 5 on the FEM δmax and eq 7 (eq 4 + 5, both E'); writes ``path``
    (``band`` as for :func:`plot_deflection`)."""
    plt = _pyplot()
    dp = _dp_grid(curve)
    e_paper = cc.plane_strain_modulus_pa(young_pa, paper_poisson, "paper")
    e_correct = cc.plane_strain_modulus_pa(young_pa, poisson, "correct")
    nl = 1e12  # m³ -> nL
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    if band is not None:
        shade_band(ax, dp, band[0], "swept_volume_m3", nl, f"FEM, material band {band[1]}")
    ax.plot(curve.dp_pa / 1e3, curve.swept_volume_m3 * nl, "-", color="C0", lw=2.2, label="FEM (this work)")
    ax.plot(
        curve.dp_pa / 1e3,
        cc.parabolic_volume_m3(curve.delta_max_m, length_m, width_m) * nl,
        "-",
        color="C0",
        lw=1,
        alpha=0.6,
        label="eq 5 on the FEM δmax: (2/3) lm wm δmax",
    )
    ax.plot(
        dp / 1e3,
        cc.parabolic_volume_m3(cc.linear_fit_delta_max_m(dp), length_m, width_m) * nl,
        "-.",
        color="C3",
        label="eq 5 on the paper fit 1.284 µm/kPa · ΔP",
    )
    ax.plot(
        dp / 1e3,
        cc.analytic_volume_m3(dp, length_m, width_m, thickness_m, e_paper) * nl,
        "--",
        color="C1",
        label=f"eq 7 (eq 4 + 5), E' = {e_paper / 1e6:.2f} MPa (paper)",
    )
    ax.plot(
        dp / 1e3,
        cc.analytic_volume_m3(dp, length_m, width_m, thickness_m, e_correct) * nl,
        "--",
        color="C4",
        label=f"eq 7 (eq 4 + 5), E' = {e_correct / 1e6:.2f} MPa",
    )
    v_paper = cc.parabolic_volume_m3(PAPER_POINT_DELTA_M, length_m, width_m)
    ax.plot(
        [PAPER_POINT_DP_PA / 1e3], [v_paper * nl], "k*", ms=12, label="paper design point via eq 5 (100 µm, 77.9 kPa)"
    )
    _finish_curve_axes(ax, curve, "swept volume V [nL]")
    try:
        return _save(fig, path, axes_in=CURVE_AXES_IN)
    finally:
        plt.close(fig)


def plot_convergence(result, path, *, dp_pa: float = 80e3) -> Path:
    """δmax and V at ``dp_pa`` against the DOFs of every level, with the Richardson limit and the
    fine-grid GCI band of the finest level (Roache 1998; Celik et al. 2008); writes ``path``.

    ``result`` is a :class:`fem.convergence.ConvergenceResult`.
    """
    plt = _pyplot()
    j = result.index_of_pressure(dp_pa)
    finest = result.levels[-1]
    dofs = np.asarray(result.n_dofs, dtype=float)
    if not np.all(dofs > 0):
        dofs = np.asarray(result.n_tets, dtype=float)
        xlabel = "tetrahedra (quarter model) [-]"
    else:
        xlabel = "degrees of freedom (quarter model) [-]"
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2))

    panels = (
        (axes[0], result.delta_max_m[:, j] * 1e6, result.delta, "delta_max", 1e6, "centre deflection δmax [µm]"),
        (axes[1], result.volume_m3[:, j] * 1e12, result.volume, "volume", 1e12, "swept volume V [nL]"),
    )
    from matplotlib.ticker import NullFormatter

    for ax, values, table, quantity, scale, ylabel in panels:
        est = table.get(finest)
        ax.plot(dofs, values, "o-", color="C0", label="FEM, levels " + ", ".join(map(str, result.levels)))
        bands = level_gci(result, quantity)
        err = np.array([bands[lvl][0][j] * v if lvl in bands else np.nan for lvl, v in zip(result.levels, values)])
        has = np.isfinite(err)
        if np.any(has):
            ax.errorbar(
                dofs[has],
                values[has],
                yerr=err[has],
                fmt="none",
                ecolor="C0",
                capsize=4,
                label="GCI of each level (Fs = 1.25)",
            )
        for x, y, lvl in zip(dofs, values, result.levels):
            ax.annotate(str(lvl), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        if est is not None and np.isfinite(est.extrapolated[j]):
            ext, gci, fine = est.extrapolated[j] * scale, est.gci[j], est.phi1[j] * scale
            ax.axhline(ext, color="C3", ls="--", label=f"Richardson limit (p = {est.order[j]:.2f}, {est.kind[j]})")
            ax.fill_between(
                [dofs.min() * 0.8, dofs.max() * 1.25],
                fine * (1 - gci),
                fine * (1 + gci),
                color="C3",
                alpha=0.15,
                label=f"GCI band of level {finest}: ±{100 * gci:.2g} %",
            )
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlim(dofs.min() * 0.8, dofs.max() * 1.25)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(f"Mesh convergence at ΔP = {dp_pa / 1e3:g} kPa", fontsize=10)
    try:
        return _save(fig, path)
    finally:
        plt.close(fig)


DEFLECTION_PNG = "membrane_deflection.png"
VOLUME_PNG = "membrane_volume.png"
CONVERGENCE_PNG = "membrane_convergence.png"


def membrane_figures(
    curve,
    out_dir,
    *,
    geometry,
    young_pa: float,
    poisson: float,
    convergence=None,
    paper_poisson: float = 0.5,
    convergence_dp_pa: float = 80e3,
    band=None,
) -> dict[str, Path]:
    """The membrane stage's figures in ``out_dir``: ``membrane_deflection.png``,
    ``membrane_volume.png`` and, with a :class:`fem.convergence.ConvergenceResult`,
    ``membrane_convergence.png`` (at ``convergence_dp_pa`` if every level reached it, else at
    the highest common pressure). ``geometry`` has ``length_m``, ``width_m``, ``thickness_m``;
    ``young_pa``/``poisson`` give the "correct" E' = E/(1 − ν²), ``paper_poisson`` the paper's
    E' = E/(1 − ν)²; ``band`` = ``(ends, label)`` shades the material band in the first two.
    Returns ``{kind: path}``."""
    out = Path(out_dir)
    dims = dict(
        length_m=geometry.length_m,
        width_m=geometry.width_m,
        thickness_m=geometry.thickness_m,
        young_pa=young_pa,
        poisson=poisson,
        paper_poisson=paper_poisson,
        band=band,
    )
    paths = {
        "deflection_png": plot_deflection(curve, out / DEFLECTION_PNG, **dims),
        "volume_png": plot_volume(curve, out / VOLUME_PNG, **dims),
    }
    if convergence is not None:
        dp = convergence_dp_pa
        if not np.any(np.abs(convergence.dp_pa - dp) <= 1e-6):
            dp = float(convergence.dp_pa[-1])
            logger.warning(
                "convergence figure at %.1f kPa: %.1f kPa was not reached by every level",
                dp / 1e3,
                convergence_dp_pa / 1e3,
            )
        paths["convergence_png"] = plot_convergence(convergence, out / CONVERGENCE_PNG, dp_pa=dp)
    return paths
