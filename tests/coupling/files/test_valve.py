"""valve_map.csv round trip, the two accepted layouts, malformed tables (every refusal one line
naming the file, the line and the column as written in its header), and the figures."""

import numpy as np
import pytest

from cfd_surrogate.valve_map import ValveMap
from coupling.commands import main
from coupling.commands._shared import EXIT_ERROR
from coupling.files import tables
from coupling.files.tables import TableError
from coupling.files.valve import read_valve_map_csv, write_valve_map_csv, write_valve_outputs
from coupling.plots.valve import valve_figures

OPENING = np.array([0.2, 0.5, 1.0])
DP = np.array([20e3, 80e3, 200e3])
RV = np.array([[5.2e14, 4.2e14, 3.1e14], [4.1e13, 4.85e13, 5.8e13], [1.58e13, 2.87e13, 4.22e13]])
RI = 1.57e12


@pytest.fixture
def vm():
    return ValveMap(OPENING, DP, RV, provenance={"model": "test"})


def write(tmp_path, text, name="t.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_long_csv_round_trip_and_rw_column(tmp_path, vm):
    path = write_valve_map_csv(tmp_path / "valve_map.csv", vm, ri_pa_s_per_m3=RI)
    table = tables.read_csv(path)
    assert list(table) == ["opening", "dP", "Rv", "Rw"]
    assert [table[k][0] for k in table] == ["-", "kPa", "Pa·s/m³", "Pa·s/m³"]
    rv = tables.column_si(table, "Rv")
    np.testing.assert_allclose(tables.column_si(table, "Rw"), RI + rv, rtol=1e-9)
    assert len(rv) == OPENING.size * DP.size
    back = read_valve_map_csv(path)
    np.testing.assert_allclose(back.opening, OPENING, rtol=1e-12)
    np.testing.assert_allclose(back.dp_pa, DP, rtol=1e-12)
    np.testing.assert_allclose(back.rv_pa_s_per_m3, RV, rtol=1e-9)
    assert back.provenance["layout"] == "long"


def test_long_rows_in_any_order_and_other_units(tmp_path):
    text = (
        "# bench export\n"
        "dP [Pa],Rv [Pa*s/m^3],opening [%]\n"
        "80000,2.87e13,100\n20000,5.2e14,20\n80000,4.2e14,20\n20000,1.58e13,100\n"
    )
    vm = read_valve_map_csv(write(tmp_path, text))
    np.testing.assert_allclose(vm.opening, [0.2, 1.0])
    np.testing.assert_allclose(vm.dp_pa, [20e3, 80e3])
    np.testing.assert_allclose(vm.rv_pa_s_per_m3, [[5.2e14, 4.2e14], [1.58e13, 2.87e13]])


def test_wide_layout_equals_long(tmp_path, vm):
    text = (
        "opening [-],dP=20 kPa [Pa·s/m³],Rv(dP=80 kPa) [Pa·s/m³],dP=0.2 MPa [Pa·s/m³]\n"
        + "\n".join(",".join([f"{s:g}"] + [f"{r:.6e}" for r in row]) for s, row in zip(OPENING, RV))
        + "\n"
    )
    wide = read_valve_map_csv(write(tmp_path, text))
    long = read_valve_map_csv(write_valve_map_csv(tmp_path / "l.csv", vm, ri_pa_s_per_m3=0.0))
    np.testing.assert_allclose(wide.dp_pa, long.dp_pa, rtol=1e-12)
    np.testing.assert_allclose(wide.rv_pa_s_per_m3, long.rv_pa_s_per_m3, rtol=1e-6)
    assert wide.provenance["layout"] == "wide"
    # the interpolant of a table read back is exact at its nodes
    assert wide.rv(0.5, 80e3) == wide.rv_pa_s_per_m3[1, 1]


LONG_HEAD = "opening [-],dP [kPa],Rv [Pa·s/m³]\n"
WIDE_HEAD = "opening [-],dP=20 kPa [Pa·s/m³],dP=80 kPa [Pa·s/m³]\n"


@pytest.mark.parametrize(
    "text, match",
    [
        # unknown / missing units
        ("opening [-],dP [psi],Rv [Pa·s/m³]\n0.5,20,1e13\n", r"line 1: column `dP \[psi\]`: unknown unit `psi`"),
        ("opening [-],dP [kPa],Rv [bar]\n0.5,20,1e13\n", r"line 1: column `Rv \[bar\]`: unknown unit `bar`"),
        ("opening,dP [kPa],Rv [Pa·s/m³]\n0.5,20,1e13\n", r"line 1: column `opening` has no unit"),
        ("opening [-],dP=20 psi [Pa·s/m³]\n0.5,1e13\n", r"line 1: column `dP=20 psi \[Pa·s/m³\]`: unknown unit `psi`"),
        ("opening [-],dP=20 kPa\n0.5,1e13\n", r"line 1: column `dP=20 kPa` has no unit"),
        # cells
        (LONG_HEAD + "0.5,20,1e13\n0.5,80,\n", r"line 3: column `Rv \[Pa·s/m³\]`: missing cell"),
        (LONG_HEAD + "0.5,20,1e13\n0.5,80,nan\n", r"line 3: column `Rv \[Pa·s/m³\]`: value `nan` is not finite"),
        (LONG_HEAD + "0.5,20,1e13\n0.5,80,-2e13\n", r"line 3: column `Rv \[Pa·s/m³\]`: value -2e13 is negative"),
        (LONG_HEAD + "0.5,20,1e13\n0.5,abc,2e13\n", r"line 3: column `dP \[kPa\]`: `abc` is not a number"),
        (LONG_HEAD + "1.5,20,1e13\n", r"line 2: column `opening \[-\]`: opening 1.5 is outside the allowed range"),
        (WIDE_HEAD + "0.2,1e14,\n1.0,1e13,2e13\n", r"line 2: column `dP=80 kPa \[Pa·s/m³\]`: missing cell"),
        (WIDE_HEAD + "0.2,1e14,NaN\n", r"line 2: column `dP=80 kPa \[Pa·s/m³\]`: value `NaN` is not finite"),
        (
            WIDE_HEAD + "0.2,1e14,9e13\n1.0,-1e13,2e13\n",
            r"line 3: column `dP=20 kPa \[Pa·s/m³\]`: value -1e13 is negative",
        ),
        # axes and nodes
        (
            WIDE_HEAD + "0.5,1e14,9e13\n0.2,1e13,2e13\n",
            r"line 3: column `opening \[-\]`: opening axis is not strictly ascending: 0.2 after 0.5",
        ),
        (
            "opening [-],dP=80 kPa [Pa·s/m³],dP=20 kPa [Pa·s/m³]\n0.2,1e14,9e13\n1.0,1e13,2e13\n",
            r"line 1: column 3 `dP=20 kPa \[Pa·s/m³\]`: dP axis is not strictly ascending: 20 kPa after 80 kPa",
        ),
        (LONG_HEAD + "0.5,20,1e13\n0.5,80,2e13\n1.0,20,1e13\n", r"missing cell: no row for opening 1, dP 80 kPa"),
        (
            LONG_HEAD + "0.5,20,1e13\n0.5,20,2e13\n",
            r"line 3: duplicate node \(opening 0.5, dP 20 kPa\), first given on line 2",
        ),
        # structure
        ("# only a comment\n", r"no header line"),
        (LONG_HEAD + "0.5,20\n", r"line 2: 2 cells, the header \(line 1\) has 3"),
        ("s [-],p [kPa]\n0.5,20\n", r"neither the long layout"),
        (
            LONG_HEAD + "0.5,20,1e13\n",
            r"line 2: column `opening \[-\]`: the only data row has 0.5; a valve map needs at least two openings and "
            r"two pressures to interpolate",
        ),
    ],
)
def test_malformed_tables_give_the_promised_messages(tmp_path, text, match):
    with pytest.raises(TableError, match=match):
        read_valve_map_csv(write(tmp_path, text))


#: (case, file text, the message after ``<file>: ``): the cases a new user meets, in full
BAD_MAPS = {
    "one-row": (
        LONG_HEAD + "0.5,20,1e13\n",
        "line 2: column `opening [-]`: the only data row has 0.5; a valve map needs at least two openings and "
        "two pressures to interpolate",
    ),
    "one-opening": (
        LONG_HEAD + "0.5,20,1e13\n0.5,80,2e13\n",
        "line 2: column `opening [-]`: every row has 0.5; a valve map needs at least two openings and two "
        "pressures to interpolate",
    ),
    "one-pressure": (
        "opening [%],dP [Pa],Rv [Pa·s/m³]\n50,20000,1e13\n100,20000,2e13\n",
        "line 2: column `dP [Pa]`: every row has 20000; a valve map needs at least two openings and two "
        "pressures to interpolate",
    ),
    "wide-one-row": (
        WIDE_HEAD + "0.5,1e13,2e13\n",
        "line 2: column `opening [-]`: the only data row; a valve map needs at least two openings (rows) to "
        "interpolate",
    ),
    "wide-one-pressure": (
        "opening [-],dP=20 kPa [Pa·s/m³]\n0.5,1e13\n1,2e13\n",
        "line 1: column `dP=20 kPa [Pa·s/m³]`: the only pressure column; a valve map needs at least two pressures "
        "(columns `dP=<value> kPa [Pa·s/m³]`) to interpolate",
    ),
    "non-numeric": (LONG_HEAD + "0.5,20,1e13\n0.5,80,abc\n", "line 3: column `Rv [Pa·s/m³]`: `abc` is not a number"),
    "nan": (
        LONG_HEAD + "0.5,20,1e13\n0.5,80,nan\n",
        "line 3: column `Rv [Pa·s/m³]`: value `nan` is not finite (NaN or inf)",
    ),
    "negative": (
        LONG_HEAD + "0.5,20,1e13\n0.5,80,-2e13\n",
        "line 3: column `Rv [Pa·s/m³]`: value -2e13 is negative or zero; must be > 0",
    ),
    "too-large": (
        "opening [-],dP [MPa],Rv [Pa·s/m³]\n0.5,1e306,1e13\n",
        "line 2: column `dP [MPa]`: value 1e306 is too large",
    ),
    "dp-not-ascending": (
        "opening [-],dP=80 kPa [Pa·s/m³],dP=20 kPa [Pa·s/m³]\n0.2,1e14,9e13\n1.0,1e13,2e13\n",
        "line 1: column 3 `dP=20 kPa [Pa·s/m³]`: dP axis is not strictly ascending: 20 kPa after 80 kPa",
    ),
    "opening-not-ascending": (
        WIDE_HEAD + "0.5,1e14,9e13\n0.2,1e13,2e13\n",
        "line 3: column `opening [-]`: opening axis is not strictly ascending: 0.2 after 0.5",
    ),
    "missing-column": (
        "opening [-],Rv [Pa·s/m³]\n0.5,1e13\n",
        "line 1: missing column `dP` (e.g. `dP [kPa]`; long layout); the header has `opening [-]`, `Rv [Pa·s/m³]`",
    ),
    "neither-layout": (
        "s [-],p [kPa]\n0.5,20\n",
        "line 1: header `s [-]`, `p [kPa]` is neither the long layout (columns `opening [-]`, `dP [kPa]`, "
        "`Rv [Pa·s/m³]`) nor the wide layout (`opening [-]` then `dP=<value> kPa [Pa·s/m³]` per column)",
    ),
}


@pytest.mark.parametrize("case", list(BAD_MAPS))
def test_a_bad_map_is_one_table_error_in_the_users_words(tmp_path, case):
    text, message = BAD_MAPS[case]
    path = write(tmp_path, text)
    with pytest.raises(TableError) as err:
        read_valve_map_csv(path)
    assert str(err.value) == f"{path}: {message}"


def test_a_bad_map_named_in_a_design_is_one_line_from_pneumact_run(tmp_path, capsys):
    """As a new user meets it: the CSV named by `valve.map_csv` in the design file."""
    write(tmp_path, BAD_MAPS["one-row"][0], name="v.csv")
    design = write(
        tmp_path,
        'name = "d"\n[system]\nmembrane_law = "analytic"\n[valve]\nmap_csv = "v.csv"\n'
        "[operation]\nopenings = [1.0]\nsupplies_kpa = [20]\n",
        name="d.toml",
    )
    args = ["run", "--design", str(design), "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "c")]
    rc = main([*args, "-q", "--no-figures"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("pneumact: WARNING")]
    assert rc == EXIT_ERROR and len(lines) == 1, err
    assert f"{tmp_path / 'v.csv'}: {BAD_MAPS['one-row'][1]}" in lines[0]
    assert "Traceback" not in err


def test_missing_file(tmp_path):
    with pytest.raises(TableError, match="file not found"):
        read_valve_map_csv(tmp_path / "nope.csv")


def test_write_valve_outputs_writes_the_files(tmp_path, vm):
    paths = write_valve_outputs(vm, tmp_path / "out", ri_pa_s_per_m3=RI)
    paths.update(valve_figures(vm, tmp_path / "out", ri_pa_s_per_m3=RI, title="test"))
    assert set(paths) == {"valve_map_csv", "rv_vs_opening_png", "rv_vs_dp_png", "rw_vs_opening_png"}
    assert paths["valve_map_csv"].name == "valve_map.csv"
    for key, p in paths.items():
        assert p.is_file() and p.stat().st_size > 0, key
        if key.endswith("png"):
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = read_valve_map_csv(paths["valve_map_csv"])
    np.testing.assert_allclose(back.rv_pa_s_per_m3, RV, rtol=1e-9)
    only = write_valve_outputs(vm, tmp_path / "tables", ri_pa_s_per_m3=RI)
    assert list(only) == ["valve_map_csv"]


def test_bad_ri_is_refused(tmp_path, vm):
    with pytest.raises(ValueError, match="ri_pa_s_per_m3"):
        write_valve_map_csv(tmp_path / "x.csv", vm, ri_pa_s_per_m3=-1.0)


def test_valve_json_records_the_calibration(tmp_path):
    import json

    from cfd_surrogate.calibration import calibrate_valve

    valve = calibrate_valve("B", variant="incompressible", ri_pa_s_per_m3=RI)
    vm = valve.table([0.2, 0.5, 0.8, 1.0], [20e3, 80e3, 200e3], "incompressible")
    paths = write_valve_outputs(vm, tmp_path, ri_pa_s_per_m3=RI, valve=valve)
    data = json.loads(paths["valve_json"].read_text(encoding="utf-8"))
    assert data["calibration"]["preset"] == "B" and data["variant"] == "incompressible"
    assert data["port_diameter_m"] == valve.port_diameter_m
    # Rw(1.0) from the table read back (Ri + Rv) equals the calibration target
    back = read_valve_map_csv(paths["valve_map_csv"])
    assert abs(RI + back.rv(1.0, 80e3) - 2.87e13) / 2.87e13 < 5e-3
    assert abs(data["rw_pa_s_per_m3"]["1"] - 2.87e13) / 2.87e13 < 5e-3
