"""The pipeline behind ``pneumact run`` (design.md, "`pneumact run`").

mesh (graded, the design's level) → FEM sweep 0 → dp_max (or the limit point) → valve map →
compliance law → transients for every opening × supply (inflation and deflation) → response
times → ``results/<name>/``. Each stage is a function of the :class:`~coupling.design.Design`
that writes its own files (atomically) as soon as it finishes, so a failure part-way keeps
everything finished so far; :func:`run` records each stage's status and time in ``run.json``
whatever happens, then re-raises.

The stage objects come from :mod:`coupling.build` (the only code that reads a Design into
them). The FEM curve is cached by :func:`coupling.build.fem_cache_key` (membrane, material, FEM
settings, mesher and solver versions): a second run with the same membrane skips the FEM; any
change to those inputs invalidates the entry. Model variants for comparisons live in
:mod:`coupling.paper.scenarios`, the summary in :mod:`coupling.paper.summary`, the
mesh-convergence study in :mod:`coupling.mesh_convergence`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

from coupling.band import (
    BandResult,
    ModulusBand,
    band_columns,
    band_studies,
    fem_design_for_band,
    modulus_band,
    valve_time_band_columns,
)
from coupling.build import (
    ValveStage,
    curve_for_design,
    dimensionless_curve,
    fem_cache_key,
    fem_inputs,
    fem_state_key,
    gci_key,
    limit_by_volume,
    system_inputs,
    valve_of,
    valve_variant,
)
from coupling.design import Design, design_toml
from coupling.files.cache import (
    CacheError,
    curve_cache_path,
    load_entry,
    parse_curve,
    parse_state_vtu,
    read_entry,
    remove_entry,
    save_curve,
)
from coupling.files.closing import write_closing_csv, write_valve_times_csv
from coupling.files.gci import closing_gci, closing_kind, load_gci
from coupling.files.membrane import write_membrane_outputs
from coupling.files.response import RESPONSE_CSV, write_response_csv, write_response_outputs
from coupling.files.tables import write_csv
from coupling.files.valve import write_valve_outputs
from coupling.options import RunOptions
from coupling.paper.summary import write_summary
from coupling.plots.closing import closing_figures
from coupling.plots.material import MATERIAL_FIGURES, plot_membrane_band, plot_response_band
from coupling.plots.membrane import membrane_figures
from coupling.plots.picture import membrane_picture, render_contact_pressure
from coupling.plots.pool import FigurePool, named_figure, worth_a_worker
from coupling.plots.response import FIGURES as RESPONSE_FIGURES
from coupling.plots.response import (
    REFERENCE_SUPPLY_FIGURES,
    compliance_curves,
    draw_compliance,
    plot_response_vs_supply,
    reference_supply,
    response_figure_jobs,
    response_figures,
)
from coupling.plots.valve import draw_valve_figures, valve_curves
from coupling.system.closing import DEFINITIONS
from coupling.system.response import ResponseStudy, merge_studies, run_response_study
from coupling.valve_closing import closing_of, closing_section, solve_with_contact, valve_times, with_design_viscosity
from fem.curve import MembraneCurve
from fem.mesh import build_mesh
from pneumact_common.atomic import atomic_copy, atomic_write_json, atomic_write_text, remove_stale_temporaries

log = logging.getLogger(__name__)


class StageFailed(RuntimeError):
    """A stage of the pipeline failed; earlier stages' files are on disk (see run.json)."""


@dataclass
class MembraneStage:
    curve: MembraneCurve
    vtu: Path | None  # deformed full membrane at the last converged load
    mesh_stats: dict
    cached: bool
    seconds: float
    timings: dict = field(default_factory=dict)
    paths: dict = field(default_factory=dict)


def _figures(options: RunOptions, fn, *args, **kwargs) -> dict:
    """``fn(*args, **kwargs)``'s figures: drawn now, or (a run with a figure worker,
    ``options.figure_pool``) queued to the worker: ``{}`` now, the paths when :func:`run` collects them."""
    if options.figure_pool is None:
        return fn(*args, **kwargs)
    options.figure_pool.submit(fn, *args, **kwargs)
    return {}


def _wait_for_figures(options: RunOptions) -> None:
    """Let the figures queued to the worker finish (a stage that draws over one of them does
    so after it)."""
    if options.figure_pool is not None:
        options.figure_pool.wait()


