"""The paper's scenarios (coupling.paper.scenarios) reproduce physics.md §6 (numbers computed there
independently from the paper's constants): model (i) at 80 kPa, the printed times at ΔP* = 44.6 kPa,
the closed forms of models (ii) and (ii-b)."""

import dataclasses

import pytest

from coupling.reference import PAPER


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
