"""The response stage with a figure worker (coupling.stages.response.response_stage): the compliance
figure is queued before any transient, the reference supply's four figures once its cases are
computed and before the other supplies are, the supply figure at the end; and the study is the
one a single pass over all supplies gives (coupling.system.response.merge_studies)."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import replace

from _paths import DATA

from coupling.build import system_inputs
from coupling.design import load_design
from coupling.options import RunOptions
from coupling.plots.response import REFERENCE_SUPPLY_FIGURES
from coupling.stages.response import response_stage
from tests.coupling._helpers import same_cases

TINY = DATA / "tiny.toml"


class RecordingPool:
    """A figure pool that draws nothing and records what was queued when."""

    def __init__(self, done):
        self.done, self.queued = done, []

    def submit(self, fn, name, *args, **kwargs):
        self.queued.append((name, self.done[0]))


def test_figures_are_queued_as_their_cases_are_done(tmp_path):
    design = load_design(TINY)
    design = replace(
        design, operation=replace(design.operation, openings=(0.5, 1.0), supplies_pa=(20e3, 50e3, 80e3, 110e3))
    )
    inputs = system_inputs(replace(design, system=replace(design.system, membrane_law="analytic")))
    done = [0]

    @contextmanager
    def progress(total, desc):
        def update(n=1, **kw):
            done[0] += n

        yield update

    pool = RecordingPool(done)
    opts = RunOptions(cache_dir=None, progress=progress, figure_pool=pool)
    study, _ = response_stage(design, tmp_path, inputs, opts)
    n_ref = len(design.operation.openings) * 2  # inflation and deflation at the reference supply
    when = dict(pool.queued)
    assert len(when) == len(pool.queued) == 6
    assert when["compliance_png"] == 0
    assert {when[k] for k in REFERENCE_SUPPLY_FIGURES} == {n_ref}
    assert when["supply_png"] == len(study.cases) == done[0]
    plain, _ = response_stage(design, tmp_path / "plain", inputs, replace(opts, figure_pool=None, figures=False))
    same_cases(study, plain)
