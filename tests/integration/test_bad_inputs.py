"""Table of bad inputs through the command line: design keys, study files, CSV tables
and options. Each must end with exactly one error line on stderr that names the key, option or
file, the documented exit status (2 usage, 1 input/run error; README "Exit status"), and no
traceback. Every case is rejected before any mesh or FEM work, so the table runs in seconds.

The cases are data: ``(id, files, argv, status, must_name)``. ``files`` maps a file name in the
case's folder to its content (text, or bytes for raw content); ``argv`` may use ``{d}`` for that
folder; ``must_name`` is a text the message must contain.
"""

from __future__ import annotations

import pytest
from _paths import DATA, ROOT

from coupling.commands import EXIT_ERROR, EXIT_USAGE, main

TINY = (DATA / "tiny.toml").read_text(encoding="utf-8")
HUGE = "9" * 401  # a 401-digit integer

MEMBRANE_OK = "dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,10,0.5\n20,19,1.0\n40,35,2.0\n"
VALVE_OK = "opening [-],dP [kPa],Rv [Pa·s/m³]\n0.5,20,3e13\n0.5,80,3e13\n1,20,2e13\n1,80,2e13\n"
FIELD = "x" * 140_000  # over the csv module's default field limit (131 072)

# what every command line below ends with: its output and cache folders in {d}, quiet, no figures
OUTPUTS = ["--out", "{d}/out", "--cache", "{d}/cache", "-q", "--no-figures"]
# run a design file: every bad design is caught while loading, before the mesh
RUN = ["run", "--design", "{d}/bad.toml", *OUTPUTS]
# the system model from a membrane CSV (no FEM)
RESPOND_M = ["respond", "--design", "{d}/tiny.toml", "--membrane-csv", "{d}/m.csv", *OUTPUTS]
RESPOND_V = ["respond", "--design", "{d}/tiny.toml", "--law", "analytic", "--valve-csv", "{d}/v.csv", *OUTPUTS]
SWEEP = ["sweep", "{d}/study.toml", "--serial", *OUTPUTS]

STUDY_OK_AXES = '[axes]\n"membrane.thickness_um" = [40]\n'


def design(text, key):
    """A design file ``bad.toml`` (the physical preset + ``text``) run by ``pneumact run``."""
    return ({"bad.toml": text}, RUN, EXIT_ERROR, key)


def study(text, key, extra=None):
    files = {"study.toml": text}
    files.update(extra or {})
    return (files, SWEEP, EXIT_ERROR, key)


def mcsv(content, key="m.csv"):
    return ({"tiny.toml": TINY, "m.csv": content}, RESPOND_M, EXIT_ERROR, key)


def vcsv(content, key="v.csv"):
    return ({"tiny.toml": TINY, "v.csv": content}, RESPOND_V, EXIT_ERROR, key)


def option(argv, status, key, files=None):
    return (files or {}, argv, status, key)


