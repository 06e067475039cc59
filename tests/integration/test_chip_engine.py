"""`pneumact chip`'s valve FEM engine: ``--serial`` and ``--workers 2`` (a local Dask cluster) give the
same valves.csv on net_valve_test.json at level 0; an unreachable ``--scheduler`` and ``--serial``
combined with ``--workers`` are one-line errors."""

from __future__ import annotations

import dask
import pytest
from _paths import ROOT

from coupling.commands import main

CHIPS = ROOT / "tests" / "data" / "chips"

#: A cheap valve FEM that closes at the default supply: the coarsest mesh, a 20 µm membrane over a 10 µm deep channel.
QUICK = "[membrane]\nthickness_um = 20\n[liquid]\ndepth_um = 10\n[actuator]\nlevel = 0\n"


def chip_args(tmp_path, name: str) -> list[str]:
    config = tmp_path / "chip.toml"
    config.write_text(QUICK, encoding="utf-8")
    return [
        "chip",
        str(CHIPS / "net_valve_test.json"),
        "--config",
        str(config),
        "--cache",
        str(tmp_path / f"cache-{name}"),
        "--out",
        str(tmp_path / name),
        "--no-figures",
        "-q",
    ]


@pytest.mark.slow
def test_serial_and_two_workers_give_the_same_valves(tmp_path):
    assert main([*chip_args(tmp_path, "serial"), "--serial"]) == 0
    assert main([*chip_args(tmp_path, "dask"), "--workers", "2"]) == 0
    serial = (tmp_path / "serial" / "valves.csv").read_text(encoding="utf-8")
    parallel = (tmp_path / "dask" / "valves.csv").read_text(encoding="utf-8")
    assert parallel == serial
    assert "true" in serial  # the valves close: the comparison is of timed valves
    assert list((tmp_path / "cache-dask").glob("curve-*.npz"))  # the workers filled the cache


def test_an_unreachable_scheduler_is_one_line(tmp_path, capsys):
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert main([*chip_args(tmp_path, "out"), "--scheduler", "tcp://127.0.0.1:9"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("pneumact: error: cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'")


def test_serial_with_workers_is_a_usage_error(tmp_path, capsys):
    assert main([*chip_args(tmp_path, "out"), "--serial", "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--serial runs without Dask" in err
