"""response.csv / transients.csv / figures (coupling/files/response.py, coupling/plots/response.py): headers with units
that parse back, SI round trip, "not reached" as empty cells with the reason, errors kept."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from coupling.build import system_model_of
from coupling.design import preset
from coupling.files.response import write_response_outputs
from coupling.files.tables import column_si, read_csv
from coupling.plots.response import response_figures
from coupling.system.compliance import AnalyticLaw, FemCurveLaw, LinearFitLaw
from coupling.system.flow import FlowFamily
from coupling.system.response import run_response_study
from fem.curve import MembraneCurve

PAPER_MODEL = system_model_of(preset("paper"))  # model (i): frozen C, no gas, linear flow (physics.md §3.3)
PHYSICAL_MODEL = system_model_of(preset())

RW = {0.5: 6e13, 1.0: 3e13}
MODEL = replace(PAPER_MODEL, frozen_compliance=False, start_pressure_pa=0.0, n_output=21)


def _study(law, supplies=(50e3, 90e3)):
    return run_response_study(law, FlowFamily.linear(RW), MODEL, openings=(0.5, 1.0), supplies_pa=supplies)


def test_csvs_round_trip_and_mark_not_reached(tmp_path):
    law = LinearFitLaw()
    study = _study(law)
    paths = write_response_outputs(study, tmp_path)
    tab = read_csv(paths["response_csv"])
    assert [f"{n} [{u}]" if u else n for n, (u, _) in tab.items()][:7] == [
        "opening [-]",
        "P1 [kPa]",
        "direction",
        "T63 [ms]",
        "t90 [ms]",
        "t97 [ms]",
        "t_target [ms]",
    ]
    assert len(tab["direction"][1]) == 8  # 2 openings × 2 supplies × 2 directions
    # T63 = Rw C for this constant-C law, in ms in the file and back in SI
    rc = {s: rw * law.compliance_m3_per_pa(1.0) for s, rw in RW.items()}
    t63 = column_si(tab, "T63")
    op = column_si(tab, "opening")
    np.testing.assert_allclose(t63, [rc[s] for s in op], rtol=1e-6)
    # 100 µm needs 77.9 kPa: not reached at 50 kPa -> empty cell and a reason
    cells = tab["t_target"][1]
    p1 = column_si(tab, "P1")
    dirs = tab["direction"][1]
    for i, (p, d) in enumerate(zip(p1, dirs)):
        if d == "inflate" and p == 50e3:
            assert cells[i] == "" and "needs ΔP = 77.88 kPa ≥ supply 50 kPa" in tab["note"][1][i]
        elif d == "inflate":
            assert float(cells[i]) * 1e-3 == pytest.approx(-rc[op[i]] * math.log(1 - 77.88162e3 / p), rel=1e-5)
    tr = read_csv(paths["transients_csv"])
    assert len(tr["t"][1]) == sum(c.transient.t_s.size for c in study.cases)
    assert tr["delta_max"][0] == "µm" and tr["Q"][0] == "µL/min"


def test_failed_cases_are_rows_with_the_error(tmp_path):
    dp = np.linspace(0, 60e3, 13)
    law = FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=1.284e-9 * dp, swept_volume_m3=8.56e-17 * dp))
    study = _study(law)
    paths = write_response_outputs(study, tmp_path)
    tab = read_csv(paths["response_csv"])
    p1 = column_si(tab, "P1")
    for i, p in enumerate(p1):
        if p == 90e3:
            assert tab["T63"][1][i] == "" and tab["note"][1][i].startswith("not computed: supply P1 = 90 kPa")
        else:
            assert tab["T63"][1][i] != ""


def test_figures_are_written(tmp_path):
    study = run_response_study(
        AnalyticLaw(),
        FlowFamily.linear(RW),
        replace(PAPER_MODEL, n_output=21),
        openings=(0.5, 1.0),
        supplies_pa=(80e3,),
    )
    paths = response_figures(study, tmp_path)
    for key in ("compliance_png", "transients_png", "deflation_png", "rwc0_png", "supply_png", "inflate_deflate_png"):
        data = paths[key].read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", key
