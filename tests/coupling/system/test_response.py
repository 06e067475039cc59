"""Response metrics and the study (coupling/system/response.py): thresholds, "not reached" reasons,
and the times against the exponential of a constant-RC chamber (closed form)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from _paths import DATA

from coupling.build import system_model_of
from coupling.design import load_design, preset
from coupling.plots.response import reference_supply
from coupling.system.compliance import AnalyticLaw, FemCurveLaw, LinearFitLaw
from coupling.system.flow import FlowFamily, LinearFlow
from coupling.system.response import (
    LEVEL_FRACTIONS,
    effective_rw_pa_s_per_m3,
    merge_studies,
    response_levels,
    response_times,
    run_response_study,
)
from fem.curve import MembraneCurve
from tests.coupling._helpers import same_cases

PAPER_MODEL = system_model_of(preset("paper"))  # model (i): frozen C, no gas, linear flow (physics.md §3.3)
PHYSICAL_MODEL = system_model_of(preset())

P1 = 80e3
RW = 3.158e13
LIN = LinearFitLaw()  # δ = 1.284 µm/kPa ΔP, constant C
RC = RW * LIN.compliance_m3_per_pa(1.0)
CONST = replace(PAPER_MODEL, frozen_compliance=False, start_pressure_pa=0.0)


def test_level_fractions_match_definitions():
    assert LEVEL_FRACTIONS["T63"] == pytest.approx(0.632, abs=5e-4)
    assert LEVEL_FRACTIONS["t97"] == pytest.approx(0.9698, abs=5e-5)  # 1 − e^(−3.5), the paper's 3.5 T


def test_inflation_times_are_the_exponential():
    _, rt = response_times(LIN, LinearFlow(RW), CONST, supply_pa=P1)
    assert rt.t63_s == pytest.approx(RC, rel=1e-6)
    assert rt.t90_s == pytest.approx(RC * math.log(10), rel=1e-6)
    assert rt.t97_s == pytest.approx(3.5 * RC, rel=1e-6)
    # 100 µm at 100/1.284 kPa: t = −RC ln(1 − ΔP_t/P1)
    dp_t = 100e-6 / 1.284e-9
    assert rt.target_dp_pa == pytest.approx(dp_t, rel=1e-9)
    assert rt.t_target_s == pytest.approx(-RC * math.log(1 - dp_t / P1), rel=1e-6)
    assert rt.reasons == {}


def test_deflation_times_are_the_exponential():
    _, rt = response_times(LIN, LinearFlow(RW), CONST, supply_pa=P1, direction="deflate")
    assert rt.t63_s == pytest.approx(RC, rel=1e-6)  # down to 36.8 %
    assert rt.t97_s == pytest.approx(3.5 * RC, rel=1e-6)  # down to 3.02 %
    dp_r = 10e-6 / 1.284e-9  # δ < 10 µm
    assert rt.t_target_s == pytest.approx(RC * math.log(P1 / dp_r), rel=1e-6)


def test_target_beyond_supply_has_a_reason():
    law = AnalyticLaw()  # E' = 3 MPa needs 1.6 MPa for 100 µm (physics.md §2)
    levels, reasons, dp_t = response_levels(law, P1, "inflate")
    assert "t_target" not in levels
    assert dp_t == pytest.approx(1.6e6, rel=1e-9)
    assert reasons["t_target"] == "target 100 µm needs ΔP = 1600 kPa ≥ supply 80 kPa"
    _, rt = response_times(law, LinearFlow(RW), PAPER_MODEL, supply_pa=P1)
    assert rt.t_target_s is None and "1600 kPa" in rt.reasons["t_target"]
    assert rt.t63_s is not None


def test_target_beyond_curve_range_has_a_reason():
    dp = np.linspace(0, 100e3, 11)
    law = FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=0.5e-9 * dp, swept_volume_m3=2e-17 * dp))
    _, reasons, dp_t = response_levels(law, P1, "inflate")
    assert dp_t is None
    assert "never reached" in reasons["t_target"] and "100 kPa" in reasons["t_target"]


def test_not_reached_within_t_max():
    model = replace(PAPER_MODEL, frozen_compliance=False, start_pressure_pa=0.0, t_max_s=0.5 * RC)
    tr, rt = response_times(LIN, LinearFlow(RW), model, supply_pa=P1)
    assert tr.stop_reason == "reached t_max"
    assert rt.t63_s is None and rt.t97_s is None
    assert rt.reasons["T63"].startswith("not reached within t_max")
    # P2 at the end is the exponential at t_max
    assert tr.p2_gauge_pa[-1] == pytest.approx(P1 * (1 - math.exp(-0.5)), rel=1e-6)


def test_effective_rw_of_linear_flow():
    assert effective_rw_pa_s_per_m3(LinearFlow(RW), CONST, 80e3) == pytest.approx(RW, rel=1e-12)


def test_study_grid_progress_and_errors():
    # a curve up to 100 kPa: the 150 kPa cases must fail with a message, the others run
    dp = np.linspace(0, 100e3, 21)
    law = FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=1.284e-9 * dp, swept_volume_m3=8.56e-17 * dp))
    calls = []
    family = FlowFamily.linear({0.5: 2 * RW, 1.0: RW})
    study = run_response_study(
        law,
        family,
        CONST,
        openings=(0.5, 1.0),
        supplies_pa=(50e3, 150e3),
        progress=lambda n=1, **kw: calls.append(kw["case"]),
    )
    assert len(study.cases) == len(calls) == 8
    bad = [c for c in study.cases if c.error]
    assert {(c.supply_pa, c.direction) for c in bad} == {(150e3, "inflate"), (150e3, "deflate")}
    assert all("exceeds the range" in c.error for c in bad)
    c = study.case(0.5, 50e3, "inflate")
    assert c.times.t63_s == pytest.approx(2 * RC, rel=1e-6)  # T = Rw C doubles with Rw
    assert study.rw_pa_s_per_m3 == {0.5: pytest.approx(2 * RW), 1.0: pytest.approx(RW)}
    with pytest.raises(ValueError, match="`openings` value 1.5"):
        run_response_study(law, family, CONST, openings=(1.5,), supplies_pa=(50e3,))


def test_release_threshold_met_at_start_gives_zero_time():
    """A membrane that never exceeds the release deflection is 'released' at t = 0 when
    venting (the event cannot be placed on the initial value)."""
    from coupling.system.compliance import LinearFitLaw
    from coupling.system.flow import LinearFlow
    from coupling.system.response import response_times

    law = LinearFitLaw()  # 1.284 µm/kPa: 5 kPa gives 6.4 µm < 10 µm
    model = replace(PAPER_MODEL, frozen_compliance=False, dp_eval_pa=None)
    _, rt = response_times(
        law, LinearFlow(3.158e13), model, supply_pa=5e3, direction="deflate", release_deflection_m=10e-6
    )
    assert rt.t_target_s == 0.0
    assert rt.t63_s > 0


TINY = DATA / "tiny.toml"


def test_merge_studies_is_the_single_pass():
    law, flows = AnalyticLaw(), FlowFamily.linear({0.5: 6e13, 1.0: 3e13})
    model = replace(system_model_of(load_design(TINY)), n_output=21)
    openings, supplies = (0.5, 1.0), (20e3, 80e3, 150e3)
    whole = run_response_study(law, flows, model, openings, supplies)
    ref = reference_supply(supplies)
    parts = [
        run_response_study(law, flows, model, openings, [ref]),
        run_response_study(law, flows, model, openings, [p for p in supplies if p != ref]),
    ]
    same_cases(merge_studies(parts, openings, supplies), whole)
    with pytest.raises(ValueError, match="exactly once"):
        merge_studies(parts[:1], openings, supplies)
