"""Study files (coupling.commands.sweep.spec): grid order, ranges and the operating point, nested axis tables
and the preset axis, a base design file with inline overrides, errors that name the key, an invalid
base; law coefficients as axes: accepted for the base's law, the points carry the swept coefficient,
and an axis the base's law does not have is a load-time error."""

import numpy as np
import pytest

from coupling.commands.sweep.sampling import generate_points
from coupling.commands.sweep.spec import StudyError, load_study, study_from_mapping
from coupling.design import design_toml, preset
from tests.coupling.commands.sweep._helpers import write_study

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


# Design sweeps (coupling.commands.sweep.run): study files, points, LHS, failures, Dask vs one by one,
# resuming after an interruption and after a kill.
#
# Only one test starts a Dask cluster (2 worker processes); the others run the same engine
# serially. FEM points use mesh level 0 and a 40 kPa sweep (about 2 s); most points use the
# analytic membrane law (eq 4), so their outputs can be checked against the closed forms.


def test_grid_order_ranges_and_operating_point(tmp_path):
    spec = load_study(
        write_study(
            tmp_path,
            """
        [axes]
        "membrane.thickness_um" = [30, 40]
        "operation.opening" = [0.4, 1.0]
        "operation.supply_kpa" = {start = 20, stop = 60, num = 3}
        "material.young_mpa" = {start = 0.1, stop = 10, num = 3, spacing = "log"}
    """,
        )
    )
    assert spec.name == "study"
    supply_axis, young_axis = spec.axes[2], spec.axes[3]
    assert supply_axis.values == (20.0, 40.0, 60.0)  # linspace
    np.testing.assert_allclose(young_axis.values, [0.1, 1.0, 10.0], rtol=1e-12)  # geomspace
    points = generate_points(spec)
    assert len(points) == 2 * 2 * 3 * 3
    # full factorial, the last axis fastest (itertools.product order)
    p = points[1 * 18 + 0 * 9 + 2 * 3 + 1]
    assert p.inputs == {
        "membrane.thickness_um": 40,
        "operation.opening": 0.4,
        "operation.supply_kpa": 60.0,
        "material.young_mpa": 1.0,
    }
    d = p.design
    assert d.membrane.thickness_m == pytest.approx(40e-6, rel=1e-15)
    assert d.material.young_pa == pytest.approx(1e6, rel=1e-12)
    assert d.operation.openings == (0.4,) and d.operation.supplies_pa == (60e3,)  # single-entry lists
    assert d.membrane.width_m == preset("physical").membrane.width_m  # the rest is the base
    assert len({q.key for q in points}) == len(points)  # a key per design


def test_nested_axis_tables_and_preset_axis(tmp_path):
    """``[axes.membrane] thickness_um = ...`` is the same as ``"membrane.thickness_um" = ...``;
    the preset itself can be swept, the base's inline overrides applying on top of it."""
    spec = load_study(
        write_study(
            tmp_path,
            """
        [axes]
        preset = ["physical", "paper"]
        [axes.membrane]
        thickness_um = {start = 30, stop = 50, num = 2}
    """,
        )
    )
    assert [a.key for a in spec.axes] == ["preset", "membrane.thickness_um"]
    points = generate_points(spec)
    assert [(p.design.preset, p.design.membrane.thickness_m) for p in points] == [
        ("physical", 30e-6),
        ("physical", 50e-6),
        ("paper", 30e-6),
        ("paper", 50e-6),
    ]
    assert {p.design.channel.resistance for p in points if p.design.preset == "paper"} == {"paper"}
    assert all(p.design.system.membrane_law == "analytic" for p in points)  # [base.system] override


def test_base_design_file_with_inline_overrides(tmp_path):
    base = preset("physical")
    import dataclasses

    base = dataclasses.replace(base, membrane=dataclasses.replace(base.membrane, thickness_m=35e-6))
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "valve.toml").write_text(design_toml(base), encoding="utf-8")
    spec = load_study(
        write_study(
            tmp_path / "sub",
            """
        [axes]
        "material.young_mpa" = [1.5]
    """,
            base="""
        [base]
        design = "valve.toml"
        [base.membrane]
        width_um = 150
    """,
        )
    )
    (p,) = generate_points(spec)
    assert p.design.membrane.thickness_m == pytest.approx(35e-6)  # from the file
    assert p.design.membrane.width_m == pytest.approx(150e-6)  # inline override
    assert p.design.material.young_pa == pytest.approx(1.5e6)  # the axis


@pytest.mark.parametrize(
    "body, match",
    [
        ('[axes]\n"membrane.thicknes_um" = [30]\n', r"axis `membrane.thicknes_um` is not a design key"),
        (
            'sampling = "lhs"\nn = 4\n[axes]\n"membrane.thickness_um" = {start = 1, stop = 2, num = 3}\n',
            r"`num` does not apply",
        ),
        (
            'sampling = "list"\n[axes]\n"membrane.thickness_um" = [30, 40]\n"material.young_mpa" = [1]\n',
            r"equal length",
        ),
        ('sampling = "lhs"\n[axes]\n"membrane.thickness_um" = {start = 1, stop = 2}\n', r"needs an integer `n`"),
        ('smapling = "grid"\n[axes]\n"membrane.thickness_um" = [30]\n', r"unknown key\(s\) \['smapling'\]"),
        ('[axes]\n"membrane.thickness_um" = {start = 30, stop = 40}\n', r"integer `num`, 1 ≤ num ≤ 100000"),
        ("[axes]\n", r"\[axes\] is missing or empty"),
    ],
)
def test_study_file_errors_name_the_key(tmp_path, body, match):
    with pytest.raises(StudyError, match=match):
        load_study(write_study(tmp_path, body))


def test_invalid_base_is_a_study_error():
    with pytest.raises(StudyError, match=r"`membrane.thickness_um` = -1 is outside the allowed range: 1 … 2000"):
        study_from_mapping({"base": {"membrane": {"thickness_um": -1}}, "axes": {"material.young_mpa": [1]}})
