"""FEM cache entries round-trip exactly; a corrupt entry is a clear error."""

import numpy as np
import pytest

from coupling.files.cache import CacheError, load_curve, save_curve
from fem.curve import MembraneCurve


def _curve():
    dp = np.linspace(0, 4e4, 9)
    return MembraneCurve(
        dp,
        1.2e-9 * dp,
        3e-17 * dp,
        delta_max_top_m=1.1e-9 * dp,
        provenance={"mesh_level": 0},
        diagnostics={"newton_iterations": np.full(9, 3.0)},
        limit_pressure_pa=None,
        stop_reason="reached dp_max",
    )


def test_round_trip(tmp_path):
    c = load_curve(save_curve(tmp_path / "c.npz", _curve()))
    ref = _curve()
    np.testing.assert_array_equal(c.dp_pa, ref.dp_pa)
    np.testing.assert_array_equal(c.swept_volume_m3, ref.swept_volume_m3)
    np.testing.assert_array_equal(c.delta_max_top_m, ref.delta_max_top_m)
    assert c.provenance == ref.provenance and c.stop_reason == ref.stop_reason
    np.testing.assert_array_equal(c.diagnostics["newton_iterations"], ref.diagnostics["newton_iterations"])


@pytest.mark.parametrize("content", [b"", b"not a zip file", b"PK\x03\x04garbage"])
def test_corrupt_entry_names_the_file_and_the_remedy(tmp_path, content):
    p = tmp_path / "curve-x.npz"
    p.write_bytes(content)
    with pytest.raises(CacheError, match=r"curve-x.npz \(FEM curve\) is corrupt .*--refresh-cache"):
        load_curve(p)


def test_a_curve_stopped_while_stiff_is_not_reused_and_a_true_limit_point_is(tmp_path):
    """A "limit point" end with the last secant stiffness dΔp/dV at its largest (the old stop at a
    local instability) is refused, so the pipeline recomputes it; a softening end is kept."""
    import dataclasses

    stiff = dataclasses.replace(_curve(), stop_reason="limit point", limit_pressure_pa=4e4)
    with pytest.raises(CacheError, match="still stiff"):
        load_curve(save_curve(tmp_path / "stiff.npz", stiff))
    dp = np.linspace(0, 4e4, 9)
    volume = 3e-17 * dp / (1.0 - dp / 4.4e4)  # dΔp/dV falls to a tenth at the end
    soft = dataclasses.replace(_curve(), swept_volume_m3=volume, stop_reason="limit point", limit_pressure_pa=4e4)
    assert load_curve(save_curve(tmp_path / "soft.npz", soft)).stop_reason == "limit point"
