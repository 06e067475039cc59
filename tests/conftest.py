"""Shared test set-up: the tests folder is importable, so shared helpers such as
``_fem_testmesh`` are imported the same way from every sub-folder (tests mirror the package tree)."""

import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))
