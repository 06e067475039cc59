"""The findings of physics.md §5 (coupling.paper.findings): all nineteen are checked with computed evidence, each
by its own function."""

import pytest

from coupling.build import channel_resistance_of
from coupling.design import preset
from coupling.paper.findings import Evidence, check_paper
from coupling.reference import PAPER


def test_all_nineteen_findings_have_computed_evidence(scen):
    phys = scen.physical
    ev = Evidence(phys, channel_resistance_of(phys), 1.57e12, None, scen.respond)
    findings = check_paper(ev)
    assert [f.number for f in findings] == list(range(1, 20))
    assert all(f.evidence and f.verdict for f in findings)
    # the Ri finding states the ratio computed from eq 2 (physics.md §2: 104.8×)
    assert "104.8×" in findings[0].evidence
    # item 4: the design violates wm/tm ≥ 10 and δ > tm
    assert findings[3].verdict == "confirmed error"


def test_each_finding_is_its_own_function():
    """A finding can be computed alone from a context: no FEM curve and no system model needed for
    the ones that do not use them; physics.md §6 numbers (choking above 90.5 kPa gauge; the printed
    Ri 104.8× eq 2's) come out of the closed forms."""
    from coupling.paper import findings as fd

    def no_model(*args):
        raise ValueError("not computed in this test")

    d = preset("physical")
    ri_eq2 = channel_resistance_of(d)
    c = fd.context(Evidence(d, ri_eq2, PAPER["ri"].value, None, no_model))
    assert len(fd.FINDINGS) == 19 and [f(c).number for f in fd.FINDINGS] == list(range(1, 20))
    g = d.gas.gamma
    p_choke = d.gas.p_atm_pa * ((g + 1) / 2) ** (g / (g - 1)) - d.gas.p_atm_pa
    assert p_choke == pytest.approx(90.5e3, abs=0.1e3)
    assert f"{p_choke / 1e3:.1f} kPa gauge" in fd.finding_13_constant_density(c).evidence
    assert f"{PAPER['ri'].value / ri_eq2:.1f}× larger" in fd.finding_01_channel_resistance(c).evidence
    assert fd.finding_05_paper_fem_is_linear(c).verdict == "not checked"  # no FEM curve
    assert "not reached" in fd.finding_09_two_definitions_of_dp(c).evidence  # the model failed: said so
