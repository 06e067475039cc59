"""The paper preset reproduces physics.md §6 (numbers computed there independently from the
paper's constants), the findings of §5 are all checked, and the attribution names gas
compressibility as the assumption that moves the response time most (physics.md §3.3)."""

import dataclasses

import pytest

from coupling.build import channel_resistance_of
from coupling.design import preset
from coupling.paper.findings import Evidence, check_paper
from coupling.paper.scenarios import Scenarios
from coupling.paper.summary import attribution, headline_rows, render_summary
from coupling.reference import PAPER


@pytest.fixture(scope="module")
def scen():
    # no FEM here (fast): the physical column uses the paper's FEM fit as its membrane law
    phys = preset("physical")
    phys = dataclasses.replace(phys, system=dataclasses.replace(phys.system, membrane_law="linear_fit"))
    return Scenarios(phys, preset("paper"), None)


# model (i), eq 10: T = Rw·C0·ΔP^-2/3 with the printed RwC0 = 0.6 (opening 0.8) and Rw(1.0)·C0
@pytest.mark.parametrize(
    "opening, rwc0", [(0.8, PAPER["rwc0_08"].value), (1.0, PAPER["rw_full"].value * PAPER["c0"].value)]
)
def test_model_i_at_80_kpa(scen, opening, rwc0):
    rt = scen.respond("paper", opening, 80e3)
    assert rt.t63_s == pytest.approx(rwc0 * 80e3 ** (-2 / 3), rel=1e-3)  # 0.3232 / 0.2937 ms (physics.md §6)
    # an exponential: t97 (96.98 %) is 3.5 T
    assert rt.t97_s / rt.t63_s == pytest.approx(3.5, rel=2e-3)


def test_printed_times_need_dp_star_44_6_kpa(scen):
    paper = scen.paper
    d = dataclasses.replace(paper, system=dataclasses.replace(paper.system, dp_eval_pa=44.61e3))
    rt = scen.run(d, 0.8, 80e3)
    assert rt.t63_s == pytest.approx(PAPER["t63_08"].value, rel=2e-3)
    assert rt.t97_s == pytest.approx(PAPER["t_08"].value, rel=3e-3)


def test_model_ii_and_ii_b_closed_forms(scen):
    # physics.md §6: (ii) 1.054 / 1.950 ms (1 %), (ii-b) 0.4594 / 4.514 ms (0.5 %)
    r2 = scen.respond("ii", 0.8, 80e3)
    assert r2.t63_s * 1e3 == pytest.approx(1.054, rel=1e-2)
    assert r2.t97_s * 1e3 == pytest.approx(1.950, rel=1e-2)
    r2b = scen.respond("ii-b", 0.8, 80e3)
    assert r2b.t63_s * 1e3 == pytest.approx(0.4594, rel=5e-3)
    assert r2b.t97_s * 1e3 == pytest.approx(4.514, rel=5e-3)


def test_channel_resistance_paper_and_eq2():
    assert channel_resistance_of(preset("paper")) == 1.57e12
    assert channel_resistance_of(preset("physical")) == pytest.approx(1.4976e10, rel=1e-3)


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


def test_attribution_puts_gas_compressibility_first(scen):
    rows = attribution(scen)
    factors = {r[0].split("`")[1]: float(r[2]) for r in rows[1:-1] if r[2] not in ("—",)}
    assert max(factors, key=factors.get) == "system.gas_capacitance"
    # physics.md §3.3: the isothermal gas raises the time by an order of magnitude
    assert factors["system.gas_capacitance"] > 10


def test_summary_renders_every_section(scen):
    text = render_summary(
        design_name="t",
        headline=headline_rows(scen, ri_paper=1.57e12, ri_eq2=1.5e10),
        attribution_rows=attribution(scen),
        findings=[],
    )
    for heading in ("## Headline numbers", "## Which assumption", "## The paper's errors"):
        assert heading in text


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
