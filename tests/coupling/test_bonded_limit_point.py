"""A bonded membrane without a liquid side (issue 11): the main job's sweep goes on by volume
control where pressure control ends and reports the membrane's pressure maximum as its limit point
(it does not fail); the clamped box keeps its pressure-controlled sweep and cache key."""

import numpy as np
from _paths import DATA

from coupling.build import limit_by_volume
from coupling.design import load_design, with_changes
from coupling.options import RunOptions
from coupling.stages import membrane

TINY = DATA / "tiny.toml"


def test_bonded_sweep_ends_at_its_pressure_maximum(tmp_path):
    clamped = with_changes(load_design(TINY), "fem", dp_max_pa=200e3)
    bonded = with_changes(clamped, "membrane", support="bonded")
    assert limit_by_volume(bonded) and not limit_by_volume(clamped)
    stage = membrane.membrane_stage(bonded, None, RunOptions(cache_dir=tmp_path / "cache"))
    c = stage.curve
    assert c.stop_reason == "limit point"
    assert c.limit_pressure_pa == c.dp_max_pa < 200e3
    assert 1.0 <= c.provenance["limit_pressure_located_over_end"] < 1.001
    assert "past the maximum" in c.provenance["limit_search"]
    # at the maximum the path is vertical: dV/dΔP far above its value on the stiff path
    assert c.dswept_volume_ddp[-1] > 30 * c.dswept_volume_ddp[np.argmin(np.abs(c.dp_pa - 80e3))]
