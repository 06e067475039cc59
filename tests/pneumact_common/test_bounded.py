"""The one bounded reader: every refusal names the file and says why."""

from __future__ import annotations

import pytest

from pneumact_common.bounded import read_text


class Bad(Exception):
    pass


def test_reads_utf8_with_a_byte_order_mark(tmp_path):
    p = tmp_path / "a.toml"
    p.write_bytes("\ufeffx = 1\n".encode("utf-8"))
    assert read_text(p, max_bytes=100) == "x = 1\n"


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(Bad, match=r"design file .*nope.toml: file not found$"):
        read_text(tmp_path / "nope.toml", max_bytes=10, what="design file", error=Bad)
    with pytest.raises(Bad, match=r"\(it is a folder\)"):
        read_text(tmp_path, max_bytes=10, error=Bad)


def test_size_cap(tmp_path):
    p = tmp_path / "big.csv"
    p.write_text("x" * 11, encoding="utf-8")
    with pytest.raises(Bad, match=r"big.csv: 11 bytes, more than the 10 a table may have"):
        read_text(p, max_bytes=10, what="table", error=Bad)


def test_not_utf8_names_the_line(tmp_path):
    p = tmp_path / "t.csv"
    p.write_bytes(b"a,b\n1,2\n\xff,3\n")
    with pytest.raises(Bad, match=r"t.csv: line 3: not UTF-8 text"):
        read_text(p, max_bytes=100, what="table", error=Bad)
