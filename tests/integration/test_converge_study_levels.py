"""``pneumact converge`` on a design that names its study (``[fem] study_levels``): the study
solves the design's levels without ``--levels``, ``--levels`` overrides them, and a design
without the key keeps the default levels. The membrane stage is replaced by synthetic curves of
a known error law (as in tests/coupling/commands/test_converge.py), so no FEM runs."""

import csv

import numpy as np
import pytest
from _paths import DATA

from coupling.commands import converge, main
from coupling.stages import membrane
from fem.curve import MembraneCurve

TINY = DATA / "tiny.toml"  # [fem] study_levels = [0, 1, 2]


@pytest.fixture
def solved(monkeypatch):
    """The levels the study solved, in order (a synthetic curve per level, h halved per level)."""
    levels = []

    def stage(design, out_dir, options=None, **kw):
        lv = design.fem.level
        levels.append(lv)
        h = 2e-5 / 2**lv
        dp = np.arange(0.0, design.fem.dp_max_pa + 1, design.fem.dp_step_pa)
        curve = MembraneCurve(dp, 1e-9 * dp * (1 + 4e6 * h**2), 4e-17 * dp * (1 + 2e6 * h**2), provenance={})
        return membrane.MembraneStage(curve, None, {"n_tets": 100 * 8**lv, "h_rep_m": h}, True, 0.0)

    monkeypatch.setattr(converge, "membrane_stage", stage)
    return levels


def _run(design, tmp_path, *extra) -> list[int]:
    out = tmp_path / "out"
    argv = ["converge", "--design", str(design), "--out", str(out), "--cache", str(tmp_path / "cache"), "--no-figures"]
    assert main(argv + list(extra)) == 0
    with open(out / "convergence.csv", encoding="utf-8") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    return sorted({int(float(r[0])) for r in rows[1:]})


def test_the_study_takes_the_designs_levels(solved, tmp_path, capsys):
    assert _run(TINY, tmp_path) == [0, 1, 2]
    assert solved == [0, 1, 2]
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "levels 0, 1, 2 (the design's [fem] study_levels)"
    assert "level 1 (medium grid of levels 0-1-2):" in out


def test_the_study_takes_levels_other_than_the_default(solved, tmp_path, capsys):
    wide = tmp_path / "wide.toml"
    wide.write_text(TINY.read_text(encoding="utf-8").replace("[0, 1, 2]", "[0, 2, 4]"), encoding="utf-8")
    assert _run(wide, tmp_path) == [0, 2, 4]
    assert solved == [0, 2, 4]
    assert capsys.readouterr().out.splitlines()[0] == "levels 0, 2, 4 (the design's [fem] study_levels)"


def test_levels_overrides_the_designs_levels(solved, tmp_path, capsys):
    assert _run(TINY, tmp_path, "--levels", "1,2,3") == [1, 2, 3]
    assert solved == [1, 2, 3]
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "levels 1, 2, 3 (--levels)"
    assert "level 2 (medium grid of levels 1-2-3):" in out


def test_without_the_key_the_default_levels(solved, tmp_path, capsys):
    plain = tmp_path / "plain.toml"
    plain.write_text(TINY.read_text(encoding="utf-8").replace("study_levels = [0, 1, 2]\n", ""), encoding="utf-8")
    assert _run(plain, tmp_path) == [0, 1, 2]
    assert (
        capsys.readouterr().out.splitlines()[0] == "levels 0, 1, 2 (the default: the design sets no [fem] study_levels)"
    )
