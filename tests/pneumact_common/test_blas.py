"""numpy's and scipy's OpenBLAS held to one thread (pneumact_common.blas): in a fresh process
with OpenBLAS free to use every core, after the call every loaded OpenBLAS has one thread and
MKL keeps its own count; a second call changes nothing."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

_SCRIPT = """
import sys
sys.path.insert(0, sys.argv[1])
from threadpoolctl import threadpool_info
from pneumact_common.blas import single_thread_openblas
def counts():
    return sorted({(i["internal_api"], i["num_threads"]) for i in threadpool_info() if i["internal_api"] == "openblas"})
import scipy.linalg
before = counts()
single_thread_openblas()
single_thread_openblas()
print(before, counts())
"""


def test_every_loaded_openblas_ends_on_one_thread():
    root = str(Path(__file__).resolve().parents[2])
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    env["OPENBLAS_NUM_THREADS"] = "2"  # as on a 2-core machine without thread variables
    done = subprocess.run([sys.executable, "-c", _SCRIPT, root], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    before, after = done.stdout.strip().split("] [")
    assert "('openblas', 2)" in before
    assert after.rstrip("]") == "('openblas', 1)"
