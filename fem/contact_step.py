"""Step-length control of the contact Newton: the fraction of a correction that takes no point
of the top face deeper than a given depth into the counter-surface.

A ratio test on the gap, as in the step-length control of penalty contact (P. Wriggers,
*Computational Contact Mechanics*, 2nd ed., Springer 2006, ch. 6): a Newton correction from a
tangent in which a point is not yet in contact moves that point as if the counter-surface were
absent, and with the stiff penalty of :mod:`fem.contact` a penetration of a few % of h makes a
residual hundreds of times the load's (``docs/fem.md``, "Contact", has the measurements).
:meth:`fem.contact.ContactSystem.step_limit` applies it to every correction of
:func:`fem.newton.newton_solve`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MIN_STEP_FRACTION", "STEP_PRESSURE_RATIO", "check_step_pressure_ratio", "step_fraction"]

#: Default of :attr:`fem.contact.ContactSettings.step_pressure_ratio`: a Newton correction takes
#: no point of the top face deeper than where the penalty's pressure would be this multiple of
#: the load, 100 ζ h = 0.3 % of h with the default ζ.
STEP_PRESSURE_RATIO = 100.0
#: A correction shortened by :func:`step_fraction` keeps at least this fraction of its length.
MIN_STEP_FRACTION = 0.05


def check_step_pressure_ratio(value) -> float | None:
    """``value`` as a float in [1, 1e6], or ``None`` (no limit); else a ``ValueError`` naming it."""
    if value is None:
        return None
    try:
        ratio = float(value)
    except (TypeError, ValueError):
        ratio = float("nan")
    if not (np.isfinite(ratio) and 1.0 <= ratio <= 1e6):
        raise ValueError(
            f"`step_pressure_ratio` = {value!r} is outside the allowed range 1 ≤ ratio ≤ 1e6, or None (no limit)"
        )
    return ratio


def step_fraction(g0: np.ndarray, g1: np.ndarray, depth_m: float) -> float:
    """The fraction α ∈ [:data:`MIN_STEP_FRACTION`, 1] of a correction that takes no point
    deeper than ``depth_m`` = b, from the gaps before (``g0``) and after (``g1``) the whole
    correction (m; > 0 open).

    For every point with g0 > −b and g1 < −b the gap is interpolated linearly along the
    correction, α_i = (g0 + b)/(g0 − g1), and α = min α_i; points already deeper than b are not
    limited (their penalty force is in the tangent). For a plane the gap is linear in the
    displacement and the deepest such point ends exactly b deep.
    """
    b = float(depth_m)
    entering = (g1 < -b) & (g0 > -b)
    if not entering.any():
        return 1.0
    alpha = float(np.min((g0[entering] + b) / (g0[entering] - g1[entering])))
    return min(max(alpha, MIN_STEP_FRACTION), 1.0)
