"""write_summary with the run's response study (coupling.paper.scenarios.Scenarios, ``studies``):
the cases the study already holds are not computed again, and summary.md is the same text."""

from __future__ import annotations

from dataclasses import replace

import coupling.paper.scenarios as scenarios
from coupling.build import system_inputs, valve_of
from coupling.design import preset, with_changes
from coupling.paper.summary import write_summary
from coupling.system.response import run_response_study


def test_summary_reuses_the_studys_cases(tmp_path, monkeypatch):
    design = with_changes(preset("physical"), "system", membrane_law="analytic")
    valve = valve_of(design)
    law, family, model = system_inputs(design, None, valve)
    study = run_response_study(
        law,
        family,
        replace(model),
        openings=(0.8, 1.0),
        supplies_pa=(80e3,),
        directions=("inflate",),
        target_deflection_m=design.operation.target_deflection_m,
        release_deflection_m=design.operation.release_deflection_m,
    )
    calls = []
    real = scenarios.response_times

    def counting(*args, **kwargs):
        calls.append(kwargs.get("supply_pa"))
        return real(*args, **kwargs)

    monkeypatch.setattr(scenarios, "response_times", counting)
    texts = {}
    for name, kw in (("alone", {}), ("with the study", {"study": study})):
        calls.clear()
        texts[name] = (
            write_summary(design, tmp_path / name.replace(" ", "_"), None, valve=valve, **kw).read_text(
                encoding="utf-8"
            ),
            len(calls),
        )
    assert texts["with the study"][0] == texts["alone"][0]
    assert texts["with the study"][1] == texts["alone"][1] - 2  # s = 0.8 and 1.0 at 80 kPa, inflation
