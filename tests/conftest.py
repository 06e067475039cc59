"""Shared test set-up.

The tests folder is importable, so shared helpers such as ``_fem_testmesh`` are imported the
same way from every sub-folder (tests mirror the package tree).

The hypothesis profiles of the property tests: ``default`` (what ``python -m pytest`` and CI
run) a few dozen derandomised examples per property, so the suite stays fast and reproducible;
``long`` (``python -m pytest tests/integration/test_fuzz_loaders.py --hypothesis-profile=long``)
10 000 examples per property, for a fuzzing session. Neither keeps an example database
(nothing is written into the working folder).
"""

import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

TESTS = Path(__file__).resolve().parent
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))

_COMMON = dict(
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
        HealthCheck.function_scoped_fixture,
    ],
)

settings.register_profile("default", max_examples=40, derandomize=True, **_COMMON)
settings.register_profile("long", max_examples=10_000, **_COMMON)
settings.load_profile("default")  # `--hypothesis-profile=long` loads the other one after this file
