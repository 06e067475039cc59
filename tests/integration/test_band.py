"""The material band end to end: on the tiny design a zero-width band gives the point answer exactly, and the
band's end computed by scaling agrees with a run made at that modulus; a plane with a liquid
pressure (tiny_plane.toml with the plane 30 µm up, out of reach: the cheap sweep without contact;
P_l = 2 kPa, level 0) does not scale, so each end is its own FEM solve under its own key, and the
stiff end is the run of the design at that E (same cache entry, same numbers)."""

import json

import numpy as np
import pytest
from _paths import DATA

from coupling.commands import main
from coupling.files import tables

TINY = (DATA / "tiny.toml").read_text()


def _run(root, name, band):
    design = root / f"{name}.toml"
    design.write_text(TINY.replace('name = "tiny"', f'name = "{name}"') + f"\n[material]\nyoung_mpa = {band}\n")
    out = root / name
    assert main(["run", "--design", str(design), "--out", str(out), "--cache", str(root / "cache"), "-q"]) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("band")
    return _run(root, "zero", "{low = 0.75, high = 0.75}"), _run(root, "wide", "{low = 0.75, high = 1.5}")


def _col(out, name):
    t = tables.read_csv(out / "response.csv")
    return np.array([np.nan if c == "" else float(c) for c in t[name][1]])


def test_zero_width_band_is_the_point_answer_exactly(runs):
    zero, _ = runs
    for m in ("T63", "t90", "t97", "t_target"):
        point = _col(zero, m)
        np.testing.assert_array_equal(_col(zero, f"{m}_band_low"), point)
        np.testing.assert_array_equal(_col(zero, f"{m}_band_high"), point)
    text = (zero / "summary.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| δmax at the supply P1 = 40 kPa"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == cells[2] == cells[3] and cells[4] == f"{cells[1].split()[0]}–{cells[1]}"
    assert "Inverse fit of our FEM to the bulge-test fit (eq 12)" in text


def test_band_end_by_scaling_matches_a_run_at_that_modulus(runs):
    zero, wide = runs
    low = _col(wide, "T63_band_low"), _col(wide, "t97_band_low")
    high = _col(wide, "T63_band_high"), _col(wide, "t97_band_high")
    point = _col(zero, "T63"), _col(zero, "t97")  # E = 0.75 MPa, its own FEM solve
    nominal = _col(wide, "T63"), _col(wide, "t97")  # E = 1.125 MPa
    for lo, hi, p, n in zip(low, high, point, nominal):
        ok = np.isfinite(p)
        assert ok.sum() >= 2
        assert np.all(lo[ok] <= n[ok]) and np.all(n[ok] <= hi[ok])
        # softer membrane = larger compliance = slower: E = 0.75 is the slow end of the band
        np.testing.assert_allclose(hi[ok], p[ok], rtol=2e-3)
    for png in ("membrane_band.png", "response_band.png"):
        assert (wide / png).stat().st_size > 1000


# The material band's closing pressures and t_close / t_open through the pipeline.
#
# - A channel design on a contact curve made by hand (P_l = 0, first contact above the penalty
#   floor: the exact scaling applies): the band stage's closing pressures are the nominal ones ×
#   E/E_nom, response.csv keeps t_close / t_open and gets their bands, a softer membrane closes
#   sooner and reopens later, and a zero-width band is the point answer exactly.
# - A plane with a liquid pressure (tiny_plane.toml with the plane 30 µm up, out of reach: the
#   cheap sweep without contact; P_l = 2 kPa, level 0): the curve does not scale, so each end is
#   its own FEM solve under its own key; the stiff end is the run of the design at that E (same
#   cache entry, same numbers).


@pytest.fixture(scope="module")
def plane_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("plane_band")
    base = (DATA / "tiny_plane.toml").read_text(encoding="utf-8").replace("depth_um = 8", "depth_um = 30")
    outs = {}
    for name, young in (("point", "0.9"), ("band", "{low = 0.6, high = 0.9}")):
        f = root / f"{name}.toml"
        f.write_text(
            base.replace('name = "tiny_plane"', f'name = "{name}"') + f"\n[material]\nyoung_mpa = {young}\n",
            encoding="utf-8",
        )
        out = root / name
        assert (
            main(["run", "--design", str(f), "--out", str(out), "--cache", str(root / "cache"), "-q", "--no-figures"])
            == 0
        )
        outs[name] = out
    return outs


def test_a_liquid_pressure_makes_each_end_an_fem_solve(plane_runs):
    run = json.loads((plane_runs["band"] / "run.json").read_text(encoding="utf-8"))
    st = run["stages"]["band"]
    assert st["exact_scaling"] is False and "P_l = 2 kPa" in st["why"]
    assert st["fem_solves"] == 2 and st["fem_solves_cached"] == 1  # E = 0.9 MPa: the point run's entry
    dp = tables.column_si(tables.read_csv(plane_runs["band"] / "membrane.csv"), "dP", allowed_units=("kPa",))
    assert dp[-1] == pytest.approx(15e3)  # the nominal sweep is not extended: each end has its own
    text = (plane_runs["band"] / "summary.md").read_text(encoding="utf-8")
    row = next(line for line in text.splitlines() if line.startswith("| δmax at the supply P1 = 15 kPa"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    m = tables.read_csv(plane_runs["point"] / "membrane.csv")
    point = tables.column_si(m, "delta_max", allowed_units=("µm",))[-1]  # at 15 kPa, E = 0.9 MPa
    assert cells[3] == f"{point * 1e6:.4g} µm"  # the stiff end is the run at E = 0.9 MPa
    lo, hi = (float(x) for x in cells[4].split(" ")[0].split("–"))
    assert hi == float(cells[2].split()[0]) > float(cells[1].split()[0]) > lo == float(cells[3].split()[0])
    assert "closing pressure (touch)" not in text  # out of reach at every E
    assert "The band cost 2 extra FEM solves (1 in this run, 1 from the cache" in text
