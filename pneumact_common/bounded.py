"""The one reader of the text files users bring (designs, studies, networks, tables).

:func:`read_text` refuses, with an error naming the file, a missing file or a folder, a file
larger than its cap, an unreadable one and one that is not UTF-8 (a byte-order mark is allowed:
spreadsheet programs write one). The caller chooses the exception type, so each file kind keeps
its own (``DesignError``, ``TableError``, …).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["read_text"]


def read_text(
    path: str | os.PathLike, *, max_bytes: int, what: str = "file", error: type[Exception] = ValueError
) -> str:
    """The UTF-8 text of ``path`` (at most ``max_bytes`` bytes); any problem raises ``error``
    naming the file (``what`` says what kind of file it is)."""
    path = Path(path)
    try:
        if not path.is_file():
            raise error(f"{what} {path}: file not found" + (" (it is a folder)" if path.is_dir() else ""))
        size = path.stat().st_size
        if size > max_bytes:
            raise error(f"{path}: {size} bytes, more than the {max_bytes} a {what} may have")
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{what} {path} cannot be read: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise error(
            f"{path}: line {line}: not UTF-8 text (byte {raw[exc.start : exc.start + 1]!r}); save the {what} as UTF-8"
        ) from None
