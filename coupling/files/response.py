"""Files of a response study: ``transients.csv`` and ``response.csv`` (the Fig 8-style figures are
:mod:`coupling.plots.response`).

``transients.csv`` (long format, one row per sample): ``opening [-]``, ``P1 [kPa]``,
``direction`` (inflate/deflate), ``t [ms]``, ``P2 [kPa]``, ``delta_max [µm]``, ``V [nL]``,
``Q [µL/min]`` (volume flow into the chamber at chamber conditions; < 0 when venting),
``mdot [kg/s]``.

``response.csv`` (one row per opening, supply and direction): ``opening [-]``, ``P1 [kPa]``,
``direction``, ``T63 [ms]``, ``t90 [ms]``, ``t97 [ms]``, ``t_target [ms]``,
``target_delta [µm]`` (the inflation target or the deflation release deflection),
``target_dP [kPa]`` (the load at that deflection), ``Rw [Pa·s/m³]`` (effective total resistance
at the flow family's ``rw_eval_pa``), ``model`` and ``note``.
**A time that was not reached is an empty cell**, and ``note`` gives the reason ("target 100 µm
needs ΔP = 1600 kPa ≥ supply 80 kPa", "not reached within t_max = 10 s ...", or the error that
stopped the case, in which case every time is empty). With a material band
(``[material] young_mpa = {low, high}`` or ``{mean, sd}``) it has eight more columns,
``T63_band_low [ms]``, ``T63_band_high [ms]`` and the same for ``t90``, ``t97``, ``t_target``: the
range of each time over the band's moduli (empty if it is not reached at some modulus). A design
with a ``[liquid]`` side adds ``t_close [ms]`` (inflation rows) and ``t_open [ms]`` (deflation
rows), and with a band also ``t_close_band_low/high [ms]`` and ``t_open_band_low/high [ms]``
(:mod:`coupling.stages.closing`, :func:`coupling.stages.band.valve_time_band_columns`).

All units are converted by :func:`coupling.files.tables.write_csv`; files are written atomically.
"""

from __future__ import annotations

from pathlib import Path

from coupling.files.tables import write_csv

TRANSIENTS_CSV = "transients.csv"
RESPONSE_CSV = "response.csv"


def write_transients_csv(study, path) -> Path:
    """The transients of every computed case in long format (module docstring)."""
    cols = {k: [] for k in ("opening", "P1", "direction", "t", "P2", "delta_max", "V", "Q", "mdot")}
    for c in study.cases:
        tr = c.transient
        if tr is None:
            continue
        n = tr.t_s.size
        cols["opening"] += [c.opening] * n
        cols["P1"] += [c.supply_pa] * n
        cols["direction"] += [c.direction] * n
        cols["t"] += tr.t_s.tolist()
        cols["P2"] += tr.p2_gauge_pa.tolist()
        cols["delta_max"] += tr.delta_max_m.tolist()
        cols["V"] += tr.volume_m3.tolist()
        cols["Q"] += tr.volume_flow_m3_s.tolist()
        cols["mdot"] += tr.mass_flow_kg_s.tolist()
    units = {
        "opening": "-",
        "P1": "kPa",
        "direction": "",
        "t": "ms",
        "P2": "kPa",
        "delta_max": "µm",
        "V": "nL",
        "Q": "µL/min",
        "mdot": "kg/s",
    }
    return write_csv(
        path, {k: (units[k], v) for k, v in cols.items()}, comment=f"pneumact transients; {study.description}"
    )


def write_response_csv(study, path, extra: dict | None = None) -> Path:
    """One row per opening, supply and direction (module docstring). ``extra`` adds columns
    ``{name: (unit, values in SI)}`` in the order of ``study.cases`` (the material band's
    ``T63_band_low [ms]`` …, :func:`coupling.stages.band.band_columns`)."""
    names = (
        "opening",
        "P1",
        "direction",
        "T63",
        "t90",
        "t97",
        "t_target",
        "target_delta",
        "target_dP",
        "Rw",
        "model",
        "note",
    )
    cols = {k: [] for k in names}
    for c in study.cases:
        rt = c.times
        cols["opening"].append(c.opening)
        cols["P1"].append(c.supply_pa)
        cols["direction"].append(c.direction)
        cols["Rw"].append(study.rw_pa_s_per_m3.get(c.opening))
        if rt is None:
            for k in ("T63", "t90", "t97", "t_target", "target_dP"):
                cols[k].append(None)
            cols["target_delta"].append(
                study.target_deflection_m if c.direction == "inflate" else study.release_deflection_m
            )
            cols["model"].append(study.description)
            cols["note"].append(f"not computed: {c.error}")
            continue
        cols["T63"].append(rt.t63_s)
        cols["t90"].append(rt.t90_s)
        cols["t97"].append(rt.t97_s)
        cols["t_target"].append(rt.t_target_s)
        cols["target_delta"].append(rt.target_deflection_m)
        cols["target_dP"].append(rt.target_dp_pa)
        cols["model"].append(rt.model)
        cols["note"].append("; ".join(f"{k}: {v}" for k, v in rt.reasons.items()))
    units = {
        "opening": "-",
        "P1": "kPa",
        "direction": "",
        "T63": "ms",
        "t90": "ms",
        "t97": "ms",
        "t_target": "ms",
        "target_delta": "µm",
        "target_dP": "kPa",
        "Rw": "Pa·s/m³",
        "model": "",
        "note": "",
    }
    table = {k: (units[k], cols[k]) for k in names}
    for k, (unit, values) in (extra or {}).items():
        if len(values) != len(study.cases):
            raise ValueError(f"extra column `{k}` has {len(values)} values for {len(study.cases)} cases")
        table[k] = (unit, list(values))
    return write_csv(
        path, table, comment=f"pneumact response times (empty cell = not reached, see note); {study.description}"
    )


def write_response_outputs(study, out_dir, extra: dict | None = None) -> dict[str, Path]:
    """Write ``transients.csv`` and ``response.csv`` of a :class:`coupling.system.response.ResponseStudy`
    into ``out_dir`` (created if missing); returns ``{"transients_csv", "response_csv"} -> path``.
    The figures are :func:`coupling.plots.response.response_figures`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {
        "transients_csv": write_transients_csv(study, out / TRANSIENTS_CSV),
        "response_csv": write_response_csv(study, out / RESPONSE_CSV, extra),
    }