CASES = {
    # ---- design keys (run --design) ----------------------------------------------------------
    "thickness-negative": design("[membrane]\nthickness_um = -4\n", "membrane.thickness_um"),
    "thickness-zero": design("[membrane]\nthickness_um = 0\n", "membrane.thickness_um"),
    "thickness-string": design('[membrane]\nthickness_um = "40"\n', "membrane.thickness_um"),
    "thickness-nan": design("[membrane]\nthickness_um = nan\n", "membrane.thickness_um"),
    "thickness-inf": design("[membrane]\nthickness_um = inf\n", "membrane.thickness_um"),
    "thickness-tiny": design("[membrane]\nthickness_um = 1e-300\n", "membrane.thickness_um"),
    "thickness-huge-int": design(f"[membrane]\nthickness_um = {HUGE}\n", "membrane.thickness_um"),
    "thickness-1um-dofs": design("[membrane]\nthickness_um = 1\n", "fem.max_dofs"),
    "length-absurd": design("[membrane]\nlength_um = 1e9\n", "membrane.length_um"),
    "width-bool": design("[membrane]\nwidth_um = true\n", "membrane.width_um"),
    "width-list": design("[membrane]\nwidth_um = [200]\n", "membrane.width_um"),
    "poisson-half": design("[material]\npoisson = 0.5\n", "material.poisson"),
    "young-bool": design("[material]\nyoung_mpa = true\n", "material.young_mpa"),
    "young-list": design("[material]\nyoung_mpa = [1]\n", "material.young_mpa"),
    "young-huge-int": design(f"[material]\nyoung_mpa = {HUGE}\n", "material.young_mpa"),
    "young-table": design("[material.young_mpa]\nx = 1\n", "material.young_mpa"),
    "level-float": design("[fem]\nlevel = 1.5\n", "fem.level"),
    "level-7": design("[fem]\nlevel = 7\n", "fem.level"),
    "level-negative": design("[fem]\nlevel = -1\n", "fem.level"),
    "level-huge-int": design(f"[fem]\nlevel = {HUGE}\n", "fem.level"),
    "dp-step-over-5": design("[fem]\ndp_step_kpa = 10\n", "fem.dp_step_kpa"),
    "dp-step-over-max": design("[fem]\ndp_max_kpa = 2\ndp_step_kpa = 3\n", "fem.dp_step_kpa"),
    "dp-max-zero": design("[fem]\ndp_max_kpa = 0\n", "fem.dp_max_kpa"),
    "max-dofs-small": design("[fem]\nmax_dofs = 10\n", "fem.max_dofs"),
    "load-unknown": design('[fem]\nload = "pushing"\n', "fem.load"),
    "openings-over-1": design("[operation]\nopenings = [0.5, 1.2]\n", "operation.openings"),
    "openings-empty": design("[operation]\nopenings = []\n", "operation.openings"),
    "openings-too-many": design("[operation]\nopenings = [" + ", ".join(["0.5"] * 201) + "]\n", "operation.openings"),
    "supplies-scalar": design("[operation]\nsupplies_kpa = 5\n", "operation.supplies_kpa"),
    "supplies-absurd": design("[operation]\nsupplies_kpa = [1e12]\n", "operation.supplies_kpa"),
    "supplies-huge-int": design(f"[operation]\nsupplies_kpa = [{HUGE}]\n", "operation.supplies_kpa"),
    "deflate-string": design('[operation]\ndeflate = "yes"\n', "operation.deflate"),
    "preset-empty-list": design("preset = []\n", "preset"),
    "preset-list": design("preset = [1]\n", "preset"),
    "preset-unknown": design('preset = "fast"\n', "preset"),
    "name-dotdot": design('name = ".."\n', "name"),
    "name-separator": design('name = "a/b"\n', "name"),
    "name-del": design('name = "x\\u007f"\n', "name"),
    "name-nul": design('name = "a\\u0000b"\n', "name"),
    "name-long": design(f'name = "{"a" * 300}"\n', "name"),
    "name-number": design("name = 5\n", "name"),
    "section-unknown": design("[membrme]\nx = 1\n", "membrme"),
    "key-unknown": design("[membrane]\nthicknes_um = 40\n", "thicknes_um"),
    "section-not-table": design("membrane = 5\n", "membrane"),
    "calibration-unknown": design('[valve]\ncalibration = "C"\n', "valve.calibration"),
    "map-csv-missing": design('[valve]\nmap_csv = "missing.csv"\n', "valve.map_csv"),
    "law-unknown": design('[system]\nmembrane_law = "spline"\n', "system.membrane_law"),
    "gamma-one": design("[gas]\ngamma = 1\n", "gas.gamma"),
    "resistance-number": design("[channel]\nresistance = 3\n", "channel.resistance"),
    "start-pressure-negative": design("[system]\nstart_pressure_pa = -1\n", "system.start_pressure_pa"),
    "dead-volume-negative": design("[chamber]\ndead_volume_nl = -1\n", "chamber.dead_volume_nl"),
    "toml-broken": design("[membrane\nthickness_um = 4\n", "bad.toml"),
    "toml-not-utf8": design(b'name = "caf\xe9"\n', "bad.toml"),
    "toml-deep-nesting": design("x = " + "[" * 5000 + "]" * 5000 + "\n", "bad.toml"),
    "design-missing": option(RUN, EXIT_ERROR, "bad.toml"),
    "design-is-folder": option(RUN, EXIT_USAGE, "bad.toml", files={"bad.toml/x": ""}),
    # ---- study files (sweep) -------------------------------------------------------------------
    "study-unknown-key": study("colour = 1\n" + STUDY_OK_AXES, "colour"),
    "study-sampling": study('sampling = "random"\n' + STUDY_OK_AXES, "sampling"),
    "study-lhs-no-n": study('sampling = "lhs"\n[axes]\n"membrane.thickness_um" = {start = 30, stop = 50}\n', "`n`"),
    "study-lhs-n-zero": study(
        'sampling = "lhs"\nn = 0\n[axes]\n"membrane.thickness_um" = {start = 30, stop = 50}\n', "`n`"
    ),
    "study-lhs-n-huge": study(
        'sampling = "lhs"\nn = 1000000000\n[axes]\n"membrane.thickness_um" = {start = 30, stop = 50}\n', "`n`"
    ),
    "study-lhs-n-401-digits": study(
        f'sampling = "lhs"\nn = {HUGE}\n[axes]\n"membrane.thickness_um" = {{start = 30, stop = 50}}\n', "`n`"
    ),
    "study-seed-negative": study(
        'sampling = "lhs"\nn = 2\nseed = -1\n[axes]\n"membrane.thickness_um" = {start = 30, stop = 50}\n', "seed"
    ),
    "study-no-axes": study('name = "s"\n', "[axes]"),
    "study-axis-unknown": study('[axes]\n"membrane.colour" = [1]\n', "membrane.colour"),
    "study-axis-empty": study('[axes]\n"membrane.thickness_um" = []\n', "membrane.thickness_um"),
    "study-range-num-zero": study(
        '[axes]\n"membrane.thickness_um" = {start = 30, stop = 50, num = 0}\n', "membrane.thickness_um"
    ),
    "study-range-num-huge": study(
        '[axes]\n"membrane.thickness_um" = {start = 30, stop = 50, num = 1000000000000}\n', "membrane.thickness_um"
    ),
    "study-range-no-stop": study('[axes]\n"membrane.thickness_um" = {start = 30, num = 3}\n', "stop"),
    "study-grid-too-big": study(
        '[axes]\n"membrane.thickness_um" = {start = 30, stop = 50, num = 1000}\n'
        '"material.young_mpa" = {start = 0.5, stop = 2, num = 1000}\n',
        "limit",
    ),
    "study-outputs-number": study("outputs = 5\n" + STUDY_OK_AXES, "outputs"),
    "study-base-preset-list": study("[base]\npreset = []\n" + STUDY_OK_AXES, "preset"),
    "study-base-bad-key": study("[base.membrane]\nthickness_um = -1\n" + STUDY_OK_AXES, "membrane.thickness_um"),
    "study-base-design-missing": study('[base]\ndesign = "nope.toml"\n' + STUDY_OK_AXES, "nope.toml"),
    "study-name-dotdot": study('name = ".."\n' + STUDY_OK_AXES, "name"),
    "study-not-utf8": study(b'name = "\xff"\n', "study.toml"),
    "study-missing": option(SWEEP, EXIT_ERROR, "study.toml"),
    # ---- CSV tables (respond --membrane-csv / --valve-csv) ---------------------------------------
    "mcsv-empty": mcsv(""),
    "mcsv-missing-column": mcsv("dP [kPa],delta_max [µm]\n0,0\n10,5\n", "`V`"),
    "mcsv-unknown-unit": mcsv("dP [psi],delta_max [µm],V [nL]\n0,0,0\n10,5,1\n", "psi"),
    "mcsv-text-cell": mcsv("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,abc,1\n", "abc"),
    "mcsv-nan-cell": mcsv("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,nan,1\n", "delta_max"),
    "mcsv-ragged": mcsv("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n10,5\n", "line 3"),
    "mcsv-decreasing": mcsv("dP [kPa],delta_max [µm],V [nL]\n0,0,0\n20,5,1\n10,6,2\n", "m.csv"),
    "mcsv-field-limit": mcsv("dP [kPa],delta_max [µm],V [nL]\n0,0," + FIELD + "\n"),
    "mcsv-not-utf8": mcsv(b"dP [kPa],delta_max [\xb5m],V [nL]\n0,0,0\n"),
    "mcsv-is-folder": ({"tiny.toml": TINY, "m.csv/x": ""}, RESPOND_M, EXIT_USAGE, "m.csv"),
    "mcsv-missing": ({"tiny.toml": TINY}, RESPOND_M, EXIT_ERROR, "m.csv"),
    "vcsv-neither-layout": vcsv("a [-],b [-]\n1,2\n"),
    "vcsv-negative-rv": vcsv(VALVE_OK.replace("3e13\n0.5,80", "-3e13\n0.5,80"), "Rv"),
    "vcsv-opening-over-1": vcsv(VALVE_OK.replace("1,20", "1.5,20"), "opening"),
    "vcsv-field-limit": vcsv("opening [-],dP [kPa],Rv [Pa·s/m³]\n0.5,20," + FIELD + "\n"),
    "vcsv-not-utf8": vcsv(b"opening [-],dP [kPa],Rv [Pa\xb7s/m3]\n0.5,20,1\n"),
    "vcsv-missing": ({"tiny.toml": TINY}, RESPOND_V, EXIT_ERROR, "v.csv"),
    # ---- options ---------------------------------------------------------------------------------
    "opt-level-9": option(["run", "--level", "9", "--out", "{d}/o"], EXIT_USAGE, "--level"),
    "opt-level-text": option(["mesh", "--level", "one", "--out", "{d}/o"], EXIT_USAGE, "--level"),
    "opt-unknown": option(["run", "--frob"], EXIT_USAGE, "--frob"),
    "opt-command-unknown": option(["nosuch"], EXIT_USAGE, "nosuch"),
    "opt-preset-unknown": option(["run", "--preset", "fast"], EXIT_USAGE, "--preset"),
    "opt-design-and-preset": option(["run", "--design", "{d}/x.toml", "--preset", "paper"], EXIT_USAGE, "--preset"),
    "opt-levels-fraction": option(["converge", "--levels", "0.5,1.5,2.5", "--out", "{d}/o"], EXIT_USAGE, "--levels"),
    "opt-levels-text": option(["converge", "--levels", "a,b,c", "--out", "{d}/o"], EXIT_USAGE, "--levels"),
    "opt-levels-two": option(["converge", "--levels", "0,1", "--out", "{d}/o"], EXIT_ERROR, "levels"),
    "opt-openings-text": option(["respond", "--openings", "a,b", "--out", "{d}/o"], EXIT_USAGE, "--openings"),
    "opt-openings-over-1": option(
        ["respond", "--law", "analytic", "--openings", "1.5", "--out", "{d}/o"], EXIT_ERROR, "operation.openings"
    ),
    "opt-supplies-negative": option(
        ["respond", "--law", "analytic", "--supplies-kpa=-5", "--out", "{d}/o"], EXIT_ERROR, "operation.supplies_kpa"
    ),
    "opt-sweep-no-file": option(["sweep"], EXIT_USAGE, "study file"),
    "opt-sweep-serial-workers": option(["sweep", "{d}/s.toml", "--serial", "--workers", "2"], EXIT_USAGE, "--serial"),
    "opt-sweep-workers-zero": option(["sweep", "{d}/s.toml", "--workers", "0"], EXIT_USAGE, "--workers"),
    "opt-init-exists": option(["init", "{d}/exists.toml"], EXIT_ERROR, "exists.toml", files={"exists.toml": ""}),
    "opt-out-is-file": option(["valve", "--out", "{d}/f", "-q"], EXIT_USAGE, "--out", files={"f": "x"}),
}


