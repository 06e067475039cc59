"""The mesh-convergence study of a design's membrane (``pneumact converge``).

Each level is the main job's membrane stage (:func:`coupling.stages.membrane.membrane_stage`, so every
curve is cached); the GCI bands of the levels (Roache 1998; Celik et al. 2008; computed by
:mod:`fem.convergence`) are stored beside the cache (:mod:`coupling.files.gci`), so that a later
``pneumact run`` of one of these levels reports its discretisation error. With a liquid side the
closing pressures of every level get their GCI too (:func:`closing_estimates`; closing.csv's
``GCI [%]`` column).
"""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from coupling.build import gci_key
from coupling.commands._shared import cache_options, design_options, report, resolve_design, resolve_out, run_options
from coupling.design import Design, with_changes
from coupling.files.gci import gci_summary, save_gci
from coupling.files.membrane import write_convergence_csv
from coupling.options import RunOptions
from coupling.plots.membrane import plot_convergence
from coupling.stages.closing import closing_of
from coupling.stages.membrane import membrane_stage
from coupling.system.closing import DEFINITIONS
from fem.convergence import cheapest_level, study_from_values, three_grid_estimate

#: The closing quantities that get a three-grid estimate: the three closing pressures and the
#: leak area at the largest load of a channel that does not seal.
CLOSING_QUANTITIES = DEFINITIONS + ("leak_area",)
#: The levels of a study when neither ``--levels`` nor the design's ``[fem] study_levels`` names them.
DEFAULT_LEVELS = (0, 1, 2)


def closing_estimates(design: Design, levels, h_rep_m, curves) -> dict:
    """The three-grid estimates of the closing pressures (touch, seal, hydraulic; ΔP = P2 − P_l,
    :func:`coupling.stages.closing.closing_of`) and of the leak area of a channel that does not
    seal (at the largest load, the same at every level) of a design with a liquid side, as
    ``{level: {definition: {"dp_pa" (``"area_m2"`` for ``leak_area``), "gci", "order", "kind",
    "source"}}}``: like the δmax bands
    (:func:`fem.convergence.level_gci`), a level that is the medium grid of a triple gets its
    medium-grid GCI, the finest level the fine-grid GCI of the triple ending at it. A definition
    not reached at every level of a triple gets no band. Empty without a liquid side."""
    if design.liquid.kind == "none":
        return {}
    values = {}
    for v in levels:
        c = closing_of(with_changes(design, "fem", level=v), curves[v])
        values[v] = {
            **{name: c.value(name) for name in DEFINITIONS},
            "leak_area": c.leak_area_m2,
            "end_pa": float(np.asarray(curves[v].dp_pa)[-1]),
        }
    h = list(h_rep_m)
    out: dict = {}
    for i in range(2, len(levels)):
        trio = levels[i - 2 : i + 1]
        est_of = {}
        for name in CLOSING_QUANTITIES:
            vals = [values[v][name] for v in trio]
            if any(x is None for x in vals):
                continue
            ends = [values[v]["end_pa"] for v in trio]
            if name == "leak_area" and max(ends) - min(ends) > 1e-6 * max(ends):
                continue  # leak areas at different largest loads are not one quantity
            est_of[name] = three_grid_estimate(vals[2], vals[1], vals[0], h[i - 1] / h[i], h[i - 2] / h[i - 1])
        src = "-".join(str(v) for v in trio)
        for level, which, label in (
            (trio[1], "gci_medium", f"medium grid of levels {src}"),
            (trio[2], "gci", f"fine grid of levels {src}"),
        ):
            if which == "gci" and i != len(levels) - 1:
                continue  # a level inside the family takes its medium-grid band
            for name, e in est_of.items():
                out.setdefault(level, {})[name] = {
                    "dp_pa" if name != "leak_area" else "area_m2": float(values[level][name]),
                    "gci": float(getattr(e, which)),
                    "order": float(e.order),
                    "kind": str(e.kind),
                    "source": label,
                }
    return out


