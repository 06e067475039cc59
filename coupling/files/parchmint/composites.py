"""The membrane valves of composite parts, where the part's params say how (3DuF's conventions).

A 3DuF PUMP (rectangular pads) or PUMP3D (circular pads) is a straight flow channel between its
FLOW ports ``1`` and ``2``, ``flowChannelWidth`` wide, crossed by one membrane valve per CONTROL
port (``3``, ``4``, ``5``), each centred on its port: a PUMP's pad is ``width`` across the flow
channel × ``length`` along it, a PUMP3D's a circle of ``valveRadius``. Those params and the ports
determine every valve, so :func:`expand` returns them as
:class:`~coupling.files.parchmint.model.CompositeValve`.

A MUX's params give its flow tree (``in`` / ``out``, the stage length and spacing), but the size of
its valve pads and where each sits along its branch differ between the versions of 3DuF that write
the part, and the file does not say which version; any other composite has no rule. Those are not
expanded, with the reason.
"""

from __future__ import annotations

import math

from .model import CONTROL, FLOW, UM_PER_M, Component, CompositeValve, normalised_entity

__all__ = ["expand", "EXPANDED_ENTITIES"]

#: Composite entities whose membrane valves :func:`expand` derives from their params.
EXPANDED_ENTITIES = frozenset({"PUMP", "PUMP3D"})


def _um(comp: Component, name: str) -> float | None:
    v = comp.params.get(name)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
        return float(v) / UM_PER_M
    return None


def _centre(comp: Component, port) -> tuple[float, float] | None:
    """The chip position of a port of an unrotated, unmirrored part; else the part's span centre."""
    turned = any(comp.params.get(k) not in (None, 0, 0.0) for k in ("rotation", "mirrorByX", "mirrorByY"))
    if comp.position_m is None:
        return None
    x, y = comp.position_m
    if not turned and port.x_m is not None and port.y_m is not None:
        return x + port.x_m, y + port.y_m
    if comp.x_span_m is not None and comp.y_span_m is not None:
        return x + comp.x_span_m / 2, y + comp.y_span_m / 2
    return None


def expand(comp: Component) -> tuple[tuple[CompositeValve, ...], str]:
    """The membrane valves of the composite ``comp`` and ``""``, or ``()`` and why they are not known."""
    entity = normalised_entity(comp.entity)
    if entity in ("MUX", "MUX3D"):
        return (), (
            "its params give the flow tree but not its valve pads: their size and place along each branch "
            "differ between the versions of 3DuF that write a MUX"
        )
    if entity not in EXPANDED_ENTITIES:
        return (), f"pneumact has no rule for the membrane valves of a {comp.entity}"
    flow = [p.label for p in comp.ports if p.kind == FLOW]
    control = [p for p in comp.ports if p.kind == CONTROL]
    names = ("valveRadius", "flowChannelWidth") if entity == "PUMP3D" else ("width", "length", "flowChannelWidth")
    size = {n: _um(comp, n) for n in names}
    missing = [n for n, v in size.items() if v is None]
    if missing:
        return (), f"its params give no {' or '.join(missing)} (µm), which size its valves"
    if len(flow) != 2:
        return (), f"it has {len(flow)} FLOW ports, not the 2 its flow channel joins"
    path = f"{comp.id}:{flow[0]}-{flow[1]}"
    valves = tuple(
        CompositeValve(
            id=f"{comp.id}.{p.label}",
            component=comp.id,
            entity=comp.entity,
            control_port=p.label,
            width_m=size.get("width"),
            length_m=size.get("length"),
            radius_m=size.get("valveRadius"),
            flow_width_m=size["flowChannelWidth"],
            flow_path=path,
            position_m=_centre(comp, p),
        )
        for p in control
    )
    return valves, ""
