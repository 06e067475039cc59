"""membrane.csv is a function of the design: two independent FEM solves of one design (no cache)
write the same file byte for byte (the per-step wall times stay out of it), so a regenerated
results/ folder differs from the committed one only where the physics did."""

from pathlib import Path

from coupling.design import load_design
from coupling.options import RunOptions
from coupling.stages.membrane import membrane_stage

TINY = Path(__file__).resolve().parents[1] / "data" / "tiny.toml"


def test_two_solves_write_the_same_membrane_csv(tmp_path):
    design = load_design(TINY)
    texts = []
    for name in ("a", "b"):
        out = tmp_path / name
        out.mkdir()
        st = membrane_stage(design, out, RunOptions(cache_dir=None, figures=False))
        assert not st.cached and "seconds" in st.curve.diagnostics  # timed, but not tabulated
        texts.append((out / "membrane.csv").read_bytes())
    assert texts[0] == texts[1]
    assert b"seconds" not in texts[0].splitlines()[1]
