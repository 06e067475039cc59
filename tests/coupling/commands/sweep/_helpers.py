"""Study files for the tests of `pneumact sweep` (tests/coupling/commands/sweep/ and tests/integration/)."""

from __future__ import annotations

import textwrap
from pathlib import Path

# a physical-preset base with the analytic membrane law (eq 4), so a point's outputs have closed forms
ANALYTIC_BASE = """
[base]
preset = "physical"
[base.system]
membrane_law = "analytic"
[base.operation]
target_deflection_um = 30
"""


def write_study(tmp_path: Path, body: str, *, name: str = "study", base: str = ANALYTIC_BASE) -> Path:
    """The study file ``<tmp_path>/<name>.toml``: `body` (dedented) followed by `base`."""
    path = tmp_path / f"{name}.toml"
    # the body first: its top-level keys (sampling, n, seed) must precede any [table]
    path.write_text(textwrap.dedent(body) + textwrap.dedent(base), encoding="utf-8")
    return path


def write_study_file(tmp_path: Path, name: str, base: str, axis: str) -> Path:
    """The study file ``<tmp_path>/<name>.toml`` named `name`: a physical-preset base with the tables
    `base` (dedented) and one axis line `axis`."""
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'name = "{name}"\n[base]\npreset = "physical"\n' + textwrap.dedent(base) + f"\n[axes]\n{axis}\n",
        encoding="utf-8",
    )
    return path
