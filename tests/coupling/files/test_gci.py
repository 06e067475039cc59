"""The GCI store beside the cache (coupling.files.gci): SI on disk, formatted only at the edge; the band at
a pressure interpolated, refused outside; the closing bands kept."""

import numpy as np
import pytest

from coupling import build
from coupling.design import preset
from coupling.files.gci import closing_gci, gci_at, load_gci


def test_gci_at_interpolates_the_stored_band_and_refuses_outside():
    band = {
        "dp_pa": [0, 10e3, 20e3, 30e3],
        "gci_delta": [float("nan"), 0.002, 0.004, 0.008],
        "gci_volume": [0, 0.01, 0.01, 0.01],
    }
    assert gci_at(band, 15e3) == pytest.approx(0.003)
    assert gci_at(band, 30e3) == pytest.approx(0.008)
    assert gci_at(band, 25e3, "volume") == pytest.approx(0.01)
    assert gci_at(band, 35e3) is None and gci_at(band, 5e3) is None
    assert gci_at(None, 15e3) is None


def test_store_is_si_and_formatted_only_at_the_edge(tmp_path):
    """The GCI store holds SI and fractions; the summary's text shows µm, nL and %; a store of the
    old display-unit layout is ignored rather than misread."""
    import json

    from coupling.files.gci import gci_path
    from coupling.paper.summary import gci_band_text

    row = {"dp_pa": 80e3, "delta_max_m": 69.75e-6, "gci_delta": 0.0038, "volume_m3": 3.44e-12, "gci_volume": 0.0081}
    assert gci_band_text(row) == "80 kPa: δmax = 69.75 µm ± 0.38 %, V = 3.44 nL ± 0.81 %"
    # a pressure where the triple does not converge monotonically has no GCI (was "± nan %")
    assert gci_band_text({**row, "gci_volume": float("nan")}) == (
        "80 kPa: δmax = 69.75 µm ± 0.38 %, V = 3.44 nL (no GCI: not monotone over the levels)"
    )
    key = build.gci_key(preset())
    gci_path(tmp_path, key).write_text(json.dumps({"by_level": {"1": {"dP_kPa": [80], "GCI_delta_pct": [0.38]}}}))
    assert load_gci(tmp_path, key, 1) is None


# The GCI of the closing pressures: the three-grid estimates of touch / seal /
# hydraulic over the levels of a `pneumact converge` study, stored with the level's band and
# written as closing.csv's `GCI [%]` column by a later run.
#
# The values per level follow φ(h) = φ₀ (1 + c h^p) exactly (an independent calculation), so the
# observed order must come out as p and the GCI as Fs |φ1 − φ2|/φ1 / (r^p − 1).


def test_the_store_keeps_the_closing_bands(tmp_path):
    """save_gci → load_gci round trip of a level's closing bands (what a later run reads)."""
    from coupling.files.gci import load_gci, save_gci
    from fem.convergence import study_from_values

    dp = np.array([0.0, 20e3])
    d = np.array([[0, 1.0], [0, 1.1], [0, 1.12]]) * 1e-5
    result = study_from_values([0, 1, 2], [10, 30, 100], [3e-6, 2e-6, 1.3e-6], dp, d, d * 1e-7)
    closing = {1: {"seal": {"dp_pa": 16e3, "gci": 0.02, "order": 1.5, "kind": "monotone", "source": "m"}}}
    save_gci(tmp_path, "k", result, cheapest_level=None, reason="r", closing=closing)
    assert closing_gci(load_gci(tmp_path, "k", 1), "seal") == pytest.approx(0.02)
    assert closing_gci(load_gci(tmp_path, "k", 2), "seal") is None
