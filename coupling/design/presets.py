"""The built-in designs as data: ``physical`` (the default) and ``paper`` (Liu, Li & Bao 2015 as
printed, each of its assumptions a named setting, :data:`PAPER_ASSUMPTIONS`).
:func:`coupling.design.preset` builds the :class:`~coupling.design.Design` of one."""

from __future__ import annotations

from typing import Any

__all__ = ["PRESETS", "PAPER_ASSUMPTIONS"]

#: ``{preset: {"name": design name, section: {SI attribute: value}}}``: what each preset sets
#: besides the section defaults.
PRESETS: dict[str, dict[str, Any]] = {
    "physical": {"name": "default"},
    "paper": {
        "name": "paper",
        "channel": {"resistance": "paper"},
        "valve": {"flow": "linear", "rw_eval_pa": 80e3},
        "system": {
            "membrane_law": "analytic",
            "plane_strain_modulus": "paper",
            "plane_strain_poisson": 0.5,
            "compliance_argument": "P2",
            "frozen_compliance": True,
            "dp_eval_pa": None,
            "gas_capacitance": "none",
        },
    },
}

#: The paper preset's assumptions, each a named setting (for summaries).
PAPER_ASSUMPTIONS: dict[str, str] = {
    "channel.resistance": "Ri = 1.57e12 Pa·s/m³ as printed (eq 2 gives 1.50e10: 105× smaller)",
    "system.membrane_law": "analytic plane-strain membrane (eqs 4/9) instead of an FEM of the plate",
    "system.plane_strain_modulus": "E' = E/(1 − ν)² (the standard plane-strain modulus is E/(1 − ν²), 3× softer)",
    "system.plane_strain_poisson": "ν = 0.5 in E' (Table 2 gives 0.499)",
    "system.frozen_compliance": "C frozen at C0·ΔP_eval^(-2/3), ΔP_eval = P1 (eqs 10/11, model (i))",
    "system.gas_capacitance": "no gas compressibility (the chamber gas is an 'air capacitor' 9–23× the membrane's)",
    "valve.flow": "constant Rw(opening) frozen at 80 kPa (linear flow; eq 3 makes Rv flow-dependent)",
}
