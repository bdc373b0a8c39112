"""The paper's figures from a run (matplotlib): position heat maps (Fig. 3, 5), sonar
distances and attitude over time (Fig. 4, 6), opposite-sonar sums during a rotation
(Fig. 7). Axes in metres and seconds.

`python -m finken.plots SCENARIO|RUN.mcap [--seed N] [--duration S] [--out DIR]` writes them
as PNG: from a fresh run of a scenario, or from the log of a run (`finken run --out`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from finken import RunResult, read_log, run

SONARS = ("front", "right", "back", "left")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _arena_size(result: RunResult) -> tuple[float, float]:
    # the paper's arena unless the positions say otherwise
    xmax = max(4.0, float(np.nanmax(result.positions[..., 0])))
    ymax = max(3.0, float(np.nanmax(result.positions[..., 1])))
    return xmax, ymax


def heatmap(result: RunResult, ax=None, copters=None, rate_hz: float = 40.0, cell: float = 0.1):
    """Heat map of the copters' positions, resampled at `rate_hz` (the paper: 40 Hz)."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    t = result.time
    grid = np.arange(t[0], t[-1], 1.0 / rate_hz)
    idx = range(result.positions.shape[1]) if copters is None else copters
    xs, ys = [], []
    for i in idx:
        xs.append(np.interp(grid, t, result.positions[:, i, 0]))
        ys.append(np.interp(grid, t, result.positions[:, i, 1]))
    sx, sy = _arena_size(result)
    h, xe, ye = np.histogram2d(np.concatenate(xs), np.concatenate(ys),
                               bins=[int(round(sx / cell)), int(round(sy / cell))], range=[[0, sx], [0, sy]])
    im = ax.imshow(h.T, origin="lower", extent=[0, sx, 0, sy], cmap="hot", aspect="equal")
    ax.figure.colorbar(im, ax=ax, label=f"samples at {rate_hz:g} Hz")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"positions, {result.summary['scenario']} seed {result.summary['seed']}")
    return ax


def sonar_series(result: RunResult, copter: int = 0, axis: str = "x", ax=None):
    """Sonar distances along one axis (x: front/back, y: left/right) and the attitude about it."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 4))
    pair = ("front", "back") if axis == "x" else ("left", "right")
    r = result.readings
    for name in pair:
        m = (r.copter == copter) & (r.sonar == SONARS.index(name))
        ax.plot(r.time[m], r.metres[m], ".", ms=2, label=f"{name} sonar")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance (m)")
    ax2 = ax.twinx()
    k = 1 if axis == "x" else 0  # pitch moves along x, roll along y
    ax2.plot(result.time, np.degrees(result.attitudes[:, copter, k]), "k-", lw=0.7,
             label="pitch" if axis == "x" else "roll")
    ax2.set_ylabel(("pitch" if axis == "x" else "roll") + " (deg)")
    ax.legend(loc="upper left")
    ax2.legend(loc="upper right")
    ax.set_title(f"copter {result.copter_ids[copter]}: sonars along {axis}")
    return ax


def opposite_sums(result: RunResult, copter: int = 0, ax=None):
    """Front + back and left + right over time (Fig. 7): constant while the walls are seen."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 4))
    r = result.readings
    for a, b in (("front", "back"), ("left", "right")):
        ma = (r.copter == copter) & (r.sonar == SONARS.index(a))
        mb = (r.copter == copter) & (r.sonar == SONARS.index(b))
        if ma.sum() and mb.sum():
            tb = r.time[mb]
            vb = np.interp(r.time[ma], tb, r.metres[mb])
            ax.plot(r.time[ma], r.metres[ma] + vb, ".", ms=2, label=f"{a} + {b}")
    bad = (r.copter == copter) & r.corrupted()
    if bad.any():
        ax.plot(r.time[bad], np.zeros(bad.sum()), "rx", ms=3, label="crosstalk (truth)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("sum of opposite sonars (m)")
    ax.legend(loc="upper right")
    ax.set_title(f"copter {result.copter_ids[copter]}: opposite sonars")
    return ax


def report(result: RunResult, out: str | Path) -> list[Path]:
    """Writes heatmap.png, sonar_x.png, sonar_y.png and opposite.png into `out`."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, draw in (
        ("heatmap.png", lambda ax: heatmap(result, ax=ax)),
        ("sonar_x.png", lambda ax: sonar_series(result, 0, "x", ax=ax)),
        ("sonar_y.png", lambda ax: sonar_series(result, 0, "y", ax=ax)),
        ("opposite.png", lambda ax: opposite_sums(result, 0, ax=ax)),
    ):
        fig, ax = plt.subplots(figsize=(9, 4.5))
        draw(ax)
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    return files


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m finken.plots", description=__doc__.splitlines()[0])
    p.add_argument("scenario")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--out", default="out/figures")
    a = p.parse_args(argv)
    if a.scenario.endswith(".mcap"):
        if a.seed is not None or a.duration is not None:
            p.error("--seed and --duration apply to a scenario, not to a log")
        result = read_log(a.scenario)
    else:
        result = run(a.scenario, seed=a.seed, duration=a.duration)
    for f in report(result, a.out):
        print(f)


if __name__ == "__main__":
    main()