# ---------------------------------------------------------------------------------------------
# valve stage


def valve_stage(design: Design, out_dir: Path | None, options: RunOptions = RunOptions()) -> ValveStage:
    """The valve of :func:`valve_of`, tabulated as Rv(opening, ΔP); writes valve_map.csv + figures."""
    t0 = time.perf_counter()
    stage = valve_of(design)
    if stage.valve_map is None:
        stage.valve_map = stage.valve.table(variant=valve_variant(design), p_atm_pa=design.gas.p_atm_pa)
    if out_dir is not None:
        stage.paths = write_valve_outputs(
            stage.valve_map, out_dir, ri_pa_s_per_m3=stage.ri_pa_s_per_m3, valve=stage.valve
        )
        if options.figures:
            # evaluated here: the worker draws arrays (no scipy to import for the map's interpolant)
            stage.paths.update(
                _figures(
                    options,
                    draw_valve_figures,
                    valve_curves(stage.valve_map),
                    out_dir,
                    ri_pa_s_per_m3=stage.ri_pa_s_per_m3,
                )
            )
    stage.seconds = time.perf_counter() - t0
    return stage


# ---------------------------------------------------------------------------------------------
# membrane stage


def _partial_membrane_csv(out_dir: Path, points) -> None:
    """Stream the converged load steps so far to ``membrane.partial.csv`` (atomic rewrite)."""
    write_csv(
        out_dir / "membrane.partial.csv",
        {
            "dP": ("kPa", [p.dp_pa for p in points]),
            "delta_max": ("µm", [p.delta_max_m for p in points]),
            "delta_max_top": ("µm", [p.delta_max_top_m for p in points]),
            "V": ("nL", [p.swept_volume_m3 for p in points]),
            "newton_iterations": ("-", [p.newton_iterations for p in points]),
        },
        comment="pneumact: converged load steps of a sweep in progress (removed when the sweep completes)",
    )


DIVERGED = "did not converge"