def convergence_stage(
    design: Design,
    levels,
    out_dir: Path | None,
    options: RunOptions = RunOptions(),
    *,
    dp_pa: float = 80e3,
    tolerance: float = 0.005,
):
    """Mesh-convergence study of the design's membrane over ``levels`` (≥ 3, coarse to fine).

    Each level is the main job's membrane stage (so every curve is cached and a later
    ``pneumact run`` at one of these levels reuses it). The pressures compared are the common
    nodes of all curves. Returns ``(ConvergenceResult, cheapest_level, reason, paths)``: the
    coarsest level whose fine-grid GCI of δmax at ``dp_pa`` is ≤ ``tolerance`` (Roache 1998;
    Celik et al. 2008), or ``None`` with the numbers that say why not.
    """
    levels = sorted({int(v) for v in levels})
    if len(levels) < 3:
        raise ValueError(f"`levels` = {levels}: a convergence study needs at least 3 levels")
    curves, stats, seconds = {}, {}, {}
    for level in levels:
        d = with_changes(design, "fem", level=level)
        st = membrane_stage(d, None, options, accept_partial=True)
        curves[level], stats[level], seconds[level] = st.curve, st.mesh_stats, st.seconds
    dp_common = curves[levels[0]].dp_pa
    for c in curves.values():
        dp_common = dp_common[np.isin(np.round(dp_common, 6), np.round(c.dp_pa, 6))]

    def at(c, name):
        idx = np.searchsorted(c.dp_pa, dp_common - 1e-6)
        return getattr(c, name)[idx]

    result = study_from_values(
        levels,
        [stats[v].get("n_tets", stats[v].get("n_hex")) for v in levels],
        [stats[v]["h_rep_m"] for v in levels],
        dp_common,
        [at(curves[v], "delta_max_m") for v in levels],
        [at(curves[v], "swept_volume_m3") for v in levels],
        n_dofs=[
            int(curves[v].provenance.get("n_dofs", stats[v].get("n_dofs_p2", stats[v].get("n_dofs_q2", 0))))
            for v in levels
        ],
        curves=curves,
        seconds=seconds,
    )
    best, reason = (None, f"ΔP = {dp_pa / 1e3:g} kPa is not reached by every level")
    if np.any(np.abs(dp_common - dp_pa) < 1e-6):
        best, reason = cheapest_level(result, dp_pa=dp_pa, tolerance=tolerance)
    closing = closing_estimates(design, levels, [stats[v]["h_rep_m"] for v in levels], curves)
    if options.cache_dir is not None:
        save_gci(options.cache_dir, gci_key(design), result, cheapest_level=best, reason=reason, closing=closing)
    paths = {}
    if out_dir is not None:
        paths["convergence_csv"] = write_convergence_csv(
            out_dir / "convergence.csv", result, cells="n_hex" if design.fem.element == "hex" else "n_tets"
        )
        if options.figures:
            at_dp = dp_pa if np.any(np.abs(dp_common - dp_pa) < 1e-6) else float(dp_common[-1])
            paths["convergence_png"] = plot_convergence(result, out_dir / "convergence.png", dp_pa=at_dp)
    return result, best, reason, paths


def study_levels(design: Design, levels: str | None) -> tuple[list[int], str]:
    """The levels of the study and where they come from: ``levels`` (the ``--levels`` text) if
    given, else the design's ``[fem] study_levels`` if set, else :data:`DEFAULT_LEVELS`."""
    if levels is not None:
        return _csv_levels(levels), "--levels"
    if design.fem.study_levels:
        return list(design.fem.study_levels), "the design's [fem] study_levels"
    return list(DEFAULT_LEVELS), "the default: the design sets no [fem] study_levels"


def _csv_levels(text: str, name: str = "--levels") -> list[int]:
    """Comma-separated mesh levels: integers 0 … 6 written as such (``1.5`` is an error, not 1)."""
    cells = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in cells if not (v.isascii() and v.isdigit() and int(v) <= 6)]
    if bad or not cells:
        raise click.BadParameter(f"{text!r}: expected comma-separated integers 0 … 6 (e.g. 0,1,2)", param_hint=name)
    return [int(v) for v in cells]


@click.command("converge")
@design_options(with_level=False)
@cache_options
@click.option(
    "--levels",
    default=None,
    help="Comma-separated mesh levels (≥ 3), coarse to fine. Default: the design's [fem] study_levels, "
    f"else {','.join(map(str, DEFAULT_LEVELS))}; --levels overrides study_levels.",
)
@click.option("--no-figures", is_flag=True, help="Tables only.")
def converge_cmd(design_file, preset_name, out_dir, quiet, cache_dir, refresh_cache, levels, no_figures) -> None:
    """Mesh-convergence study: Richardson extrapolation, observed order and GCI per pressure."""
    design = resolve_design(design_file, preset_name)
    out = resolve_out(design, out_dir)
    lv, source = study_levels(design, levels)
    if not quiet:
        click.echo(f"levels {', '.join(map(str, lv))} ({source})")
    result, best, reason, paths = convergence_stage(
        design, lv, out, run_options(cache_dir, refresh_cache, quiet, not no_figures)
    )
    if not quiet:
        for level, band in gci_summary(result)["by_level"].items():
            click.echo(f"level {level} ({band['source']}):")
            for row in band["pressures"]:
                click.echo(
                    f"  {row['dp_pa'] / 1e3:>4g} kPa: δmax = {row['delta_max_m'] * 1e6:.4g} µm "
                    f"(GCI {100 * row['gci_delta']:.2g} %, p = {row['p_delta']:.2f}), "
                    f"V = {row['volume_m3'] * 1e12:.4g} nL (GCI {100 * row['gci_volume']:.2g} %)"
                )
        for level, rows in closing_estimates(design, result.levels, result.h_rep_m, result.curves).items():
            click.echo(
                f"level {level} closing (ΔP = P2 − Pl): "
                + "; ".join(
                    (
                        f"{name} {row['dp_pa'] / 1e3:.4g} kPa"
                        if "dp_pa" in row
                        else f"{name} {row['area_m2'] * 1e12:.4g} µm²"
                    )
                    + f" (GCI {100 * row['gci']:.2g} %, p = {row['order']:.2f}, {row['kind']})"
                    for name, row in rows.items()
                )
            )
        click.echo(reason)
    report(quiet, paths.values())
