"""Figures of a design sweep: response time and required pressure against each swept parameter.

One PNG per swept key, ``sweep_<key>.png``, two panels:

- response times at the point's opening and supply: T63 and t97 (= "3.5 T", Liu, Li & Bao
  2015 eq 11) of inflation and deflation, in ms (log axis when they span more than a decade);
- the load ΔP that gives the target deflection (:func:`coupling.system.compliance.dp_for_delta_max_pa`)
  and the point's supply pressure, in kPa; the paper's FEM fit δmax = 1.284 µm/kPa · ΔP
  (Fig 5) gives the reference line ΔP = target / 1.284 µm/kPa;
- for a design with a liquid side (issue 11), a third panel: the valve's closing pressures
  ΔP = P2 − P_l (seal and hydraulic; touch over a plane or a rectangular channel, where it is
  a closing pressure, not the rounded channel's side-wall artefact), in kPa, with the supply;
  and t_close / t_open join the response times.

Points that share all other inputs are joined by thin lines (a grid's slices); failed points are
left out and counted in the title. The paper's value of the swept parameter (Tables 1–2; for the
operating point the headline case of Fig 8, 80 kPa at opening 0.8) is marked by a dotted line
where it lies within a quarter of the swept span of the points (a push-up valve's 6–15 µm
membranes are not compared with the paper's 40 µm), and the 1.284 µm/kPa line only when every
point has the paper's membrane length and width (the fit is of that membrane).
Display units appear only here, in labels.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from coupling.design import preset
from coupling.plots._figure import pyplot as _pyplot
from coupling.plots._figure import save as _save
from coupling.system.compliance import LINEAR_FIT_M_PER_PA

#: The paper's operating point of its headline response times (Fig 8: P1 = 80 kPa, opening 0.8).
PAPER_OPERATING_POINT = {
    "operation.supply_kpa": 80.0,
    "operation.supplies_kpa": 80.0,
    "operation.opening": 0.8,
    "operation.openings": 0.8,
}

_SERIES = (  # record field, label, colour, marker
    ("t63_inflate_s", "T63 inflation", "C0", "o"),
    ("t97_inflate_s", "t97 inflation", "C0", "^"),
    ("t63_deflate_s", "T63 deflation", "C3", "s"),
    ("t97_deflate_s", "t97 deflation", "C3", "v"),
)
_VALVE_TIMES = (("t_close_s", "t_close (valve closed)", "C4", "P"), ("t_open_s", "t_open (valve reopened)", "C1", "X"))
_CLOSING = (("dp_seal_pa", "seal", "C5", "s"), ("dp_hydraulic_pa", "hydraulic (R/R_open = closed ratio)", "C4", "P"))
_TOUCH = ("dp_touch_pa", "touch (first contact)", "C9", "o")


def paper_value(key: str):
    """The paper's value of a study axis key (display units), or ``None``."""
    if key in PAPER_OPERATING_POINT:
        return PAPER_OPERATING_POINT[key]
    sec, _, name = key.partition(".")
    v = preset("paper").to_dict().get(sec, {})
    v = v.get(name) if isinstance(v, Mapping) else None
    if isinstance(v, list):
        v = v[0] if v else None
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _positions(values: Sequence) -> tuple[np.ndarray, list | None]:
    """Numeric x positions; categorical values get 0, 1, ... and tick labels."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float), None
    cats = list(dict.fromkeys(str(v) for v in values))
    return np.asarray([cats.index(str(v)) for v in values], dtype=float), cats


def _log_worthy(vals: np.ndarray) -> bool:
    v = vals[np.isfinite(vals) & (vals > 0)]
    return v.size > 1 and v.max() / v.min() > 10


def _near_the_points(value: float, xs: np.ndarray, *, log: bool) -> bool:
    """Whether ``value`` lies within the span of ``xs`` widened by a quarter of it on each side
    (in log space on a log axis; a single point's span is a quarter of its value)."""
    xs = np.asarray(xs, dtype=float)
    xs = xs[np.isfinite(xs) & (xs > 0)] if log else xs[np.isfinite(xs)]
    if not xs.size or (log and value <= 0):
        return False
    if log:
        xs, value = np.log10(xs), float(np.log10(value))
    lo, hi = float(xs.min()), float(xs.max())
    if hi > lo:
        pad = 0.25 * (hi - lo)
    else:  # one point: a quarter of its value (a tenth of a decade on a log axis)
        pad = 0.1 if log else 0.25 * abs(hi)
    return lo - pad <= value <= hi + pad


def plot_sweep_axis(
    axis,
    others: Sequence,
    inputs: Sequence[Mapping],
    outputs: Sequence[Mapping | None],
    path: Path,
    *,
    title: str,
    n_failed: int,
    touch_closes: bool = False,
    paper_fit: bool = True,
) -> Path:
    """The two panels (three with a liquid side) against one swept parameter (see the module docstring).

    Parameters
    ----------
    axis
        The :class:`coupling.commands.sweep.spec.Axis` on the x axis; ``others`` the other axes.
    inputs, outputs
        Per point: ``{axis key: display value}`` and the record outputs (SI; ``None`` for a
        point without a successful row).
    touch_closes
        Plot the touch pressure with the closing pressures (a plane or a rectangular channel;
        not a rounded channel, whose first contact is a mesh artefact).
    paper_fit
        Draw the paper's 1.284 µm/kPa line (the points have the paper's membrane footprint).
    """
    plt = _pyplot()
    keep = [i for i, o in enumerate(outputs) if o is not None]
    x_all, cats = _positions([inputs[i][axis.key] for i in range(len(inputs))])
    valve = any(outputs[i].get(f) is not None for i in keep for f, *_ in _CLOSING + (_TOUCH,))
    if valve:
        fig, (ax_t, ax_p, ax_c) = plt.subplots(1, 3, figsize=(16, 4.4))
    else:
        fig, (ax_t, ax_p) = plt.subplots(1, 2, figsize=(11, 4.2))
        ax_c = None
    groups: dict[tuple, list[int]] = {}
    for i in keep:
        groups.setdefault(tuple(repr(inputs[i][o.key]) for o in others), []).append(i)
    join = 1 < len(groups) <= 12 or len(groups) == 1

    def series(ax, field, scale, label, colour, marker, **kw):
        xs = np.array([x_all[i] for i in keep])
        ys = np.array([np.nan if outputs[i].get(field) is None else outputs[i][field] / scale for i in keep])
        ok = np.isfinite(ys)
        if not ok.any():
            return np.array([])
        ax.plot(xs[ok], ys[ok], linestyle="none", marker=marker, color=colour, label=label, **kw)
        if join:
            for members in groups.values():
                m = sorted(members, key=lambda i: x_all[i])
                gx = np.array([x_all[i] for i in m])
                gy = np.array([np.nan if outputs[i].get(field) is None else outputs[i][field] / scale for i in m])
                if np.isfinite(gy).sum() > 1:
                    ax.plot(gx, gy, "-", color=colour, lw=0.8, alpha=0.5)
        return ys[ok]

    t_all = [series(ax_t, f, 1e-3, lab, c, m) for f, lab, c, m in _SERIES + (_VALVE_TIMES if valve else ())]
    t_vals = np.concatenate([t for t in t_all if t.size]) if any(t.size for t in t_all) else np.array([])
    if _log_worthy(t_vals):
        ax_t.set_yscale("log")
    ax_t.set_ylabel("response time [ms]")
    p_vals = series(ax_p, "dp_for_target_pa", 1e3, "ΔP for the target deflection", "C2", "D")
    series(ax_p, "supply_pa", 1e3, "supply pressure P1", "0.4", "_", markersize=12)
    targets = {outputs[i].get("target_deflection_m") for i in keep}
    if paper_fit and len(targets) == 1 and None not in targets:
        target = targets.pop()
        ax_p.axhline(
            target / LINEAR_FIT_M_PER_PA / 1e3,
            color="k",
            ls="--",
            lw=0.9,
            label=f"paper's 1.284 µm/kPa fit: {target / LINEAR_FIT_M_PER_PA / 1e3:.4g} kPa for {target * 1e6:.4g} µm",
        )
    if _log_worthy(p_vals):
        ax_p.set_yscale("log")
    ax_p.set_ylabel("pressure [kPa]")
    axes = [ax_t, ax_p]
    if valve:
        axes.append(ax_c)
        c_vals = [series(ax_c, f, 1e3, lab, c, m) for f, lab, c, m in _CLOSING]
        if touch_closes:
            c_vals.append(series(ax_c, _TOUCH[0], 1e3, *_TOUCH[1:]))
        series(ax_c, "supply_pa", 1e3, "supply pressure P1", "0.4", "_", markersize=12)
        c_all = np.concatenate([v for v in c_vals if v.size]) if any(v.size for v in c_vals) else np.array([])
        if _log_worthy(c_all):
            ax_c.set_yscale("log")
        ax_c.set_ylabel("closing pressure ΔP = P2 − Pl [kPa]")
        ax_c.set_title("valve closing pressures", fontsize=9)
    pv = paper_value(axis.target if axis.key not in PAPER_OPERATING_POINT else axis.key)
    for ax in axes:
        ax.set_xlabel(axis.label)
        if cats is not None:
            ax.set_xticks(range(len(cats)), cats)
        elif axis.log or _log_worthy(x_all):
            ax.set_xscale("log")
        if pv is not None and cats is None and _near_the_points(pv, x_all, log=axis.log or _log_worthy(x_all)):
            ax.axvline(pv, color="0.3", ls=":", lw=1.2, label=f"paper design: {pv:g}")
        ax.grid(True, which="both", alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        if handles:
            ax.legend(fontsize=7.5, loc="best")
    ax_t.set_title("response times at the point's opening and supply", fontsize=9)
    ax_p.set_title("pressure for the target deflection", fontsize=9)
    fail = f", {n_failed} failed point(s) not shown" if n_failed else ""
    fig.suptitle(f"{title}: {len(keep)} points{fail}", fontsize=10)
    fig.tight_layout()
    try:
        return _save(fig, path)
    finally:
        plt.close(fig)


def figure_name(key: str) -> str:
    return "sweep_" + re.sub(r"[^A-Za-z0-9]+", "_", key).strip("_") + ".png"


def plot_sweep(spec, points: Sequence, records: Mapping[str, Mapping], out_dir: Path) -> dict[str, Path]:
    """Every figure of a study (one per swept key) into ``out_dir``; returns ``{name: path}``."""
    out_dir = Path(out_dir)
    inputs = [p.inputs for p in points]
    outputs = []
    n_failed = 0
    for p in points:
        rec = records.get(p.key)
        if rec is not None and rec["status"] == "ok":
            outputs.append(rec["outputs"])
        else:
            outputs.append(None)
            n_failed += rec is not None
    paper = preset("paper").membrane
    paper_fit = all(
        p.design is None or (p.design.membrane.length_m, p.design.membrane.width_m) == (paper.length_m, paper.width_m)
        for p in points
    )
    touch_closes = any(
        p.design is not None
        and p.design.liquid.kind != "none"
        and not (p.design.liquid.kind == "channel" and p.design.liquid.profile == "rounded")
        for p in points
    )
    paths = {}
    for axis in spec.axes:
        others = [a for a in spec.axes if a is not axis]
        paths[f"figure {axis.key}"] = plot_sweep_axis(
            axis,
            others,
            inputs,
            outputs,
            out_dir / figure_name(axis.key),
            title=f"sweep `{spec.name}` against {axis.label}",
            n_failed=n_failed,
            touch_closes=touch_closes,
            paper_fit=paper_fit,
        )
    return paths
