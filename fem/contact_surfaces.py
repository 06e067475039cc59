"""The rigid counter-surfaces of :mod:`fem.contact`: the ceiling of the liquid side as a height
function z = s(x, y) of the in-plane coordinates (reference frame of :mod:`fem.mesh`, top face at
z = ``top_m``), with its slopes and curvatures for the contact tangent.

- :class:`Plane`: s = top + h over the whole membrane (a liquid chamber, the doormat seat);
- :class:`ChannelCeiling`: a channel of width w, axis along x or y, ``"rectangular"``
  (s = top + h) or ``"rounded"`` (the reflowed-resist profile taken parabolic,
  s = top + h (1 − (2η/w)²)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumact_common.checks import check_positive as _positive

__all__ = ["Plane", "ChannelCeiling"]

_PROFILES = ("rectangular", "rounded")


@dataclass(frozen=True)
class Plane:
    """Rigid plane z = ``top_m`` + ``depth_m`` (``top_m``: the membrane's top face, tm)."""

    top_m: float
    depth_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_m", _positive("depth_m", self.depth_m, "m"))

    def evaluate(self, x: np.ndarray, y: np.ndarray):
        """s, (s,x, s,y), (s,xx, s,xy, s,yy) at the points (arrays of one shape)."""
        z = np.zeros_like(x)
        return z + self.top_m + self.depth_m, (z, z), (z, z, z)


@dataclass(frozen=True)
class ChannelCeiling:
    """Ceiling of a channel of ``width_m`` centred at 0 with its axis along ``direction``.

    ``profile = "rounded"`` is parabolic: s = top + h (1 − (2η/w)²) for |η| ≤ w/2 (reflowed
    resist), ``"rectangular"``: s = top + h. Outside |η| ≤ w/2 the ceiling is at ``top_m``.
    """

    top_m: float
    depth_m: float
    width_m: float
    direction: str = "x"
    profile: str = "rounded"

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_m", _positive("depth_m", self.depth_m, "m"))
        object.__setattr__(self, "width_m", _positive("width_m", self.width_m, "m"))
        if self.direction not in ("x", "y"):
            raise ValueError(f"`direction` = {self.direction!r} is not one of ('x', 'y')")
        if self.profile not in _PROFILES:
            raise ValueError(f"`profile` = {self.profile!r} is not one of {_PROFILES}")

    def evaluate(self, x: np.ndarray, y: np.ndarray):
        eta = y if self.direction == "x" else x
        z = np.zeros_like(eta)
        if self.profile == "rectangular":
            return z + self.top_m + self.depth_m, (z, z), (z, z, z)
        w2 = (0.5 * self.width_m) ** 2
        inside = np.abs(eta) < 0.5 * self.width_m
        s = self.top_m + self.depth_m * np.where(inside, 1.0 - eta**2 / w2, 0.0)
        ds = np.where(inside, -2.0 * self.depth_m * eta / w2, 0.0)
        dds = np.where(inside, -2.0 * self.depth_m / w2, 0.0)
        if self.direction == "x":
            return s, (z, ds), (z, z, dds)
        return s, (ds, z), (dds, z, z)
