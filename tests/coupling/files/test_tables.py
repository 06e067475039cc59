"""Round trip SI -> CSV (display units) -> SI, header parsing and malformed-table errors."""

import numpy as np
import pytest

from coupling.files import tables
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


def test_a_table_knows_the_file_line_and_header_of_every_cell(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("# note\n\n dP  [kPa] ,V [nL]\n0,0\n\n# mid\n10,x\n", encoding="utf-8")
    table = tables.read_csv(p)
    assert (table.source, table.header_line, table.lines) == (str(p), 3, [4, 7])
    assert table.heading("dP") == "dP  [kPa]" and table.at("V", 1) == f"{p}: line 7: column `V [nL]`"
    with pytest.raises(tables.TableError) as err:
        tables.column_si(table, "V")
    assert str(err.value) == f"{p}: line 7: column `V [nL]`: `x` is not a number"


def test_column_si_of_a_plain_mapping_names_the_source_and_data_row():
    plain = {"dP": ("kPa", ["1", "oops"])}
    with pytest.raises(tables.TableError) as err:
        tables.column_si(plain, "dP", source="mine")
    assert str(err.value) == "mine: data row 2: column `dP`: `oops` is not a number"
    np.testing.assert_array_equal(tables.column_si({"dP": ("kPa", ["2"])}, "dP"), [2e3])