def membrane_stage(
    design: Design, out_dir: Path | None, options: RunOptions = RunOptions(), *, accept_partial: bool = False
) -> MembraneStage:
    """Mesh + FEM sweep of the design's membrane (or the cached curve), then membrane.csv,
    membrane.vtu, the picture and figures. A load step that fails away from a limit point keeps
    the converged steps in ``membrane.partial.csv`` and raises :class:`StageFailed`.

    The cache holds the dimensionless curve of the design's shape (``curve-<key>.npz``, key
    :func:`coupling.build.fem_cache_key`: a design that differs only in E or in uniform size
    reuses it, mapped and resampled by :func:`coupling.build.curve_for_design`) and the deformed
    state of this design at the last converged load (``state-<key>.vtu``, key
    :func:`coupling.build.fem_state_key`, written by :func:`fem.export.write_state_vtu`; a
    mapped curve has no state unless this very design was solved before). Both are read and
    checked through :mod:`coupling.files.cache`: a bad curve or a bad state (a warning names
    it) is regenerated by solving the FEM again; ``options.refresh`` always solves it again,
    replacing whatever is in the cache.

    With ``accept_partial`` (the convergence study) a diverged sweep returns, and caches, the
    curve of its converged steps with ``stop_reason`` starting "did not converge"; without it
    (the main job) such a curve, fresh or cached, raises :class:`StageFailed`.
    """
    t0 = time.perf_counter()
    cache_dir = options.cache_dir
    geometry, settings, material = fem_inputs(design)
    # with a liquid side the curve (contact, Pl, R_liquid) is not a dimensionless one: it is
    # cached as it is, under the design's own key (liquid section included), and never resampled
    as_is = design.liquid.kind != "none"
    key = fem_state_key(design) if as_is else fem_cache_key(design)
    cache_path = curve_cache_path(cache_dir, key) if cache_dir is not None else None
    if cache_dir is not None:
        vtu = Path(cache_dir) / f"state-{fem_state_key(design)}.vtu"
    else:
        vtu = Path(out_dir) / "membrane.vtu" if out_dir is not None else None
    curve = None
    if cache_path is not None:
        # the dimensionless curve of this shape, mapped to the design's E and size (None if it
        # stops short of the design's dp_max: solve again, and keep the longer curve)
        stored = load_entry(cache_path, parse_curve, what="FEM curve", refresh=options.refresh)
        curve = (
            None
            if stored is None
            else (with_design_viscosity(stored, design) if as_is else curve_for_design(stored, design))
        )
        # this design's state: absent is normal for a mapped curve (curve only); bad means solve again
        try:
            if options.refresh:
                remove_entry(vtu)
            read_entry(vtu, parse_state_vtu, what="FEM state")
        except CacheError as exc:
            log.warning("%s; regenerating it (the FEM is solved again)", exc)
            remove_entry(vtu)
            curve = None
    cached = curve is not None
    timings: dict = {}
    if cached:
        mesh_stats = dict(curve.provenance.get("mesh_stats", {}))
    else:
        solved, result, mesh_stats, timings = _solve_membrane(
            design, geometry, settings, material, out_dir, options, accept_partial
        )
        if vtu is not None:
            from fem.export import write_state_vtu  # heavy (scikit-fem)

            if not vtu.is_file():
                remove_entry(vtu)  # a folder in its place
            write_state_vtu(vtu, result.system, result.final_state, field_data={"dP [Pa]": solved.dp_max_pa})
        stored = solved if as_is else dimensionless_curve(solved, design)
        if cache_path is not None:
            save_curve(cache_path, stored)
        # the same path as a cache hit: identical curves
        curve = stored if as_is else curve_for_design(stored, design)
    if cached and not as_is and vtu is not None and not vtu.is_file():
        _map_solved_state(stored, curve, design, vtu)
    if vtu is not None and not vtu.is_file():
        vtu = None  # a mapped curve without its solved state (or an entry from before): curve only
    if curve.stop_reason.startswith(DIVERGED) and not accept_partial:
        raise StageFailed(
            f"membrane FEM{' (cached)' if cached else ''}: {curve.stop_reason}; the curve of the "
            f"converged steps ends at {curve.dp_max_pa / 1e3:.4g} kPa (try another mesh level or a "
            f"lower fem.dp_max_kpa)"
        )
    paths = {}
    if out_dir is not None:
        paths = write_membrane_outputs(curve, out_dir)
        if options.figures:
            paths.update(
                _figures(
                    options,
                    membrane_figures,
                    curve,
                    out_dir,
                    geometry=geometry,
                    young_pa=design.material.young_pa,
                    poisson=design.material.poisson,
                )
            )
        if vtu is not None:
            paths.update(_write_state_outputs(out_dir, vtu, curve, options))
    return MembraneStage(curve, vtu, mesh_stats, cached, time.perf_counter() - t0, timings, paths)


def _map_solved_state(stored, curve, design: Design, vtu: Path) -> None:
    """A mapped curve's deformed state: the state of the design that was solved for the stored
    dimensionless curve (``state-<its key>.vtu`` beside it in the cache), scaled to this
    design's size and modulus (:func:`fem.export.scale_state_vtu`), written to ``vtu``, when
    that state lies at this curve's last pressure (else there is no state: curve only)."""
    solved = dict(stored.provenance.get("solved_for") or {})
    key, young, thickness = solved.get("state_key"), solved.get("young_pa"), solved.get("thickness_m")
    if not key or not young or not thickness:
        return  # an entry from before the solved state was recorded
    src = vtu.with_name(f"state-{key}.vtu")
    end_pa = stored.dp_max_pa * design.material.young_pa  # the solved state's load, mapped
    if not src.is_file() or not math.isclose(end_pa, curve.dp_max_pa, rel_tol=1e-9):
        return
    try:
        read_entry(src, parse_state_vtu, what="FEM state")
        from fem.export import scale_state_vtu  # heavy (scikit-fem)

        scale_state_vtu(
            src,
            vtu,
            length_scale=design.membrane.thickness_m / float(thickness),
            stress_scale=design.material.young_pa / float(young),
        )
    except (CacheError, ValueError) as exc:
        log.warning("the solved state %s cannot be mapped to this design (%s): curve only", src.name, exc)
        remove_entry(vtu)


def build_mesh_with_progress(geometry, settings, options: RunOptions = RunOptions()):
    """:func:`fem.mesh.build_mesh` with its fractional progress shown as a 0-100 bar."""
    with options.progress(100, "mesh") as update:
        done = [0]

        def mesh_progress(frac, msg=""):
            n = int(round(100 * float(frac))) - done[0]
            if n > 0:
                update(n)
                done[0] += n

        mm = build_mesh(geometry, settings, cache_dir=options.cache_dir, progress=mesh_progress)
        mesh_progress(1.0)
    return mm