def _params():
    for case_id, case in CASES.items():
        yield pytest.param(case_id, *case, id=case_id)


def test_the_table_has_at_least_60_bad_inputs_of_every_kind():
    kinds = {"design": 0, "study": 0, "csv": 0, "option": 0}
    for case_id, (_, argv, _, _) in CASES.items():
        kind = (
            "option"
            if case_id.startswith("opt-") or argv not in (RUN, SWEEP, RESPOND_M, RESPOND_V)
            else {id(RUN): "design", id(SWEEP): "study", id(RESPOND_M): "csv", id(RESPOND_V): "csv"}[id(argv)]
        )
        kinds[kind] += 1
    assert len(CASES) >= 60 and all(n >= 10 for n in kinds.values()), kinds


def _error_lines(err: str) -> list[str]:
    """stderr without the library warnings logged on the way (``pneumact: WARNING: ...``)."""
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("pneumact: WARNING")]


@pytest.mark.parametrize("case_id, files, argv, status, must_name", list(_params()))
def test_bad_input_is_one_line_naming_it(tmp_path, capsys, case_id, files, argv, status, must_name):
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    args = [a.replace("{d}", str(tmp_path)) for a in argv]
    rc = main(args)
    captured = capsys.readouterr()
    lines = _error_lines(captured.err)
    assert "Traceback" not in captured.err + captured.out
    assert rc == status, captured.err
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(("pneumact: error: ", "pneumact: usage error: ")), lines[0]
    assert must_name in lines[0], lines[0]
    assert len(lines[0]) < 2000, "a one-line message a person can read"
    assert not (tmp_path / "out" / "run.json").exists() or status == EXIT_ERROR


def test_a_design_with_a_byte_order_mark_loads(tmp_path):
    """Editors on Windows save UTF-8 with a BOM; the CSV readers accept one, so does the design loader."""
    from coupling.design import load_design

    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + TINY.encode("utf-8"))
    assert load_design(p).fem.level == 0


def test_usage_errors_and_the_readme_agree():
    """The README states the exit convention the CLI implements."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert (EXIT_USAGE, EXIT_ERROR) == (2, 1)
    for text in ("0 on success", "2 for a usage error", "1 for an input or run error", "130 when interrupted"):
        assert " ".join(text.split()) in " ".join(readme.split()), text
