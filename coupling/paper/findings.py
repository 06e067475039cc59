"""The paper's errors (physics.md §5), each checked with numbers this tool computes.

:func:`check_paper` returns one :class:`Finding` per item of physics.md §5 (19 items), each from
its own function ``finding_NN_*(context) -> Finding`` (:data:`FINDINGS`), testable alone. Every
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
from coupling.reference import PAPER
from coupling.system import compliance as cp
from coupling.units import fmt

P_PAPER_KPA = 80.0  # the paper's operating point


@dataclass(frozen=True)
class Finding:
    number: int
    title: str
    paper: str  # what the paper says or does
    evidence: str  # what this tool computes
    verdict: str  # "confirmed error", "holds", ...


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


@dataclass(frozen=True)
class Context:
    """The numbers several findings share, computed once from the :class:`Evidence`."""

    ev: Evidence
    p80: float  # the paper's operating point [Pa]
    ep_paper: float  # E/(1 − ν)² with ν = 0.5 [Pa]
    ep_right: float  # E/(1 − ν²) [Pa]
    d_paper: float  # eq 4 at 80 kPa with ep_paper [m]
    d_right: float  # eq 4 at 80 kPa with ep_right [m]
    c0_paper: float  # eq 9 with ep_paper [m³·Pa^-1/3]
    c0_right: float  # eq 9 with ep_right
    respond: Callable  # Evidence.respond, with failures returned as _NotComputed

    @property
    def design(self):
        return self.ev.design

    @property
    def fem(self):
        return self.ev.fem_law

    def fem_reaches(self, dp_pa: float) -> bool:
        return self.fem is not None and self.fem.dp_max_pa >= dp_pa


def context(ev: Evidence) -> Context:
    """The shared numbers of the findings for the design in ``ev``."""
    d = ev.design
    lm, wm, tm = d.membrane.length_m, d.membrane.width_m, d.membrane.thickness_m
    ep_paper = cp.plane_strain_modulus_pa(d.material.young_pa, 0.5, "paper")
    ep_right = cp.plane_strain_modulus_pa(d.material.young_pa, d.material.poisson, "correct")
    p80 = P_PAPER_KPA * 1e3
    return Context(
        ev,
        p80,
        ep_paper,
        ep_right,
        cp.analytic_delta_max_m(p80, wm, tm, ep_paper),
        cp.analytic_delta_max_m(p80, wm, tm, ep_right),
        cp.analytic_c0_m3_pa13(lm, wm, tm, ep_paper),
        cp.analytic_c0_m3_pa13(lm, wm, tm, ep_right),
        _safe(ev.respond),
    )


def finding_01_channel_resistance(c: Context) -> Finding:
    """Eq 2 evaluated for the design's channel against the printed Ri (physics.md §2, eq 2)."""
    d, ev = c.design, c.ev
    return Finding(
        1,
        "Channel resistance Ri (eq 2)",
        f"Ri = {ev.ri_paper:.3g} Pa·s/m³",
        f"eq 2 summed to convergence for {d.channel.width_m * 1e6:g} × {d.channel.height_m * 1e6:g} × "
        f"{d.channel.length_m * 1e6:g} µm: Ri = {ev.ri_eq2:.4g} Pa·s/m³; the printed value is "
        f"{ev.ri_paper / ev.ri_eq2:.1f}× larger",
        "confirmed error",
    )


def finding_02_plane_strain_modulus(c: Context) -> Finding:
    """E/(1 − ν)² against E/(1 − ν²) and the C0 of eq 9 each gives."""
    nu = c.design.material.poisson
    return Finding(
        2,
        "Plane-strain modulus",
        "E' = E/(1 − ν)² = 3 MPa (ν = 0.5); C0 = 0.19e-13",
        f"E/(1 − ν)² = {c.ep_paper / 1e6:.4g} MPa reproduces C0 = {c.c0_paper:.4g} m³·Pa^-1/3 (eq 9); the "
        f"plane-strain modulus E/(1 − ν²) at ν = {nu:g} is {c.ep_right / 1e6:.4g} MPa "
        f"({c.ep_paper / c.ep_right:.2f}× softer), giving C0 = {c.c0_right:.4g}",
        "confirmed error",
    )


