"""Law coefficients as sweep axes (coupling.commands.sweep.spec): accepted for the base's law, the points
carry the swept coefficient, and an axis the base's law does not have is a load-time error."""

import pytest

from coupling.commands.sweep.sampling import generate_points
from coupling.commands.sweep.spec import StudyError, study_from_mapping

YEOH = {"material": {"law": "yeoh", "c10_mpa": 0.25, "c20_mpa": 0.0, "c30_mpa": 0.0}}


def test_yeoh_coefficient_axis_sets_the_point_coefficient_and_its_label():
    spec = study_from_mapping({"base": YEOH, "axes": {"material.c20_mpa": [0.0, 0.02]}})
    pts = generate_points(spec)
    assert [p.error for p in pts] == [None, None]
    assert [p.design.material.c20_pa for p in pts] == [0.0, pytest.approx(0.02e6)]
    assert pts[0].key != pts[1].key and spec.axes[0].label == "material.c20 [MPa]"
    # the small-strain E follows c10 only (E = 2·2c10·(1 + ν)): the same in both points
    assert pts[0].design.material.young_pa == pts[1].design.material.young_pa


def test_gent_jm_axis_and_a_bad_value_is_a_failed_point():
    spec = study_from_mapping(
        {"base": {"material": {"law": "gent", "mu_mpa": 0.25, "jm": 50}}, "axes": {"material.jm": [20, -1]}}
    )
    ok, bad = generate_points(spec)
    assert ok.design.material.jm == 20 and bad.design is None and "material.jm" in bad.error


@pytest.mark.parametrize(
    "base, axes, match",
    [
        (
            {},
            {"material.c20_mpa": [0.01]},
            r"axis `material.c20_mpa` is not a coefficient of the base's law \"neo_hookean\"",
        ),
        (YEOH, {"material.jm": [20]}, r"axis `material.jm` is not a coefficient of the base's law \"yeoh\""),
        (YEOH, {"material.young_mpa": [1.0]}, r"takes its modulus from its coefficients"),
        ({}, {"material.c2O_mpa": [0.01]}, r"axis `material.c2O_mpa` is not a design key"),
    ],
)
def test_law_axis_errors_at_load(base, axes, match):
    with pytest.raises(StudyError, match=match):
        study_from_mapping({"base": base, "axes": axes})


def test_a_law_axis_with_its_coefficients_is_checked_per_point():
    spec = study_from_mapping(
        {"base": {}, "axes": {"material.law": ["neo_hookean", "yeoh"], "material.c10_mpa": [0.25]}}
    )
    nh, yeoh = generate_points(spec)
    assert nh.design is None and "c10_mpa" in nh.error  # not a neo-Hookean coefficient
    assert yeoh.design is None and "c20_mpa" in yeoh.error  # yeoh needs c20, c30 too
