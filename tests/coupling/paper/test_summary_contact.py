"""summary.md of a valve design (issue 11): its rows must not fail on our own limits. A contact
curve, whose δmax plateaus at the ceiling, is a valid compliance law for every variant that
reads it (law_curve by the curve's provenance), and the headline/attribution rows use the
design's own supplies when its FEM curve does not reach the paper's 80 kPa."""

import numpy as np
import pytest

from coupling.build import membrane_law_of
from coupling.design import design_from_mapping, preset, with_changes
from fem.curve import MembraneCurve


def _contact_curve(dp_max_pa=40e3, contact=True):
    dp = np.linspace(0.0, dp_max_pa, 9)
    delta = np.minimum(10e-6, 3e-9 * dp)  # held by the ceiling at 10 µm
    delta[-2] += 1e-9  # a dip within the penetration bound
    vol = 1e-15 * np.sqrt(dp / 1e3)
    prov = {"contact": "ChannelCeiling"} if contact else {}
    return MembraneCurve(dp_pa=dp, delta_max_m=delta, swept_volume_m3=vol, provenance=prov)


def test_a_contact_curve_is_a_compliance_law_for_a_variant_without_a_liquid_side():
    paper_fem = with_changes(preset("paper"), "system", membrane_law="fem")
    law = membrane_law_of(paper_fem, _contact_curve())
    assert np.all(np.diff(law.curve.delta_max_m) > 0)
    assert law.volume_m3(20e3) == pytest.approx(1e-15 * np.sqrt(20.0), rel=1e-9)  # V is untouched
    with pytest.raises(ValueError, match="strictly increasing"):  # a free curve that dips is still refused
        membrane_law_of(paper_fem, _contact_curve(contact=False))


def test_headline_supply_is_the_designs_own_when_the_curve_stops_short():
    from coupling.paper.scenarios import Scenarios
    from coupling.paper.summary import P80, headline_supply

    design = design_from_mapping({"liquid": {"kind": "channel"}, "operation": {"supplies_kpa": [20, 40, 60]}})
    p1, why = headline_supply(Scenarios(design, preset("paper"), _contact_curve(40e3)))
    assert p1 == 40e3 and "40 kPa" in why and "instead of the paper's 80 kPa" in why
    p1, why = headline_supply(Scenarios(design, preset("paper"), _contact_curve(90e3)))
    assert p1 == P80 and why == ""
