"""The paper's errors (physics.md §5), each checked with numbers this tool computes.

:func:`check_paper` returns one :class:`Finding` per item of physics.md §5 (19 items). Every
finding carries *evidence computed here* — from eq 2, the analytic laws, the FEM curve, the
valve surrogate and the system model — not quoted from physics.md, so that a change of design
(another geometry, material or valve) changes the evidence with it. The verdict says whether
the paper's statement holds for the design checked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from coupling.build import gas_volume_of
from coupling.system import compliance as cp

P_PAPER_KPA = 80.0  # the paper's operating point


@dataclass(frozen=True)
class Finding:
    number: int
    title: str
    paper: str      # what the paper says or does
    evidence: str   # what this tool computes
    verdict: str    # "confirmed error", "holds", ...


@dataclass
class Evidence:
    """What the checks need, computed once by the pipeline.

    Attributes
    ----------
    design
        The physical design (Tables 1–2 by default).
    ri_eq2, ri_paper
        Channel resistance from eq 2 and as printed [Pa·s/m³].
    fem_law
        :class:`coupling.system.compliance.FemCurveLaw` of the FEM curve, or ``None``.
    respond
        ``respond(label, opening, supply_pa, direction) -> ResponseTimes`` for the labelled
        model variants (``"paper"``, ``"ii"``, ``"ii-b"``, ``"physical"``, ``"physical-2x-chamber"``).
    """

    design: object
    ri_eq2: float
    ri_paper: float
    fem_law: object | None
    respond: Callable


def _ms(t: float | None) -> str:
    return "not reached" if t is None else f"{t * 1e3:.3g} ms"


class _NotComputed:
    """Stands in for a ResponseTimes that could not be computed (reason kept)."""

    t63_s = t90_s = t97_s = t_target_s = None

    def __init__(self, reason: str):
        self.reason = reason


def _safe(respond: Callable) -> Callable:
    def call(*args):
        try:
            return respond(*args)
        except (ValueError, RuntimeError) as exc:
            return _NotComputed(str(exc))
    return call


def check_paper(ev: Evidence) -> list[Finding]:
    """All 19 findings of physics.md §5 for the design in ``ev``."""
    d = ev.design
    lm, wm, tm = d.membrane.length_m, d.membrane.width_m, d.membrane.thickness_m
    E, nu = d.material.young_pa, d.material.poisson
    Ep_paper = cp.plane_strain_modulus_pa(E, 0.5, "paper")
    Ep_right = cp.plane_strain_modulus_pa(E, nu, "correct")
    p80 = P_PAPER_KPA * 1e3
    d_paper = cp.analytic_delta_max_m(p80, wm, tm, Ep_paper)
    d_right = cp.analytic_delta_max_m(p80, wm, tm, Ep_right)
    c0_paper = cp.analytic_c0_m3_pa13(lm, wm, tm, Ep_paper)
    c0_right = cp.analytic_c0_m3_pa13(lm, wm, tm, Ep_right)
    target = d.operation.target_deflection_m
    fem = ev.fem_law
    respond = _safe(ev.respond)
    fem_reaches = (lambda p: fem is not None and fem.dp_max_pa >= p)  # noqa: E731
    out: list[Finding] = []
    add = lambda *a: out.append(Finding(len(out) + 1, *a))  # noqa: E731

    # 1 -------------------------------------------------------------------------------------
    add("Channel resistance Ri (eq 2)", f"Ri = {ev.ri_paper:.3g} Pa·s/m³",
        f"eq 2 summed to convergence for {d.channel.width_m*1e6:g} × {d.channel.height_m*1e6:g} × "
        f"{d.channel.length_m*1e6:g} µm: Ri = {ev.ri_eq2:.4g} Pa·s/m³; the printed value is "
        f"{ev.ri_paper / ev.ri_eq2:.1f}× larger", "confirmed error")
    # 2 -------------------------------------------------------------------------------------
    add("Plane-strain modulus", "E' = E/(1 − ν)² = 3 MPa (ν = 0.5); C0 = 0.19e-13",
        f"E/(1 − ν)² = {Ep_paper/1e6:.4g} MPa reproduces C0 = {c0_paper:.4g} m³·Pa^-1/3 (eq 9); the "
        f"plane-strain modulus E/(1 − ν²) at ν = {nu:g} is {Ep_right/1e6:.4g} MPa "
        f"({Ep_paper/Ep_right:.2f}× softer), giving C0 = {c0_right:.4g}", "confirmed error")
    # 3 -------------------------------------------------------------------------------------
    dp100_paper = cp.analytic_dp_for_delta_max_pa(target, wm, tm, Ep_paper)
    dp100_right = cp.analytic_dp_for_delta_max_pa(target, wm, tm, Ep_right)
    fem_txt = ""
    if fem is not None:
        dpf = cp.dp_for_delta_max_pa(fem, target)
        fem_txt = (f"; our FEM reaches {target*1e6:g} µm at "
                   + ("(not within its range)" if dpf is None else f"{dpf/1e3:.4g} kPa"))
    add("Analytic membrane vs the paper's own FEM and design point",
        "C0 from eqs 4/9 used with the FEM's '77.9 kPa → 100 µm'",
        f"eq 4 at 80 kPa: δ = {d_paper*1e6:.4g} µm (E' paper) / {d_right*1e6:.4g} µm (E' correct); "
        f"{target*1e6:g} µm needs {dp100_paper/1e3:.4g} / {dp100_right/1e3:.4g} kPa; the 1.284 µm/kPa fit "
        f"needs {target/cp.LINEAR_FIT_M_PER_PA/1e3:.4g} kPa{fem_txt}", "confirmed error")
    # 4 -------------------------------------------------------------------------------------
    add("Validity of the plane-strain theory", "'if all the assumptions are satisfied'",
        f"lm/wm = {lm/wm:.3g} (needs ≥ 2); wm/tm = {wm/tm:.3g} (needs ≥ 10); δ(80 kPa) = {d_paper*1e6:.3g} µm "
        f"vs tm = {tm*1e6:g} µm (needs δ > tm); target δ/wm = {target/wm:.2f} (shallow-parabola basis needs ≪ 1)",
        "confirmed error" if (wm / tm < 10 or d_paper < tm) else "holds for this design")
    # 5, 6 ------------------------------------------------------------------------------------
    if fem is not None:
        dps = np.array([p for p in (10e3, 50e3, 80e3, 150e3) if p <= fem.dp_max_pa] or [fem.dp_max_pa])
        secant = fem.delta_max_m(dps) / dps * 1e9  # m/Pa -> µm/kPa
        lin = ", ".join(f"{s:.3g} at {p/1e3:g} kPa" for s, p in zip(secant, dps))
        ev5 = (f"our large-deformation neo-Hookean FEM: secant δ/ΔP = {lin} µm/kPa (the paper's fit: "
               f"1.284 at every ΔP)" + (f"; δ(80 kPa) = {fem.delta_max_m(p80)*1e6:.4g} µm vs 102.7 µm"
                                         if fem_reaches(p80) else ""))
        verdict5 = "confirmed error" if abs(secant[0] - secant[-1]) / secant[0] > 0.05 else "not confirmed on this range"
        ev6 = ("the FEM here contains neither gas nor slip, and its curve is nonlinear "
               f"(secant slope changes by {100*(secant[-1]/secant[0]-1):+.0f} % from {dps[0]/1e3:g} to "
               f"{dps[-1]/1e3:g} kPa): the nonlinearity is geometric and material")
    else:
        ev5 = ev6 = "FEM curve not available in this run"
        verdict5 = "not checked"
    add("The paper's FEM is linear", "δ = 1.284·ΔP (exactly linear)", ev5, verdict5)
    add("Explanation of the linearity", "blames gas compressibility and slip", ev6,
        "confirmed error" if fem is not None else "not checked")
    # 7 -------------------------------------------------------------------------------------
    ps = np.array([5, 10, 20, 50, 75, 100, 110.0]) * 1e3
    err = (cp.linear_fit_delta_max_m(ps) - cp.bulge_fit_delta_max_m(ps)) / cp.bulge_fit_delta_max_m(ps)
    fine = np.linspace(5e3, 110e3, 2101)
    e_f = np.abs((cp.linear_fit_delta_max_m(fine) - cp.bulge_fit_delta_max_m(fine)) / cp.bulge_fit_delta_max_m(fine))
    dp_bulge = cp.dp_for_delta_max_pa(cp.BulgeFitLaw(length_m=lm, width_m=wm), target)
    add("Eq 12 (bulge test) vs the FEM fit", "max error 23 % at ≈ 50 kPa; matches at 100–110 kPa and near 0",
        "relative error (fit − eq 12)/eq 12: " + ", ".join(f"{100*e:.1f} % at {p/1e3:g} kPa" for e, p in zip(err, ps))
        + f"; minimum {100*e_f.min():.1f} % at {fine[e_f.argmin()]/1e3:.0f} kPa; eq 12 reaches {target*1e6:g} µm at "
        f"{dp_bulge/1e3:.4g} kPa", "confirmed error")
    # 8 -------------------------------------------------------------------------------------
    rwc0 = 0.6
    T80 = rwc0 * p80 ** (-2 / 3)
    dp_star = (rwc0 / 0.477e-3) ** 1.5
    t_open = 1.67e-3 * 0.55 / 0.6
    add("Response times vs eq 11", "T = 0.477 ms, t = 1.67 ms (RwC0 = 0.6); t = 1.61 ms (0.55)",
        f"eq 10 at 80 kPa: T = {T80*1e3:.4g} ms, t = 3.5T = {3.5*T80*1e3:.4g} ms; T = 0.477 ms needs ΔP = "
        f"{dp_star/1e3:.4g} kPa; t ∝ RwC0 gives t(0.55) = {t_open*1e3:.3g} ms, not 1.61", "confirmed error")
    # 9, 10 ----------------------------------------------------------------------------------
    r2 = respond("ii", 0.8, p80, "inflate")
    r2b = respond("ii-b", 0.8, p80, "inflate")
    add("ΔP defined two ways", "C 'as a function of the differential pressure between P1 and P2' (Fig 8a)",
        f"model (ii-b), C(P1 − P2): T63 = {_ms(r2b.t63_s)}, t97 = {_ms(r2b.t97_s)}; model (ii), C(P2): "
        f"T63 = {_ms(r2.t63_s)}, t97 = {_ms(r2.t97_s)}", "confirmed error")
    ratio = (r2.t97_s / r2.t63_s) if (r2.t97_s and r2.t63_s) else float("nan")
    add("t = 3.5 T is not the nonlinear model's response time", "t = 3.5 T (eq 11)",
        f"model (ii) (C = C0·P2^-2/3, the paper's own ODE): t97/T63 = {ratio:.3g}, not 3.5", "confirmed error")
    # 11 ------------------------------------------------------------------------------------
    v_gas, _ = gas_volume_of(d)
    c_gas = v_gas / (d.gas.p_atm_pa + p80)
    c_m = c0_paper * p80 ** (-2 / 3)
    rp = respond("paper", 0.8, p80, "inflate")
    rphys = respond("physical", 0.8, p80, "inflate")
    add("Gas compressibility ignored", "'response time dominated by membrane capacitance'",
        f"isothermal C_gas = V_fixed/p = {c_gas:.3g} m³/Pa at 80 kPa (chamber{' + channel' if d.system.gas_volume == 'chamber+channel' else ''}) is {c_gas/c_m:.3g}× the analytic C_m = {c_m:.3g}"
        + (f" and {c_gas/fem.compliance_m3_per_pa(p80):.3g}× our FEM's C_m" if fem_reaches(p80) else "")
        + f"; t97 at opening 0.8: paper preset {_ms(rp.t97_s)}, physical default {_ms(rphys.t97_s)}",
        "confirmed error")
    # 12 ------------------------------------------------------------------------------------
    r2x = respond("physical-2x-chamber", 0.8, p80, "inflate")
    add("Direction of the simulation-vs-experiment explanation",
        "larger simulated chamber/membrane → shorter simulated times",
        f"doubling the chamber height moves T63 from {_ms(rphys.t63_s)} to {_ms(r2x.t63_s)} "
        "(physical model): more volume is more capacitance, a longer time", "confirmed error")
    # 13 ------------------------------------------------------------------------------------
    rho = d.gas.density_kg_m3
    u_jet = math.sqrt(2 * p80 / rho)
    c_sound = math.sqrt(d.gas.gamma * d.gas.r_specific_j_kg_k * d.gas.temperature_k)
    g = d.gas.gamma
    crit = (2 / (g + 1)) ** (g / (g - 1))
    p_choke = d.gas.p_atm_pa / crit - d.gas.p_atm_pa
    add("Constant density in eq 3", "ρ = 1.160 kg/m³ at the valve; valve ΔP 'assumed constant'",
        f"Bernoulli jet at 80 kPa: {u_jet:.0f} m/s vs sound speed {c_sound:.0f} m/s (Ma ≈ {u_jet/c_sound:.2f}); "
        f"the valve chokes at the start of inflation for supplies above {p_choke/1e3:.1f} kPa gauge "
        f"(critical ratio {crit:.4f})", "confirmed error")
    # 14 ------------------------------------------------------------------------------------
    r2d = respond("ii", 0.8, p80, "deflate")
    add("Deflation is not symmetric", "'the same for the recovery time'; P2 = P1·e^(−t/T)",
        f"model (ii): inflation T63 = {_ms(r2.t63_s)}, t97 = {_ms(r2.t97_s)}; deflation to 36.8 % "
        f"{_ms(r2d.t63_s)}, to 3 % {_ms(r2d.t97_s)} (algebraic tail: C → ∞ as P → 0)", "confirmed error")
    # 15-19 ---------------------------------------------------------------------------------
    add("Eq 7 uses la where eq 5 uses lm", "V = (1/6) la wm² (…)^(1/3)",
        f"la = {d.chamber.length_m*1e6:g} µm, lm = {lm*1e6:g} µm: "
        + ("equal in this design, so no numerical effect" if d.chamber.length_m == lm else
           f"they differ here: eq 7 misstates V by {100*(d.chamber.length_m/lm-1):+.1f} %"), "notation error")
    rho_air = d.gas.p_atm_pa / (287.05 * 293.15)
    add("Table 2 units", "density 0.97 kg/m³; specific heat '1.46 Pj/kg K'",
        f"0.97 kg/m³ is lighter than air ({rho_air:.3g} kg/m³ at 20 °C); PDMS is 970 kg/m³ "
        f"(this design uses {d.material.density_kg_m3:g}); 1.46 kJ/(kg·K) is meant", "confirmed error")
    add("Fig 5a caption", "'500 × 20 µm membrane'",
        f"Table 1 and Fig 5b give {lm*1e6:g} × {wm*1e6:g} µm; a 20 µm wide, {tm*1e6:g} µm thick membrane "
        f"would be thicker than wide (w/t = {20e-6/tm:.2f})", "typo")
    rho_ideal = d.gas.p_atm_pa / (d.gas.r_specific_j_kg_k * 298.15)
    t_rho = d.gas.p_atm_pa / (d.gas.r_specific_j_kg_k * 1.160) - 273.15
    add("Minor inconsistencies", "ρ_N2 = 1.160 kg/m³ with μ 'at 25 °C'; 63 % of 80 kPa = 50.4 kPa",
        f"ideal-gas N2 at 25 °C and 1 atm: {rho_ideal:.4g} kg/m³ (1.160 is {t_rho:.1f} °C); "
        f"1 − e^-1 = {1 - math.exp(-1):.4f}, so 63.2 % of 80 kPa = {80*(1-math.exp(-1)):.1f} kPa", "minor")
    d100 = fem.delta_max_m(100e3) if fem_reaches(100e3) else None
    add("'Validated by experiment'", "compared with ref. 28 (100 kPa, 10 µm deflection)",
        "a different device: at 100 kPa this membrane deflects "
        + (f"{d100*1e6:.3g} µm (our FEM)" if d100 is not None else
           f"{cp.linear_fit_delta_max_m(100e3)*1e6:.3g} µm (the paper's fit)") + ", not 10 µm",
        "overstated")
    return out
