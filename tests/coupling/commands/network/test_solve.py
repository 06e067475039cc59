"""The integration of a control network (coupling.commands.network.solve): the TBC as the one-node special
case, gas mass conservation for every example, convergence of a blocked line to the
diffusion-equation series (isothermal, adiabatic, with gas inertia). The examples run with the
linear-fit membrane law (1.284 µm/kPa, eq 5) instead of the FEM curve, to keep the suite fast; the
FEM law enters through the same MembraneLaw interface."""

import dataclasses
import math

import numpy as np
import pytest
from _paths import ROOT
from scipy.optimize import brentq

from coupling.build import system_inputs
from coupling.commands.network import load_network, network_from_mapping
from coupling.commands.network.elements import segments_for_accuracy
from coupling.design import preset
from coupling.options import RunOptions
from coupling.system.compliance import LinearFitLaw
from coupling.system.tbc import simulate_transient
from tests.coupling.commands.network._helpers import one_actuator

NOCACHE = RunOptions(cache_dir=None)


# the network files among the examples (examples/ also holds design files, e.g. the valves with a liquid side)
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.toml") if "[network]" in p.read_text(encoding="utf-8"))


def _tbc(direction):
    """`pneumact respond`'s transient for the physical preset with the linear-fit law at opening 0.8."""
    design = preset("physical")
    design = dataclasses.replace(design, system=dataclasses.replace(design.system, membrane_law="linear_fit"))
    law, family, model = system_inputs(design)
    assert isinstance(law, LinearFitLaw)
    model = dataclasses.replace(model, start_pressure_pa=0.0, rtol=1e-11, atol=1e-14)
    return simulate_transient(law, family(0.8), model, supply_pa=80e3, direction=direction)


def test_one_actuator_network_reproduces_the_tbc_transient():
    """supply → valve → channel → actuator (channel lumped as the TBC lumps it) = simulate_transient."""
    tr = _tbc("inflate")
    net = network_from_mapping(one_actuator(t_end_ms=tr.t_end_s * 1e3), options=NOCACHE)
    net = dataclasses.replace(net, rtol=1e-11, atol=1e-14)
    res = net.simulate()
    i = res.actuator_node("v")
    p = res.solution.pressure_gauge_at(tr.t_s)[i]
    err = np.max(np.abs(p - tr.p2_gauge_pa)) / 80e3
    assert err < 1e-6, err
    assert res.assembly.n_nodes == 1  # the valve outlet joined the chamber: the TBC's one node


def test_one_actuator_network_reproduces_the_tbc_venting():
    tr = _tbc("deflate")
    t_off = 1.0  # ≈ 100 time constants: inflated to equilibrium before venting
    net = network_from_mapping(one_actuator(off_ms=[t_off * 1e3], t_end_ms=(t_off + tr.t_end_s) * 1e3), options=NOCACHE)
    net = dataclasses.replace(net, rtol=1e-11, atol=1e-14)
    res = net.simulate()
    p = res.solution.pressure_gauge_at(t_off + tr.t_s)[res.actuator_node("v")]
    assert np.max(np.abs(p - tr.p2_gauge_pa)) / 80e3 < 1e-6


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_conserve_gas_mass(path):
    res = load_network(path, options=NOCACHE, law_override="linear_fit").simulate()
    mb = res.mass_balance
    assert mb["supplied_kg"] > 0 and mb["vented_kg"] > 0
    assert abs(mb["stored_change_kg"] - mb["net_inflow_kg"]) <= 1e-9 * max(
        mb["supplied_kg"], abs(mb["stored_change_kg"])
    )
    # and every actuator closes and opens in every event of the example's schedule
    assert res.events and res.all_reached()


def test_stored_mass_is_the_membrane_and_gas_inventory():
    """The node masses the solver carries equal ρ(p)(V + Vm(P)) of the pressures it reports."""
    res = load_network(EXAMPLES[0], options=NOCACHE, law_override="linear_fit").simulate(t_end_s=0.05)
    sol = res.solution
    m = sol.masses_at(0.03)[:, 0]
    p = sol.pressure_gauge_at(0.03)[:, 0] + sol.physics.p_atm
    np.testing.assert_allclose(sol.physics.stored_mass(p), m, rtol=1e-12)


def test_node_rows_are_those_of_the_whole_dense_output():
    """node_y_at and node_mass (one component's dense output) give bit for bit the rows of y_at (all of them)."""
    pump = ROOT / "examples" / "peristaltic_pump.toml"
    res = load_network(pump, options=NOCACHE, law_override="linear_fit").simulate(t_end_s=0.05)
    sol = res.solution
    assert len(sol.parts) > 1  # several components: the rows come from different parts
    t = np.concatenate([np.linspace(0.0, 0.05, 97), sol.seg_bounds])
    y = sol.y_at(t)
    for i in range(sol.asm.n_nodes):
        np.testing.assert_array_equal(sol.node_y_at(i, t), y[i])
        assert sol.node_mass(i, 0.0123) == sol.y_at(0.0123)[i, 0] * sol.physics.m0[i]
    with pytest.raises(KeyError):
        sol.node_y_at(sol.asm.n_nodes, t)


