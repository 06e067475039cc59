"""`pneumact network`: template, a run's files and their headers, exit status of bad input."""

import csv
import tomllib

from _paths import ROOT

from coupling.commands import main


def test_template_prints_and_runs(capsys, tmp_path):
    assert main(["network", "--template"]) == 0
    text = capsys.readouterr().out
    tomllib.loads(text)
    f = tmp_path / "template.toml"
    f.write_text(text, encoding="utf-8")
    assert (
        main(
            [
                "network",
                str(f),
                "--law",
                "linear_fit",
                "--no-studies",
                "--no-figures",
                "-q",
                "--out",
                str(tmp_path / "out"),
                "--cache",
                str(tmp_path / "cache"),
            ]
        )
        == 0
    )
    assert (tmp_path / "out" / "actuators.csv").is_file()


def test_run_writes_the_tables(tmp_path):
    out = tmp_path / "eight"
    rc = main(
        [
            "network",
            str(ROOT / "examples/eight_valve_line.toml"),
            "--law",
            "linear_fit",
            "--no-studies",
            "--no-figures",
            "--out",
            str(out),
            "-q",
            "--cache",
            str(tmp_path / "cache"),
        ]
    )
    assert rc == 0
    with open(out / "actuators.csv", encoding="utf-8") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    assert rows[0] == [
        "actuator",
        "event",
        "direction",
        "T63 [ms]",
        "t97 [ms]",
        "t_close [ms]",
        "t_open [ms]",
        "p_reached [kPa]",
        "note",
    ]
    assert len(rows) == 1 + 8 * 2
    # along the line the valves close in order of their distance from the tube
    t_close = [float(r[5]) for r in rows[1:] if r[2] == "close"]
    assert t_close == sorted(t_close)
    with open(out / "network.csv", encoding="utf-8") as fh:
        header = next(line for line in fh if not line.startswith("#")).strip().split(",")
    assert header[0] == "t [ms]" and all(h.endswith("[kPa]") for h in header[1:])


def test_bad_file_is_one_line_and_exit_1(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[network]\naccuracy = 2\n", encoding="utf-8")
    assert main(["network", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "`network.accuracy` = 2" in err
    assert main(["network"]) == 2  # usage error: no file
