"""`evaluate(..., executor=)`: a sweep split over any concurrent.futures.Executor gives the rows of
the sweep run here (timings aside), so a lab runs it on its own cluster engine."""

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

import swarmcast as sc

TIMINGS = ("step_time_ms", "prediction_time_ms", "solve_time_ms")


def rows_without_timings(rows):
    return [{k: v for k, v in row.items() if k not in TIMINGS} for row in rows]


def sweep(**kwargs):
    return sc.evaluate(
        ["pairwise-swap", sc.Scenario.builtin("symmetric-swap", instance=1, seed=3)],
        ["cvm", "go-to-goal"],
        instances=3,
        seed=5,
        **kwargs,
    )


@pytest.fixture(scope="module")
def here():
    return rows_without_timings(sweep())


def test_a_process_pool_gives_the_rows_of_the_sweep_run_here(here):
    with ProcessPoolExecutor(max_workers=2) as pool:
        assert rows_without_timings(sweep(executor=pool)) == here
    # However it is split.
    with ThreadPoolExecutor(max_workers=2) as pool:
        assert rows_without_timings(sweep(executor=pool, shards=5)) == here
        assert rows_without_timings(sweep(executor=pool, shards=1)) == here


def test_a_dask_cluster_on_loopback_gives_the_same_rows(here):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        protocol="tcp",
    ) as cluster, distributed.Client(cluster) as client:
        assert rows_without_timings(sweep(executor=client.get_executor(), shards=4)) == here


def test_bad_shard_counts_are_named():
    with ThreadPoolExecutor(max_workers=1) as pool:
        with pytest.raises(ValueError, match="shards"):
            sweep(executor=pool, shards=0)
