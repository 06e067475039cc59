"""Flow-law adapters (coupling/flow.py): the valve-map series solve against closed forms, and
the adapters against the valve model they wrap."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from cfd_surrogate.calibration import calibrate_valve
from cfd_surrogate.channel import RI_PAPER_PA_S_PER_M3
from cfd_surrogate.valve_map import ValveMap
from coupling.build import channel_resistance_of, system_model_of
from coupling.design import preset
from coupling.system.flow import (
    CompressibleValveFlow,
    FlowFamily,
    IncompressibleValveFlow,
    LinearFlow,
    ValveMapFlow,
    linear_flow_from_valve,
)

PA = 101325.0
RI = 1.4976e10


def _map(rv_of_dp):
    s = np.array([0.2, 0.6, 1.0])
    dp = np.geomspace(1e3, 200e3, 12)
    return ValveMap(opening=s, dp_pa=dp, rv_pa_s_per_m3=np.array([[rv_of_dp(p) / x for p in dp] for x in s]))


def test_valve_map_constant_rv_is_series_resistance():
    vm = _map(lambda p: 3e13)
    f = ValveMapFlow(vm, 1.0, RI)
    for dp in (2e3, 80e3, -30e3):
        assert f.volume_flow_m3_s(PA + dp, PA) == pytest.approx(dp / (RI + 3e13), rel=1e-10)
    assert f.volume_flow_m3_s(PA, PA) == 0.0


def test_valve_map_quadratic_valve_solves_the_series():
    # an inertial valve Rv = k·sqrt(ΔPv) (eq 3 at fixed ΔP) with a large Ri: ΔP = Ri Q + ΔPv, Q = ΔPv/Rv
    k = 1e11
    vm = _map(lambda p: k * math.sqrt(p))
    f = ValveMapFlow(vm, 1.0, 1e13)
    dp = 80e3
    q = f.volume_flow_m3_s(PA + dp, PA)
    # closed form: ΔPv = (Q k)², so ΔP = Ri Q + k² Q²  =>  Q = (−Ri + sqrt(Ri² + 4k²ΔP))/(2k²)
    q_ref = (-1e13 + math.sqrt(1e26 + 4 * k * k * dp)) / (2 * k * k)
    assert q == pytest.approx(q_ref, rel=1e-6)  # the map interpolates log Rv in log ΔP: exact for a power law
    with pytest.raises(ValueError, match="opening"):
        ValveMapFlow(vm, 0.1, RI)


def test_valve_map_on_arrays_is_the_scalar_root_find():
    # the quadrature of a transient asks for the flow at all its nodes at once: the vectorised
    # root find gives what Brent gives one pressure at a time, venting and zero flow included
    k = 1e11
    f = ValveMapFlow(_map(lambda p: k * math.sqrt(p)), 0.8, 1e13)
    p_to = PA + np.array([-40e3, -5e3, -0.5e3, 0.0, 1e3, 20e3, 79e3, 80e3])
    got = f.volume_flow_m3_s(PA + 80e3, p_to)
    assert got.shape == p_to.shape and got[-1] == 0.0
    np.testing.assert_allclose(got, [f.volume_flow_m3_s(PA + 80e3, float(x)) for x in p_to], rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="outside the valve table"):
        f.volume_flow_m3_s(PA + 500e3, p_to)


def test_incompressible_valve_on_arrays():
    valve = calibrate_valve("A", variant="incompressible", ri_pa_s_per_m3=RI)
    inc = IncompressibleValveFlow(valve, 0.8, RI)
    p_to = PA + np.array([-30e3, 0.0, 5e3, 79e3])
    np.testing.assert_allclose(
        inc.volume_flow_m3_s(PA + 80e3, p_to),
        [inc.volume_flow_m3_s(PA + 80e3, float(x)) for x in p_to],
        rtol=1e-15,
        atol=0,
    )


def test_adapters_call_the_valve():
    valve = calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=RI)
    c = CompressibleValveFlow(valve, 0.8, RI)
    assert c.mass_flow_kg_s(PA + 80e3, PA) == valve.mass_flow_kg_s(PA + 80e3, PA, 0.8, ri_pa_s_per_m3=RI)
    assert c.mass_flow_kg_s(PA, PA + 80e3) < 0  # venting
    inc = IncompressibleValveFlow(valve, 0.8, RI)
    assert inc.volume_flow_m3_s(PA + 5e3, PA) == valve.volume_flow_incompressible_m3_s(5e3, 0.8, ri_pa_s_per_m3=RI)
    # the paper's constant Rw(0.8) at 80 kPa is the calibration target 3.158e13 (valve A)
    assert linear_flow_from_valve(valve, 0.8, ri_pa_s_per_m3=RI).rw_pa_s_per_m3 == pytest.approx(3.158e13, rel=1e-6)
    fam = FlowFamily.from_valve(valve, "compressible", ri_pa_s_per_m3=RI)
    assert isinstance(fam(1.0), CompressibleValveFlow)
    with pytest.raises(ValueError, match="`flow`"):
        FlowFamily.from_valve(valve, "laminar", ri_pa_s_per_m3=RI)


def test_linear_family_table_and_validation():
    fam = FlowFamily.linear({0.8: 3.158e13})
    assert fam(0.8).volume_flow_m3_s(PA + 1e3, PA) == pytest.approx(1e3 / 3.158e13)
    with pytest.raises(ValueError, match="has no Rw"):
        fam(0.5)
    with pytest.raises(ValueError, match="`rw_pa_s_per_m3`"):
        LinearFlow(-1.0)


# ---------------------------------------------------------------------------------------------
# the physical default with the valve surrogate against physics.md §3.3 / §6 (tolerance 5 %:
# "depends on the surrogate"), and mass conservation through the real compressible valve

from coupling.system.compliance import AnalyticLaw  # noqa: E402
from coupling.system.response import response_times  # noqa: E402
from coupling.system.tbc import simulate_transient  # noqa: E402

PAPER_MODEL = system_model_of(preset("paper"))  # model (i): frozen C, no gas, linear flow (physics.md §3.3)
PHYSICAL_MODEL = system_model_of(preset())
RI_EQ2 = channel_resistance_of(preset())  # eq 2 for Table 1's channel


@pytest.fixture(scope="module")
def valve_a():
    return calibrate_valve("A", variant="compressible", ri_pa_s_per_m3=RI_EQ2)


def test_model_iii_b_valve_a(valve_a):
    model = PHYSICAL_MODEL
    flow = CompressibleValveFlow(valve_a, 0.8, RI_EQ2)
    _, rt = response_times(AnalyticLaw(), flow, model, supply_pa=80e3)
    assert rt.t63_s == pytest.approx(10.4e-3, rel=0.05)
    assert rt.t97_s == pytest.approx(22.2e-3, rel=0.05)
    _, rt = response_times(AnalyticLaw(), flow, model, supply_pa=80e3, direction="deflate")
    assert rt.t63_s == pytest.approx(11.3e-3, rel=0.05)  # to 36.8 %
    assert rt.t97_s == pytest.approx(28.6e-3, rel=0.05)  # to 3.02 %


def test_model_ii_c_bulge_gas_only(valve_a):
    # physics.md §3.3 (ii-c) "compressible valve, analytic membrane, no gas": 1.35 / 2.48 ms
    model = replace(PHYSICAL_MODEL, fixed_gas_volume_m3=0.0, gas_volume_label="membrane")
    _, rt = response_times(AnalyticLaw(), CompressibleValveFlow(valve_a, 0.8, RI_EQ2), model, supply_pa=80e3)
    assert rt.t63_s == pytest.approx(1.35e-3, rel=0.05)
    assert rt.t97_s == pytest.approx(2.48e-3, rel=0.05)


def test_mass_conserved_through_the_compressible_valve(valve_a):
    model = PHYSICAL_MODEL
    tr = simulate_transient(
        AnalyticLaw(modulus="correct", poisson=0.499),
        CompressibleValveFlow(valve_a, 1.0, RI_EQ2),
        model,
        supply_pa=150e3,
    )
    p2 = tr.p2_gauge_pa + model.p_atm_pa
    m = p2 * (model.fixed_gas_volume_m3 + tr.volume_m3) / (model.gas.r_specific_j_kg_k * model.gas.temperature_k)
    np.testing.assert_allclose(tr.mass_in_kg, m - m[0], rtol=0, atol=1e-6 * (m[-1] - m[0]))


def test_valve_map_route_matches_the_valve_it_tabulates():
    # the same incompressible valve, directly and through its own Rv(s, ΔP) table: the series
    # solve Ri Q + Rv(ΔPv) Q = ΔP is the same physics, so T63/t97 differ only by the table's
    # interpolation (exact at nodes; s = 0.8 is a node) and the held Rv below its 5 kPa column
    # the paper's Ri (5 % of Rw) so that dropping or double-counting the channel would show
    model = PHYSICAL_MODEL
    ri = RI_PAPER_PA_S_PER_M3
    valve = calibrate_valve("A", variant="incompressible", ri_pa_s_per_m3=ri)
    vm = valve.table(variant="incompressible", dps_pa=np.geomspace(1e3, 200e3, 25))
    law = AnalyticLaw()
    _, direct = response_times(law, IncompressibleValveFlow(valve, 0.8, ri), model, supply_pa=80e3)
    _, mapped = response_times(law, ValveMapFlow(vm, 0.8, ri), model, supply_pa=80e3)
    assert mapped.t63_s == pytest.approx(direct.t63_s, rel=2e-3)
    assert mapped.t97_s == pytest.approx(direct.t97_s, rel=2e-3)
