"""The network solver's analytic Jacobian (coupling.commands.network.jacobian) against finite differences
of the right-hand side: a central difference per column (independent of both Jacobian codes) and
the grouped one-sided difference on the sparsity pattern, for both examples (with their inertial
tube segments), both gas models and two membrane laws, at random non-equilibrium states."""

import dataclasses

import numpy as np
import pytest
from _paths import ROOT

from coupling.commands.network import load_network
from coupling.commands.network.assembly import assemble
from coupling.commands.network.jacobian import AnalyticJacobian, GroupedJacobian
from coupling.commands.network.solve import _Physics
from coupling.options import RunOptions

# the network files among the examples (examples/ also holds membrane design files)
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.toml") if "[network]" in p.read_text(encoding="utf-8"))


def _state(ph, rng):
    """Node masses 1.05-1.6 × rest (pressurised, away from the valves' zero-flow point), random
    inertial-link flows, and valves alternately on and off."""
    n, nq = ph.asm.n_nodes, ph.nq
    y = np.empty(n + nq + 2)
    y[:n] = rng.uniform(1.05, 1.6, n)
    y[n : n + nq] = rng.uniform(-0.3, 0.3, nq)
    y[-2:] = rng.uniform(0.0, 2.0, 2)
    ph.valve_state = [k % 2 == 0 for k in range(len(ph.valve_state))]
    return y


def _central(fun, y, rel=1e-6):
    f0 = fun(0.0, y)
    J = np.empty((f0.size, y.size))
    for j in range(y.size):
        h = rel * max(abs(y[j]), 1.0)
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        J[:, j] = (fun(0.0, yp) - fun(0.0, ym)) / (2 * h)
    return J


@pytest.mark.parametrize("gas_model", ["isothermal", "adiabatic"])
@pytest.mark.parametrize("law", ["linear_fit", "analytic"])
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_analytic_jacobian_equals_finite_differences(path, law, gas_model):
    net = load_network(path, options=RunOptions(cache_dir=None), law_override=law)
    net = dataclasses.replace(net, gas_model=gas_model)
    asm = assemble(net)
    ph = _Physics(net, asm)
    assert ph.nq > 0  # the examples' tubes carry gas inertia
    y = _state(ph, np.random.default_rng(13))
    J = AnalyticJacobian(ph)(0.0, y).toarray()
    Jd = AnalyticJacobian(ph, dense=True)(0.0, y)
    assert np.array_equal(J, Jd)
    Jc = _central(ph.rhs, y)
    scale = np.abs(Jc).max(axis=1, keepdims=True)
    assert np.all(np.abs(J - Jc) <= 1e-6 * scale + 1e-300), np.abs(J - Jc).max()
    # the closed form has no entry outside the solver's sparsity pattern
    pattern = asm.sparsity().toarray() != 0
    assert not np.any(J[~pattern])
    Jg = GroupedJacobian(ph.rhs, asm.sparsity(), asm.n_nodes + ph.nq)(0.0, y).toarray()
    assert np.all(np.abs(J - Jg) <= 1e-5 * scale + 1e-300)


def test_the_three_methods_agree_on_the_eight_valve_line():
    """LSODA (default), BDF and Radau, each with the analytic Jacobian, give the same switching
    times to the solver tolerance (rtol 1e-5: 1e-4 relative allowed) and conserve mass."""
    path = ROOT / "examples" / "eight_valve_line.toml"
    net = load_network(path, options=RunOptions(cache_dir=None), law_override="linear_fit")
    runs = {m: net.simulate(method=m) for m in ("LSODA", "BDF", "Radau")}
    ref = runs["LSODA"].events
    for m, r in runs.items():
        assert r.mass_balance["relative_error"] < 1e-9
        assert len(r.events) == len(ref)
        for e, e0 in zip(r.events, ref):
            for key in ("T63_s", "t97_s", "t_close_s", "t_open_s"):
                if e0[key] is not None:
                    assert e[key] == pytest.approx(e0[key], rel=1e-4), (m, e["actuator"], key)
    with pytest.raises(ValueError, match="method"):
        net.simulate(method="RK45")
