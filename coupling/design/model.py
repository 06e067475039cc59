"""The :class:`Design`: every input of every stage (SI), validated once on construction from the
key declarations of its sections (:mod:`coupling.design.sections`,
:mod:`coupling.design.system_sections`), with the checks that span keys (liquid channel width,
step ≤ range, the law's coefficients, the mesh size), the presets and the FEM's key."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field, replace
from typing import Any

from coupling.design.keys import NAME_RULE, DesignError, Key, keys_of, name_ok, round_display, short, to_display
from coupling.design.material import check_material
from coupling.design.presets import PRESETS
from coupling.design.sections import FemSpec, LiquidSpec, MaterialSpec, MembraneSpec
from coupling.design.system_sections import ChamberSpec, GasChannelSpec, GasSpec, OperationSpec, SystemSpec, ValveSpec
from fem.mesh import MembraneGeometry, MeshSettings, estimate_dofs

__all__ = ["Design", "SECTIONS", "DESIGN_KEYS", "preset", "with_changes", "fem_payload"]


def _section(cls):
    return field(default_factory=cls, metadata={"section": True})


@dataclass(frozen=True)
class Design:
    """Every input of every stage (SI). Build with :func:`~coupling.design.preset`,
    :func:`~coupling.design.load_design` or :func:`dataclasses.replace`; validated on construction."""

    name: str = "default"
    preset: str = "physical"
    membrane: MembraneSpec = _section(MembraneSpec)
    material: MaterialSpec = _section(MaterialSpec)
    chamber: ChamberSpec = _section(ChamberSpec)
    channel: GasChannelSpec = _section(GasChannelSpec)
    gas: GasSpec = _section(GasSpec)
    valve: ValveSpec = _section(ValveSpec)
    fem: FemSpec = _section(FemSpec)
    system: SystemSpec = _section(SystemSpec)
    liquid: LiquidSpec = _section(LiquidSpec)
    operation: OperationSpec = _section(OperationSpec)

    def __post_init__(self) -> None:
        if not name_ok(self.name):
            raise DesignError(f"`name` = {short(self.name)}: must be a safe file name, {NAME_RULE}")
        if not isinstance(self.preset, str) or self.preset not in PRESETS:
            raise DesignError(f"`preset` = {self.preset!r}: allowed values are {', '.join(PRESETS)}")
        for sec, keys in DESIGN_KEYS.items():
            obj = getattr(self, sec)
            for k in keys:
                value = getattr(obj, k.attr)
                if value is None and k.none_as is not None:
                    continue
                shown = to_display(value, k)
                shown = list(shown) if isinstance(shown, tuple) else shown
                if not k.check(shown):
                    raise DesignError(f"`{sec}.{k.toml}` = {short(shown)} is outside the allowed range: {k.rule}")
        self._check_liquid()
        if self.fem.dp_step_pa > self.fem.dp_max_pa:
            raise DesignError(
                f"`fem.dp_step_kpa` = {round_display(self.fem.dp_step_pa / 1e3)} is larger than "
                f"`fem.dp_max_kpa` = {round_display(self.fem.dp_max_pa / 1e3)}; allowed: step ≤ dp_max_kpa"
            )
        if self.fem.dp_step_closed_pa < self.fem.dp_step_pa * (1 - 1e-12):
            raise DesignError(
                f"`fem.dp_step_closed_kpa` = {round_display(self.fem.dp_step_closed_pa / 1e3)} is smaller than "
                f"`fem.dp_step_kpa` = {round_display(self.fem.dp_step_pa / 1e3)}; allowed: ≥ dp_step_kpa"
            )
        check_material(self.material)
        self._check_mesh_size()

    def _check_liquid(self) -> None:
        liq, mem = self.liquid, self.membrane
        if liq.kind == "channel":
            across = mem.width_m if liq.direction == "x" else mem.length_m
            if liq.width_m > across * (1 + 1e-12):
                raise DesignError(
                    f"`liquid.width_um` = {round_display(liq.width_m / 1e-6)!r} is outside the allowed range: "
                    f"≤ the membrane's extent across a channel along {liq.direction} "
                    f"({round_display(across / 1e-6)} µm)"
                )
        if liq.kind != "none" and self.system.membrane_law != "fem":
            raise DesignError(
                f'`liquid.kind` = {liq.kind!r} needs `system.membrane_law` = "fem" (contact is '
                f"an FEM result), got {self.system.membrane_law!r}"
            )

    def _check_mesh_size(self) -> None:
        """The FEM's unknowns, estimated from the mesh layout (no meshing), within fem.max_dofs."""
        m = self.membrane
        n = estimate_dofs(
            MembraneGeometry(m.length_m, m.width_m, m.thickness_m),
            MeshSettings(level=self.fem.level, ratio=self.fem.ratio, element=self.fem.element),
        )
        if n > self.fem.max_dofs:
            raise DesignError(
                f"`fem.level` = {self.fem.level} (refinement_ratio {round_display(self.fem.ratio)}) with the "
                f"membrane {round_display(m.length_m * 1e6)} × "
                f"{round_display(m.width_m * 1e6)} × {round_display(m.thickness_m * 1e6)} µm gives about {n:,} FEM "
                f"unknowns, more than the limit `fem.max_dofs` = {self.fem.max_dofs:,}; use a lower level or a "
                f"thicker membrane, or raise fem.max_dofs (memory ~ 4 kB per unknown)"
            )

    # -- derived ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The design as display-unit TOML-like data (what :func:`~coupling.design.design_toml` writes)."""
        out: dict[str, Any] = {"name": self.name, "preset": self.preset}
        for sec, keys in DESIGN_KEYS.items():
            obj = getattr(self, sec)
            shown = {k.toml: to_display(getattr(obj, k.attr), k) for k in keys}
            out[sec] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in shown.items() if v is not None}
        mat = self.material
        if mat.young_band is not None:
            form, a, b = mat.young_band
            names = ("low", "high") if form == "low_high" else ("mean", "sd")
            out["material"]["young_mpa"] = {names[0]: round_display(a / 1e6), names[1]: round_display(b / 1e6)}
        elif mat.law != "neo_hookean":
            del out["material"]["young_mpa"]  # derived from the coefficients
        return out

    def fem_key(self) -> str:
        """Hash of everything the FEM curve depends on: the keys declared ``fem_input`` (:func:`fem_payload`)."""
        text = json.dumps(fem_payload(self), sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: The sections of a design, in file order: ``{table name: section class}``.
SECTIONS: dict[str, type] = {f.name: f.default_factory for f in dataclasses.fields(Design) if f.metadata.get("section")}
#: The declared keys of every section: ``{table name: (Key, ...)}``.
DESIGN_KEYS: dict[str, tuple[Key, ...]] = {sec: keys_of(cls) for sec, cls in SECTIONS.items()}


def fem_payload(design: Design) -> dict[str, dict[str, Any]]:
    """The FEM inputs of ``design`` (SI attribute names): every key declared ``fem_input`` whose
    condition holds for this design, except values ``None`` (coefficients the law does not use)."""
    out: dict[str, dict[str, Any]] = {}
    for sec, keys in DESIGN_KEYS.items():
        obj = getattr(design, sec)
        part = {k.attr: getattr(obj, k.attr) for k in keys if k.in_fem(design) and getattr(obj, k.attr) is not None}
        if part:
            out[sec] = part
    return out


def preset(name: str = "physical") -> Design:
    """A built-in design (:data:`~coupling.design.presets.PRESETS`): ``"physical"`` (default) or ``"paper"``."""
    try:
        settings = PRESETS[name]
    except (KeyError, TypeError):
        raise DesignError(f"preset `{name}` is unknown; allowed: {', '.join(PRESETS)}") from None
    sections = {sec: SECTIONS[sec](**values) for sec, values in settings.items() if sec != "name"}
    return Design(name=settings["name"], preset=name, **sections)


def with_changes(design: Design, section: str, **changes) -> Design:
    """A copy of ``design`` with keyword ``changes`` (SI attribute names) to one section,
    validated like any design: ``with_changes(d, "fem", level=2)``."""
    return replace(design, **{section: replace(getattr(design, section), **changes)})