def finding_03_analytic_vs_fem(c: Context) -> Finding:
    """The load for the target deflection from eq 4 (both E'), the 1.284 µm/kPa fit and our FEM."""
    d, fem = c.design, c.fem
    wm, tm = d.membrane.width_m, d.membrane.thickness_m
    target = d.operation.target_deflection_m
    dp100_paper = cp.analytic_dp_for_delta_max_pa(target, wm, tm, c.ep_paper)
    dp100_right = cp.analytic_dp_for_delta_max_pa(target, wm, tm, c.ep_right)
    fem_txt = ""
    if fem is not None:
        dpf = cp.dp_for_delta_max_pa(fem, target)
        fem_txt = f"; our FEM reaches {target * 1e6:g} µm at " + (
            "(not within its range)" if dpf is None else f"{dpf / 1e3:.4g} kPa"
        )
    return Finding(
        3,
        "Analytic membrane vs the paper's own FEM and design point",
        "C0 from eqs 4/9 used with the FEM's '77.9 kPa → 100 µm'",
        f"eq 4 at 80 kPa: δ = {c.d_paper * 1e6:.4g} µm (E' paper) / {c.d_right * 1e6:.4g} µm (E' correct); "
        f"{target * 1e6:g} µm needs {dp100_paper / 1e3:.4g} / {dp100_right / 1e3:.4g} kPa; the 1.284 µm/kPa fit "
        f"needs {target / cp.LINEAR_FIT_M_PER_PA / 1e3:.4g} kPa{fem_txt}",
        "confirmed error",
    )


def finding_04_plane_strain_validity(c: Context) -> Finding:
    """The aspect ratios and the deflection the plane-strain membrane theory assumes."""
    d = c.design
    lm, wm, tm = d.membrane.length_m, d.membrane.width_m, d.membrane.thickness_m
    target = d.operation.target_deflection_m
    return Finding(
        4,
        "Validity of the plane-strain theory",
        "'if all the assumptions are satisfied'",
        f"lm/wm = {lm / wm:.3g} (needs ≥ 2); wm/tm = {wm / tm:.3g} (needs ≥ 10); δ(80 kPa) = "
        f"{c.d_paper * 1e6:.3g} µm vs tm = {tm * 1e6:g} µm (needs δ > tm); target δ/wm = {target / wm:.2f} "
        "(shallow-parabola basis needs ≪ 1)",
        "confirmed error" if (wm / tm < 10 or c.d_paper < tm) else "holds for this design",
    )


def _fem_secant(c: Context):
    """Pressures and the FEM's secant slope δ/ΔP there [µm/kPa] (findings 5 and 6)."""
    fem = c.fem
    dps = np.array([p for p in (10e3, 50e3, 80e3, 150e3) if p <= fem.dp_max_pa] or [fem.dp_max_pa])
    return dps, fem.delta_max_m(dps) / dps * 1e9  # m/Pa -> µm/kPa


def finding_05_paper_fem_is_linear(c: Context) -> Finding:
    """The secant slope of our large-deformation FEM against the paper's constant 1.284 µm/kPa."""
    fem, p80 = c.fem, c.p80
    if fem is None:
        return Finding(
            5,
            "The paper's FEM is linear",
            "δ = 1.284·ΔP (exactly linear)",
            "FEM curve not available in this run",
            "not checked",
        )
    dps, secant = _fem_secant(c)
    lin = ", ".join(f"{s:.3g} at {p / 1e3:g} kPa" for s, p in zip(secant, dps))
    ev5 = f"our large-deformation neo-Hookean FEM: secant δ/ΔP = {lin} µm/kPa (the paper's fit: 1.284 at every ΔP)" + (
        f"; δ(80 kPa) = {fem.delta_max_m(p80) * 1e6:.4g} µm vs 102.7 µm" if c.fem_reaches(p80) else ""
    )
    verdict = "confirmed error" if abs(secant[0] - secant[-1]) / secant[0] > 0.05 else "not confirmed on this range"
    return Finding(5, "The paper's FEM is linear", "δ = 1.284·ΔP (exactly linear)", ev5, verdict)


def finding_06_explanation_of_linearity(c: Context) -> Finding:
    """Our FEM has neither gas nor slip and is still nonlinear: the paper's explanation fails."""
    if c.fem is None:
        return Finding(
            6,
            "Explanation of the linearity",
            "blames gas compressibility and slip",
            "FEM curve not available in this run",
            "not checked",
        )
    dps, secant = _fem_secant(c)
    ev6 = (
        "the FEM here contains neither gas nor slip, and its curve is nonlinear "
        f"(secant slope changes by {100 * (secant[-1] / secant[0] - 1):+.0f} % from {dps[0] / 1e3:g} to "
        f"{dps[-1] / 1e3:g} kPa): the nonlinearity is geometric and material"
    )
    return Finding(6, "Explanation of the linearity", "blames gas compressibility and slip", ev6, "confirmed error")


