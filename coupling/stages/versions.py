"""Versions of pneumact, its solvers and libraries (the provenance of every file it writes)."""

from __future__ import annotations

import functools
import platform
import sys
from importlib import metadata


def versions() -> dict:
    """Versions of pneumact, its solvers and libraries, Python and the platform (provenance)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> tuple:
    # looked up once per process: run.json is rewritten after every stage, and each lookup of
    # the installed distributions' metadata reads the site-packages folder
    def v(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    out = {d: v(d) for d in ("pneumact", "scikit-fem", "gmsh", "numpy", "scipy", "meshio", "pyvista")}
    out["python"] = sys.version.split()[0]
    out["platform"] = platform.platform()
    return tuple(out.items())
