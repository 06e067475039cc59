"""The throttle-blind-capacitor system model (physics.md §3): membrane laws
(:mod:`~coupling.system.compliance`), flow laws of the supply path (:mod:`~coupling.system.flow`),
the chamber-pressure ODE (:mod:`~coupling.system.tbc`) and the response metrics and study
(:mod:`~coupling.system.response`).

This is pneumact's physics layer: it imports only :mod:`fem.curve` (as a type),
:mod:`cfd_surrogate`, :mod:`coupling.units` (for messages), numpy and scipy, never the design, the files or
the pipeline above it
(tests/test_layering.py).
"""

from coupling.system.compliance import AnalyticLaw, BulgeFitLaw, FemCurveLaw, LinearFitLaw, MembraneLaw
from coupling.system.flow import FlowFamily, FlowLaw, LinearFlow
from coupling.system.model import SystemModel
from coupling.system.response import ResponseStudy, ResponseTimes, response_times, run_response_study
from coupling.system.tbc import Transient, TransientError, simulate_transient

__all__ = [
    "MembraneLaw",
    "AnalyticLaw",
    "BulgeFitLaw",
    "LinearFitLaw",
    "FemCurveLaw",
    "FlowLaw",
    "FlowFamily",
    "LinearFlow",
    "SystemModel",
    "Transient",
    "TransientError",
    "simulate_transient",
    "ResponseTimes",
    "ResponseStudy",
    "response_times",
    "run_response_study",
]
