"""pneumact_common.owner: a temporary's owner is alive only while it runs and only if it predates the write.

These cases decide whether an interrupted run's leftovers are removed (a dead owner) or kept
(a live one); the kill series (tests/coupling/test_kill.py) once failed because an ended
process still answered ``kill(pid, 0)``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from pneumact_common.atomic import remove_stale_temporaries
from pneumact_common.owner import host_tag, owner_alive

linux_only = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc (Linux)")


def test_this_process_is_alive_and_owns_what_it_writes_now():
    assert owner_alive(os.getpid())
    assert owner_alive(os.getpid(), time.time())


def test_a_reaped_process_is_dead():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    assert not owner_alive(p.pid)


@linux_only
def test_an_unreaped_zombie_is_dead():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    deadline = time.time() + 30
    while time.time() < deadline:  # ended but not waited for: a zombie that answers kill(pid, 0)
        with open(f"/proc/{p.pid}/stat") as fh:
            if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                break
        time.sleep(0.01)
    os.kill(p.pid, 0)  # the old test would have called it alive
    assert not owner_alive(p.pid)
    p.wait()


@linux_only
def test_a_process_started_after_the_write_is_not_the_owner():
    """A reused pid: this process started long after a file written a day ago."""
    assert not owner_alive(os.getpid(), time.time() - 86400.0)


@linux_only
def test_remove_stale_temporaries_keeps_a_live_owners_and_removes_a_zombies(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    time.sleep(0.5)  # p has ended, not reaped
    mine = tmp_path / f".a.csv.{host_tag()}-{os.getpid()}.x1.tmp"
    zombies = tmp_path / f".b.csv.{host_tag()}-{p.pid}.x2.tmp"
    for f in (mine, zombies):
        f.write_text("partial")
    removed = remove_stale_temporaries(tmp_path)
    p.wait()
    assert removed == [zombies] and mine.exists() and not zombies.exists()
