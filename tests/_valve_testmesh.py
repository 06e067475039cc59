"""The coarse mesh the valve-closing tests solve on: a design's level-0 mesh with twice its centre
element sizes and 2 layers through the thickness (about 3 000 free DOFs for the push-up example)."""

from __future__ import annotations

import dataclasses

from coupling.build import fem_inputs
from coupling.design import with_changes
from fem.mesh import build_mesh


def coarse_valve_mesh(design, cache_dir, *, coarse_y: bool = True):
    """``(mesh, material)`` of ``design`` at level 0 with the centre sizes along x (and along y
    unless ``coarse_y`` is False) doubled and 2 layers, built into ``cache_dir``."""
    geometry, settings, material = fem_inputs(with_changes(design, "fem", level=0))
    changes = {"centre_size_x_rel": 2 * settings.centre_size_x_rel, "layers": 2}
    if coarse_y:
        changes["centre_size_y_rel"] = 2 * settings.centre_size_y_rel
    return build_mesh(geometry, dataclasses.replace(settings, **changes), cache_dir=cache_dir), material
