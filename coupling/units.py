"""Display units: the one table of factors to SI (:data:`UNITS`) and the one formatter of an SI
value in a display unit (:func:`fmt`).

SI is used inside pneumact; display units (kPa, µm, nL, ms, Pa·s/m³) appear only in files,
figures, summaries, messages and the CLI. CSV headers convert with :data:`UNITS`
(:mod:`coupling.files.tables`), text converts with :func:`fmt`.
"""

from __future__ import annotations

__all__ = ["UNITS", "fmt"]

#: Display unit -> factor to SI (value_SI = value_display * factor). ASCII spellings accepted.
UNITS: dict[str, float] = {
    "-": 1.0,
    "1": 1.0,
    "Pa": 1.0,
    "kPa": 1e3,
    "MPa": 1e6,
    "m": 1.0,
    "mm": 1e-3,
    "µm": 1e-6,
    "um": 1e-6,
    "nm": 1e-9,
    "m³": 1.0,
    "m^3": 1.0,
    "µm²": 1e-12,
    "um^2": 1e-12,
    "µm³": 1e-18,
    "um^3": 1e-18,
    "nL": 1e-12,
    "pL": 1e-15,
    "s": 1.0,
    "ms": 1e-3,
    "µs": 1e-6,
    "us": 1e-6,
    "Pa·s/m³": 1.0,
    "Pa*s/m^3": 1.0,
    "Pa s/m3": 1.0,
    "m³/Pa": 1.0,
    "m^3/Pa": 1.0,
    "µm³/kPa": 1e-21,
    "nL/kPa": 1e-15,
    "m³/s": 1.0,
    "m^3/s": 1.0,
    "µL/min": 1e-9 / 60.0,
    "uL/min": 1e-9 / 60.0,
    "kg/s": 1.0,
    "K": 1.0,
    "%": 1e-2,
    "m³·Pa^-1/3": 1.0,
    "s·Pa^2/3": 1.0,
}


def fmt(value_si: float | None, unit: str, digits: int = 4, *, missing: str = "not reached") -> str:
    """``value_si`` in ``unit`` of :data:`UNITS` with ``digits`` significant digits and the unit,
    e.g. ``fmt(77.88e3, "kPa")`` → ``"77.88 kPa"``; ``missing`` for ``None``."""
    if value_si is None:
        return missing
    return f"{value_si / UNITS[unit]:.{digits}g} {unit}"
