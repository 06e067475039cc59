"""A cached contact curve read for another liquid viscosity: the viscosity is not in the FEM's
cache key (the membrane does not depend on it), so the curve is reused, and its Stokes
resistances must follow the design's viscosity. The check is an independent fresh solve at that
viscosity (without the rescaling the cached R_liquid was the old viscosity's)."""

import numpy as np
from _paths import ROOT

from coupling.design import load_design, with_changes
from coupling.options import RunOptions
from coupling.stages.membrane import membrane_stage

PUSHUP = ROOT / "examples" / "pushup_valve.toml"


def test_a_cached_channel_curve_follows_the_liquid_viscosity(tmp_path):
    water = with_changes(load_design(PUSHUP), "fem", level=0, dp_max_pa=4e3, dp_step_pa=2e3)
    thick = with_changes(water, "liquid", viscosity_pa_s=2.5 * water.liquid.viscosity_pa_s)
    shared = RunOptions(cache_dir=tmp_path / "cache", figures=False)
    a = membrane_stage(water, None, shared)
    b = membrane_stage(thick, None, shared)
    fresh = membrane_stage(thick, None, RunOptions(cache_dir=tmp_path / "fresh", figures=False))
    assert not a.cached and b.cached and not fresh.cached  # one FEM problem, reused
    r_a, r_b, r_fresh = (np.asarray(s.curve.diagnostics["R_liquid_pa_s_per_m3"]) for s in (a, b, fresh))
    fin = np.isfinite(r_fresh)
    assert fin.sum() >= 2
    np.testing.assert_allclose(r_b[fin], r_fresh[fin], rtol=1e-9)
    np.testing.assert_allclose(r_b[fin], 2.5 * r_a[fin], rtol=1e-9)
    assert np.isclose(
        b.curve.provenance["R_open_pa_s_per_m3"], fresh.curve.provenance["R_open_pa_s_per_m3"], rtol=1e-12
    )
    assert b.curve.provenance["liquid"]["viscosity_pa_s"] == thick.liquid.viscosity_pa_s
