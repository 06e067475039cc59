"""The material band end to end on the tiny design: a zero-width band gives the point answer
exactly, and the band's end computed by scaling agrees with a run made at that modulus."""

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
