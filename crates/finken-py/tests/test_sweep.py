"""Sweeps: the same rows whatever executes them, equal to single runs."""

import concurrent.futures

import finken


def test_sweep_rows_equal_single_runs_on_any_executor():
    rows = finken.sweep(["sim-1", "real-2"], seeds=[1, 2], duration=2.0, as_dataframe=False)
    assert [(r["scenario"], r["seed"], r["copter"]) for r in rows] == [
        ("sim-1", 1, "c0"), ("sim-1", 2, "c0"),
        ("real-2", 1, "a"), ("real-2", 1, "b"), ("real-2", 2, "a"), ("real-2", 2, "b"),
    ]
    assert rows[0]["state_hash"] == finken.run("sim-1", seed=1, duration=2.0).state_hash
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        threaded = finken.sweep(["sim-1", "real-2"], seeds=[1, 2], duration=2.0, executor=pool, as_dataframe=False)
    assert threaded == rows


def test_sweep_checks_its_seeds():
    import pytest

    with pytest.raises(ValueError):
        finken.sweep("sim-1", seeds=[-1], duration=1.0, executor=concurrent.futures.ThreadPoolExecutor(1))


def test_a_grid_sweep_sets_every_point_and_labels_its_rows():
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        rows = finken.sweep("real-2", seeds=[4], duration=2.0, executor=pool, as_dataframe=False,
                            grid={"channel.enabled": [True, False], "copters[*].filter": ["firmware", "kalman"]})
    points = [(r["channel.enabled"], r["copters[*].filter"]) for r in rows if r["copter"] == "a"]
    assert points == [(True, "firmware"), (True, "kalman"), (False, "firmware"), (False, "kalman")]
    # each point is the run of that scenario, changed by hand
    sc = finken.Scenario.load("real-2").channel(False).set_all("filter", "kalman")
    expect = finken.run(sc, seed=4, duration=2.0).state_hash
    assert [r["state_hash"] for r in rows if r["copter"] == "a"][3] == expect
    # with the channel off, nothing is corrupted
    assert all(r["corrupted_fraction"] == 0.0 for r in rows if not r["channel.enabled"])


def test_a_bad_grid_value_fails_before_any_run_naming_its_field():
    import pytest

    with pytest.raises(finken.ScenarioError) as e:
        finken.sweep("real-2", seeds=[1], duration=1.0, executor=concurrent.futures.ThreadPoolExecutor(1),
                     grid={"copters[0].position": [[9.0, 1.0]]})
    assert e.value.field == "copters[0].position"


def test_a_sweep_on_a_dask_cluster_equals_the_local_pool():
    from dask.distributed import Client, LocalCluster

    local = finken.sweep(["sim-1", "real-2"], seeds=[1, 2], duration=2.0, as_dataframe=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        distributed = finken.sweep(["sim-1", "real-2"], seeds=[1, 2], duration=2.0, executor=client,
                                   as_dataframe=False)
    assert distributed == local
