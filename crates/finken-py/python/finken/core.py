"""finken-core from Python, vectorised: the behaviour and signal code the copter runs, over
numpy arrays. Stateless functions apply element-wise (or row-wise); filters and controllers
run along a time series, one state carried from row to row, exactly as the copter steps
them. Computation is finken-core's f32, results come back as float64.

>>> finken.core.ir_adc_to_metres(np.array([2000.0, 1000.0]))
>>> finken.core.kalman(readings, dt=0.3)          # estimates, outcomes
>>> finken.core.wall_avoid(filtered)              # (T, 2) roll, pitch in rad

Parameters are dicts with finken-core's field names (missing ones take its defaults).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from finken import _finken

__all__ = [
    "battery_compensate",
    "capped_differences",
    "consistency_check",
    "firmware_filter",
    "height_controller",
    "ir_adc_to_metres",
    "ir_metres_to_adc",
    "kalman",
    "paper_displacement",
    "paper_repulsion",
    "schedule_pings",
    "wall_avoid",
    "KALMAN_OUTCOMES",
]

KALMAN_OUTCOMES = ("accepted", "rejected", "reset", "missing")
"""The meaning of `kalman`'s outcome codes 0..3."""


def _vec(x: Any, name: str) -> tuple[np.ndarray, tuple[int, ...]]:
    a = np.asarray(x, dtype=np.float64)
    return np.ascontiguousarray(a.reshape(-1)), a.shape


def _rows(x: Any, name: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64))
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != 4:
        raise ValueError(f"{name} must have shape (N, 4) (front, right, back, left), not {a.shape}")
    return a


def _params(p: dict[str, Any] | None, name: str) -> str:
    if p is None:
        return "{}"
    if not isinstance(p, dict):
        raise TypeError(f"{name} must be a dict, not {type(p).__name__}")
    return json.dumps(p)


def ir_adc_to_metres(counts: Any) -> np.ndarray:
    """IR ADC counts to metres through the FINken's table (any shape)."""
    v, shape = _vec(counts, "counts")
    return _finken.ir_adc_to_metres(v).reshape(shape)


def ir_metres_to_adc(z: Any) -> np.ndarray:
    """Metres to IR ADC counts (any shape)."""
    v, shape = _vec(z, "z")
    return _finken.ir_metres_to_adc(v).reshape(shape)


def battery_compensate(thrust: Any, volts: Any) -> np.ndarray:
    """The firmware's battery compensation of a thrust command (broadcast)."""
    t, v = np.broadcast_arrays(np.asarray(thrust, dtype=np.float64), np.asarray(volts, dtype=np.float64))
    shape = t.shape
    return _finken.battery_compensate(np.ascontiguousarray(t.reshape(-1)),
                                      np.ascontiguousarray(v.reshape(-1))).reshape(shape)


def paper_displacement(readings: Any, params: dict[str, Any] | None = None) -> np.ndarray:
    """The paper's displacement (eq. 1-2) per row of readings (N, 4) -> (N, 2): x, y."""
    return _finken.paper_displacement(_rows(readings, "readings"), _params(params, "params"))


def capped_differences(readings: Any) -> np.ndarray:
    """Wall-Avoid's capped differences per row (N, 4) -> (N, 2): front - back, left - right."""
    return _finken.capped_differences(_rows(readings, "readings"))


def firmware_filter(readings: Any) -> np.ndarray:
    """The firmware's sonar filter (clamp, whole cm, mean of 3) along a series (T, 4)."""
    return _finken.firmware_filter(_rows(readings, "readings"))


def consistency_check(series: Any, tolerance: float = 0.05, initial: float = 7.65) -> np.ndarray:
    """The consistency check along one sonar's series (T,): a reading passes once it agrees
    with the previous one within `tolerance` metres."""
    v, _ = _vec(series, "series")
    return _finken.consistency_check(v, float(tolerance), float(initial))


def kalman(series: Any, dt: Any = 0.2, params: dict[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The sonar Kalman filter with its innovation gate along one sonar's series (T,);
    `dt` is the time since the previous reading (scalar or (T,)). Returns the estimates and
    the outcome codes (see KALMAN_OUTCOMES)."""
    v, _ = _vec(series, "series")
    d = np.ascontiguousarray(np.broadcast_to(np.asarray(dt, dtype=np.float64), v.shape))
    return _finken.kalman(v, d, _params(params, "params"))


def height_controller(setpoint: Any, measured: Any, gains: str | dict[str, Any] = "finken3",
                      period: float = 1.0 / 30.0) -> np.ndarray:
    """The firmware's PID-T1 height loop along set-points and IR heights (T,) at `period`
    seconds; gains `finken3`, `finken2` or a dict (kp, tn, tv, t1, thrust_default)."""
    s, m = np.broadcast_arrays(np.asarray(setpoint, dtype=np.float64), np.asarray(measured, dtype=np.float64))
    g = gains if isinstance(gains, str) else _params(gains, "gains")
    return _finken.height_controller(np.ascontiguousarray(s.reshape(-1)),
                                     np.ascontiguousarray(m.reshape(-1)), g, float(period))


def wall_avoid(readings: Any, params: dict[str, Any] | None = None) -> np.ndarray:
    """Wall-Avoid (capped differences, lead-lag, clamp) along filtered readings (T, 4) at
    its 5 Hz, pilot sticks centred -> roll, pitch set-points in rad (T, 2)."""
    return _finken.wall_avoid(_rows(readings, "readings"), _params(params, "params"))


def paper_repulsion(readings: Any, params: dict[str, Any] | None = None) -> np.ndarray:
    """The paper's repulsion with its PD along readings (T, 4) -> roll, pitch in rad (T, 2)."""
    return _finken.paper_repulsion(_rows(readings, "readings"), _params(params, "params"))


def schedule_pings(schedule: dict[str, Any], n: int, seed: int = 0, copter: int = 0,
                   phase_us: int = 0) -> dict[str, np.ndarray]:
    """The first `n` pings of a firing schedule, e.g. `{"round_robin": {"tick_us": 50000}}`
    or `{"cumulative": {"gap_us": 50000, "jitter_us": 50000}}`: arrays `index`, `sonar`,
    `fire_us`, `latch_us`, `available_us` (copter clock, us)."""
    if not isinstance(n, int) or n < 0:
        raise ValueError(f"n must be a non-negative int, not {n!r}")
    return _finken.schedule_pings(_params(schedule, "schedule"), n, int(seed), int(copter), int(phase_us))
