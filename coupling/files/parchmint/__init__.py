"""Reading a microfluidic chip in ParchMint v1.2 (JSON, lengths in µm) as its files in the wild are.

:func:`read_chip` returns a :class:`Chip`: its layers, components, connections and membrane valves,
in SI, plus the warnings of what it had to work around and notes of what it made of the chip
(a composite expanded). Pure data, no physics.

The reader copes with the known deviations of real files, each reported in :attr:`Chip.warnings`
and never fatal:

- the valve map may be the top-level ``valves`` list (v1.2), the top-level ``valveMap`` /
  ``valveTypeMap`` objects (v1.1) or ``params.valveMap`` / ``params.valveTypeMap`` (3DuF);
- a layer's ``type`` decides FLOW or CONTROL (its ``name`` is unreliable);
- a connection end that names a port label its component does not declare is resolved to the
  component itself (:attr:`Terminal.port` is ``None``);
- composite parts with control ports (PUMP, PUMP3D, MUX, …) are listed in :attr:`Chip.composites`,
  with their membrane valves where their params say how (:mod:`.composites`: a PUMP's or PUMP3D's
  one valve per control port), otherwise with the reason they are not expanded;
- an entity the reader does not know, and whatever else the published v1.2 JSON schema
  (``schemas/parchmint_v1_2.schema.json``, BSD 3-Clause, licence beside it) finds.

What a chip cannot be timed without is a :class:`ChipError`, one line naming the file and the JSON
path of the offending item (``components[12].ports[0].label``): malformed JSON (with its line and
column), a missing ``layers`` / ``components`` / ``connections``, a valve that names a missing
component or connection, a port whose label is not a string, no CONTROL layer, a negative or absurd
size, a file over :data:`MAX_CHIP_BYTES`.

The package: :mod:`.model` (the dataclasses, constants and :class:`ChipError`), :mod:`.reader`
(the JSON walk, its checks and messages, the schema), :mod:`.routes` (routed lengths and
polylines of connections), :mod:`.valve_map` (the valve map, wherever it stands), :mod:`.composites`
(the membrane valves of composite parts).
"""

from __future__ import annotations

from .composites import EXPANDED_ENTITIES, expand
from .model import (
    CONTROL,
    FLOW,
    KNOWN_ENTITIES,
    MAX_CHIP_BYTES,
    MAX_SIZE_M,
    UM_PER_M,
    VALVE_ENTITIES,
    Chip,
    ChipError,
    Component,
    Composite,
    CompositeValve,
    Connection,
    Layer,
    Port,
    Route,
    Terminal,
    Valve,
    normalised_entity,
)
from .reader import read_chip

__all__ = [
    "ChipError",
    "Chip",
    "Layer",
    "Port",
    "Component",
    "Terminal",
    "Connection",
    "Route",
    "Valve",
    "Composite",
    "CompositeValve",
    "expand",
    "EXPANDED_ENTITIES",
    "read_chip",
    "normalised_entity",
    "VALVE_ENTITIES",
    "KNOWN_ENTITIES",
    "MAX_CHIP_BYTES",
    "MAX_SIZE_M",
    "UM_PER_M",
    "FLOW",
    "CONTROL",
]
