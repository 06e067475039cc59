"""Round trip SI -> CSV (display units) -> SI, header parsing and malformed-table errors."""

import numpy as np
import pytest

from coupling.files import tables
from coupling.files.membrane import read_membrane_csv, write_membrane_csv
from fem.curve import MembraneCurve
from pneumact_common import atomic as _atomic


def test_round_trip_si_through_display_units(tmp_path):
    dp = np.linspace(0, 2e5, 41)
    delta = 1.3e-9 * dp
    vol = 4e-17 * dp
    path = tables.write_csv(
        tmp_path / "t.csv", {"dP": ("kPa", dp), "delta": ("µm", delta), "V": ("nL", vol)}, comment="test"
    )
    table = tables.read_csv(path)
    assert list(table) == ["dP", "delta", "V"]
    assert table["dP"][0] == "kPa"
    np.testing.assert_allclose(tables.column_si(table, "dP"), dp, rtol=1e-9)
    np.testing.assert_allclose(tables.column_si(table, "delta"), delta, rtol=1e-9)
    np.testing.assert_allclose(tables.column_si(table, "V"), vol, rtol=1e-9)


def test_membrane_csv_round_trip(tmp_path):
    dp = np.array([0.0, 1e4, 2e4])
    curve = MembraneCurve(dp, [0, 1e-5, 2e-5], [0, 1e-12, 2.5e-12], diagnostics={"min_det_F": [1, 0.99, 0.98]})
    back = read_membrane_csv(write_membrane_csv(tmp_path / "membrane.csv", curve))
    np.testing.assert_allclose(back.dp_pa, dp, rtol=1e-9)
    np.testing.assert_allclose(back.swept_volume_m3, curve.swept_volume_m3, rtol=1e-9)


@pytest.mark.parametrize(
    "text, message",
    [
        ("dP [kPa],delta_max [furlong],V [nL]\n0,0,0\n", "column `delta_max` has unit `furlong`; allowed"),
        ("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,x,1\n", "data row 2: `x` is not a number"),
        ("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,1\n", "line 3: 2 cells"),
        ("dP [kPa],delta_max [µm]\n0,0\n", "missing column `V`"),
        ("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,5,1\n5,6,2\n", "strictly ascending"),
        ("dP [µm],delta_max [µm],V [nL]\n0,0,0\n", "unit `µm`; allowed"),
    ],
)
def test_malformed_membrane_csv_names_the_problem(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(tables.TableError, match=message):
        read_membrane_csv(p)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(tables.TableError, match="file not found"):
        tables.read_csv(tmp_path / "nope.csv")


def test_atomic_write_leaves_old_file_on_failure(tmp_path):
    p = tmp_path / "a.txt"
    _atomic.atomic_write_text(p, "old")
    with pytest.raises(RuntimeError):
        with _atomic.atomic_open(p) as fh:
            fh.write("new, half")
            raise RuntimeError("interrupted")
    assert p.read_text() == "old"
    assert [q.name for q in tmp_path.iterdir()] == ["a.txt"]
