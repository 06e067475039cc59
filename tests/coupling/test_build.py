"""coupling.build, the only Design -> stage-objects builder: each law name gives its law, a
membrane CSV gives the curve it holds, and the system inputs agree with the stage objects built
one by one."""

import numpy as np
import pytest

from coupling import build
from coupling.design import preset, with_changes
from coupling.files.membrane import write_membrane_csv
from coupling.system import compliance as cm
from fem.curve import MembraneCurve


def _curve(n=15):
    dp = np.linspace(0.0, 200e3, n)
    d = 5e-10 * dp + 1e-15 * dp ** 2
    return MembraneCurve(dp_pa=dp, delta_max_m=d, swept_volume_m3=2 / 3 * 0.8 * 500e-6 * 200e-6 * d)


def test_membrane_csv_law_round_trip(tmp_path):
    c = _curve()
    path = write_membrane_csv(tmp_path / "membrane.csv", c)
    law = build.membrane_law_of(with_changes(preset(), "system", membrane_law=str(path)))
    assert law.name == "curve membrane.csv"
    p = np.linspace(0, 200e3, 37)
    np.testing.assert_allclose(law.volume_m3(p), cm.FemCurveLaw(c).volume_m3(p), rtol=1e-9)


@pytest.mark.parametrize("name, cls", [("analytic", cm.AnalyticLaw), ("bulge_fit", cm.BulgeFitLaw),
                                       ("linear_fit", cm.LinearFitLaw)])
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
    assert q == pytest.approx(build.flow_family_of(d, valve)(0.8).volume_flow_m3_s(101325.0 + 80e3, 101325.0),
                              rel=1e-12)
    assert law.description == build.membrane_law_of(d).description