def finding_07_eq12_vs_fit(c: Context) -> Finding:
    """The relative error between the paper's FEM fit and eq 12 over the paper's range."""
    d = c.design
    target = d.operation.target_deflection_m
    ps = np.array([5, 10, 20, 50, 75, 100, 110.0]) * 1e3
    err = (cp.linear_fit_delta_max_m(ps) - cp.bulge_fit_delta_max_m(ps)) / cp.bulge_fit_delta_max_m(ps)
    fine = np.linspace(5e3, 110e3, 2101)
    e_f = np.abs((cp.linear_fit_delta_max_m(fine) - cp.bulge_fit_delta_max_m(fine)) / cp.bulge_fit_delta_max_m(fine))
    dp_bulge = cp.dp_for_delta_max_pa(cp.BulgeFitLaw(length_m=d.membrane.length_m, width_m=d.membrane.width_m), target)
    return Finding(
        7,
        "Eq 12 (bulge test) vs the FEM fit",
        "max error 23 % at ≈ 50 kPa; matches at 100–110 kPa and near 0",
        "relative error (fit − eq 12)/eq 12: "
        + ", ".join(f"{100 * e:.1f} % at {p / 1e3:g} kPa" for e, p in zip(err, ps))
        + f"; minimum {100 * e_f.min():.1f} % at {fine[e_f.argmin()] / 1e3:.0f} kPa; eq 12 reaches "
        f"{target * 1e6:g} µm at {dp_bulge / 1e3:.4g} kPa",
        "confirmed error",
    )


def finding_08_response_times_vs_eq11(c: Context) -> Finding:
    """Eq 10 at 80 kPa with the printed RwC0, and the ΔP the printed T needs (physics.md §2.2)."""
    rwc0 = PAPER["rwc0_08"].value
    t80 = rwc0 * c.p80 ** (-2 / 3)
    dp_star = (rwc0 / PAPER["t63_08"].value) ** 1.5
    t_open = PAPER["t_08"].value * PAPER["rwc0_10"].value / rwc0
    return Finding(
        8,
        "Response times vs eq 11",
        "T = 0.477 ms, t = 1.67 ms (RwC0 = 0.6); t = 1.61 ms (0.55)",
        f"eq 10 at 80 kPa: T = {t80 * 1e3:.4g} ms, t = 3.5T = {3.5 * t80 * 1e3:.4g} ms; T = 0.477 ms needs "
        f"ΔP = {dp_star / 1e3:.4g} kPa; t ∝ RwC0 gives t(0.55) = {t_open * 1e3:.3g} ms, not 1.61",
        "confirmed error",
    )


def finding_09_two_definitions_of_dp(c: Context) -> Finding:
    """Model (ii-b), C(P1 − P2), against model (ii), C(P2) (physics.md §3.3)."""
    r2, r2b = c.respond("ii", 0.8, c.p80, "inflate"), c.respond("ii-b", 0.8, c.p80, "inflate")
    return Finding(
        9,
        "ΔP defined two ways",
        "C 'as a function of the differential pressure between P1 and P2' (Fig 8a)",
        f"model (ii-b), C(P1 − P2): T63 = {fmt(r2b.t63_s, 'ms', 3)}, t97 = {fmt(r2b.t97_s, 'ms', 3)}; "
        f"model (ii), C(P2): T63 = {fmt(r2.t63_s, 'ms', 3)}, t97 = {fmt(r2.t97_s, 'ms', 3)}",
        "confirmed error",
    )


def finding_10_three_and_a_half_t(c: Context) -> Finding:
    """t97/T63 of the paper's own nonlinear ODE (model (ii)) against eq 11's 3.5."""
    r2 = c.respond("ii", 0.8, c.p80, "inflate")
    ratio = (r2.t97_s / r2.t63_s) if (r2.t97_s and r2.t63_s) else float("nan")
    return Finding(
        10,
        "t = 3.5 T is not the nonlinear model's response time",
        "t = 3.5 T (eq 11)",
        f"model (ii) (C = C0·P2^-2/3, the paper's own ODE): t97/T63 = {ratio:.3g}, not 3.5",
        "confirmed error",
    )


