"""The paper's printed numbers, one cited table (docs/physics.md §6, "[paper]" rows).

Liu, Li & Bao 2015 (J. Lab. Autom., DOI 10.1177/2211068215584769). Every value is SI and is
what the paper *prints* (not what this tool computes); the summary, the findings, the figures
and the tests import them from here instead of pasting them. Numbers the paper implies but does
not print (e.g. T = Rw·C0·ΔP^-2/3 = 0.3232 ms) are computed where they are used.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Printed", "PAPER"]


@dataclass(frozen=True)
class Printed:
    """One printed number: its SI value, the unit it is printed in, and where it is printed."""

    value: float
    unit: str
    source: str


#: The paper's printed numbers by name (physics.md §6 and §2.2).
PAPER: dict[str, Printed] = {
    "ri": Printed(1.57e12, "Pa·s/m³", "eq 2 evaluated in the text (physics.md §2: eq 2 gives 1.4976e10)"),
    "c0": Printed(0.19e-13, "m³·Pa^-1/3", "eq 9 with E' = E/(1 − ν)² = 3 MPa"),
    "linear_fit": Printed(1.284e-9, "m/Pa", "Fig 5: the FEM fit δmax = 1.284 µm/kPa · ΔP"),
    "design_dp": Printed(77.9e3, "kPa", "§3: ΔP for the design deflection (≈ 80 kPa)"),
    "design_delta": Printed(100e-6, "µm", "§3: the design deflection"),
    "dp_operating": Printed(80e3, "kPa", "the operating supply of Figs 6c and 8"),
    "rw_full": Printed(2.87e13, "Pa·s/m³", "Fig 6c: Rw at opening 1.0 (80 kPa assumed)"),
    "rwc0_08": Printed(0.6, "s·Pa^2/3", "Fig 8c/text: RwC0 at opening 0.8"),
    "rwc0_10": Printed(0.55, "s·Pa^2/3", "Fig 8c/text: RwC0 fully open"),
    "t63_08": Printed(0.477e-3, "ms", "§3.3: time constant T at opening 0.8"),
    "t_08": Printed(1.67e-3, "ms", "§3.3: response time t = 3.5 T at opening 0.8"),
    "t_10": Printed(1.61e-3, "ms", "§3.3: response time fully open"),
}
