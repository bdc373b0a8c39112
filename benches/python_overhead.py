"""The Python layer's overhead: simulation experiment 2 (two copters, 90 s) through
`finken.run` against the `finken` program, as a ratio of wall times (median of N, one run
each, alternating). Run by `scripts/bench-python.sh`, which builds both in release.

    python benches/python_overhead.py [--repeat N] [--bin target/release/finken]

Prints one JSON line: the medians, their ratio (Python / program; 1.0 = no overhead; the
program's time includes its process start, Python's does not include importing finken).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import time

import finken


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--bin", default="target/release/finken")
    p.add_argument("--scenario", default="sim-2")
    p.add_argument("--duration", type=float, default=90.0)
    a = p.parse_args()
    py, prog, loop = [], [], []
    hashes = set()
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        r = finken.run(a.scenario, seed=1, duration=a.duration, readings=True)
        py.append(time.perf_counter() - t0)
        hashes.add(r.state_hash)
        t0 = time.perf_counter()
        out = subprocess.run([a.bin, "run", a.scenario, "--seed", "1", "--duration", str(a.duration), "--json"],
                             check=True, capture_output=True, text=True)
        prog.append(time.perf_counter() - t0)
        s = json.loads(out.stdout)
        loop.append(s["wall_seconds"])
        hashes.add(s["state_hash"])
    assert len(hashes) == 1, f"Python and the program disagree: {hashes}"
    result = {
        "scenario": a.scenario,
        "duration_s": a.duration,
        "repeat": a.repeat,
        "python_median_s": statistics.median(py),
        "program_median_s": statistics.median(prog),
        "program_loop_median_s": statistics.median(loop),
        "ratio_python_to_program": statistics.median(py) / statistics.median(prog),
        "ratio_python_to_program_loop": statistics.median(py) / statistics.median(loop),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
