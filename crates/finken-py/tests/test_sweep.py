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
