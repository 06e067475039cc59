"""The pipeline of ``pneumact run``: every stage, the summary and run.json.

mesh and FEM sweep → valve map → compliance law → transients for every opening × supply → response
times (→ the valve closing, the material band) → summary.md, in ``results/<name>/``. Each stage
writes its own files (atomically) as soon as it finishes, so a failure part-way keeps everything
finished so far; :func:`run` records each stage's status and time in ``run.json`` whatever happens,
then re-raises. The stages and the files: docs/commands.md.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

from coupling.build import ValveStage, gci_key, system_inputs
from coupling.commands.run.band_stage import band_stage
from coupling.commands.run.closing_stage import closing_stage
from coupling.design import Design, design_toml
from coupling.files.gci import load_gci
from coupling.options import RunOptions
from coupling.paper.summary import write_summary
from coupling.plots.pool import FigurePool, worth_a_worker
from coupling.stages import StageFailed
from coupling.stages.band import BandResult, fem_design_for_band, modulus_band
from coupling.stages.membrane import MembraneStage, membrane_stage
from coupling.stages.response import response_stage
from coupling.stages.valve import valve_stage
from coupling.stages.versions import versions
from coupling.system.response import ResponseStudy
from pneumact_common.atomic import atomic_write_json, atomic_write_text, remove_stale_temporaries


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
        # be told stale at the start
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
