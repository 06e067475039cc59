"""Valve-closing outputs of a design sweep (issue 11's valve in `pneumact sweep`): the closing
pressures, the leak area and t_close / t_open of every point with a liquid side.

- Physics: a neo-Hookean membrane against a rigid surface is similar under E → kE with every
  pressure (steps, range, liquid pressure, supply) scaled by k, so the closing pressure of two
  independent FEM solves (no cache, no curve mapping) scales by k exactly, to the solver's tolerance.
- examples/pushup_thickness_sweep.toml, coarse: the sweep's outputs are the same as ``pneumact
  run``'s closing.csv and valve_times.csv of the point's design (the FEM curve shared through the
  cache), and a rounded channel's touch carries the note that it is a mesh artefact.
Coarse: mesh level 0 and short sweeps (about 7 s and 22 s of FEM).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from _paths import DATA, ROOT

from coupling.commands import main
from coupling.commands.sweep.run import run_sweep
from coupling.commands.sweep.sampling import generate_points
from coupling.commands.sweep.spec import load_study, study_from_mapping
from coupling.design import design_toml
from coupling.files.tables import column_si, read_csv
from coupling.options import RunOptions


def _write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_closing_pressure_of_independent_solves_scales_with_the_modulus(tmp_path):
    """The doormat (a plane 8 µm above the membrane, P_l = 2 kPa): halving E and every pressure
    halves the touch pressure; t_close exists where the supply passes P_l + ΔP_touch."""
    (tmp_path / "plane.toml").write_text((DATA / "tiny_plane.toml").read_text(encoding="utf-8"), encoding="utf-8")
    study = _write(
        tmp_path / "study.toml",
        """
        name = "modulus"
        sampling = "list"
        [base]
        design = "plane.toml"
        [axes]
        "material.young_mpa" = [0.75, 0.375]
        "fem.dp_max_kpa" = [15, 7.5]
        "fem.dp_step_kpa" = [5, 2.5]
        "liquid.pressure_kpa" = [2, 1]
        "operation.supply_kpa" = [15, 7.5]
    """,
    )
    res = run_sweep(load_study(study), tmp_path / "out", RunOptions(cache_dir=None, figures=False), serial=True)
    assert res.n_ok == 2, [r["error"] for r in res.records.values()]
    by_e = {r["inputs"]["material.young_mpa"]: r for r in res.records.values()}
    full, half = by_e[0.75]["outputs"], by_e[0.375]["outputs"]
    assert full["dp_touch_pa"] is not None and 2e3 < full["dp_touch_pa"] < 13e3
    assert half["dp_touch_pa"] == pytest.approx(0.5 * full["dp_touch_pa"], rel=1e-6)
    assert half["delta_max_at_supply_m"] == pytest.approx(full["delta_max_at_supply_m"], rel=1e-6)
    for o in (full, half):  # a plane has no channel: no seal, no hydraulic pressure, no leak
        assert o["dp_seal_pa"] is None and o["dp_hydraulic_pa"] is None and o["leak_area_m2"] is None
        assert o["t_close_s"] is not None and o["t_open_s"] is not None and o["t_close_s"] > 0
    notes = by_e[0.75]["notes"]
    assert notes["dP_seal"] == notes["dP_hydraulic"] == "defined for a channel only"
    table = read_csv(tmp_path / "out" / "sweep.csv")
    assert table["dP_touch"][0] == "kPa" and table["t_close"][0] == "ms" and table["leak_area"][0] == "µm²"
    assert column_si(table, "dP_touch", allowed_units=("kPa",))[0] == pytest.approx(full["dp_touch_pa"], rel=1e-9)


#: Every study file among the examples (examples/ also holds design and network files).
STUDIES = sorted(p for p in (ROOT / "examples").glob("*.toml") if "[axes]" in p.read_text(encoding="utf-8"))


def test_the_study_examples_are_listed():
    assert [p.stem for p in STUDIES] == ["pushup_thickness_sweep"]


@pytest.fixture(scope="module")
def channel(tmp_path_factory):
    """examples/pushup_thickness_sweep.toml, coarse: one thickness (the example valve's 10 µm),
    the membrane over 120 µm of the control channel instead of 300 µm, level 0 to 7.5 kPa (past
    first contact and the hydraulic closing); then `pneumact run` of the point's design with the
    same cache (its FEM curve is read, not solved again)."""
    import tomllib

    root = tmp_path_factory.mktemp("channel")
    (path,) = STUDIES
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    base = data["base"]
    base["membrane"] = {**base.get("membrane", {}), "length_um": 120}
    base["chamber"] = {**base.get("chamber", {}), "length_um": 120}
    base["fem"] = {**base.get("fem", {}), "level": 0, "dp_max_kpa": 7.5, "dp_step_kpa": 2.5}
    base["operation"] = {**base.get("operation", {}), "openings": [1.0], "supplies_kpa": [7.5]}
    data["axes"] = {"membrane.thickness_um": [10]}
    spec = study_from_mapping(data, source=str(path), base_dir=path.parent, default_name=path.stem)
    cache = root / "cache"
    res = run_sweep(spec, root / "sweep", RunOptions(cache_dir=cache), serial=True)
    (point,) = generate_points(spec)
    (root / "valve.toml").write_text(design_toml(point.design), encoding="utf-8")
    assert (
        main(
            [
                "run",
                "--design",
                str(root / "valve.toml"),
                "--out",
                str(root / "run"),
                "--cache",
                str(cache),
                "-q",
                "--no-figures",
            ]
        )
        == 0
    )
    return spec, res, root


def test_sweep_closing_outputs_are_those_of_the_main_job(channel):
    _, res, root = channel
    (rec,) = res.records.values()
    assert rec["status"] == "ok", rec["error"]
    o, notes = rec["outputs"], rec["notes"]
    rows = {r["definition"]: r for r in _rows(root / "run" / "closing.csv")}
    for name in ("touch", "hydraulic"):
        assert o[f"dp_{name}_pa"] == pytest.approx(float(rows[name]["dP [kPa]"]) * 1e3, rel=1e-5)
    assert o["dp_touch_pa"] < o["dp_hydraulic_pa"] < 7.5e3
    assert "mesh artefact" in notes["dP_touch"]
    # not sealed at 7.5 kPa: no seal pressure, and the open area left is the leak area
    assert o["dp_seal_pa"] is None and "does not seal up to P2 = 7.5 kPa" in notes["dP_seal"]
    assert o["leak_area_m2"] == pytest.approx(float(rows["seal"]["leak_area [µm²]"]) * 1e-12, rel=1e-5)
    (vt,) = _rows(root / "run" / "valve_times.csv")
    assert o["t_close_s"] == pytest.approx(float(vt["t_close [ms]"]) * 1e-3, rel=1e-5)  # the CSV: 6 digits
    assert o["t_open_s"] == pytest.approx(float(vt["t_open [ms]"]) * 1e-3, rel=1e-5)
    assert o["fem_gci_hydraulic"] is None  # no convergence study of this membrane


def test_sweep_figure_has_the_closing_panel(channel, tmp_path):
    from coupling.plots.sweep import plot_sweep

    spec, res, _ = channel
    paths = plot_sweep(spec, generate_points(spec), res.records, tmp_path)
    (png,) = paths.values()
    from PIL import Image

    with Image.open(png) as im:  # three panels: wider than the two-panel figure's 11 × 4.2 in
        w, h = im.size
    assert w / h > 3.0


def _rows(path: Path) -> list[dict]:
    import csv

    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    return list(csv.DictReader(lines))
