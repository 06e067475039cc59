"""Figures of the system model, in the spirit of Liu, Li & Bao 2015, Fig 8.

- the compliance C(ΔP) of the membrane law in use against the paper's C0·ΔP^(−2/3) (Fig 8a;
  log-log), with the isothermal gas capacitance the paper leaves out;
- P2(t) and δmax(t) for several openings at one supply (Fig 8b);
- response time against Rw·C0 (Fig 8c), with the paper's model-(i) line and its two quoted
  points (0.6 s·Pa^2/3, 1.67 ms) and (0.55, 1.61 ms);
- response time against the supply pressure per opening (Fig 8d);
- inflation against deflation (the paper claims they are the same; physics.md §5, item 14).

Every function takes a :class:`coupling.system.response.ResponseStudy` and a path and returns the
path. Display units (kPa, µm, ms) appear only here, in labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupling.plots._figure import pyplot as _pyplot
from coupling.plots._figure import save as _save
from coupling.reference import PAPER
from coupling.system.compliance import AnalyticLaw

#: The paper's C0 = 0.19e-13 m³·Pa^(−1/3) (eq 9, E' = 3 MPa) and the quoted (RwC0, t) points.
PAPER_C0_M3_PA13 = PAPER["c0"].value
PAPER_POINTS = ((PAPER["rwc0_08"].value, PAPER["t_08"].value), (PAPER["rwc0_10"].value, PAPER["t_10"].value))

FIGURES = {
    "compliance_png": "response_compliance.png",
    "transients_png": "response_transients.png",
    "deflation_png": "response_transients_deflate.png",
    "rwc0_png": "response_vs_rwc0.png",
    "supply_png": "response_vs_supply.png",
    "inflate_deflate_png": "response_inflate_vs_deflate.png",
}


#: the axes box [in] of the one-axes figures and of each of the two stacked transient axes, and
#: the gap between those (:func:`coupling.plots._figure.fixed_layout`)
AXES_IN = (4.65, 3.31)
TRANSIENT_AXES_IN = (4.96, 2.24)
TRANSIENT_GAP_IN = 0.45


def _title(ax, text: str, study) -> None:
    ax.set_title(f"{text}\n{study.model.description}", fontsize=8)


def reference_supply(supplies_pa, wanted: float = 80e3) -> float:
    """The supply the one-supply figures show: the one nearest 80 kPa (the paper's Fig 8b-c)."""
    sup = np.array(supplies_pa)
    return float(sup[np.argmin(np.abs(sup - wanted))])


def _reference_supply(study, wanted: float = 80e3) -> float:
    return reference_supply(study.supplies_pa, wanted)


def _ok(study, direction: str):
    return [c for c in study.cases if c.direction == direction and c.times is not None]


def study_c0(study) -> tuple[float, str]:
    """C0 for the Rw·C0 axis: the law's own (analytic law) or the paper's 1.90e-14 as a scale."""
    c0 = getattr(study.law, "c0_m3_pa13", None)
    if c0 is not None:
        return float(c0), "C0 of the law"
    return PAPER_C0_M3_PA13, "C0 = paper's 1.90e-14 m³·Pa^-1/3 (scale only)"


@dataclass(frozen=True)
class ComplianceCurves:
    """What :func:`plot_compliance` draws of the study's law, evaluated where the law lives:
    arrays and labels only, so that a figure worker unpickles them without scipy (a FEM law
    is a scipy spline)."""

    dp_pa: np.ndarray
    law_compliance_m3_per_pa: np.ndarray
    law_label: str
    gas_compliance_m3_per_pa: np.ndarray
    gas_volume_label: str
    model_description: str


def compliance_curves(law, model, *, dp_max_pa: float = 200e3) -> ComplianceCurves:
    """C(ΔP) of the membrane ``law`` and C_gas = Vg/p2 (isothermal) of the gas volume of the
    system ``model`` on 200 log-spaced loads up to ``dp_max_pa`` (or the law's range): all the
    compliance figure needs, known before any transient is run."""
    m = model
    hi = min(dp_max_pa, law.dp_max_pa)
    dp = np.geomspace(min(1e3, hi / 10), hi, 200)
    vg = m.fixed_gas_volume_m3 + law.volume_m3(dp)
    return ComplianceCurves(
        dp,
        law.compliance_m3_per_pa(dp),
        f"{law.name} (in use)",
        vg / (m.p_atm_pa + dp),
        m.gas_volume_label,
        m.description,
    )


def plot_compliance(study, path, *, dp_max_pa: float = 200e3) -> Path:
    """C(ΔP) of the law in use against C0·ΔP^(−2/3) with the paper's and the corrected E'
    (eq 8), and C_gas = Vg/p2 (isothermal) of the study's gas volume (log-log)."""
    return draw_compliance(compliance_curves(study.law, study.model, dp_max_pa=dp_max_pa), path)


def draw_compliance(curves: ComplianceCurves, path) -> Path:
    """:func:`plot_compliance` from the evaluated :class:`ComplianceCurves`."""
    plt = _pyplot()
    dp = curves.dp_pa
    fig, ax = plt.subplots(figsize=(6.0, 4.3))
    ax.loglog(dp / 1e3, curves.law_compliance_m3_per_pa, lw=2, label=curves.law_label)
    for lab, a in (
        ("C0·ΔP^-2/3, E' = E/(1−ν)² (paper, C0 = 1.90e-14 m³·Pa^-1/3)", AnalyticLaw(modulus="paper")),
        ("C0·ΔP^-2/3, E' = E/(1−ν²) (C0 = 2.74e-14 m³·Pa^-1/3)", AnalyticLaw(poisson=0.499, modulus="correct")),
    ):
        ax.loglog(dp / 1e3, a.compliance_m3_per_pa(dp), "--", lw=1.1, label=lab)
    ax.loglog(
        dp / 1e3,
        curves.gas_compliance_m3_per_pa,
        ":",
        color="k",
        lw=1.2,
        label=f"C_gas = Vg/p2 (isothermal, {curves.gas_volume_label})",
    )
    ax.plot([80.0], [1.023e-17], "k*", ms=9, label="paper: C(80 kPa) = 1.02e-17 m³/Pa")
    ax.set_xlabel("membrane load ΔP [kPa]")
    ax.set_ylabel("compliance C = dV/dΔP [m³/Pa]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"Membrane compliance (Fig 8a)\n{curves.model_description}", fontsize=8)
    return _save(fig, path, axes_in=AXES_IN)


def plot_transients(study, path, *, supply_pa: float | None = None, direction: str = "inflate") -> Path:
    """P2(t) and δmax(t) for every opening at one supply (default: nearest 80 kPa)."""
    plt = _pyplot()
    p1 = _reference_supply(study) if supply_pa is None else supply_pa
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True)
    cases = [c for c in _ok(study, direction) if c.supply_pa == p1]
    for c in cases:
        tr = c.transient
        k = tr.t_s > 0  # log time axis: the openings span decades
        (line,) = a1.plot(tr.t_s[k] * 1e3, tr.p2_gauge_pa[k] / 1e3, lw=1.3, label=f"opening {c.opening:g}")
        a2.plot(tr.t_s[k] * 1e3, tr.delta_max_m[k] * 1e6, lw=1.3, color=line.get_color())
        t63 = c.times.t63_s
        if t63 is not None:
            a1.plot([t63 * 1e3], [c.times.levels_pa["T63"] / 1e3], "o", ms=3.5, color=line.get_color())
    lvl = 0.632 if direction == "inflate" else 0.368
    a1.axhline(lvl * p1 / 1e3, color="0.5", lw=0.8, ls=":", label=f"{lvl:.1%} of P1 (T63)")
    thr = study.target_deflection_m if direction == "inflate" else study.release_deflection_m
    a2.axhline(
        thr * 1e6,
        color="0.5",
        lw=0.8,
        ls="--",
        label=f"{'target' if direction == 'inflate' else 'release'} {thr * 1e6:g} µm",
    )
    a1.set_ylabel("chamber pressure P2 [kPa]")
    a2.set_ylabel("centre deflection δmax [µm]")
    a2.set_xlabel("time t [ms] (log scale)")
    a2.set_xscale("log")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    _title(a1, f"{direction.capitalize()} at P1 = {p1 / 1e3:g} kPa (Fig 8b)", study)
    return _save(fig, path, axes_in=TRANSIENT_AXES_IN, gap_in=TRANSIENT_GAP_IN)


def plot_response_vs_rwc0(study, path, *, supply_pa: float | None = None) -> Path:
    """T63 and t97 against Rw(opening)·C0 at one supply, with the paper's model (i)
    t = 3.5 RwC0 ΔP^(−2/3) (at P1 and at the ΔP* = 44.6 kPa that the printed 0.477 ms needs)
    and the two quoted points."""
    plt = _pyplot()
    p1 = _reference_supply(study) if supply_pa is None else supply_pa
    c0, c0_label = study_c0(study)
    cases = sorted(
        (c for c in _ok(study, "inflate") if c.supply_pa == p1 and c.opening in study.rw_pa_s_per_m3),
        key=lambda c: c.opening,
    )
    fig, ax = plt.subplots(figsize=(6.0, 4.3))
    x = np.array([study.rw_pa_s_per_m3[c.opening] * c0 for c in cases])
    for metric, mk in (("T63", "o-"), ("t97", "s-")):
        y = np.array([np.nan if c.times.get(metric) is None else c.times.get(metric) for c in cases])
        ax.plot(x, y * 1e3, mk, ms=4, label=f"{metric}, this model")
    xmax = max(0.7, float(np.nanmax(x)) if x.size else 0.7) * 1.3
    xmin = min(0.4, float(np.nanmin(x)) if x.size else 0.4) / 1.3
    xs = np.geomspace(xmin, xmax, 50)
    for dp, ls in ((p1, "--"), (44.6e3, ":")):
        ax.plot(
            xs,
            3.5 * xs * dp ** (-2 / 3) * 1e3,
            ls,
            color="0.4",
            lw=1,
            label=f"paper eq 11: 3.5·RwC0·({dp / 1e3:g} kPa)^-2/3",
        )
    ax.plot(*zip(*[(a, b * 1e3) for a, b in PAPER_POINTS]), "k*", ms=9, label="paper: (0.6, 1.67 ms), (0.55, 1.61 ms)")
    for c, xi in zip(cases, x):
        ax.annotate(
            f"{c.opening:g}",
            (xi, (c.times.t97_s or np.nan) * 1e3),
            fontsize=7,
            xytext=(3, 3),
            textcoords="offset points",
        )
    ax.set_xlabel(f"Rw·C0 [s·Pa^2/3]  (Rw at {study.rw_eval_pa / 1e3:g} kPa; {c0_label})")
    ax.set_ylabel("response time [ms]")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, bbox_to_anchor=(1.02, 1.0), loc="upper left")
    _title(ax, f"Response time against RwC0, P1 = {p1 / 1e3:g} kPa (Fig 8c)", study)
    return _save(fig, path, axes_in=AXES_IN)


