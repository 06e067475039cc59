"""The figure jobs a run sends to its worker (coupling.plots.pool) unpickle without scipy: the valve
figures get the evaluated ValveCurves, the compliance figure its ComplianceCurves, the other
response figures the study's figure view (ResponseStudy.for_figures, the law as a LawLabel); and
the figure view tells the figures what the study itself does."""

from __future__ import annotations

import pickle
import subprocess
import sys
from dataclasses import replace

import numpy as np
from _paths import ROOT

from cfd_surrogate.valve_map import ValveMap
from coupling.build import system_model_of
from coupling.design import preset
from coupling.plots.response import response_figure_jobs, study_c0
from coupling.plots.valve import draw_valve_figures, valve_curves
from coupling.system.compliance import AnalyticLaw, FemCurveLaw
from coupling.system.flow import FlowFamily
from coupling.system.response import run_response_study
from fem.curve import MembraneCurve

MODEL = replace(system_model_of(preset()), n_output=21)
FLOWS = FlowFamily.linear({0.5: 6e13, 1.0: 3e13})


def _fem_law():
    dp = np.linspace(0.0, 150e3, 16)
    delta = 1.1e-9 * dp / (1 + dp / 4e5)
    return FemCurveLaw(MembraneCurve(dp_pa=dp, delta_max_m=delta, swept_volume_m3=5e-8 * delta))


def test_the_workers_jobs_unpickle_without_scipy(tmp_path):
    vm = ValveMap(np.array([0.2, 0.5, 1.0]), np.array([5e3, 80e3, 200e3]), np.geomspace(1e15, 1e13, 9).reshape(3, 3))
    study = run_response_study(_fem_law(), FLOWS, MODEL, openings=(0.5, 1.0), supplies_pa=(80e3,))
    jobs = [(draw_valve_figures, (valve_curves(vm), tmp_path), {"ri_pa_s_per_m3": 1e10})]
    jobs += [(fn, args, kwargs) for _, fn, args, kwargs in response_figure_jobs(study, tmp_path)]
    blob = tmp_path / "jobs.pkl"
    blob.write_bytes(pickle.dumps(jobs))
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT)!r}); import pickle, coupling.plots.pool; "
        f"pickle.loads(open({str(blob)!r}, 'rb').read()); "
        "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_figure_view_keeps_what_the_figures_read():
    for law in (AnalyticLaw(), _fem_law()):
        study = run_response_study(law, FLOWS, MODEL, openings=(1.0,), supplies_pa=(80e3,))
        view = study.for_figures()
        assert study_c0(view) == study_c0(study)
        assert (view.law.name, view.law.description, view.law.dp_max_pa) == (law.name, law.description, law.dp_max_pa)
        assert [c.times for c in view.cases] == [c.times for c in study.cases]
        for a, b in zip(view.cases, study.cases):
            np.testing.assert_array_equal(a.transient.p2_gauge_pa, b.transient.p2_gauge_pa)
            assert a.transient._sol is None
