"""The valve examples (every examples/*.toml with a [liquid] side) run end to end
in the tests, coarse: their own geometry and mesh level 0, the FEM sweep cut to a few steps past
first contact and one supply inside it. The committed results/<name>/ come from the full files
(`pneumact run --design examples/<name>.toml`, results/README.md)."""

import pytest
from _paths import ROOT

from coupling.commands import main
from coupling.design import design_toml, load_design, with_changes
from coupling.files import tables

EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.toml") if "[liquid]" in p.read_text(encoding="utf-8"))
#: A sweep end just past first contact for each example (kPa; one or two steps in contact): the
#: doormat touches at 29 kPa, the rounded push-up valve at 3.8 kPa, the rectangular one at 6.2 kPa.
COARSE_DP_MAX_KPA = {"doormat": 35.0, "pushup_valve": 5.0, "rect_channel_valve": 7.5}


def test_the_liquid_examples_are_listed():
    assert {p.stem for p in EXAMPLES} == set(COARSE_DP_MAX_KPA)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_liquid_example_runs_coarse(path, tmp_path):
    design = load_design(path)
    top = COARSE_DP_MAX_KPA[path.stem] * 1e3
    design = with_changes(design, "fem", level=0, dp_max_pa=top, dp_step_pa=min(5e3, top / 3))
    design = with_changes(design, "operation", openings=(1.0,), supplies_pa=(top,))
    coarse = tmp_path / f"{path.stem}.toml"
    coarse.write_text(design_toml(design), encoding="utf-8")
    out = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "--design",
                str(coarse),
                "--out",
                str(out),
                "--cache",
                str(tmp_path / "cache"),
                "-q",
                "--no-figures",
            ]
        )
        == 0
    )
    rows = {
        line.split(",")[0]: line.split(",")
        for line in (out / "closing.csv").read_text(encoding="utf-8").splitlines()[2:]
    }
    touch = float(rows["touch"][1])
    assert 0 < touch < top / 1e3
    if design.liquid.kind != "channel":
        return
    m = tables.read_csv(out / "membrane.csv")
    area = tables.column_si(m, "open_area", allowed_units=("µm²",))
    assert area[0] > 0 and area[-1] < area[0]
    if design.liquid.profile == "rectangular":  # never seals: the leak area at the largest load
        assert rows["seal"][1] == "" and float(rows["seal"][4]) > 0
        assert float(rows["seal"][4]) == pytest.approx(area[-1] * 1e12, rel=1e-5)
        assert "does not seal" in (out / "summary.md").read_text(encoding="utf-8")
    else:  # the rounded channel closes: R/R_open rises by orders of magnitude past the touch
        r = tables.column_si(m, "R_liquid", allowed_units=("Pa·s/m³",))
        assert r[-1] > 30 * r[0]