def _blocked_line(n, dp=1.0, gas_model="isothermal", inertance="off"):
    data = {
        "network": {"name": "blocked", "t_end_ms": 60, "rtol": 1e-11, "atol": 1e-15, "gas_model": gas_model},
        "supply": [{"name": "sup", "pressure_kpa": dp / 1e3}],
        "vent": [{"name": "atm"}],
        "solenoid": [
            {
                "name": "sv",
                "supply": "sup",
                "vent": "atm",
                "outlet": "a",
                "flow": "iso6358",
                "sonic_conductance_dm3_s_bar": 10,
                "critical_ratio": 0.5,
                "on_ms": [0],
            }
        ],
        "tube": [{"name": "t", "from": "a", "length_mm": 1000, "bore_mm": 0.5, "segments": n, "inertance": inertance}],
    }
    return network_from_mapping(data, options=NOCACHE)


def test_blocked_line_converges_to_the_diffusion_series():
    """Small step at one end, closed at the other: p(L, t)/Δ = 1 − Σ 4(−1)^k/((2k+1)π)
    exp(−(2k+1)²π² t/(4 R C)) with R = 8μL/(πr⁴), C = V/p_atm (isothermal linearisation)."""
    net = _blocked_line(5)
    line = net.lines[0]
    R = line.resistance_pa_s_per_m3(net.gas.viscosity_pa_s)
    RC = R * line.volume_m3() / net.p_atm_pa
    t = np.linspace(0.02, 3.0, 150) * RC
    k = np.arange(400)[:, None]
    exact = 1 - np.sum(
        4 * (-1.0) ** k / ((2 * k + 1) * math.pi) * np.exp(-((2 * k + 1) ** 2) * math.pi**2 * t[None, :] / (4 * RC)),
        axis=0,
    )
    errors = {}
    for n in (5, 10, 20, 40):
        res = _blocked_line(n).simulate(t_end_s=t[-1] * 1.01)
        end = res.assembly.node("t:end")
        p = res.solution.pressure_gauge_at(t)[end] / 1.0
        errors[n] = float(np.max(np.abs(p - exact)))
    orders = [math.log2(errors[a] / errors[2 * a]) for a in (5, 10, 20)]
    assert all(1.8 < q < 2.2 for q in orders), (errors, orders)
    chosen = segments_for_accuracy(0.01)
    assert chosen == 5 and errors[chosen] < 0.01


def test_adiabatic_blocked_line_has_the_adiabatic_capacitance():
    """Adiabatic nodes: C = V/(γ p) (the TBC's adiabatic gas), so the same series with RC/γ."""
    net = _blocked_line(40, gas_model="adiabatic")
    line = net.lines[0]
    RC = line.resistance_pa_s_per_m3(net.gas.viscosity_pa_s) * line.volume_m3() / (net.gas.gamma * net.p_atm_pa)
    t = np.linspace(0.02, 3.0, 60) * RC
    k = np.arange(400)[:, None]
    exact = 1 - np.sum(
        4 * (-1.0) ** k / ((2 * k + 1) * math.pi) * np.exp(-((2 * k + 1) ** 2) * math.pi**2 * t[None, :] / (4 * RC)),
        axis=0,
    )
    res = net.simulate(t_end_s=t[-1] * 1.01)
    p = res.solution.pressure_gauge_at(t)[res.assembly.node("t:end")]
    assert np.max(np.abs(p - exact)) < 5e-4  # the N = 40 discretisation error (1.5e-4 isothermal)
    assert res.mass_balance["relative_error"] < 1e-9


def test_blocked_line_with_inertance_converges_to_the_telegraph_series():
    """With gas inertia the line obeys l c p_tt + r c p_t = p_xx (r, c, l per length; l the
    Poiseuille inertance (4/3)ρ/A): each mode sin((2k+1)πx/2L) decays as the damped oscillator
    lc a'' + rc a' + k² a = 0 with a(0) = −4Δ/((2k+1)π), a'(0) = 0 (no flow at t = 0)."""
    net = _blocked_line(40, inertance="on")
    line = net.lines[0]
    L = line.length_m
    r = line.resistance_pa_s_per_m3(net.gas.viscosity_pa_s) / L
    c = line.area_m2 / net.p_atm_pa
    l = 4 / 3 * (net.p_atm_pa / net.gas.rt_j_kg) / line.area_m2
    RC = r * c * L * L
    k = np.arange(300)
    kk = ((2 * k + 1) * math.pi / (2 * L)) ** 2
    alpha = r / (2 * l)  # a'' + 2α a' + ω0² a = 0
    w0sq = kk / (l * c)
    wd = np.sqrt((w0sq - alpha**2).astype(complex))
    amp = -4 * (-1.0) ** k / ((2 * k + 1) * math.pi)
    far = lambda tt: 1 + np.real(np.exp(-alpha * tt) * (np.cos(wd * tt) + alpha * np.sin(wd * tt) / wd)) @ amp  # noqa
    level = 1 - math.exp(-1)
    t63_exact = brentq(lambda tt: far(tt) - level, 0.05 * RC, 0.9 * RC)

    def t63(res):
        i = res.assembly.node("t:end")
        return brentq(lambda tt: res.solution.pressure_gauge_at(tt)[i, 0] - level, 0.05 * RC, 0.9 * RC)

    res = net.simulate(t_end_s=RC)
    res0 = _blocked_line(40).simulate(t_end_s=RC)
    err, err0 = abs(t63(res) / t63_exact - 1), abs(t63(res0) / t63_exact - 1)
    # the wave front (the step arrives at the far end after L·sqrt(lc)) is not resolved in the max
    # norm by any N; the far end's T63 converges (1.6e-5 at N = 40), and without inertia it is off
    assert err < 2e-4 and err0 > 10 * err, (err, err0)
    assert res.mass_balance["relative_error"] < 1e-9
