"""``Design``: every input of every stage, loaded from TOML, validated once.

A design file is TOML whose keys carry their display unit in the name (``thickness_um = 40``);
values are converted to SI on load, so everything inside pneumact is SI. Sections:
``[membrane] [material] [chamber] [channel] [gas] [valve] [fem] [system] [liquid] [operation]``. A file
starts from a preset (``preset = "physical"`` or ``"paper"``) and overrides what it lists.
Unknown sections or keys are errors (a misspelt key must not be silently ignored), and every
value is checked against its allowed range with a message naming the key, the value and the
range.

Each key is declared once, as a field of its section (:mod:`coupling.design.sections` and
:mod:`coupling.design.system_sections`, with :func:`coupling.design.keys.key`); loading,
validation, :meth:`Design.to_dict`, the template and the FEM's key (:meth:`Design.fem_key`) are
derived from those declarations (docs/design-keys.md).

Presets
-------
``physical`` (the default)
    FEM membrane curve (large-deformation neo-Hookean), compliance argument P2, isothermal gas
    over chamber + channel, compressible valve flow (calibration A) and eq 2's channel resistance.
``paper``
    Liu, Li & Bao 2015 as printed: each assumption is a named setting — analytic membrane
    (eqs 4/9) with the paper's plane-strain modulus E' = E/(1 − ν)² evaluated at ν = 0.5,
    compliance frozen at ΔP_eval = P1 (model (i) of physics.md §3.3), no gas capacitance,
    constant Rw(opening) (eq 1, linear flow), and the printed Ri = 1.57e12 Pa·s/m³.
"""

from coupling.design.keys import NAME_RULE, DesignError, Key, name_ok, safe_name
from coupling.design.material import LAW_KEYS, MATERIAL_LAWS, law_shear_modulus_pa
from coupling.design.model import DESIGN_KEYS, SECTIONS, Design, fem_payload, preset, with_changes
from coupling.design.presets import PAPER_ASSUMPTIONS, PRESETS
from coupling.design.sections import (
    DEFAULT_MAX_DOFS,
    DEFAULT_RATIO,
    SEAL_FRACTION_RANGE,
    FemSpec,
    LiquidSpec,
    MaterialSpec,
    MembraneSpec,
)
from coupling.design.system_sections import (
    MAX_LIST_VALUES,
    MEMBRANE_LAWS,
    ChamberSpec,
    GasChannelSpec,
    GasSpec,
    OperationSpec,
    SystemSpec,
    ValveSpec,
)
from coupling.design.toml_io import MAX_TOML_BYTES, design_from_mapping, design_toml, load_design, read_toml

__all__ = [
    "Design",
    "DesignError",
    "Key",
    "SECTIONS",
    "DESIGN_KEYS",
    "fem_payload",
    "with_changes",
    "preset",
    "PRESETS",
    "PAPER_ASSUMPTIONS",
    "design_from_mapping",
    "design_toml",
    "load_design",
    "read_toml",
    "MAX_TOML_BYTES",
    "NAME_RULE",
    "name_ok",
    "safe_name",
    "LAW_KEYS",
    "MATERIAL_LAWS",
    "MEMBRANE_LAWS",
    "law_shear_modulus_pa",
    "DEFAULT_MAX_DOFS",
    "DEFAULT_RATIO",
    "MAX_LIST_VALUES",
    "SEAL_FRACTION_RANGE",
    "MembraneSpec",
    "MaterialSpec",
    "ChamberSpec",
    "GasChannelSpec",
    "GasSpec",
    "ValveSpec",
    "FemSpec",
    "SystemSpec",
    "LiquidSpec",
    "OperationSpec",
]
