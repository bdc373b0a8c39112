"""Parameter sweeps: many runs over scenarios and seeds, in parallel, as a tidy table.

The default executor is a local process pool; any concurrent.futures-style executor with
`submit()` works too (a `dask.distributed.Client` included), so a sweep moves to a cluster
unchanged. Results are identical whatever runs them: each run depends only on its scenario
and seed.
"""

from __future__ import annotations

import concurrent.futures
import itertools
from collections.abc import Iterable
from os import PathLike
from typing import Any


def _one(scenario: str, seed: int, duration: float | None) -> list[dict[str, Any]]:
    # top-level so process pools can pickle it; one row per copter
    import finken

    r = finken.run(scenario, seed=seed, duration=duration, readings=False)
    rows = []
    for c in r.summary["copters"]:
        corrupted = sum(s["corrupted"] for s in c["sonars"])
        readings = sum(s["readings"] for s in c["sonars"])
        rows.append({
            "scenario": r.summary["scenario"],
            "seed": seed,
            "copter": c["id"],
            "crashed": c["crashed"],
            "crash_time": c["crash_time"],
            "crash_cause": c["crash_cause"],
            "mean_x": c["mean_x"],
            "mean_y": c["mean_y"],
            "std_x": c["std_x"],
            "std_y": c["std_y"],
            "min_wall_distance": c["min_wall_distance"],
            "corrupted_fraction": corrupted / readings if readings else 0.0,
            "sim_seconds": r.summary["sim_seconds"],
            "state_hash": r.state_hash,
        })
    return rows


def sweep(
    scenarios: str | PathLike[str] | Iterable[str | PathLike[str]],
    seeds: Iterable[int],
    duration: float | None = None,
    executor: Any = None,
    as_dataframe: bool | None = None,
):
    """Runs every (scenario, seed) pair and returns one row per copter and run.

    `executor` is anything with `submit(fn, *args)` returning a future with `result()`
    (concurrent.futures executors, `dask.distributed.Client`); by default a local process
    pool. Returns a pandas DataFrame if pandas is installed (or `as_dataframe=True`),
    otherwise a list of dicts; rows are ordered by scenario, then seed, then copter.
    """
    if isinstance(scenarios, (str, PathLike)):
        scenarios = [scenarios]
    pairs = list(itertools.product([str(s) for s in scenarios], list(seeds)))
    for _, seed in pairs:
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seeds must be non-negative ints, not {seed!r}")
    own = executor is None
    if own:
        executor = concurrent.futures.ProcessPoolExecutor()
    try:
        futures = [executor.submit(_one, s, seed, duration) for s, seed in pairs]
        rows = [row for f in futures for row in f.result()]
    finally:
        if own:
            executor.shutdown()
    if as_dataframe is None:
        try:
            import pandas  # noqa: F401

            as_dataframe = True
        except ImportError:
            as_dataframe = False
    if as_dataframe:
        import pandas as pd

        return pd.DataFrame(rows)
    return rows