def mesh_stage(design: Design, out_dir: Path, options: RunOptions = RunOptions()):
    """Build (or reuse) the design's mesh and write it as ``mesh.vtu``; returns (MembraneMesh, path)."""
    import meshio

    geometry, settings, _ = fem_inputs(design)
    mm = build_mesh_with_progress(geometry, settings, options)
    m = mm.mesh
    path = Path(out_dir) / "mesh.vtu"
    fd, tmp = tempfile.mkstemp(prefix=".mesh.", suffix=".vtu", dir=out_dir)  # meshio writes by name
    os.close(fd)
    try:
        meshio.write(tmp, meshio.Mesh(m.p.T, [("tetra", m.t.T)]), file_format="vtu")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return mm, path


def _solve_membrane(design, geometry, settings, material, out_dir, options: RunOptions, accept_partial: bool = False):
    from fem.load_path import LoadStepDidNotConverge  # heavy (scikit-fem)
    from fem.sweep import SweepOptions, pressure_targets, sweep_membrane

    mm = build_mesh_with_progress(geometry, settings, options)
    n_steps = len(pressure_targets(design.fem.dp_max_pa, design.fem.dp_step_pa)) - 1
    provenance = {
        "design_fem_key": design.fem_key(),
        "fem_cache_key": fem_cache_key(design),
        "mesh_level": settings.level,
        "mesh_key": mm.key,
        "mesh_stats": {k: v for k, v in mm.stats.items() if k != "cache_hit"},
        "element": "P2/P1 Taylor-Hood (mixed u-p)",
        "load": design.fem.load,
        "young_pa": design.material.young_pa,
        "poisson": design.material.poisson,
        "material_law": design.material.law,
        "shear_modulus_pa": design.material.shear_modulus_pa,
        "versions": versions(),
    }
    points = []
    partial_csv = out_dir / "membrane.partial.csv" if out_dir is not None else None
    if partial_csv is not None:
        partial_csv.unlink(missing_ok=True)  # an earlier run's

    def on_step(point):
        points.append(point)
        if out_dir is not None and len(points) > 1:
            _partial_membrane_csv(out_dir, points)

    with options.progress(n_steps, "FEM load steps") as update:
        last = [0.0]

        def step_progress(dp_pa):
            # targets are uniform: advance the bar by the targets passed (cutback steps add 0)
            k = int(round(dp_pa / design.fem.dp_max_pa * n_steps)) - int(
                round(last[0] / design.fem.dp_max_pa * n_steps)
            )
            update(max(k, 0), dP=f"{dp_pa / 1e3:.1f} kPa")
            last[0] = dp_pa

        try:
            if design.liquid.kind != "none":  # contact with the liquid side's ceiling (issue 11)
                _, result = solve_with_contact(
                    design, mm, material, on_step=on_step, progress=step_progress, provenance=provenance
                )
            else:
                # the bonded layer: continue past the pressure-controlled end by volume control to
                # the membrane's pressure maximum (issue 11; fem.sweep, benchmarks/bench_bonded_convergence.py)
                result = sweep_membrane(
                    mm,
                    material,
                    SweepOptions(
                        dp_max_pa=design.fem.dp_max_pa,
                        dp_step_pa=design.fem.dp_step_pa,
                        load=design.fem.load,
                        limit_by_volume=limit_by_volume(design),
                    ),
                    progress=step_progress,
                    on_step=on_step,
                    provenance=provenance,
                )
        except LoadStepDidNotConverge as exc:
            partial = getattr(exc, "partial_result", None)
            if accept_partial and partial is not None:
                result = dataclasses.replace(
                    partial, curve=dataclasses.replace(partial.curve, stop_reason=f"{DIVERGED}: {exc}")
                )
                if out_dir is not None:
                    (out_dir / "membrane.partial.csv").unlink(missing_ok=True)
                return result.curve, result, provenance["mesh_stats"], {k: float(v) for k, v in result.timings.items()}
            if partial_csv is not None and partial_csv.is_file():
                kept = (
                    f"the {len(points)} converged load steps (to {points[-1].dp_pa / 1e3:.4g} kPa) are in {partial_csv}"
                )
            elif len(points) > 1:
                kept = f"{len(points)} load steps converged (to {points[-1].dp_pa / 1e3:.4g} kPa); no output folder"
            else:
                kept = (
                    "no load step above 0 kPa converged, so there is no partial curve (check material.young_mpa, "
                    "or try a smaller fem.dp_step_kpa)"
                )
            raise StageFailed(f"membrane FEM: {exc}; {kept}") from exc
    if out_dir is not None:
        (out_dir / "membrane.partial.csv").unlink(missing_ok=True)
    timings = {k: float(v) for k, v in result.timings.items()}
    return result.curve, result, provenance["mesh_stats"], timings