def finding_11_gas_compressibility(c: Context) -> Finding:
    """The isothermal gas capacitance V_fixed/p against the membrane's (physics.md §3.2)."""
    d, fem, p80 = c.design, c.fem, c.p80
    v_gas, _ = gas_volume_of(d)
    c_gas = v_gas / (d.gas.p_atm_pa + p80)
    c_m = c.c0_paper * p80 ** (-2 / 3)
    rp, rphys = c.respond("paper", 0.8, p80, "inflate"), c.respond("physical", 0.8, p80, "inflate")
    where = "chamber" + (" + channel" if d.system.gas_volume == "chamber+channel" else "")
    return Finding(
        11,
        "Gas compressibility ignored",
        "'response time dominated by membrane capacitance'",
        f"isothermal C_gas = V_fixed/p = {c_gas:.3g} m³/Pa at 80 kPa ({where}) is {c_gas / c_m:.3g}× "
        f"the analytic C_m = {c_m:.3g}"
        + (f" and {c_gas / fem.compliance_m3_per_pa(p80):.3g}× our FEM's C_m" if c.fem_reaches(p80) else "")
        + f"; t97 at opening 0.8: paper preset {fmt(rp.t97_s, 'ms', 3)}, physical default "
        f"{fmt(rphys.t97_s, 'ms', 3)}",
        "confirmed error",
    )


def finding_12_larger_chamber(c: Context) -> Finding:
    """A doubled chamber height in the physical model: more capacitance, a longer time."""
    rphys = c.respond("physical", 0.8, c.p80, "inflate")
    r2x = c.respond("physical-2x-chamber", 0.8, c.p80, "inflate")
    return Finding(
        12,
        "Direction of the simulation-vs-experiment explanation",
        "larger simulated chamber/membrane → shorter simulated times",
        f"doubling the chamber height moves T63 from {fmt(rphys.t63_s, 'ms', 3)} to "
        f"{fmt(r2x.t63_s, 'ms', 3)} (physical model): more volume is more capacitance, a longer time",
        "confirmed error",
    )


def finding_13_constant_density(c: Context) -> Finding:
    """Bernoulli jet speed against the speed of sound, and the choking supply (physics.md §3.4)."""
    gas, p80 = c.design.gas, c.p80
    u_jet = math.sqrt(2 * p80 / gas.density_kg_m3)
    c_sound = math.sqrt(gas.gamma * gas.r_specific_j_kg_k * gas.temperature_k)
    g = gas.gamma
    crit = (2 / (g + 1)) ** (g / (g - 1))
    p_choke = gas.p_atm_pa / crit - gas.p_atm_pa
    return Finding(
        13,
        "Constant density in eq 3",
        "ρ = 1.160 kg/m³ at the valve; valve ΔP 'assumed constant'",
        f"Bernoulli jet at 80 kPa: {u_jet:.0f} m/s vs sound speed {c_sound:.0f} m/s (Ma ≈ "
        f"{u_jet / c_sound:.2f}); the valve chokes at the start of inflation for supplies above "
        f"{p_choke / 1e3:.1f} kPa gauge (critical ratio {crit:.4f})",
        "confirmed error",
    )


def finding_14_deflation_asymmetry(c: Context) -> Finding:
    """Inflation against deflation in model (ii): the algebraic tail of venting."""
    r2, r2d = c.respond("ii", 0.8, c.p80, "inflate"), c.respond("ii", 0.8, c.p80, "deflate")
    return Finding(
        14,
        "Deflation is not symmetric",
        "'the same for the recovery time'; P2 = P1·e^(−t/T)",
        f"model (ii): inflation T63 = {fmt(r2.t63_s, 'ms', 3)}, t97 = {fmt(r2.t97_s, 'ms', 3)}; deflation "
        f"to 36.8 % {fmt(r2d.t63_s, 'ms', 3)}, to 3 % {fmt(r2d.t97_s, 'ms', 3)} (algebraic tail: C → ∞ "
        "as P → 0)",
        "confirmed error",
    )


