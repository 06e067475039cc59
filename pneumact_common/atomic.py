"""Atomic file writes: every file pneumact writes goes through :func:`atomic_open`.

The data is written to a temporary file in the same folder, flushed and fsynced, then moved
over the target with :func:`os.replace`, so an interrupted run never leaves a half-written
file behind. Every temporary, a file of :func:`atomic_open` or a folder (a mesh build), is named
``.<name>.<host>-<pid>.<random>.tmp`` (:func:`temporary_prefix`): one left by a killed process
(SIGKILL gives it no chance to clean up) is recognised as stale by
:func:`remove_stale_temporaries`, which the commands call on the folders they write, while a
concurrent process's is left alone.
"""

from __future__ import annotations

import io
import json
import logging
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np

from pneumact_common.owner import host_tag, owner_alive

__all__ = [
    "atomic_open",
    "atomic_write_text",
    "atomic_write_json",
    "atomic_copy",
    "remove_stale_temporaries",
    "temporary_prefix",
]

log = logging.getLogger(__name__)

#: A temporary of another host (a shared folder), or without a process id, is stale after this.
STALE_AFTER_S = 24 * 3600.0


_host = host_tag


def temporary_prefix(name: str) -> str:
    """``.<name>.<host>-<pid>.``: the start of this process's temporaries for ``name`` (pass it
    with ``suffix=".tmp"`` to :func:`tempfile.mkstemp` or :func:`tempfile.mkdtemp`)."""
    return f".{name}.{_host()}-{os.getpid()}."


def remove_stale_temporaries(folder: str | os.PathLike, *, own: bool = False) -> list[Path]:
    """Remove the temporaries (files or folders named by :func:`temporary_prefix`) left in
    ``folder`` by processes that have ended (this host), or older than :data:`STALE_AFTER_S`
    (another host); returns them. ``own=True`` also removes this process's own (an interrupted run that is
    ending: an interrupt can land between ``mkstemp`` and the cleanup that owns the file)."""
    removed = []
    host = _host()
    try:
        entries = [p for p in Path(folder).glob(".*.tmp") if not p.is_symlink()]
    except OSError:
        return removed
    for p in entries:
        parts = p.name[: -len(".tmp")].rsplit(".", 2)
        owner = parts[1].rsplit("-", 1) if len(parts) == 3 else []
        try:
            mtime = p.lstat().st_mtime
        except OSError:
            continue
        if len(owner) == 2 and owner[0] == host and owner[1].isdigit():
            stale = (own and int(owner[1]) == os.getpid()) or not owner_alive(int(owner[1]), mtime)
        else:
            stale = time.time() - mtime > STALE_AFTER_S
        if stale:
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            log.info("removed %s, left by an interrupted write", p)
            removed.append(p)
    return removed


@contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs) -> Iterator[io.IOBase]:
    """Open a temporary file beside ``path``; on success move it over ``path`` atomically.

    On any exception (including ``KeyboardInterrupt``) the temporary file is removed and
    ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
        kwargs.setdefault("newline", "")
    fd, tmp = tempfile.mkstemp(prefix=temporary_prefix(path.name), suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _default_file_mode())  # mkstemp makes 0600; results are for sharing
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _default_file_mode() -> int:
    """0o666 less the process umask: the mode ``open()`` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
    return Path(path)


def atomic_write_json(path: str | os.PathLike, data: Mapping) -> Path:
    """Write ``data`` as indented JSON atomically (numpy scalars and arrays converted)."""

    def default(obj):
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, Path):
            return str(obj)
        raise TypeError(f"not JSON serialisable: {type(obj).__name__}")

    return atomic_write_text(path, json.dumps(data, indent=2, default=default, ensure_ascii=False) + "\n")


def atomic_copy(source: str | os.PathLike, target: str | os.PathLike) -> Path:
    """Copy the bytes of ``source`` to ``target`` atomically; returns the target."""
    with atomic_open(target, "wb") as fh:
        fh.write(Path(source).read_bytes())
    return Path(target)