def _band_values(band, case, metric: str) -> tuple[float, float]:
    """(min, max) of ``metric`` over the nominal case and the same case of the band's studies."""
    vals = [case.times.get(metric)]
    for st in band[0].values():
        try:
            c = st.case(case.opening, case.supply_pa, case.direction)
        except (KeyError, ValueError):
            c = None
        vals.append(None if c is None or c.times is None else c.times.get(metric))
    vals = [v for v in vals if v is not None]
    return (min(vals), max(vals)) if vals else (np.nan, np.nan)


def plot_response_vs_supply(study, path, *, metric: str = "t97", band=None) -> Path:
    """``metric`` (solid) and T63 (dashed) against the supply pressure, one line per opening
    (inflation), and the paper's 1.67 ms / 1.61 ms marked at 80 kPa. ``band`` = ``(studies,
    label)``, the response studies at the material band's ends ``{"low", "high"}``
    (:mod:`coupling.stages.band`): both metrics shaded between them."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.3))
    for s in study.openings:
        cases = sorted((c for c in _ok(study, "inflate") if c.opening == s), key=lambda c: c.supply_pa)
        if not cases:
            continue
        p = np.array([c.supply_pa for c in cases]) / 1e3
        y = np.array([np.nan if c.times.get(metric) is None else c.times.get(metric) for c in cases])
        y63 = np.array([np.nan if c.times.t63_s is None else c.times.t63_s for c in cases])
        (line,) = ax.plot(p, y * 1e3, "o-", ms=3.5, label=f"opening {s:g}: {metric}")
        ax.plot(p, y63 * 1e3, "--", color=line.get_color(), lw=0.9)
        if band is not None:
            for m, lab in ((metric, f"material band {band[1]}"), ("T63", None)):
                lo, hi = np.array([_band_values(band, c, m) for c in cases]).T
                ax.fill_between(
                    p,
                    lo * 1e3,
                    hi * 1e3,
                    color=line.get_color(),
                    alpha=0.18,
                    lw=0,
                    label=lab if s == study.openings[0] else None,
                )
    ax.plot([80, 80], [1.67, 1.61], "k*", ms=9, label="paper: 1.67 ms (0.8), 1.61 ms (1.0)")
    ax.plot([], [], "k--", lw=0.9, label="T63 (dashed)")
    ax.set_xlabel("supply pressure P1 [kPa]")
    ax.set_ylabel("response time [ms]")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, bbox_to_anchor=(1.02, 1.0), loc="upper left")
    _title(ax, "Response time against supply pressure (Fig 8d)", study)
    return _save(fig, path, axes_in=AXES_IN)


def plot_inflate_vs_deflate(study, path, *, opening: float | None = None, supply_pa: float | None = None) -> Path:
    """Normalised step responses, inflation (P2/P1) and deflation (1 − P2/P2(0)), at one
    opening (default nearest 0.8) and supply (nearest 80 kPa): equal curves would mean the
    symmetric response the paper claims."""
    plt = _pyplot()
    p1 = _reference_supply(study) if supply_pa is None else supply_pa
    ops = np.array(study.openings)
    s = float(ops[np.argmin(np.abs(ops - 0.8))]) if opening is None else opening
    fig, ax = plt.subplots(figsize=(6.0, 4.3))
    for d, lab in (("inflate", "inflation: P2/P1"), ("deflate", "deflation: 1 − P2/P2(0)")):
        c = next((c for c in _ok(study, d) if c.opening == s and c.supply_pa == p1), None)
        if c is None:
            continue
        tr = c.transient
        frac = tr.p2_gauge_pa / p1 if d == "inflate" else 1 - tr.p2_gauge_pa / tr.p2_initial_pa
        ax.plot(tr.t_s * 1e3, frac, lw=1.4, label=lab)
    for lv in (0.632, 0.9, 0.9698):
        ax.axhline(lv, color="0.6", lw=0.7, ls=":")
    ax.set_xlabel("time t [ms]")
    ax.set_ylabel("fraction of the step [-]")
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    _title(ax, f"Inflation against deflation, opening {s:g}, P1 = {p1 / 1e3:g} kPa", study)
    return _save(fig, path, axes_in=AXES_IN)


#: the figures that show the reference supply only (:func:`reference_supply`): drawn from the
#: cases at that supply, so a run can draw them while it computes the other supplies
REFERENCE_SUPPLY_FIGURES = ("transients_png", "rwc0_png", "deflation_png", "inflate_deflate_png")


def response_figure_jobs(study, out_dir, *, band=None) -> list[tuple]:
    """The figures of :func:`response_figures` as separate jobs ``(name, function, args,
    kwargs)``, each ``function(*args, **kwargs) -> path``, in the order they are drawn (a figure
    worker and the caller can share them, :mod:`coupling.plots.pool`)."""
    out = Path(out_dir)
    directions = {c.direction for c in study.cases if c.times is not None}
    jobs = [
        (
            "compliance_png",
            draw_compliance,
            (compliance_curves(study.law, study.model), out / FIGURES["compliance_png"]),
            {},
        )
    ]
    study = study.for_figures()  # the rest reads samples and labels only
    if "inflate" in directions:
        jobs += [
            ("transients_png", plot_transients, (study, out / FIGURES["transients_png"]), {}),
            ("rwc0_png", plot_response_vs_rwc0, (study, out / FIGURES["rwc0_png"]), {}),
            ("supply_png", plot_response_vs_supply, (study, out / FIGURES["supply_png"]), {"band": band}),
        ]
    if "deflate" in directions:
        jobs.append(
            ("deflation_png", plot_transients, (study, out / FIGURES["deflation_png"]), {"direction": "deflate"})
        )
    if directions == {"inflate", "deflate"}:
        jobs.append(("inflate_deflate_png", plot_inflate_vs_deflate, (study, out / FIGURES["inflate_deflate_png"]), {}))
    return jobs


def response_figures(study, out_dir, *, band=None) -> dict[str, Path]:
    """The figures of :data:`FIGURES` in ``out_dir`` for the directions the study ran; returns
    ``{"compliance_png", "transients_png", "deflation_png" (if deflation was run), "rwc0_png",
    "supply_png", "inflate_deflate_png" (if both directions were run)} -> path``."""
    return {name: fn(*args, **kwargs) for name, fn, args, kwargs in response_figure_jobs(study, out_dir, band=band)}