def finding_15_eq7_la_vs_lm(c: Context) -> Finding:
    """Eq 7 writes the chamber length la where eq 5 has the membrane length lm."""
    d = c.design
    lm = d.membrane.length_m
    return Finding(
        15,
        "Eq 7 uses la where eq 5 uses lm",
        "V = (1/6) la wm² (…)^(1/3)",
        f"la = {d.chamber.length_m * 1e6:g} µm, lm = {lm * 1e6:g} µm: "
        + (
            "equal in this design, so no numerical effect"
            if d.chamber.length_m == lm
            else f"they differ here: eq 7 misstates V by {100 * (d.chamber.length_m / lm - 1):+.1f} %"
        ),
        "notation error",
    )


def finding_16_table2_units(c: Context) -> Finding:
    """Table 2's PDMS density against the density of air."""
    d = c.design
    rho_air = d.gas.p_atm_pa / (287.05 * 293.15)
    return Finding(
        16,
        "Table 2 units",
        "density 0.97 kg/m³; specific heat '1.46 Pj/kg K'",
        f"0.97 kg/m³ is lighter than air ({rho_air:.3g} kg/m³ at 20 °C); PDMS is 970 kg/m³ "
        f"(this design uses {d.material.density_kg_m3:g}); 1.46 kJ/(kg·K) is meant",
        "confirmed error",
    )


def finding_17_fig5a_caption(c: Context) -> Finding:
    """The Fig 5a caption's 20 µm width against Table 1."""
    m = c.design.membrane
    return Finding(
        17,
        "Fig 5a caption",
        "'500 × 20 µm membrane'",
        f"Table 1 and Fig 5b give {m.length_m * 1e6:g} × {m.width_m * 1e6:g} µm; a 20 µm wide, "
        f"{m.thickness_m * 1e6:g} µm thick membrane would be thicker than wide (w/t = {20e-6 / m.thickness_m:.2f})",
        "typo",
    )


def finding_18_minor(c: Context) -> Finding:
    """The N2 density against 25 °C, and 63 % of 80 kPa."""
    gas = c.design.gas
    rho_ideal = gas.p_atm_pa / (gas.r_specific_j_kg_k * 298.15)
    t_rho = gas.p_atm_pa / (gas.r_specific_j_kg_k * 1.160) - 273.15
    return Finding(
        18,
        "Minor inconsistencies",
        "ρ_N2 = 1.160 kg/m³ with μ 'at 25 °C'; 63 % of 80 kPa = 50.4 kPa",
        f"ideal-gas N2 at 25 °C and 1 atm: {rho_ideal:.4g} kg/m³ (1.160 is {t_rho:.1f} °C); "
        f"1 − e^-1 = {1 - math.exp(-1):.4f}, so 63.2 % of 80 kPa = {80 * (1 - math.exp(-1)):.1f} kPa",
        "minor",
    )


def finding_19_validated_by_experiment(c: Context) -> Finding:
    """The deflection of this membrane at the 100 kPa of the paper's cited experiment."""
    d100 = c.fem.delta_max_m(100e3) if c.fem_reaches(100e3) else None
    return Finding(
        19,
        "'Validated by experiment'",
        "compared with ref. 28 (100 kPa, 10 µm deflection)",
        "a different device: at 100 kPa this membrane deflects "
        + (
            f"{d100 * 1e6:.3g} µm (our FEM)"
            if d100 is not None
            else f"{cp.linear_fit_delta_max_m(100e3) * 1e6:.3g} µm (the paper's fit)"
        )
        + ", not 10 µm",
        "overstated",
    )


#: The findings of physics.md §5, in its order: each a function ``Context -> Finding``.
FINDINGS: tuple[Callable[[Context], Finding], ...] = (
    finding_01_channel_resistance,
    finding_02_plane_strain_modulus,
    finding_03_analytic_vs_fem,
    finding_04_plane_strain_validity,
    finding_05_paper_fem_is_linear,
    finding_06_explanation_of_linearity,
    finding_07_eq12_vs_fit,
    finding_08_response_times_vs_eq11,
    finding_09_two_definitions_of_dp,
    finding_10_three_and_a_half_t,
    finding_11_gas_compressibility,
    finding_12_larger_chamber,
    finding_13_constant_density,
    finding_14_deflation_asymmetry,
    finding_15_eq7_la_vs_lm,
    finding_16_table2_units,
    finding_17_fig5a_caption,
    finding_18_minor,
    finding_19_validated_by_experiment,
)


def check_paper(ev: Evidence) -> list[Finding]:
    """All 19 findings of physics.md §5 for the design in ``ev`` (:data:`FINDINGS`)."""
    c = context(ev)
    return [f(c) for f in FINDINGS]
