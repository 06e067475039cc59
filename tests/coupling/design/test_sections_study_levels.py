"""The ``[fem] study_levels`` key of a design: the levels of its convergence study (loading, the
template, the rule and its message), not an FEM input."""

import re
import tomllib

import pytest
from _paths import ROOT

from coupling.build import fem_cache_key, fem_state_key, gci_key
from coupling.design import DesignError, design_from_mapping, design_toml, load_design, preset
from coupling.design.sections import STUDY_LEVELS_RULE, study_levels_ok


def test_the_key_loads_and_is_unset_by_default():
    assert preset().fem.study_levels == ()
    assert design_from_mapping({"fem": {"study_levels": []}}).fem.study_levels == ()
    assert design_from_mapping({"fem": {"study_levels": [0, 2, 4]}}).fem.study_levels == (0, 2, 4)
    assert design_from_mapping({"fem": {"study_levels": [1, 2, 3, 4, 5, 6]}}).fem.study_levels == (1, 2, 3, 4, 5, 6)


@pytest.mark.parametrize("levels", [[], [1, 2, 3]])
def test_the_key_round_trips_through_the_template(levels):
    d = design_from_mapping({"fem": {"study_levels": levels}})
    text = design_toml(d)
    (line,) = [s for s in text.splitlines() if s.startswith("study_levels = ")]
    assert line.startswith(f"study_levels = [{', '.join(map(str, levels))}]  # ")
    assert line.endswith(f"allowed: {STUDY_LEVELS_RULE}")
    assert design_from_mapping(tomllib.loads(text)) == d


@pytest.mark.parametrize(
    "bad",
    [
        [0, 1],  # two levels give no observed order
        [2, 1, 0],  # not ascending
        [0, 1, 1, 2],  # not distinct
        [0, 1, 7],  # above 6
        [-1, 0, 1],
        [0, 1.5, 2],
        [0, 1.0, 2],  # an integer is written as one
        [True, 2, 3],
        ["0", "1", "2"],
        "0,1,2",
        2,
    ],
)
def test_a_bad_list_is_refused_naming_the_key_and_the_rule(bad):
    assert not study_levels_ok(bad)
    rule = re.escape(STUDY_LEVELS_RULE)
    with pytest.raises(DesignError, match=rf"`fem\.study_levels` = .* is outside the allowed range: {rule}"):
        design_from_mapping({"fem": {"study_levels": bad}})


def test_the_key_is_no_fem_input():
    d = preset()
    for levels in ([0, 1, 2], [1, 2, 3]):
        e = design_from_mapping({"fem": {"study_levels": levels}})
        assert e.fem_key() == d.fem_key() and fem_cache_key(e) == fem_cache_key(d)
        assert fem_state_key(e) == fem_state_key(d) and gci_key(e) == gci_key(d)


@pytest.mark.parametrize("name, levels", [("pushup_valve", (1, 2, 3)), ("doormat", (0, 1, 2))])
def test_the_examples_name_the_studies_of_results_readme(name, levels):
    d = load_design(ROOT / "examples" / f"{name}.toml")
    assert d.fem.study_levels == levels
    assert d.fem.level in levels[1:]  # the run's level is one the study gives a GCI
    readme = (ROOT / "results" / "README.md").read_text(encoding="utf-8")
    assert f"pneumact converge --design examples/{name}.toml &&" in readme
