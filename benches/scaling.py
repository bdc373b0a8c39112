"""The scaling study: cost against swarm size, and swarm stability against arena size.

    python benches/scaling.py [--bin target/release/finken] [--out out/scaling] [--quick]
                              [--cost-only]

1. Cost: `finken run hall --copters N` (the full model: 400 Hz physics, attitude loop, the
   firmware's sonar schedule with beams and the channel on, IR, IMU, Wall-Avoid; one copter
   per 4 m^2) for N = 1 ... 10,000, at 1 and 2 threads: real-time factor, copter-steps per
   second, wall time, peak resident memory and memory per copter (against the one-copter run).
2. Stability: N copters in the swarm behaviour (Wall-Avoid with the channel on) in square
   halls of growing side, several seeds each; the smallest side at which no copter crashes
   within the set time (the paper: a larger swarm needs a larger arena).

Writes cost.csv, stability.csv and scaling.png into --out, and prints both tables.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import subprocess
from pathlib import Path


def run(bin_: str, args: list[str]) -> tuple[dict, int]:
    """Runs finken under /usr/bin/time; returns the summary and the peak RSS in KiB."""
    p = subprocess.run(["/usr/bin/time", "-v", bin_, "run", *args, "--json"],
                       capture_output=True, text=True, check=True)
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    return json.loads(p.stdout), rss


def cost(bin_: str, sizes: list[int], threads: list[int]) -> list[dict]:
    rows = []
    base_rss = None
    for n in sizes:
        secs = 10.0 if n <= 100 else (2.0 if n <= 1000 else 1.0)
        for t in threads:
            s, rss = run(bin_, ["hall", "--copters", str(n), "--duration", str(secs), "--threads", str(t)])
            if n == sizes[0] and t == threads[0]:
                base_rss = rss
            steps = s["steps"] * n
            row = {
                "copters": n, "threads": t, "sim_s": secs, "wall_s": round(s["wall_seconds"], 4),
                "real_time_factor": round(s["real_time_factor"], 3),
                "copter_steps_per_s": round(steps / s["wall_seconds"]),
                "ns_per_copter_step": round(s["wall_seconds"] / steps * 1e9, 1),
                "peak_rss_mib": round(rss / 1024, 1),
                "kib_per_copter": round((rss - base_rss) / max(n - sizes[0], 1), 2) if n > sizes[0] else "",
                "crashed": sum(c["crashed"] for c in s["copters"]),
            }
            rows.append(row)
            print(row, flush=True)
    return rows


def stability(bin_: str, swarms: list[int], seeds: int, secs: float, max_side: float) -> list[dict]:
    from concurrent.futures import ThreadPoolExecutor

    rows = []
    for n in swarms:
        side = math.ceil(0.6 * math.ceil(math.sqrt(n)) * 2) / 2
        jobs = []
        while side <= max_side:
            jobs += [(side, seed) for seed in range(1, seeds + 1)]
            side += 1.0

        def one(job):
            side, seed = job
            s, _ = run(bin_, ["hall", "--copters", str(n), "--side", str(side), "--duration", str(secs),
                              "--seed", str(seed)])
            return {"copters": n, "side_m": side, "seed": seed, "crashed": sum(c["crashed"] for c in s["copters"])}

        # independent runs, two at a time (the machine's two cores)
        with ThreadPoolExecutor(2) as ex:
            rows += list(ex.map(one, jobs))
        print(f"{n} copters: smallest side without a crash {smallest_stable(rows, n)} m", flush=True)
    return rows


def smallest_stable(rows: list[dict], n: int) -> float | None:
    """The smallest side at which no copter crashed in any seed (None: none of those tried)."""
    for side in sorted({r["side_m"] for r in rows if r["copters"] == n}):
        if not any(r["crashed"] for r in rows if r["copters"] == n and r["side_m"] == side):
            return side
    return None


def plot(costs: list[dict], stab: list[dict], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    for t in sorted({r["threads"] for r in costs}):
        rs = [r for r in costs if r["threads"] == t]
        a.loglog([r["copters"] for r in rs], [r["real_time_factor"] for r in rs], "o-", label=f"{t} thread(s)")
    a.axhline(1.0, color="grey", lw=0.8, ls="--")
    a.set_xlabel("copters (one per 4 m$^2$)")
    a.set_ylabel("real-time factor")
    a.set_title("full model: cost against swarm size")
    a.legend()
    swarms = sorted({r["copters"] for r in stab})
    for n in swarms:
        rs = sorted({r["side_m"] for r in stab if r["copters"] == n})
        frac = [sum(r["crashed"] for r in stab if r["copters"] == n and r["side_m"] == s)
                / (n * len([r for r in stab if r["copters"] == n and r["side_m"] == s])) for s in rs]
        first = smallest_stable(stab, n)
        label = f"no crash at {first} m" if first is not None else f"crashes up to {rs[-1]} m"
        b.plot(rs, frac, "o-", label=f"{n} copters ({label})")
    b.set_xlabel("hall side (m)")
    b.set_ylabel("fraction of copters crashed")
    b.set_title("swarm stability against arena size")
    b.legend()
    fig.tight_layout()
    path = out / "scaling.png"
    fig.savefig(path, dpi=110)
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bin", default="target/release/finken")
    p.add_argument("--out", default="out/scaling")
    p.add_argument("--quick", action="store_true", help="smaller sizes, fewer seeds (a smoke run)")
    p.add_argument("--cost-only", action="store_true", help="only part 1, the cost (minutes, not an hour)")
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    sizes = [1, 10, 100] if a.quick else [1, 10, 100, 1000, 10_000]
    costs = cost(a.bin, sizes, [1, 2])
    if a.cost_only:
        with open(out / "cost.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(costs[0]))
            w.writeheader()
            w.writerows(costs)
        print(out / "cost.csv")
        return
    stab = stability(a.bin, [2, 4] if a.quick else [2, 4, 8, 16], 2 if a.quick else 3,
                     30.0 if a.quick else 60.0, 6.0 if a.quick else 16.0)
    for name, rows in (("cost.csv", costs), ("stability.csv", stab)):
        with open(out / name, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    for n in sorted({r["copters"] for r in stab}):
        print(f"{n} copters: smallest hall side without a crash: {smallest_stable(stab, n)} m")
    print(plot(costs, stab, out))


if __name__ == "__main__":
    main()
