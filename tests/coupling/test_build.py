"""coupling.build, the only Design -> stage-objects builder: each law name gives its law, a
membrane CSV gives the curve it holds, and the system inputs agree with the stage objects built
one by one."""

import numpy as np
import pytest
from _paths import DATA

from coupling import build
from coupling.build import channel_resistance_of, fem_cache_key, membrane_law_of
from coupling.design import design_from_mapping, load_design, preset, with_changes
from coupling.files.membrane import write_membrane_csv
from coupling.system import compliance as cm
from fem.curve import MembraneCurve
from tests.coupling._helpers import contact_curve


def _curve(n=15):
    dp = np.linspace(0.0, 200e3, n)
    d = 5e-10 * dp + 1e-15 * dp**2
    return MembraneCurve(dp_pa=dp, delta_max_m=d, swept_volume_m3=2 / 3 * 0.8 * 500e-6 * 200e-6 * d)


def test_membrane_csv_law_round_trip(tmp_path):
    c = _curve()
    path = write_membrane_csv(tmp_path / "membrane.csv", c)
    law = build.membrane_law_of(with_changes(preset(), "system", membrane_law=str(path)))
    assert law.name == "curve membrane.csv"
    p = np.linspace(0, 200e3, 37)
    np.testing.assert_allclose(law.volume_m3(p), cm.FemCurveLaw(c).volume_m3(p), rtol=1e-9)


@pytest.mark.parametrize(
    "name, cls", [("analytic", cm.AnalyticLaw), ("bulge_fit", cm.BulgeFitLaw), ("linear_fit", cm.LinearFitLaw)]
)
def test_law_names(name, cls):
    assert isinstance(build.membrane_law_of(with_changes(preset(), "system", membrane_law=name)), cls)


def test_fem_law_needs_the_curve():
    with pytest.raises(ValueError, match="needs the FEM curve"):
        build.membrane_law_of(preset())


def test_system_inputs_agree_with_the_parts():
    d = preset("paper")
    law, family, model = build.system_inputs(d)
    assert model == build.system_model_of(d)
    valve = build.valve_of(d)
    q = family(0.8).volume_flow_m3_s(101325.0 + 80e3, 101325.0)
    assert q == pytest.approx(
        build.flow_family_of(d, valve)(0.8).volume_flow_m3_s(101325.0 + 80e3, 101325.0), rel=1e-12
    )
    assert law.description == build.membrane_law_of(d).description


def test_gas_volume_and_ri():
    """V_fixed = chamber (+ channel) (+ dead volume) of Table 1, and Ri computed once (eq 2 or printed)."""
    m = build.system_model_of(preset())
    assert m.fixed_gas_volume_m3 == pytest.approx(4e-11, rel=1e-12)  # 10 nL chamber + 30 nL channel
    d = with_changes(with_changes(preset(), "system", gas_volume="chamber"), "chamber", dead_volume_m3=1e-12)
    assert build.system_model_of(d).fixed_gas_volume_m3 == pytest.approx(1.1e-11)
    assert build.system_model_of(d).gas_volume_label == "chamber + 1 nL dead volume"
    assert build.channel_resistance_of(preset()) == pytest.approx(1.4976e10, rel=1e-3)  # eq 2, physics.md §6
    assert build.channel_resistance_of(preset("paper")) == 1.57e12
    assert build.valve_of(preset()).ri_pa_s_per_m3 == build.channel_resistance_of(preset())


def test_evaluate_at_supply_is_none_everywhere():
    """ "Evaluate the frozen C at the supply" is None in the design and the model; the file writes 0."""
    from coupling.design import design_toml

    d = preset("paper")
    assert d.system.dp_eval_pa is None and build.system_model_of(d).dp_eval_pa is None
    assert "dp_eval_kpa = 0" in design_toml(d)
    assert design_from_mapping(d.to_dict()).system.dp_eval_pa is None
    assert design_from_mapping({"preset": "paper", "system": {"dp_eval_kpa": 44.6}}).system.dp_eval_pa == 44.6e3


TINY = DATA / "tiny.toml"


def test_key_is_dimensionless_and_carries_the_other_ratios():
    d = load_design(TINY)
    k = fem_cache_key(d)
    assert fem_cache_key(with_changes(d, "material", young_pa=2.0e6)) == k
    m = d.membrane
    assert (
        fem_cache_key(
            with_changes(
                d, "membrane", length_m=1.5 * m.length_m, width_m=1.5 * m.width_m, thickness_m=1.5 * m.thickness_m
            )
        )
        == k
    )
    assert fem_cache_key(with_changes(d, "fem", dp_max_pa=30e3, dp_step_pa=2.5e3)) == k
    for section, change in (
        ("membrane", {"thickness_m": 1.1 * m.thickness_m}),
        ("material", {"poisson": 0.49}),
        ("fem", {"level": 1}),
        ("fem", {"load": "dead"}),
    ):
        assert fem_cache_key(with_changes(d, section, **change)) != k, (section, change)


# The paper preset reproduces physics.md §6 (numbers computed there independently from the
# paper's constants), the findings of §5 are all checked, and the attribution names gas
# compressibility as the assumption that moves the response time most (physics.md §3.3).


def test_channel_resistance_paper_and_eq2():
    assert channel_resistance_of(preset("paper")) == 1.57e12
    assert channel_resistance_of(preset("physical")) == pytest.approx(1.4976e10, rel=1e-3)


# summary.md of a valve design: its rows must not fail on our own limits. A contact
# curve, whose δmax plateaus at the ceiling, is a valid compliance law for every variant that
# reads it (law_curve by the curve's provenance), and the headline/attribution rows use the
# design's own supplies when its FEM curve does not reach the paper's 80 kPa.


def test_a_contact_curve_is_a_compliance_law_for_a_variant_without_a_liquid_side():
    paper_fem = with_changes(preset("paper"), "system", membrane_law="fem")
    law = membrane_law_of(paper_fem, contact_curve())
    assert np.all(np.diff(law.curve.delta_max_m) > 0)
    assert law.volume_m3(20e3) == pytest.approx(1e-15 * np.sqrt(20.0), rel=1e-9)  # V is untouched
    with pytest.raises(ValueError, match="strictly increasing"):  # a free curve that dips is still refused
        membrane_law_of(paper_fem, contact_curve(contact=False))
