"""`pneumact run` with a liquid side end to end on a tiny doormat: membrane.csv's
contact columns, closing.csv, the t_close / t_open columns and the summary section."""

import numpy as np
import pytest
from _paths import DATA

from coupling.commands import main
from coupling.files import tables

TINY = DATA / "tiny_plane.toml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("plane")
    out = root / "out"
    assert (
        main(["run", "--design", str(TINY), "--out", str(out), "--cache", str(root / "cache"), "-q", "--no-figures"])
        == 0
    )
    return out


def test_contact_columns_and_closing_table(run_dir):
    m = tables.read_csv(run_dir / "membrane.csv")
    area = tables.column_si(m, "contact_area", allowed_units=("µm²",))
    pen = tables.column_si(m, "penetration_max", allowed_units=("µm",))
    pc = tables.column_si(m, "contact_pressure_max", allowed_units=("kPa",))
    assert area[0] == 0 and area[-1] > 0 and np.all(pen <= 5e-3 * 8e-6)
    assert pc[-1] > 2e3  # the ceiling carries at least the liquid pressure where it touches
    text = (run_dir / "closing.csv").read_text(encoding="utf-8")
    assert "definition,dP [kPa],P2 [kPa],GCI [%],leak_area [µm²],note" in text
    touch = [line for line in text.splitlines() if line.startswith("touch,")][0].split(",")
    assert float(touch[2]) - float(touch[1]) == pytest.approx(2.0)  # P2 − dP = Pl
    r = tables.read_csv(run_dir / "response.csv")
    assert r["t_close"][0] == "ms" and r["t_open"][0] == "ms"
    assert "## Valve closing" in (run_dir / "summary.md").read_text(encoding="utf-8")
