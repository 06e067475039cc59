"""Cache-corruption series: each kind of cache entry (mesh, FEM curve, FEM state,
membrane picture, GCI store) truncated, garbled and replaced by a folder. Every run afterwards
regenerates the entry with a warning naming it (the GCI store, which only ``pneumact converge``
can rebuild, is removed with a warning saying so), exits 0, leaves a cache whose every entry
parses, and puts nothing corrupt into the output folder: its membrane.vtu is the state of an
uncorrupted run and every file in it parses. ``--refresh-cache`` recovers from each as well.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
from _filecheck import check_every_file_parses
from _paths import DATA

from coupling.build import gci_key
from coupling.commands import main
from coupling.design import load_design
from coupling.files.cache import parse_state_vtu
from coupling.files.gci import gci_path, save_gci
from fem.convergence import study_from_values

KILL = DATA / "kill.toml"

#: entry kind -> glob of its file in the cache folder
KINDS = {"mesh": "*.msh", "curve": "curve-*.npz", "state": "state-*.vtu", "picture": "state-*.png", "gci": "gci-*.json"}


def _truncate(p: Path):
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def _garble(p: Path):
    data = bytearray(p.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(b ^ 0xFF for b in data[mid : mid + 64])
    p.write_bytes(bytes(data))


def _folder(p: Path):
    p.unlink()
    (p / "inside").mkdir(parents=True)


CORRUPTIONS = {
    "truncated": _truncate,
    "garbled": _garble,
    "folder": _folder,
    "null": lambda p: p.write_text("null", encoding="utf-8"),
    "wrong-structure": lambda p: p.write_text(
        '{"format": 2, "by_level": {"0": {"pressures": [1, 2]}}}', encoding="utf-8"
    ),
}


def _write_gci(cache: Path) -> Path:
    """A GCI store of the kill design's membrane from a synthetic three-level study (the
    store's format, not the FEM, is what is tested here)."""
    dp = np.array([0.0, 10e3, 20e3])
    result = study_from_values(
        [0, 1, 2],
        [100, 340, 1150],
        [4e-6, 2.7e-6, 1.8e-6],
        dp,
        np.array([[0, 10e-6, 19e-6], [0, 10.4e-6, 19.8e-6], [0, 10.5e-6, 20e-6]]),
        np.array([[0, 1e-12, 2e-12], [0, 1.04e-12, 2.08e-12], [0, 1.05e-12, 2.1e-12]]),
    )
    return save_gci(cache, gci_key(load_design(KILL)), result, cheapest_level=0, reason="synthetic")


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """A cache with every kind of entry, and the output of an uncorrupted run."""
    root = tmp_path_factory.mktemp("warm")
    cache, out = root / "cache", root / "out"
    assert main(["membrane", "--design", str(KILL), "--out", str(out), "--cache", str(cache), "-q"]) == 0
    _write_gci(cache)
    for kind, pattern in KINDS.items():
        assert len(list(cache.glob(pattern))) == 1, kind
    return cache, out


def _cases():
    for kind in KINDS:
        for name in ("truncated", "garbled", "folder") + (("null", "wrong-structure") if kind == "gci" else ()):
            yield pytest.param(kind, name, False, id=f"{kind}-{name}")
        yield pytest.param(kind, "folder", True, id=f"{kind}-folder-refresh")


@pytest.mark.parametrize("kind, corruption, refresh", list(_cases()))
def test_corrupt_entry_is_regenerated_and_never_reaches_the_output(warm, tmp_path, caplog, kind, corruption, refresh):
    cache = tmp_path / "cache"
    shutil.copytree(warm[0], cache)
    entry = next(cache.glob(KINDS[kind]))
    CORRUPTIONS[corruption](entry)
    if kind == "mesh":  # the mesh is read only when the FEM is solved
        for p in (*cache.glob("curve-*"), *cache.glob("state-*")):
            p.unlink()
    out = tmp_path / "out"
    cmd = "run" if kind == "gci" else "membrane"
    argv = [cmd, "--design", str(KILL), "--out", str(out), "--cache", str(cache), "-q"]
    argv += ["--no-figures"] if kind == "gci" else []
    argv += ["--refresh-cache"] if refresh else []
    with caplog.at_level(logging.WARNING):
        assert main(argv) == 0
    warned = " ".join(r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING)
    if not refresh or kind in ("mesh", "gci"):  # --refresh-cache discards the FEM entries unread
        assert entry.name in warned, warned
        assert ("removed it" if kind == "gci" else "regenerat") in warned, warned
    check_every_file_parses(cache, out)
    if kind == "gci":
        assert not entry.exists(), "an invalid GCI store is removed, not kept"
        info = json.loads((out / "run.json").read_text(encoding="utf-8"))
        assert str(info["gci"]).startswith("not available")
    else:
        assert entry.is_file(), "regenerated"
        ref = parse_state_vtu(warm[1] / "membrane.vtu")
        got = parse_state_vtu(out / "membrane.vtu")
        np.testing.assert_allclose(
            got.point_data["displacement [m]"], ref.point_data["displacement [m]"], rtol=1e-9, atol=1e-15
        )
        assert (out / "membrane.png").stat().st_size > 1000


def test_the_gci_store_written_by_save_gci_is_read_back(warm):
    from coupling.files.gci import load_gci

    cache, _ = warm
    band = load_gci(cache, gci_key(load_design(KILL)), 1)
    assert band is not None and [row["dp_pa"] for row in band["pressures"]] == [20e3]
    assert gci_path(cache, gci_key(load_design(KILL))).is_file()
