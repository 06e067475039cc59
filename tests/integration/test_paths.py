"""Path test: no command, design, study or option makes pneumact write outside its
output folder and its cache folder. The commands run one after another in a temporary working
folder (as a new user would, with the default ``results/`` and ``meshes/``, and with ``--out``
and ``--cache``); after each, every file or folder that appeared or changed in the working
folder must lie inside the folders that command may write, and the input files are unchanged.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from _filecheck import check_every_file_parses, temporaries
from _paths import DATA

KILL = (DATA / "kill.toml").read_text(encoding="utf-8")

STUDY = """name = "two"
[base]
preset = "physical"
[base.system]
membrane_law = "analytic"
[base.operation]
openings = [1.0]
supplies_kpa = [20]
[axes]
"membrane.thickness_um" = [40, 50]
"""


def _tree(root: Path) -> dict[str, tuple]:
    out = {}
    for p in root.rglob("*"):
        st = p.lstat()
        out[str(p.relative_to(root))] = (p.is_dir(), st.st_size if not p.is_dir() else 0, st.st_mtime_ns)
    return out


def _inside(rel: str, allowed: tuple[str, ...], is_dir: bool = False) -> bool:
    """``rel`` is in an allowed folder, or is a folder on the way to one (``results/``)."""
    parts = Path(rel).parts
    return any(
        parts[: len(Path(a).parts)] == Path(a).parts or (is_dir and Path(a).parts[: len(parts)] == parts)
        for a in allowed
    )


#: (argv, folders it may write, relative to the working folder)
COMMANDS = [
    (["run", "--design", "in/kill.toml", "-q"], ("results/kill", "meshes")),
    (["respond", "--law", "analytic", "-q", "--no-figures"], ("results/default",)),
    (
        ["run", "--design", "in/kill.toml", "--out", "elsewhere/o", "--cache", "meshes", "-q", "--no-figures"],
        ("elsewhere/o", "meshes"),
    ),
    (["sweep", "in/two.toml", "--serial", "-q", "--no-figures"], ("results/two", "meshes")),
    (["init", "new.toml"], ("new.toml",)),
    (["run", "--design", "in/dotdot.toml", "-q"], ()),  # name = "..": refused, nothing written
    (["sweep", "in/dotdot-study.toml", "--serial", "-q"], ()),
]


@pytest.mark.slow
def test_nothing_is_written_outside_the_output_and_cache_folders(tmp_path):
    work = tmp_path / "work"
    (work / "in").mkdir(parents=True)
    (work / "in" / "kill.toml").write_text(KILL, encoding="utf-8")
    (work / "in" / "two.toml").write_text(STUDY, encoding="utf-8")
    (work / "in" / "dotdot.toml").write_text('name = ".."\n' + KILL.replace('name = "kill"\n', ""), encoding="utf-8")
    (work / "in" / "dotdot-study.toml").write_text(
        'name = ".."\n' + STUDY.replace('name = "two"\n', ""), encoding="utf-8"
    )
    inputs = {p: p.read_bytes() for p in (work / "in").iterdir()}
    for argv, allowed in COMMANDS:
        before = _tree(work)
        r = subprocess.run(
            [sys.executable, "-m", "coupling.commands", *argv], cwd=work, capture_output=True, text=True, timeout=300
        )
        assert (r.returncode == 0) == bool(allowed), (argv, r.stderr[-1500:])
        after = _tree(work)
        changed = sorted(k for k, v in after.items() if before.get(k) != v and not (v[0] and k in before))
        outside = [k for k in changed if not _inside(k, allowed, after[k][0])]
        assert not outside, (argv, outside)
        assert not [k for k in before if k not in after and not _inside(k, allowed)], argv
        assert {p: p.read_bytes() for p in (work / "in").iterdir()} == inputs, "an input file was changed"
    assert not temporaries(work)
    check_every_file_parses(work / "results", work / "meshes", work / "elsewhere")
