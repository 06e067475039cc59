"""The closing stage of ``pneumact run`` (a design with a liquid side): closing.csv, valve_times.csv and
response.csv with t_close / t_open."""

from __future__ import annotations

from pathlib import Path

from coupling.design import Design
from coupling.files.closing import write_closing_csv, write_valve_times_csv
from coupling.files.gci import closing_gci, closing_kind
from coupling.files.response import RESPONSE_CSV, write_response_csv
from coupling.options import RunOptions
from coupling.plots.closing import closing_figures
from coupling.stages.closing import closing_of, closing_section, valve_times
from coupling.stages.figures import wait_for_figures
from coupling.system.closing import DEFINITIONS


def valve_time_columns(study, rows: list[dict]) -> dict:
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
    wait_for_figures(options)  # its figures come after the queued ones
    paths = {
        "closing": write_closing_csv(out_dir / "closing.csv", closing, design.liquid.pressure_pa, bands, kinds),
        "valve_times": write_valve_times_csv(out_dir / "valve_times.csv", rows),
        "response_csv": write_response_csv(study, out_dir / RESPONSE_CSV, valve_time_columns(study, rows)),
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
