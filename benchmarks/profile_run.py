"""CPU seconds per stage of a cached ``pneumact run`` (target: ≤ 3 s with the FEM cached).

    python benchmarks/profile_run.py [--preset physical] [--level N] [--cache DIR] [--repeat 3]

The first run fills ``--cache`` (a cold run if it is empty; its wall time is printed). Then each
configuration (tables only, with figures) runs ``--repeat`` times in a fresh interpreter, and the
CPU seconds (user + system, ``time.process_time``) of each stage of :func:`coupling.commands.run.pipeline.run`,
of the imports and of the whole process are printed, best of the repeats, with the load
average. CPU, not wall, because the machine is shared. Where the time goes inside a stage:
``python -m cProfile -o run.prof -m coupling.commands run -q --cache DIR --out OUT``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import json, sys, time
t0 = time.process_time()
from pathlib import Path
import coupling.commands.run.pipeline as pipeline
from coupling.design import preset
from coupling.options import RunOptions
t_import = time.process_time() - t0
preset_name, level, cache, out, figures = sys.argv[1:6]
design = preset(preset_name)
if level != "default":
    import dataclasses
    design = dataclasses.replace(design, fem=dataclasses.replace(design.fem, level=int(level)))
stage_cpu = {}
class _Clock:  # the stages' clock reads CPU time here, so run.json's stage seconds are CPU seconds
    perf_counter = staticmethod(time.process_time)
pipeline.time = _Clock
res = pipeline.run(design, Path(out), RunOptions(cache_dir=Path(cache), figures=figures == "1"))
print(json.dumps({"import": t_import, **{k: v["seconds"] for k, v in res.stages.items()},
                  "process": time.process_time(), "cached": res.stages.get("membrane", {}).get("cached")}))
"""


def child(args, out: Path, figures: bool) -> dict:
    r = subprocess.run(
        [sys.executable, "-c", CHILD, args.preset, str(args.level), str(args.cache), str(out), "1" if figures else "0"],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        sys.exit(r.stderr)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="physical", choices=["physical", "paper"])
    ap.add_argument("--level", default="default")
    ap.add_argument("--cache", type=Path, default=Path("meshes"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="profile_run.") as tmp:
        t0 = time.perf_counter()
        first = child(args, Path(tmp) / "first", True)
        print(
            f"first run ({'cached' if first['cached'] else 'cold: FEM solved'}): "
            f"{time.perf_counter() - t0:.2f} s wall, {first['process']:.2f} s CPU"
        )
        print(f"load average {os.getloadavg()[0]:.2f} (1 min); CPU seconds, best of {args.repeat}, FEM cached")
        rows = {}
        for figures in (False, True):
            runs = [child(args, Path(tmp) / f"run{i}", figures) for i in range(args.repeat)]
            rows["with figures" if figures else "tables only"] = {
                k: min(r[k] for r in runs) for k in runs[0] if k != "cached"
            }
        keys = list(next(iter(rows.values())))
        print(f"{'':<14}" + "".join(f"{k:>12}" for k in keys))
        for name, row in rows.items():
            print(f"{name:<14}" + "".join(f"{row[k]:12.2f}" for k in keys))


if __name__ == "__main__":
    main()
