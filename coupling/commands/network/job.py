"""The ``pneumact network`` job: simulate, the two studies, and the files.

Studies (each one extra set of runs of the same network):

- **tubing's share** of each actuator's response: the same network with every tube of zero
  length (the solenoid outlet joined to the channel inlet), share = 1 − t(no tubes)/t for the
  first close (t_close) and the first open (t_open) event, and the same with the solenoid's
  switching delay taken off both times (the share of the pneumatic response);
- **highest frequency** for periodic schedules (:func:`coupling.commands.network.metrics.max_frequency`):
  in the periodic regime (3 cycles judged after 1 warm-up cycle) and from rest (the first
  3 cycles, where a phase sequence may start a valve with a one-phase window).
"""

from __future__ import annotations

from pathlib import Path

from .metrics import max_frequency
from .outputs import write_network_outputs

__all__ = ["tube_share", "run_network"]


def _first(result, name: str, direction: str) -> float | None:
    key = "t_close_s" if direction == "close" else "t_open_s"
    for e in result.events:
        if e["actuator"] == name and e["direction"] == direction:
            return e[key]
    return None


def tube_share(net, result) -> dict:
    """Per actuator: first t_close/t_open with and without tubes (ms) and the tubing's share."""
    if not any(ln.kind == "tube" and ln.length_m > 0 for ln in net.lines):
        return {}
    r0 = net.with_tube_length(0.0).simulate(t_end_s=result.solution.t_end_s)
    out = {}
    for e in result.events:
        name = e["actuator"]
        if name in out:
            continue
        delay = next(sv.delay_s for sv in net.solenoids if sv.name == e["solenoid"])
        row = {"delay_ms": delay * 1e3}
        for d in ("close", "open"):
            t, t0 = _first(result, name, d), _first(r0, name, d)
            row[f"t_{d}_ms"] = None if t is None else t * 1e3
            row[f"t_{d}_no_tube_ms"] = None if t0 is None else t0 * 1e3
            ok = t is not None and t0 is not None
            row[f"share_{d}"] = 1.0 - t0 / t if ok else None
            # the same without the solenoid's switching delay (the pneumatic part only)
            row[f"share_{d}_after_delay"] = 1.0 - (t0 - delay) / (t - delay) if ok and t > delay else None
        out[name] = row
    return out


def run_network(
    net,
    out_dir: Path | None,
    *,
    figures: bool = True,
    studies: bool = True,
    frequency_cycles: int = 3,
    frequency_tol: float = 0.01,
    progress=None,
) -> tuple:
    """Simulate ``net``; with ``studies``, the tubing share and (periodic schedules) the highest
    frequency; write the outputs if ``out_dir`` is given. Returns ``(result, studies, paths)``."""
    result = net.simulate(progress=progress)
    found: dict = {}
    if studies:
        share = tube_share(net, result)
        if share:
            found["tube_share"] = share
        if net.periodic:
            for key, warm in (("max_frequency", 1), ("max_frequency_from_rest", 0)):
                mf = max_frequency(net, cycles=frequency_cycles, warmup_cycles=warm, rel_tol=frequency_tol)
                mf["rel_tol"] = frequency_tol
                found[key] = mf
    paths = {}
    if out_dir is not None:
        paths = write_network_outputs(result, Path(out_dir), figures=figures, studies=found)
    return result, found, paths