def _write_state_outputs(out_dir: Path, vtu: Path, curve, options: RunOptions) -> dict:
    """membrane.vtu (a copy of the state, for ParaView) and membrane.png (its picture), each
    read and checked before it is copied (:func:`coupling.files.cache.read_entry`)."""
    out = {}
    target = out_dir / "membrane.vtu"
    mesh = read_entry(vtu, parse_state_vtu, what="FEM state")  # just written or just checked
    if vtu.resolve() != target.resolve():
        atomic_copy(vtu, target)
    out["vtu"] = target
    if options.figures:
        # the picture depends on the state only: render it once beside the cached VTU
        cached_png = vtu.with_suffix(".png")
        stale = cached_png.is_file() and cached_png.stat().st_mtime < vtu.stat().st_mtime  # an older state's
        out.update(
            _figures(
                options,
                membrane_picture,
                mesh.points,
                mesh.cells_dict["tetra10"][:, :4],
                mesh.point_data["displacement [m]"],
                cached_png,
                out_dir / "membrane.png",
                title=f"deformed membrane at ΔP = {curve.dp_max_pa / 1e3:.0f} kPa",
                refresh=options.refresh or stale,
            )
        )
        pc = mesh.point_data.get("contact pressure [Pa]")
        if pc is not None:  # a liquid side (issue 11): the closed valve's top face
            out["contact_png"] = out_dir / "membrane_contact.png"
            render_contact_pressure(
                mesh.points,
                mesh.cells_dict["tetra10"][:, :4],
                mesh.point_data["displacement [m]"],
                pc,
                out["contact_png"],
                title=f"top face at P2 = {curve.dp_max_pa / 1e3:.0f} kPa: contact pressure",
            )
    return out


def versions() -> dict:
    """Versions of pneumact, its solvers and libraries, Python and the platform (provenance)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> tuple:
    # looked up once per process: run.json is rewritten after every stage, and each lookup of
    # the installed distributions' metadata took about 10 ms
    def v(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    out = {d: v(d) for d in ("pneumact", "scikit-fem", "gmsh", "numpy", "scipy", "meshio", "pyvista")}
    out["python"] = sys.version.split()[0]
    out["platform"] = platform.platform()
    return tuple(out.items())


# ---------------------------------------------------------------------------------------------
# response stage and the whole run


def response_stage(design: Design, out_dir: Path | None, inputs: tuple, options: RunOptions = RunOptions()):
    """Transients and response times for every opening × supply (× deflation) of the system
    ``inputs`` = (law, flow family, model) of :func:`coupling.build.system_inputs`, written as
    transients.csv, response.csv and figures. Returns (:class:`coupling.system.response.ResponseStudy`, paths).

    With a figure worker (``options.figure_pool``) the figures are queued as soon as what they
    show is computed: the compliance figure before the transients, the four figures of the
    reference supply (:data:`coupling.plots.response.REFERENCE_SUPPLY_FIGURES`) once its cases,
    computed first, are done, the supply figure at the end."""
    law, family, model = inputs
    op = design.operation
    directions = ("inflate", "deflate") if op.deflate else ("inflate",)
    n = len(op.openings) * len(op.supplies_pa) * len(directions)
    pool = options.figure_pool if out_dir is not None and options.figures else None
    submitted: set[str] = set()

    def submit(study, names) -> None:
        """The figures ``names`` of ``study`` to the worker, one job each (arrays and labels
        only: coupling.plots.response.response_figure_jobs)."""
        for name, fn, args, kwargs in response_figure_jobs(study, out_dir):
            if name in names and name not in submitted:
                pool.submit(named_figure, name, fn, *args, **kwargs)
                submitted.add(name)

    def study_of(supplies, update):
        return run_response_study(
            law,
            family,
            model,
            op.openings,
            supplies,
            directions=directions,
            target_deflection_m=op.target_deflection_m,
            release_deflection_m=op.release_deflection_m,
            progress=update,
        )

    with options.progress(n, "transients") as update:
        if pool is None or len(set(op.supplies_pa)) != len(op.supplies_pa):
            study = study_of(op.supplies_pa, update)
        else:
            # the worker draws while the transients run: the compliance figure needs the law
            # only, four more the reference supply's cases only, computed first (each case is
            # computed on its own: the same study as one pass over all supplies)
            pool.submit(
                named_figure,
                "compliance_png",
                draw_compliance,
                compliance_curves(law, model),
                Path(out_dir) / RESPONSE_FIGURES["compliance_png"],
            )
            submitted.add("compliance_png")
            ref = reference_supply(op.supplies_pa)
            first = study_of([ref], update)
            submit(first, REFERENCE_SUPPLY_FIGURES)
            rest = [p for p in op.supplies_pa if p != ref]
            parts = [first, study_of(rest, update)] if rest else [first]
            study = merge_studies(parts, op.openings, op.supplies_pa, directions)
    paths = {}
    if out_dir is not None:
        paths = write_response_outputs(study, out_dir)
        if options.figures:
            if pool is None:
                paths.update(response_figures(study, out_dir))
            else:
                submit(study, RESPONSE_FIGURES)  # those not drawn yet
    return study, paths


def _valve_time_columns(study, rows: list[dict]) -> dict:
    """response.csv's ``t_close [ms]`` (inflation rows) and ``t_open [ms]`` (deflation rows)."""
    vt = {(r["opening"], r["supply_pa"]): r for r in rows}
    return {
        "t_close": (
            "ms",
            [
                vt.get((c.opening, c.supply_pa), {}).get("t_close_s") if c.direction == "inflate" else None
                for c in study.cases
            ],
        ),
        "t_open": (
            "ms",
            [
                vt.get((c.opening, c.supply_pa), {}).get("t_open_s") if c.direction == "deflate" else None
                for c in study.cases
            ],
        ),
    }


