"""finken: the FINken swarm simulator, with sonar crosstalk, from Python.

>>> import finken
>>> r = finken.run("sim-1", seed=1, duration=5.0)
>>> r.positions.shape        # (T, N, 3), sampled at the 50 Hz tracking rate
(251, 1, 3)

Everything is computed by the Rust simulator; this package converts its results.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from collections.abc import Callable
from os import PathLike
from typing import Any

import numpy as np

from finken._finken import FinkenError, ScenarioError, Simulation, SimulationError
from finken._finken import check as _check
from finken._finken import read_log as _read_log
from finken._finken import run as _run
from finken._finken import scenario_toml as _scenario_toml
from finken._finken import scenarios as _scenarios

__all__ = [
    "FinkenError",
    "LogResult",
    "Readings",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "SimulationError",
    "check",
    "core",
    "read_log",
    "run",
    "scenario_toml",
    "scenarios",
    "sweep",
]

SONARS = ("front", "right", "back", "left")

from finken.scenario import Scenario  # noqa: E402


def scenarios() -> list[str]:
    """The names of the built-in scenarios (the paper's experiments and more)."""
    return list(_scenarios())


def scenario_toml(name: str) -> str:
    """The TOML text of a built-in scenario, to read or to edit and save as a file."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, not {type(name).__name__}")
    return _scenario_toml(name)


def check(path: str | PathLike[str]) -> str:
    """Validates a scenario or arena file; raises ScenarioError (with file, line, column
    and field) if it cannot be used."""
    return _check(str(path))


@dataclass(frozen=True)
class Readings:
    """Every sonar reading of a run, one row each, with its truth label."""

    copter: np.ndarray
    """Copter index, int64."""
    time: np.ndarray
    """World time of the ping, s."""
    sonar: np.ndarray
    """Sonar index: 0 front, 1 right, 2 back, 3 left."""
    metres: np.ndarray
    """What the sensor reported, m."""
    source: list[str]
    """What won the window: own, foreign_direct, foreign_reflection or none."""

    def corrupted(self) -> np.ndarray:
        """A boolean mask of the readings won by another sonar's ping."""
        return np.array([s.startswith("foreign") for s in self.source], dtype=bool)


@dataclass(frozen=True)
class RunResult:
    """The result of a run: numpy arrays sampled at the tracking rate, the readings, the
    summary (as `finken run --json` prints it) and the state hash."""

    time: np.ndarray
    """Sample times, s, shape (T,)."""
    positions: np.ndarray
    """Copter centres, m, world frame, shape (T, N, 3)."""
    attitudes: np.ndarray
    """Roll, pitch, yaw as the IMU reports them (NED/FRD), rad, shape (T, N, 3)."""
    readings: Readings
    summary: dict[str, Any] = field(repr=False)
    state_hash: str = ""

    @property
    def copter_ids(self) -> list[str]:
        """The copters' ids, in index order."""
        return [c["id"] for c in self.summary["copters"]]

    @property
    def crashed(self) -> np.ndarray:
        """Whether each copter crashed, shape (N,)."""
        return np.array([c["crashed"] for c in self.summary["copters"]], dtype=bool)


def run(
    scenario: "str | PathLike[str] | Scenario",
    seed: int | None = None,
    duration: float | None = None,
    threads: int = 1,
    readings: bool = True,
    progress: Callable[[float, float], Any] | None = None,
) -> RunResult:
    """Runs a built-in scenario (by name), a scenario file (by path) or a Scenario object.

    The same scenario and seed give the same `state_hash` as `finken run`, at any thread
    count. The GIL is released while the simulation runs; `progress(sim_seconds,
    total_seconds)` is called about five times a second (return False, or raise, to stop:
    the exception comes back out of `run`, a False return raises SimulationError).
    """
    toml = origin = None
    if isinstance(scenario, Scenario):
        toml, origin = scenario.to_toml(), scenario.origin
        name = scenario.name
    elif isinstance(scenario, (str, PathLike)):
        name = str(scenario)
    else:
        raise TypeError(f"scenario must be a name, a path or a Scenario, not {type(scenario).__name__}")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise ValueError(f"seed must be a non-negative int, not {seed!r}")
    if duration is not None and not isinstance(duration, (int, float)):
        raise TypeError(f"duration must be a number of seconds, not {type(duration).__name__}")
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive int, not {threads!r}")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be callable, not {type(progress).__name__}")
    out = _run(name, seed, None if duration is None else float(duration), threads, readings,
               toml, origin, progress)
    r = out["readings"]
    return RunResult(
        time=out["time"],
        positions=out["positions"],
        attitudes=out["attitudes"],
        readings=Readings(r["copter"], r["time"], r["sonar"], r["metres"], list(r["source"])),
        summary=json.loads(out["summary_json"]),
        state_hash=out["state_hash"],
    )


@dataclass(frozen=True)
class LogResult(RunResult):
    """A finken MCAP log read back (`read_log`): what a RunResult has, and more."""

    orientations: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    """Quaternions x, y, z, w (world from FLU body), shape (T, N, 4)."""
    velocities: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    """Velocities, m/s, shape (T, N, 3)."""
    sonar_raw: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    """Raw sonar values in force, front, right, back, left, m, shape (T, N, 4)."""
    height: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    """IR height estimate, m, shape (T, N)."""
    crashed_at: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    """Whether each copter had crashed at each sample, shape (T, N)."""
    events: dict[str, Any] = field(default_factory=dict, repr=False)
    """Events: arrays `copter`, `time`, lists `kind`, `cause`."""
    telemetry: dict[str, Any] = field(default_factory=dict, repr=False)
    """FINKEN_SENSOR_MODEL as received: `copter`, `sent`, `received`, `height`,
    `sonars_cm` (K, 4: front, right, left, back), `attitude` (K, 3: pitch, roll, yaw)."""
    complete: bool = True
    """False if the log was cut short (a killed run): it holds what was written."""
    scenario_toml: str = field(default="", repr=False)


def read_log(path: str | PathLike[str]) -> LogResult:
    """Reads a finken MCAP log (`finken run --out`) into numpy arrays. A log cut short is
    read up to its last complete chunk (`complete` is False, the summary then lists the
    copters only)."""
    if not isinstance(path, (str, PathLike)):
        raise TypeError(f"path must be a str or a path, not {type(path).__name__}")
    d = _read_log(str(path))
    if d["summary_json"]:
        summary = json.loads(d["summary_json"])
    else:
        summary = {"scenario": d["scenario"], "seed": d["seed"], "completed": False,
                   "copters": [{"id": i, "crashed": bool(d["crashed"][-1, k]) if len(d["time"]) else False}
                               for k, i in enumerate(d["copter_ids"])],
                   "state_hash": ""}
    r = d["readings"]
    return LogResult(
        time=d["time"], positions=d["positions"], attitudes=d["attitudes"],
        readings=Readings(r["copter"], r["time"], r["sonar"], r["metres"], list(r["source"])),
        summary=summary, state_hash=summary.get("state_hash", ""),
        orientations=d["orientations"], velocities=d["velocities"], sonar_raw=d["sonar_raw"],
        height=d["height"], crashed_at=d["crashed"], events=d["events"], telemetry=d["telemetry"],
        complete=d["complete"], scenario_toml=d["scenario_toml"],
    )


from finken import core  # noqa: E402
from finken.sweeps import sweep  # noqa: E402  (re-exported; it imports finken lazily)
