"""Shared checks of the issue-12 series (kill, cache corruption, paths): every file in a folder
is read completely by its own reader, and the temporaries a killed process may leave."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from coupling.design import load_design
from coupling.files import tables
from coupling.files.cache import parse_curve, parse_png, parse_state_vtu
from coupling.files.gci import parse_gci


def temporaries(*folders: Path) -> list[Path]:
    """Hidden temporaries of atomic writes (``.*.tmp``) and of mesh builds (``.mesh.*.tmp`` folders)."""
    return [p for f in folders if f.exists() for p in f.rglob(".*") if p.name.endswith(".tmp")]


def check_every_file_parses(*folders: Path) -> int:
    """Read every (non-hidden) file of the folders completely; returns how many. Raises on any
    file that does not parse, or of a kind pneumact does not write."""
    import meshio

    n = 0
    for folder in folders:
        for path in sorted(folder.rglob("*")):
            if path.is_dir() or any(part.startswith(".") for part in path.relative_to(folder).parts):
                continue
            suffix = path.suffix
            if suffix == ".csv":
                table = tables.read_csv(path)
                assert len({len(cells) for _, cells in table.values()}) == 1, path
            elif suffix == ".json" and path.name.startswith("gci-"):
                parse_gci(path)
            elif suffix == ".json":
                json.loads(path.read_text(encoding="utf-8"))
            elif suffix == ".png":
                parse_png(path)
            elif suffix == ".vtu" and path.name.startswith(("state-", "membrane")):
                parse_state_vtu(path)
            elif suffix == ".vtu":
                m = meshio.vtu.read(str(path))
                assert m.points.size and np.all(np.isfinite(m.points)), path
            elif suffix == ".msh":
                assert meshio.gmsh.read(path).points.size, path
            elif suffix == ".npz":
                assert parse_curve(path).dp_pa.size >= 2, path
            elif suffix == ".toml":
                load_design(path)
            elif suffix == ".md":
                assert path.read_text(encoding="utf-8").strip(), path
            else:
                raise AssertionError(f"unexpected file {path}")
            n += 1
    return n
