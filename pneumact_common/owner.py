"""Is the process that owns a temporary file or folder still running?

Interrupted writes (:mod:`pneumact_common.atomic`) and mesh builds (:mod:`fem.mesh`) leave
temporaries named after their host and process id. One is stale once that process has ended.
``os.kill(pid, 0)`` alone is not enough to tell: an ended process that nobody has reaped yet
(a zombie: its parent was killed and the new parent does not reap) still answers it, and on a
busy machine the pid can be taken by an unrelated process (pid_max is 32768 by default on
Linux). On Linux the process's state and start time in ``/proc/<pid>/stat`` (proc(5)) settle
both: a zombie is not running, and a process started after the temporary was last written is
not its owner.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

__all__ = ["die_with_parent", "host_tag", "owner_alive"]

#: a process that started this long after the temporary was last written cannot be its owner
#: (the boot time in /proc/stat is in whole seconds)
_START_SLACK_S = 2.0


def host_tag() -> str:
    """This host's name reduced to letters, digits and ``_`` (at most 40 characters)."""
    return "".join(c if c.isalnum() else "_" for c in os.uname().nodename)[:40] or "host"


def _boot_time() -> float | None:
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("btime "):
                    return float(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


def _state_and_start(pid: int) -> tuple[str, float | None] | None:
    """``(state letter, start time [s since the epoch] or None)`` of ``pid`` from
    ``/proc/<pid>/stat``, or None where there is no such file (not Linux)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            text = fh.read()
    except FileNotFoundError:
        return ("X", None) if os.path.isdir("/proc/self") else None
    except OSError:
        return None
    fields = text[text.rfind(")") + 2 :].split()  # the command name may hold spaces and ')'
    if not fields:
        return None
    boot = _boot_time()
    try:
        start = boot + int(fields[19]) / os.sysconf("SC_CLK_TCK") if boot is not None else None
    except (IndexError, ValueError, OSError):
        start = None
    return fields[0], start


def owner_alive(pid: int, written_at: float | None = None) -> bool:
    """Whether process ``pid`` of this host is running and may be the one that last wrote a
    temporary at ``written_at`` (its mtime, seconds since the epoch; None: do not check).

    Unknowable cases (another user's process, no ``/proc``) count as alive: a live process's
    temporary must never be removed."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    info = _state_and_start(pid)
    if info is None:
        return True
    state, start = info
    if state in ("Z", "X", "x"):  # ended, not yet reaped
        return False
    if written_at is not None and start is not None and start > written_at + _START_SLACK_S:
        return False  # the pid was taken by a later process
    return True


def die_with_parent(parent: int) -> None:
    """Ask Linux to SIGKILL this process the moment its parent ends (prctl(2)
    ``PR_SET_PDEATHSIG``), then end at once if ``parent`` (the pid the parent passed down) has
    already gone. A helper process (the figure worker, the gmsh mesher) then never outlives a
    run killed with SIGKILL, and the temporaries it was writing belong to a dead process, which
    the next run removes. Elsewhere (not Linux) the request is skipped."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            pass
    if os.getppid() != parent:  # the parent ended before the request was in place
        os._exit(1)