def closing_stage(
    design: Design, out_dir: Path, curve, study, options: RunOptions = RunOptions(), gci: dict | None = None
) -> tuple[dict, str]:
    """closing.csv (touch / seal / hydraulic closing pressures, with their GCI from the level's
    stored band ``gci`` of a ``pneumact converge`` study), valve_times.csv and response.csv
    with t_close / t_open per opening and supply, of a design with a liquid side; returns the
    paths and the summary's "Valve closing" section."""
    closing = closing_of(design, curve)
    rows = valve_times(design, closing, study)
    bands = {name: closing_gci(gci, name) for name in DEFINITIONS + ("leak_area",)}
    bands = {k: v for k, v in bands.items() if v is not None}
    kinds = {name: closing_kind(gci, name) for name in bands}
    _wait_for_figures(options)  # its figures come after the queued ones
    paths = {
        "closing": write_closing_csv(out_dir / "closing.csv", closing, design.liquid.pressure_pa, bands, kinds),
        "valve_times": write_valve_times_csv(out_dir / "valve_times.csv", rows),
        "response_csv": write_response_csv(study, out_dir / RESPONSE_CSV, _valve_time_columns(study, rows)),
    }
    if options.figures:
        paths.update(
            closing_figures(
                curve,
                closing,
                out_dir,
                liquid_pressure_pa=design.liquid.pressure_pa,
                closed_ratio=design.liquid.closed_ratio,
            )
        )
    return paths, closing_section(design, curve, closing, rows, bands if gci is not None else None, kinds)


