"""The membrane stage's files: the output folder (files exist, unit headers parse back to SI,
values finite) and the reader of a user's membrane curve, whose every refusal is one line naming
the file, the line and the column as written in its header.

The curve and the study are synthetic (this tests I/O, not physics): δ = a ΔP^(1/3)-like law and
an exact power-law mesh family, so the expected convergence columns are known in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest

from coupling.commands import main
from coupling.commands._shared import EXIT_ERROR
from coupling.files import membrane as mo
from coupling.files.membrane import read_membrane_csv, write_membrane_csv
from coupling.files.tables import TableError, column_si, read_csv
from coupling.plots.membrane import membrane_figures
from fem.convergence import study_from_values
from fem.curve import MembraneCurve
from fem.mesh import MembraneGeometry

GEOM = MembraneGeometry()


def _curve():
    dp = np.linspace(0.0, 100e3, 11)
    delta = 1.1e-9 * dp / (1 + dp / 4e5)
    return MembraneCurve(
        dp_pa=dp,
        delta_max_m=delta,
        swept_volume_m3=0.5 * GEOM.length_m * GEOM.width_m * delta,
        delta_max_top_m=0.97 * delta,
        provenance={"mesh_level": 2},
        diagnostics={"newton_iterations": np.full(11, 4.0), "min_det_F": np.full(11, 0.99)},
    )


def _study():
    levels = (0, 1, 2, 3)
    r = 2**0.5
    h = 1e-5 / r ** np.arange(4)
    dp = np.array([0.0, 20e3, 50e3, 80e3, 100e3])
    limit = np.array([0.0, 25e-6, 60e-6, 95e-6, 118e-6])
    delta = limit * (1 - 0.04 * (h[:, None] / h[0]) ** 2)
    vol = 0.5 * GEOM.length_m * GEOM.width_m * delta
    return study_from_values(
        levels,
        n_tets=[384, 1188, 3072, 8712],
        h_rep_m=h,
        dp_pa=dp,
        delta_max_m=delta,
        volume_m3=vol,
        n_dofs=[2295, 6279, 15147, 40365],
    ), limit


def test_membrane_outputs_written_and_parse_back(tmp_path):
    curve = _curve()
    study, limit = _study()
    paths = mo.write_membrane_outputs(curve, tmp_path / "out", convergence=study)
    paths.update(
        membrane_figures(curve, tmp_path / "out", geometry=GEOM, young_pa=0.75e6, poisson=0.499, convergence=study)
    )
    for key in ("membrane_csv", "convergence_csv", "deflection_png", "volume_png", "convergence_png"):
        assert paths[key].is_file(), key
    for key in ("deflection_png", "volume_png", "convergence_png"):
        assert paths[key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert paths[key].stat().st_size > 20_000  # a real figure, not an empty canvas
    assert paths["membrane_csv"].name == "membrane.csv"
    assert paths["convergence_csv"].name == "convergence.csv"

    # membrane.csv: the required headers, and SI round trip
    table = read_csv(paths["membrane_csv"])
    for name, unit in (("dP", "kPa"), ("delta_max", "µm"), ("delta_max_top", "µm"), ("V", "nL")):
        assert table[name][0] == unit
    back = read_membrane_csv(paths["membrane_csv"])
    np.testing.assert_allclose(back.dp_pa, curve.dp_pa, rtol=1e-9)
    np.testing.assert_allclose(back.delta_max_m, curve.delta_max_m, rtol=1e-9)
    np.testing.assert_allclose(back.swept_volume_m3, curve.swept_volume_m3, rtol=1e-9)
    assert np.all(np.isfinite(column_si(table, "newton_iterations")))

    # convergence.csv: units in the header, values in SI, the extrapolated limit recovered
    conv = read_csv(paths["convergence_csv"])
    for name, unit in (
        ("level", "-"),
        ("n_dofs", "-"),
        ("h_rep", "µm"),
        ("dP", "kPa"),
        ("delta_max", "µm"),
        ("V", "nL"),
        ("delta_max_extrapolated", "µm"),
        ("p_delta", "-"),
        ("GCI_delta", "%"),
        ("GCI_V", "%"),
    ):
        assert conv[name][0] == unit, name
    level = column_si(conv, "level")
    dp = column_si(conv, "dP")
    delta = column_si(conv, "delta_max")
    assert np.all(np.isfinite(delta)) and level.size == 4 * 5
    np.testing.assert_allclose(delta, study.delta_max_m.ravel(), rtol=1e-9)
    np.testing.assert_allclose(column_si(conv, "h_rep"), np.repeat(study.h_rep_m, 5), rtol=1e-9)
    # the band columns: nan on level 0, the exact power-law answers on levels 1-3
    ext = np.array([float(c) for c in conv["delta_max_extrapolated"][1]]) * 1e-6
    gci = np.array([float(c) for c in conv["GCI_delta"][1]]) * 1e-2
    p = np.array([float(c) for c in conv["p_delta"][1]])
    banded = (level >= 1) & (dp > 0)
    assert np.all(np.isnan(ext[level == 0]))
    np.testing.assert_allclose(ext[banded], np.tile(limit[1:], 3), rtol=1e-8)
    np.testing.assert_allclose(p[banded], 2.0, rtol=1e-8)
    # exact power law: the band is 1.25 × the true relative error of each level
    true_rel = np.abs(delta - np.tile(limit, 4)) / np.where(delta > 0, delta, 1.0)
    np.testing.assert_allclose(gci[banded], 1.25 * true_rel[banded], rtol=1e-8)
    assert set(conv["kind_delta"][1]) == {"", "exact", "monotone"}
    assert conv["band"][1][5] == "medium grid of levels 0-1-2"


def test_outputs_without_study_or_figures(tmp_path):
    paths = mo.write_membrane_outputs(_curve(), tmp_path)
    assert set(paths) == {"membrane_csv"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["membrane.csv"]  # nothing half-written


def test_outputs_from_a_real_sweep_with_vtu(tmp_path):
    """A coarse real sweep: membrane.csv parses back to the curve and the VTU is readable."""
    import meshio

    from fem.material import NeoHooke
    from fem.mesh import MeshSettings, build_mesh
    from fem.sweep import SweepOptions, sweep_membrane

    mm = build_mesh(GEOM, MeshSettings(level=0))
    res = sweep_membrane(mm, NeoHooke.from_young_poisson(0.75e6, 0.499), SweepOptions(dp_max_pa=10e3, dp_step_pa=5e3))
    paths = mo.write_membrane_outputs(res.curve, tmp_path, final_state=res)
    assert paths["vtu"].name == "membrane.vtu" and paths["vtu"].is_file()
    m = meshio.read(paths["vtu"])
    assert m.points.shape[0] > 0 and all(np.all(np.isfinite(v)) for v in m.point_data.values())
    # mirrored full membrane: the x extent is the full length lm
    assert np.ptp(m.points[:, 0]) == pytest.approx(GEOM.length_m, rel=1e-9)
    back = read_membrane_csv(paths["membrane_csv"])
    np.testing.assert_allclose(back.delta_max_m, res.curve.delta_max_m, rtol=1e-9)
    assert np.all(back.delta_max_m[1:] > 0)


def test_membrane_csv_round_trip(tmp_path):
    dp = np.array([0.0, 1e4, 2e4])
    curve = MembraneCurve(dp, [0, 1e-5, 2e-5], [0, 1e-12, 2.5e-12], diagnostics={"min_det_F": [1, 0.99, 0.98]})
    back = read_membrane_csv(write_membrane_csv(tmp_path / "membrane.csv", curve))
    np.testing.assert_allclose(back.dp_pa, dp, rtol=1e-9)
    np.testing.assert_allclose(back.swept_volume_m3, curve.swept_volume_m3, rtol=1e-9)


def test_a_curve_from_above_zero_gets_the_origin_and_one_row_above_zero_is_a_curve(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("dP [kPa],delta_max [µm],V [nL]\n10,5,1\n", encoding="utf-8")
    curve = read_membrane_csv(p, increasing=True)
    np.testing.assert_array_equal(curve.dp_pa, [0.0, 10e3])
    np.testing.assert_allclose(curve.delta_max_m, [0.0, 5e-6], rtol=1e-12)


HEAD = "dP [kPa],delta_max [µm],V [nL]\n"

#: (case, file text, increasing, the message after ``<file>: ``): every refusal in the user's words
BAD_CURVES = {
    "one-row-at-zero": (
        HEAD + "0,0,0\n",
        False,
        "line 2: column `dP [kPa]`: the only data row is at 0; a curve needs at least one point above 0",
    ),
    "no-rows": (
        "# exported\n" + HEAD,
        False,
        "no data rows after the header (line 2); a curve needs at least one point above 0 in `dP [kPa]`",
    ),
    "non-numeric": (HEAD + "0,0,0\n10,x,1\n", False, "line 3: column `delta_max [µm]`: `x` is not a number"),
    "nan": (HEAD + "0,0,0\n10,nan,1\n", False, "line 3: column `delta_max [µm]`: value `nan` is not finite"),
    "too-large": (
        "dP [MPa],delta_max [µm],V [nL]\n0,0,0\n1e303,1,1\n",
        False,
        "line 3: column `dP [MPa]`: value `1e303` is too large",
    ),
    "not-ascending": (
        HEAD + "0,0,0\n\n# a note\n10,5,1\n5,6,2\n",
        False,
        "line 6: column `dP [kPa]`: 5 after 10 on line 5; the column must be strictly ascending",
    ),
    "negative-dp": (
        HEAD + "-5,0,0\n10,5,1\n",
        False,
        "line 2: column `dP [kPa]`: -5 is negative; the curve starts at 0",
    ),
    "negative-volume": (HEAD + "0,0,0\n10,5,-1\n", False, "line 3: column `V [nL]`: -1 is negative; must be ≥ 0"),
    "missing-column": (
        "dP [kPa],delta_max [µm]\n0,0\n10,5\n",
        False,
        "line 1: missing column `V` (a volume); the header has `dP [kPa]`, `delta_max [µm]`",
    ),
    "ragged": (HEAD + "0,0,0\n10,1\n", False, "line 3: 2 cells, the header (line 1) has 3"),
    "unit-of-another-kind": (
        "dP [µm],delta_max [µm],V [nL]\n0,0,0\n",
        False,
        "line 1: column `dP [µm]`: unit `µm` is not one for a pressure; allowed: Pa, kPa, MPa",
    ),
    "unknown-unit": (
        "dP [kPa],delta_max [furlong],V [nL]\n0,0,0\n",
        False,
        "line 1: column `delta_max [furlong]`: unit `furlong` is not one for a length; allowed: m, mm, µm, um, nm",
    ),
    "no-unit": (
        "dP,delta_max [µm],V [nL]\n0,0,0\n",
        False,
        "line 1: column `dP`: no unit for a pressure in brackets; allowed: Pa, kPa, MPa",
    ),
    "law-not-increasing": (
        HEAD + "0,0,0\n10,5,1\n20,4,2\n",
        True,
        "line 4: column `delta_max [µm]`: 4 after 5 on line 3; must increase strictly with `dP [kPa]` for a "
        "compliance law",
    ),
    "law-first-row-zero": (
        HEAD + "10,5,0\n",
        True,
        "line 2: column `V [nL]`: 0 at the first row (above 0 in `dP [kPa]`); must be > 0, the curve starts at 0",
    ),
}


@pytest.mark.parametrize("case", list(BAD_CURVES))
def test_a_bad_curve_is_one_table_error_in_the_users_words(tmp_path, case):
    text, increasing, message = BAD_CURVES[case]
    p = tmp_path / "bad.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(TableError) as err:
        read_membrane_csv(p, increasing=increasing)
    assert str(err.value) == f"{p}: {message}"


def test_a_bad_curve_named_in_a_design_is_one_line_from_pneumact_run(tmp_path, capsys):
    """As a new user meets it: the CSV named by `system.membrane_law` in the design file."""
    (tmp_path / "m.csv").write_text(HEAD + "0,0,0\n", encoding="utf-8")
    design = tmp_path / "d.toml"
    design.write_text(
        'name = "d"\n[system]\nmembrane_law = "m.csv"\n[operation]\nopenings = [1.0]\nsupplies_kpa = [20]\n',
        encoding="utf-8",
    )
    args = ["run", "--design", str(design), "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "c")]
    rc = main([*args, "-q", "--no-figures"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("pneumact: WARNING")]
    assert rc == EXIT_ERROR and len(lines) == 1, err
    assert f"{tmp_path / 'm.csv'}: {BAD_CURVES['one-row-at-zero'][2]}" in lines[0]
    assert "Traceback" not in err
