"""Parameter sweeps: many runs over scenarios, a parameter grid and seeds, in parallel, as
a tidy table.

>>> finken.sweep("real-2", seeds=range(31), grid={"channel.enabled": [True, False],
...              "copters[*].filter": ["firmware", "kalman"]})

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


def _one(toml: str, origin: str, seed: int, duration: float | None,
         params: dict[str, Any]) -> list[dict[str, Any]]:
    # top-level so process pools and dask can pickle it; one row per copter
    import finken

    sc = finken.Scenario.from_toml(toml, origin)
    r = finken.run(sc, seed=seed, duration=duration, readings=False)
    rows = []
    for c in r.summary["copters"]:
        corrupted = sum(s["corrupted"] for s in c["sonars"])
        readings = sum(s["readings"] for s in c["sonars"])
        rows.append({
            "scenario": r.summary["scenario"],
            **params,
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


def _apply(sc: Any, path: str, value: Any) -> None:
    """Sets `path` on a scenario; `copters[*]` stands for every copter."""
    if "[*]" in path:
        head, tail = path.split("[*]", 1)
        for i in range(len(sc.get(head))):
            _apply(sc, f"{head}[{i}]{tail}", value)
    else:
        sc.set(path, value)


def _expand(scenarios: Any, grid: dict[str, Iterable[Any]] | None) -> list[tuple[Any, dict[str, Any]]]:
    import finken

    if isinstance(scenarios, (str, PathLike, finken.Scenario)):
        scenarios = [scenarios]
    base = [s if isinstance(s, finken.Scenario) else finken.Scenario.load(s) for s in scenarios]
    if not grid:
        return [(s, {}) for s in base]
    if not isinstance(grid, dict):
        raise TypeError(f"grid must be a dict of field path -> values, not {type(grid).__name__}")
    keys = list(grid)
    values = [list(grid[k]) for k in keys]
    out = []
    for s in base:
        for combo in itertools.product(*values):
            sc = s.copy()
            for k, v in zip(keys, combo):
                _apply(sc, k, v)
            sc.validate()  # a bad grid value fails here, naming its field, before any run
            out.append((sc, dict(zip(keys, combo))))
    return out


def sweep(
    scenarios: Any,
    seeds: Iterable[int],
    duration: float | None = None,
    executor: Any = None,
    as_dataframe: bool | None = None,
    grid: dict[str, Iterable[Any]] | None = None,
):
    """Runs every (scenario, grid point, seed) and returns one row per copter and run.

    `scenarios` is a name, a path, a `finken.Scenario` or a list of them. `grid` maps field
    paths (`channel.enabled`, `copters[0].position`, `copters[*].filter` for every copter)
    to the values to try; every combination runs, and each row carries its values.
    `executor` is anything with `submit(fn, *args)` returning a future with `result()`
    (concurrent.futures executors, `dask.distributed.Client`); by default a local process
    pool. Returns a pandas DataFrame if pandas is installed (or `as_dataframe=True`),
    otherwise a list of dicts; rows are ordered by scenario, grid point, seed, copter.
    """
    seeds = list(seeds)
    for seed in seeds:
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seeds must be non-negative ints, not {seed!r}")
    points = _expand(scenarios, grid)
    jobs = [(sc.to_toml(), sc.origin, seed, duration, params) for sc, params in points for seed in seeds]
    own = executor is None
    if own:
        executor = concurrent.futures.ProcessPoolExecutor()
    try:
        futures = [executor.submit(_one, *job) for job in jobs]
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
