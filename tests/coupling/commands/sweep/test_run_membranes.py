"""``solve_membranes``: independent membranes solved serially or on Dask (an in-process cluster of
two workers, the solve replaced by a stand-in so the test needs no FEM) give the same results, the
progress counts each membrane, a failed task is an error result, and an unreachable scheduler is
one ``OSError`` naming its address."""

from __future__ import annotations

from dataclasses import replace

import dask
import pytest

from coupling.commands.sweep.points import MembraneResult
from coupling.commands.sweep.run import dask_client, solve_membranes
from coupling.design import preset


def stand_in(design, *, cache_dir, refresh_cache=False, progress=None):
    """A membrane 'solved': its key and its thickness as the seconds; progress as the FEM's."""
    with progress(2, "FEM load steps") as update:
        update(1)
        update(1)
    if design.membrane.thickness_m > 1e-3:
        raise RuntimeError("too thick")
    return MembraneResult(design.fem_key(), None, False, design.membrane.thickness_m)


def designs(*thickness_um):
    base = preset("physical")
    return {
        f"m{i}": replace(base, membrane=replace(base.membrane, thickness_m=t * 1e-6))
        for i, t in enumerate(thickness_um)
    }


def fields(results):
    return {k: (r.fem_key, r.curve, r.cached, r.seconds, r.error) for k, r in results.items()}


def test_serial_and_dask_give_the_same_membranes_and_count_each_once(tmp_path):
    from distributed import Client, LocalCluster

    calls = []
    todo = designs(20, 30, 40)
    serial = solve_membranes(
        todo, cache_dir=tmp_path, serial=True, solve=stand_in, progress=lambda n=1, **k: calls.append(n)
    )
    assert sum(calls) == 3
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            calls.clear()
            parallel = solve_membranes(
                todo,
                cache_dir=tmp_path,
                client=client,
                solve=stand_in,
                progress=lambda n=1, **k: calls.append(n),
                poll_s=0.01,
            )
    assert sum(calls) == 3
    assert fields(serial) == fields(parallel)
    assert [parallel[k].seconds for k in todo] == pytest.approx([20e-6, 30e-6, 40e-6])


def test_a_failed_task_is_an_error_result(tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            out = solve_membranes(designs(20, 2000), cache_dir=tmp_path, client=client, solve=stand_in, poll_s=0.01)
    assert out["m0"].error is None
    assert out["m1"].curve is None and out["m1"].error == "RuntimeError: too thick"


def test_an_unreachable_scheduler_is_one_error_naming_it():
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        with pytest.raises(OSError, match=r"cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
            with dask_client("tcp://127.0.0.1:9"):
                pass
