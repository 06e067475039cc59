"""The documentation a reader follows exists: every repository path cited by the packages, the README
and the docs pages is in the repository, every link of a Markdown page resolves, and the README
stays a front page with the quick-start commands that CI runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pneumact_common", "fem", "cfd_surrogate", "coupling")
#: top-level folders whose paths the code and the docs cite
TOP = PACKAGES + ("docs", "results", "examples", "benchmarks", "tests")
#: a cited path: a top-level folder, then path segments, ending in a file name with one of these
#: extensions or in "/" (a folder)
PATH_RE = re.compile(
    r"(?<![\w./<-])((?:"
    + "|".join(TOP)
    + r")/(?:[\w.-]+/)*(?:[\w-]+\.(?:py|md|toml|csv|png|json)\b|(?=[\s`'\")\],;:]|$)))"
)
#: a bare page name such as ``physics.md``: a docs page, a top-level file, or a file pneumact writes
BARE_MD_RE = re.compile(r"(?<![\w./<>-])([A-Za-z_][\w-]*\.md)\b")
#: a Markdown link target
LINK_RE = re.compile(r"\]\(([^)\s]+)\)")
README_MAX_LINES = 200
CI_MARKER = "README quick start, command 2"
QUICK_START_1 = "pip install . && pneumact run"


def _markdown_files() -> list[Path]:
    return [
        ROOT / "README.md",
        ROOT / "CHANGELOG.md",
        ROOT / "results" / "README.md",
        *sorted((ROOT / "docs").glob("*.md")),
    ]


def _python_files() -> list[Path]:
    return [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))]


def _written_names() -> set[str]:
    """The file names pneumact writes, as docs/outputs.md lists them (in backticks)."""
    text = (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8")
    return set(re.findall(r"`([\w.-]+\.\w+)`", text))


def cited_paths(text: str) -> list[str]:
    """The repository paths cited in ``text`` (see :data:`PATH_RE`)."""
    return [m.group(1) for m in PATH_RE.finditer(text)]


def _missing_citations(files: list[Path]) -> list[str]:
    written = _written_names()
    missing = []
    for path in files:
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(ROOT)
        for cited in cited_paths(text):
            if cited.startswith("results/") and cited.endswith("/"):
                continue  # a folder a run writes (results/my_valve/), not a committed file
            if not (ROOT / cited).exists():
                missing.append(f"{rel}: {cited}")
        for name in BARE_MD_RE.findall(text):
            if not ((ROOT / "docs" / name).exists() or (ROOT / name).exists() or name in written):
                missing.append(f"{rel}: {name}")
    return missing


def test_cited_paths_pattern():
    """The pattern finds paths in code, prose and links, and leaves placeholders and module names alone."""
    text = (
        "see docs/physics.md §4.1, `fem/volume_control.py`, (benchmarks/bench_run.py) and "
        "results/default/membrane.png; results/<design name>/ and fem.curve.MembraneCurve are no paths; "
        "the folder coupling/files/ is"
    )
    assert cited_paths(text) == [
        "docs/physics.md",
        "fem/volume_control.py",
        "benchmarks/bench_run.py",
        "results/default/membrane.png",
        "coupling/files/",
    ]
    assert BARE_MD_RE.findall("(design.md, layering) and docs/physics.md") == ["design.md"]


def test_every_path_the_packages_cite_exists():
    missing = _missing_citations(_python_files())
    assert not missing, "cited but not in the repository:\n" + "\n".join(missing)


def test_every_path_the_docs_cite_exists():
    missing = _missing_citations(_markdown_files())
    assert not missing, "cited but not in the repository:\n" + "\n".join(missing)


@pytest.mark.parametrize("page", _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_markdown_link_resolves(page: Path):
    text = page.read_text(encoding="utf-8")
    broken = []
    for target in LINK_RE.findall(text):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue  # a web address or an anchor on the same page
        if not (page.parent / target.split("#")[0]).exists():
            broken.append(target)
    assert not broken, f"{page.relative_to(ROOT)} links to files that do not exist: {broken}"


def test_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"


def test_readme_has_the_quick_start_commands_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    marker = [i for i, line in enumerate(ci) if CI_MARKER in line]
    assert marker, f".ci/run has no {CI_MARKER!r} marker"
    command_2 = ci[marker[0] + 1].strip()
    assert command_2, f"no command after the {CI_MARKER!r} marker of .ci/run"
    readme = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert command_2 in (line.strip() for line in readme), f"README.md lacks the command .ci/run runs: {command_2}"
    assert QUICK_START_1 in (line.strip() for line in readme), f"README.md lacks {QUICK_START_1!r}"
