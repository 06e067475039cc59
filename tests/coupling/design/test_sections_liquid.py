"""The [liquid] and [membrane] support keys of a design : loading, cross-checks, keys."""

import pytest

from coupling.build import fem_inputs, liquid_side_of
from coupling.design import DesignError, design_from_mapping, design_toml, preset


def test_default_design_is_unchanged():
    d = preset()
    assert d.liquid.kind == "none" and liquid_side_of(d) is None
    g, _, _ = fem_inputs(d)
    assert g.is_plain
    assert d.fem_key() == design_from_mapping({"liquid": {"depth_um": 15}}).fem_key()  # unused keys


def test_channel_design_and_its_footprint():
    d = design_from_mapping(
        {
            "membrane": {"support": "bonded"},
            "liquid": {"kind": "channel", "width_um": 150, "direction": "y", "depth_um": 12},
        }
    )
    g, _, _ = fem_inputs(d)
    assert g.support == "bonded" and g.margin_m == pytest.approx(80e-6)  # 2 × thickness
    assert g.liquid == "channel" and g.liquid_width_m == pytest.approx(150e-6) and g.liquid_direction == "y"
    side = liquid_side_of(d)
    assert side.valved_length_m == pytest.approx(200e-6)  # the membrane's width, along y
    assert d.fem_key() != preset().fem_key()
    assert "[liquid]" in design_toml(d) and "closed_ratio" in design_toml(d)


@pytest.mark.parametrize(
    "table, match",
    [
        ({"liquid": {"depth_um": 0}}, "liquid.depth_um"),
        ({"liquid": {"depth_um": -3}}, "liquid.depth_um"),
        ({"liquid": {"kind": "channel", "width_um": 250}}, "liquid.width_um"),  # wider than wm = 200 µm
        ({"liquid": {"kind": "tube"}}, "liquid.kind"),
        ({"liquid": {"profile": "triangular"}}, "liquid.profile"),
        ({"liquid": {"closed_ratio": 1}}, "liquid.closed_ratio"),
        ({"membrane": {"support": "glued"}}, "membrane.support"),
        ({"liquid": {"kind": "plane"}, "system": {"membrane_law": "analytic"}}, "membrane_law"),
    ],
)
def test_bad_liquid_input(table, match):
    with pytest.raises(DesignError, match=match):
        design_from_mapping(table)
