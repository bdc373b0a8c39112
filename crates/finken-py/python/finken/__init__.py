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
from os import PathLike
from typing import Any

import numpy as np

from finken._finken import FinkenError, ScenarioError, Simulation, SimulationError
from finken._finken import check as _check
from finken._finken import run as _run
from finken._finken import scenario_toml as _scenario_toml
from finken._finken import scenarios as _scenarios

__all__ = [
    "FinkenError",
    "Readings",
    "RunResult",
    "ScenarioError",
    "Simulation",
    "SimulationError",
    "check",
    "run",
    "scenario_toml",
    "scenarios",
    "sweep",
]

SONARS = ("front", "right", "back", "left")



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
    scenario: str | PathLike[str],
    seed: int | None = None,
    duration: float | None = None,
    threads: int = 1,
    readings: bool = True,
) -> RunResult:
    """Runs a built-in scenario (by name) or a scenario file (by path).

    The same scenario and seed give the same `state_hash` as `finken run`, at any thread
    count. The GIL is released while the simulation runs.
    """
    if not isinstance(scenario, (str, PathLike)):
        raise TypeError(f"scenario must be a name or a path, not {type(scenario).__name__}")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise ValueError(f"seed must be a non-negative int, not {seed!r}")
    if duration is not None and not isinstance(duration, (int, float)):
        raise TypeError(f"duration must be a number of seconds, not {type(duration).__name__}")
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive int, not {threads!r}")
    out = _run(str(scenario), seed, None if duration is None else float(duration), threads, readings)
    r = out["readings"]
    return RunResult(
        time=out["time"],
        positions=out["positions"],
        attitudes=out["attitudes"],
        readings=Readings(r["copter"], r["time"], r["sonar"], r["metres"], list(r["source"])),
        summary=json.loads(out["summary_json"]),
        state_hash=out["state_hash"],
    )


from finken.sweeps import sweep  # noqa: E402  (re-exported; it imports finken lazily)
