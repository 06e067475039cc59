"""Files of a network run (``results/<network>/``), written atomically.

- ``network.csv``: ``t [ms]`` and the gauge pressure of every node ``<node> [kPa]`` on an even
  grid plus every switch;
- ``actuators.csv``: per actuator and switching event ``actuator, event, direction, T63 [ms],
  t97 [ms], t_close [ms], t_open [ms], p_reached [kPa], note`` (definitions:
  :mod:`coupling.commands.network.metrics`);
- ``network_lines.png``: the pressure along each line over time (one panel per line, one curve
  per node, coloured by position); ``network_deflection.png``: each actuator's centre deflection
  δmax(P(t)) from its membrane law;
- ``network.json``: nodes, segments per line, solver figures, mass balance, notes, and the
  studies' figures (maximum frequency, tubing share) when they were run;
- ``summary.md``: the solver's figures, the mass balance and the tables of the first close and open
  event per actuator and of the studies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling.files.tables import write_csv
from pneumact_common.atomic import atomic_open, atomic_write_json, atomic_write_text

__all__ = ["write_network_outputs", "sample_times"]

_EVENT_COLUMNS = (
    "actuator",
    "event",
    "direction",
    "T63 [ms]",
    "t97 [ms]",
    "t_close [ms]",
    "t_open [ms]",
    "p_reached [kPa]",
    "note",
)


def sample_times(result) -> np.ndarray:
    sol = result.solution
    n = max(int(result.network.samples_per_s * sol.t_end_s), 2) + 1
    extra = [ts for _, _, ts, _ in sol.switches if 0 <= ts <= sol.t_end_s]
    extra += [tc for _, tc, _, _ in sol.switches if 0 <= tc <= sol.t_end_s]
    return np.unique(np.concatenate([np.linspace(0.0, sol.t_end_s, n), extra]))


def write_network_outputs(result, out_dir: Path, *, figures: bool = True, studies: dict | None = None) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sol, asm, net = result.solution, result.assembly, result.network
    t = sample_times(result)
    P = sol.pressure_gauge_at(t)
    cols = {"t": ("ms", t)}
    for i, name in enumerate(asm.node_names):
        cols[name] = ("kPa", P[i])
    paths = {
        "network.csv": write_csv(
            out_dir / "network.csv", cols, comment=f"network {net.name}: gauge pressure of every node"
        )
    }
    ev = result.events
    ms = lambda v: None if v is None else v  # noqa: E731
    ecols = {
        "actuator": ("", [e["actuator"] for e in ev]),
        "event": ("", [e["event"] for e in ev]),
        "direction": ("", [e["direction"] for e in ev]),
        "T63": ("ms", [ms(e["T63_s"]) for e in ev]),
        "t97": ("ms", [ms(e["t97_s"]) for e in ev]),
        "t_close": ("ms", [ms(e["t_close_s"]) for e in ev]),
        "t_open": ("ms", [ms(e["t_open_s"]) for e in ev]),
        "p_reached": ("kPa", [e["p_reached_pa"] for e in ev]),
        "note": (
            "",
            [
                f"{e['solenoid']} command at {e['t_command_s'] * 1e3:.6g} ms; times from the command; " + e["note"]
                for e in ev
            ],
        ),
    }
    paths["actuators.csv"] = write_csv(
        out_dir / "actuators.csv", ecols, comment=f"network {net.name}: switching events per actuator"
    )
    info = {
        "network": net.name,
        "source": net.source,
        "gas_model": net.gas_model,
        "accuracy": net.accuracy,
        "close_fraction": net.close_fraction,
        "open_fraction": net.open_fraction,
        "t_end_ms": sol.t_end_s * 1e3,
        "nodes": asm.node_names,
        "node_volume_nl": [v * 1e12 for v in asm.volume_m3],
        "segments_per_line": asm.segments,
        "solver": result.stats,
        "mass_balance": result.mass_balance,
        "notes": result.notes,
        "actuators": {
            a.name: {"design": a.design_name, **a.meta} for acts in asm.actuator_nodes.values() for a in acts
        },
    }
    if studies:
        info["studies"] = studies
    paths["network.json"] = atomic_write_json(out_dir / "network.json", info)
    paths["summary.md"] = atomic_write_text(out_dir / "summary.md", summary_text(result, studies or {}))
    if figures:
        paths.update(_figures(result, t, P, out_dir))
    return paths


def _fmt(v, scale=1e3, digits=4):
    return "—" if v is None else f"{v * scale:.{digits}g}"


def summary_text(result, studies: dict) -> str:
    net, st, mb = result.network, result.stats, result.mass_balance
    lines = [
        f"# Network `{net.name}`",
        "",
        f"{st['nodes']} gas nodes ({st['states']} states: node masses, the mass flows of tube segments with "
        f"gas inertia and the two mass quadratures), "
        f"{st['segments']} integration segments, {st['steps']} steps, {st['njev']} Jacobian evaluations, "
        f"{st['nfev']} right-hand sides (the wall time is in network.json: this file stays the same when the "
        "results are regenerated).",
        f"Mass balance: stored change {mb['stored_change_kg']:.6g} kg, net inflow {mb['net_inflow_kg']:.6g} kg, "
        f"relative error {mb['relative_error']:.2g}.",
        "",
        f"Closed: chamber pressure ≥ the actuator's closing pressure (its `closing_pressure_kpa`, else the "
        f"computed closing of its valve design's liquid side, else {net.close_fraction:g} × supply; "
        "actuators.csv's note names the source); open: below the matching opening pressure "
        f"(else ≤ {net.open_fraction:g} × supply). Times are from the solenoid command (they include its "
        "switching delay).",
        "",
        "## First close and open event per actuator",
        "",
        "| actuator | t_close [ms] | T63 close [ms] | t_open [ms] | T63 open [ms] |",
        "|---|---|---|---|---|",
    ]
    seen = {}
    for e in result.events:
        seen.setdefault(e["actuator"], {}).setdefault(e["direction"], e)
    for name, d in seen.items():
        c, o = d.get("close", {}), d.get("open", {})
        lines.append(
            f"| {name} | {_fmt(c.get('t_close_s'))} | {_fmt(c.get('T63_s'))} | {_fmt(o.get('t_open_s'))} | "
            f"{_fmt(o.get('T63_s'))} |"
        )
    if "max_frequency" in studies:
        mf = studies["max_frequency"]
        lines += [
            "",
            "## Highest frequency",
            "",
            f"Every valve still reaches its closing pressure in each close window and its opening pressure in "
            f"each open window up to **{mf['frequency_hz']:.4g} Hz** in the periodic regime (fails at "
            f"{mf['upper_hz']:.4g} Hz; {mf['cycles']} cycles judged after {mf['warmup_cycles']} warm-up cycle, "
            f"bisection to {100 * mf['rel_tol']:g} %).",
        ]
        if "max_frequency_from_rest" in studies:
            r = studies["max_frequency_from_rest"]
            lines.append(
                f"Counting the start from rest as well (the first {r['cycles']} cycles, where the sequence may "
                f"give a valve a one-phase first window): **{r['frequency_hz']:.4g} Hz**."
            )
    if "tube_share" in studies:
        lines += [
            "",
            "## The tubing's share of the response (same network, zero-length tubes)",
            "",
            "Shares: 1 − t(no tubes)/t, and in brackets the same after the solenoid's switching delay "
            "(the share of the pneumatic response).",
            "",
            "| actuator | t_close [ms] | without tubes [ms] | tubing's share | t_open [ms] | without tubes [ms] "
            "| tubing's share |",
            "|---|---|---|---|---|---|---|",
        ]
        pc = lambda v: "—" if v is None else f"{100 * v:.1f} %"  # noqa: E731
        for name, r in studies["tube_share"].items():
            lines.append(
                f"| {name} | {_fmt(r['t_close_ms'], 1)} | {_fmt(r['t_close_no_tube_ms'], 1)} | "
                f"{pc(r['share_close'])} ({pc(r['share_close_after_delay'])}) | {_fmt(r['t_open_ms'], 1)} | "
                f"{_fmt(r['t_open_no_tube_ms'], 1)} | {pc(r['share_open'])} ({pc(r['share_open_after_delay'])}) |"
            )
    if result.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in result.notes]
    return "\n".join(lines) + "\n"


def _figures(result, t, P, out_dir: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    asm = result.assembly
    by_line: dict[str, list] = {}
    for piece in asm.pieces:
        by_line.setdefault(piece.line, []).append(piece)
    n = len(by_line)
    ncol = min(n, 3)
    nrow = -(-n // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False, sharex=True)
    for ax, (line, pieces) in zip(axes.flat, by_line.items()):
        nodes, xs = [], []
        for p in pieces:
            for i, x in zip(p.nodes, p.positions_m):
                if i not in nodes:
                    nodes.append(i)
                    xs.append(x)
        cmap = plt.get_cmap("viridis")
        span = max(xs) - min(xs) or 1.0
        for i, x in zip(nodes, xs):
            ax.plot(t * 1e3, P[i] / 1e3, color=cmap((x - min(xs)) / span), lw=0.8)
        ax.set_title(f"{pieces[0].kind} {line} (colour: position 0–{max(xs) * 1e3:.5g} mm)", fontsize=8)
        ax.set_ylabel("gauge pressure [kPa]")
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("t [ms]")
    fig.tight_layout()
    p1 = out_dir / "network_lines.png"
    _save(fig, p1)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for i, acts in sorted(asm.actuator_nodes.items()):
        for a in acts:
            Pi = np.clip(P[i], -a.law.dp_max_pa, a.law.dp_max_pa)
            ax.plot(t * 1e3, np.asarray(a.law.delta_max_m(Pi)) * 1e6, lw=1.0, label=a.name)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("centre deflection δmax [µm]")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"network {result.network.name}: actuator deflection", fontsize=9)
    fig.tight_layout()
    p2 = out_dir / "network_deflection.png"
    _save(fig, p2)
    plt.close(fig)
    return {"network_lines.png": p1, "network_deflection.png": p2}


def _save(fig, path: Path) -> None:
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
