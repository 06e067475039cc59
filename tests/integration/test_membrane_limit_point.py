"""``pneumact membrane`` on a membrane too soft to reach ``fem.dp_max_kpa``: the sweep ends at its
limit point, the command succeeds and says so in one line on stderr."""

from _paths import DATA

from coupling.commands import main

TINY = DATA / "tiny.toml"


def test_a_sweep_ending_at_a_limit_point_below_dp_max_says_so_on_stderr(tmp_path, capsys):
    soft = tmp_path / "soft.toml"  # E = 1 kPa: the limit point is near 0.23 kPa, far below the 40 kPa asked
    soft.write_text(TINY.read_text(encoding="utf-8") + "\n[material]\nyoung_mpa = 0.001\n", encoding="utf-8")
    argv = ["membrane", "--design", str(soft), "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache")]
    for extra in ([], ["-q"]):  # solved, then cached and quiet: the warning either way
        assert main(argv + extra) == 0
        err = [line for line in capsys.readouterr().err.splitlines() if "limit point" in line]
        assert len(err) == 1, err
        assert err[0].startswith("pneumact: warning: the FEM found a limit point at 0.2")
        assert "no equilibrium above it under pressure control" in err[0]
        assert "below fem.dp_max_kpa = 40 kPa" in err[0]
