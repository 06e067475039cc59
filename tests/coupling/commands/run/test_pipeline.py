"""The pipeline of `pneumact run` (coupling.commands.run.pipeline.run): a run with a figure worker writes the same
files as one that draws its figures itself."""

import json

from _paths import DATA

import coupling.commands.run.pipeline as pipeline
from coupling.design import load_design
from coupling.options import RunOptions

TINY = DATA / "tiny.toml"


def test_run_with_a_figure_worker_writes_the_same_files(tmp_path, monkeypatch):
    design = load_design(TINY)
    cache = tmp_path / "cache"
    monkeypatch.setattr(pipeline, "worth_a_worker", lambda: True)  # whatever the machine's load
    # a cold run: the worker also renders the membrane picture into the cache
    worker = pipeline.run(design, tmp_path / "worker", RunOptions(cache_dir=cache, figure_process=True))
    assert worker.membrane.cached is False and list(cache.glob("state-*.png"))
    inline = pipeline.run(design, tmp_path / "inline", RunOptions(cache_dir=cache))
    assert worker.stages["figures"]["status"] == "done"
    assert set(worker.paths) == set(inline.paths)
    pngs = sorted(p.name for p in (tmp_path / "inline").glob("*.png"))
    assert len(pngs) >= 8 and pngs == sorted(p.name for p in (tmp_path / "worker").glob("*.png"))
    for name in pngs:
        assert (tmp_path / "inline" / name).read_bytes() == (tmp_path / "worker" / name).read_bytes(), name
    info = json.loads((tmp_path / "worker" / "run.json").read_text())
    assert set(info["files"]) == set(worker.paths) - {"run_json"}
    assert not list((tmp_path / "worker").glob(".*.tmp"))