def band_stage(
    design: Design,
    out_dir: Path | None,
    curve: MembraneCurve,
    valve: ValveStage,
    study: ResponseStudy,
    band: ModulusBand,
    options: RunOptions = RunOptions(),
) -> BandResult:
    """The material band (:mod:`coupling.band`): the curves at both ends of ``band`` by exact
    scaling of ``curve`` where that is exact (no FEM solve), else one FEM sweep per end (the
    membrane stage of each end's design, cached under its own key); the response study on each;
    with a liquid side the closing pressures and t_close / t_open of each end; response.csv
    rewritten with the band columns (and, with a liquid side, t_close / t_open and their bands);
    the shaded-band figures."""
    n = 2 * len(study.cases)
    _wait_for_figures(options)  # it redraws the membrane and response-vs-supply figures with the band

    def solve_curve(end):
        st = membrane_stage(end, None, options)
        return st.curve, st.cached

    with options.progress(n, "material band") as update:
        result = band_studies(design, curve, valve, study, band, progress=update, solve_curve=solve_curve)
    extra = {}
    if design.liquid.kind != "none":
        result.closings = {k: closing_of(design, c) for k, c in result.curves.items()}
        result.valve_times = {k: valve_times(design, result.closings[k], result.studies[k]) for k in result.curves}
        extra.update(_valve_time_columns(study, result.valve_times["nominal"]))
    extra.update({k: ("ms", v) for k, v in band_columns(result.studies).items()})
    if result.valve_times:
        extra.update({k: ("ms", v) for k, v in valve_time_band_columns(study, result.valve_times).items()})
    if out_dir is not None:
        result.paths = {"response_csv": write_response_csv(study, Path(out_dir) / RESPONSE_CSV, extra)}
        if options.figures:
            result.paths["membrane_band_png"] = plot_membrane_band(
                curve,
                {k: result.curves[k] for k in ("low", "high")},
                band,
                Path(out_dir) / MATERIAL_FIGURES["membrane_band_png"],
                exact=result.exact,
            )
            result.paths["response_band_png"] = plot_response_band(
                result.studies, band, Path(out_dir) / MATERIAL_FIGURES["response_band_png"]
            )
            # the band where people look: shaded in the membrane and response-vs-supply figures
            geometry, _, _ = fem_inputs(design)
            result.paths.update(
                membrane_figures(
                    curve,
                    out_dir,
                    geometry=geometry,
                    young_pa=design.material.young_pa,
                    poisson=design.material.poisson,
                    band=({k: result.curves[k] for k in ("low", "high")}, band.description),
                )
            )
            if any(c.direction == "inflate" and c.times is not None for c in study.cases):
                result.paths["supply_png"] = plot_response_vs_supply(
                    study,
                    Path(out_dir) / RESPONSE_FIGURES["supply_png"],
                    band=({k: result.studies[k] for k in ("low", "high")}, band.description),
                )
    return result


@dataclass
class RunResult:
    out_dir: Path
    stages: dict
    paths: dict
    membrane: MembraneStage | None = None
    valve: ValveStage | None = None
    response: ResponseStudy | None = None
    gci: dict | None = None
    band: BandResult | None = None


