"""Folders the tests read, the same from every depth of the mirrored tree (``tests/`` is on the path:
tests/conftest.py)."""

from pathlib import Path

#: The tests folder.
TESTS = Path(__file__).resolve().parent
#: The designs and inputs of the tests (tests/data/).
DATA = TESTS / "data"
#: The checkout: README.md, examples/, benchmarks/.
ROOT = TESTS.parent
