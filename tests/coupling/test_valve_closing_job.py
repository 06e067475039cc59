"""`pneumact run` with a liquid side (issue 11) end to end on a tiny doormat: membrane.csv's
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


def test_valve_times_and_a_liquid_pressure_above_every_supply():
    """t_close / t_open are the crossings of P2_close = Pl + ΔP_hydraulic; with Pl ≥ a supply
    the valve never closes there: said so in the note, not an error."""
    from types import SimpleNamespace

    from coupling.design import design_from_mapping
    from coupling.stages.closing import valve_times
    from coupling.system.closing import ClosingPressures

    t = np.linspace(0.0, 1e-2, 101)
    up = SimpleNamespace(t_s=t, p2_gauge_pa=60e3 * (1 - np.exp(-t / 2e-3)))
    down = SimpleNamespace(t_s=t, p2_gauge_pa=60e3 * np.exp(-t / 2e-3))
    cases = [
        SimpleNamespace(opening=1.0, supply_pa=60e3, direction="inflate", transient=up),
        SimpleNamespace(opening=1.0, supply_pa=60e3, direction="deflate", transient=down),
        SimpleNamespace(opening=1.0, supply_pa=20e3, direction="inflate", transient=up),
    ]

    def case(s, p, d):  # as ResponseStudy.case: KeyError for a case not simulated
        found = [c for c in cases if (c.opening, c.supply_pa, c.direction) == (s, p, d)]
        if not found:
            raise KeyError(d)
        return found[0]

    study = SimpleNamespace(cases=cases, case=case)
    design = design_from_mapping({"liquid": {"kind": "channel", "pressure_kpa": 25}})
    closing = ClosingPressures(touch_pa=5e3, seal_pa=None, hydraulic_pa=5e3, leak_area_m2=None, notes={})
    rows = valve_times(design, closing, study)  # P2_close = 30 kPa: half of the 60 kPa step
    r60 = next(r for r in rows if r["supply_pa"] == 60e3)
    assert r60["t_close_s"] == pytest.approx(2e-3 * np.log(2), rel=2e-3)
    assert r60["t_open_s"] == pytest.approx(2e-3 * np.log(2), rel=2e-3)
    r20 = next(r for r in rows if r["supply_pa"] == 20e3)
    assert r20["t_close_s"] is None and "Pl ≥ supply" in r20["note"]