def run(design: Design, out_dir: Path, options: RunOptions = RunOptions()) -> RunResult:
    """The main job (``pneumact run``): every stage, the summary and run.json.

    Each stage's files are written when it finishes. If a stage fails, ``run.json`` records
    which one and why (the stages before it are complete on disk) and :class:`StageFailed`
    is raised with a one-line message.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for folder in (out_dir, options.cache_dir):  # what a killed run (SIGKILL) left behind
        if folder is not None:
            remove_stale_temporaries(folder)
    t_start = time.perf_counter()
    res = RunResult(out_dir, {}, {})
    atomic_write_text(out_dir / "design.toml", design_toml(design))
    res.paths["design"] = out_dir / "design.toml"
    pool = None
    if options.figures and options.figure_process and options.figure_pool is None and worth_a_worker():
        pool = FigurePool()  # the figures are drawn on the other core while the stages compute
        options = dataclasses.replace(options, figure_pool=pool)

    def remove_own_temporaries() -> None:
        if pool is not None:  # its unfinished temporaries then belong to a dead process
            pool.close(kill=True)
        for folder in (out_dir, options.cache_dir):
            if folder is not None:
                remove_stale_temporaries(folder, own=True)

    def stage(name: str, fn):
        t0 = time.perf_counter()
        try:
            value = fn()
        except BaseException as exc:
            res.stages[name] = {
                "status": "failed",
                "error": f"{type(exc).__name__}: {exc}",
                "seconds": time.perf_counter() - t0,
            }
            _write_run_json(res, design, time.perf_counter() - t_start)
            if isinstance(exc, KeyboardInterrupt):  # the run ends here: leave no temporary behind
                remove_own_temporaries()
            if isinstance(exc, (KeyboardInterrupt, StageFailed)):
                raise
            if isinstance(exc, Exception):
                raise StageFailed(
                    f"stage `{name}` failed: {exc} (finished stages are in {out_dir}; see run.json)"
                ) from exc
            raise
        res.stages[name] = {"status": "done", "seconds": time.perf_counter() - t0}
        _write_run_json(res, design, time.perf_counter() - t_start)  # what is done is on record
        return value

    def stages() -> None:
        needs_fem = design.system.membrane_law == "fem"
        if needs_fem:
            res.membrane = stage("membrane", lambda: membrane_stage(fem_design_for_band(design), out_dir, options))
            res.stages["membrane"]["cached"] = res.membrane.cached
            res.paths.update(res.membrane.paths)
            res.gci = load_gci(options.cache_dir, gci_key(design), design.fem.level)
        res.valve = stage("valve", lambda: valve_stage(design, out_dir, options))
        res.paths.update(res.valve.paths)
        curve = res.membrane.curve if res.membrane is not None else None
        inputs = stage("compliance", lambda: system_inputs(design, curve, res.valve))
        res.response, paths = stage("response", lambda: response_stage(design, out_dir, inputs, options))
        res.paths.update(paths)
        sections: tuple[str, ...] = ()
        if design.liquid.kind != "none" and curve is not None:
            paths, section = stage(
                "closing", lambda: closing_stage(design, out_dir, curve, res.response, options, res.gci)
            )
            res.paths.update(paths)
            sections = (section,)
        band = modulus_band(design.material)
        if band is not None and curve is not None:  # after closing: its response.csv adds the band columns
            res.band = stage("band", lambda: band_stage(design, out_dir, curve, res.valve, res.response, band, options))
            res.stages["band"].update(
                fem_solves=res.band.fem_solves,
                fem_solves_cached=res.band.fem_cached,
                exact_scaling=res.band.exact,
                why=res.band.exact_reason,
            )
            res.paths.update(res.band.paths)
        res.paths["summary"] = stage(
            "summary",
            lambda: write_summary(
                design,
                out_dir,
                curve,
                gci=res.gci,
                band=res.band,
                sections=sections,
                valve=res.valve,
                study=res.response,
            ),
        )
        if pool is not None:
            res.paths.update(stage("figures", pool.wait))  # drawn by the worker meanwhile

    try:
        stages()
    except StageFailed:
        if pool is not None:  # the figures of the stages that finished are completed
            try:
                pool.wait()
            except Exception:  # noqa: BLE001 - the stage's own failure is the one reported
                pass
        raise
    except KeyboardInterrupt:
        if not any(st.get("status") == "failed" for st in res.stages.values()):
            # the interrupt landed between two stages (one on record, the next not begun):
            # run.json still says where the run ended
            last = next(reversed(res.stages), None)
            res.stages["interrupted"] = {
                "status": "failed",
                "seconds": 0.0,
                "error": f"KeyboardInterrupt: between stages, after `{last}`",
            }
            _write_run_json(res, design, time.perf_counter() - t_start)
            remove_own_temporaries()
        raise
    finally:
        if pool is not None:
            pool.close(kill=True)  # nothing is left running by now, unless the run failed
    _write_run_json(res, design, time.perf_counter() - t_start)
    res.paths["run_json"] = out_dir / "run.json"
    for folder in (out_dir, options.cache_dir):
        # once more at the end: the figure worker of a run killed just before this one started
        # (SIGKILL) outlives it by up to its parent-watch period, so its last temporary could not
        # be told stale at the start (seen once in the kill series [valve-map-SIGKILL])
        if folder is not None:
            remove_stale_temporaries(folder)
    return res


def _write_run_json(res: RunResult, design: Design, seconds: float) -> None:
    info = {
        "design": design.to_dict(),
        "design_fem_key": design.fem_key(),
        "versions": versions(),
        "stages": res.stages,
        "total_seconds": seconds,
        "files": {k: str(Path(v).name) for k, v in res.paths.items() if isinstance(v, (str, Path))},
    }
    if res.gci is not None:
        info["gci"] = res.gci
    elif res.membrane is not None:
        info["gci"] = "not available: run `pneumact converge` (it stores the GCI of each level for later runs)"
    if res.membrane is not None:
        c = res.membrane.curve
        info["membrane"] = {
            "mesh_stats": res.membrane.mesh_stats,
            "cached": res.membrane.cached,
            "fem_timings_s": res.membrane.timings,
            "stop_reason": c.stop_reason,
            "limit_pressure_pa": c.limit_pressure_pa,
            "dp_max_reached_pa": c.dp_max_pa,
        }
    atomic_write_json(res.out_dir / "run.json", info)
