"""Tests of the Python package against the Rust simulator and the `finken` program."""

import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import finken
from finken import _finken


def finken_bin() -> str:
    path = os.environ.get("FINKEN_BIN")
    assert path and os.path.exists(path), "set FINKEN_BIN to the built `finken` program"
    return path


def test_scenarios_are_the_builtins():
    names = finken.scenarios()
    for n in ["sim-1", "sim-2", "real-1", "real-2", "real-2-mitigated", "real-3", "real-4", "fig7-pair"]:
        assert n in names
    assert "[[copters]]" in finken.scenario_toml("sim-2")


def test_same_seed_same_state_hash_as_the_program():
    r = finken.run("sim-2", seed=3, duration=4.0)
    out = subprocess.run(
        [finken_bin(), "run", "sim-2", "--seed", "3", "--duration", "4", "--json"],
        check=True, capture_output=True, text=True,
    )
    assert r.state_hash == json.loads(out.stdout)["state_hash"]
    assert r.state_hash == finken.run("sim-2", seed=3, duration=4.0, threads=2).state_hash
    assert r.state_hash != finken.run("sim-2", seed=4, duration=4.0).state_hash


def test_array_shapes_and_dtypes():
    r = finken.run("real-2", seed=1, duration=3.0)
    t = len(r.time)
    assert t == 151  # 50 Hz over 3 s, both ends
    assert r.time.dtype == np.float64
    assert r.positions.shape == (t, 2, 3) and r.positions.dtype == np.float64
    assert r.attitudes.shape == (t, 2, 3)
    # copters start where the scenario puts them
    np.testing.assert_allclose(r.positions[0, :, :2], [[1.2, 1.5], [2.8, 1.5]], atol=1e-3)
    assert r.copter_ids == ["a", "b"]
    assert r.crashed.dtype == bool and r.crashed.shape == (2,)
    k = len(r.readings.metres)
    assert k > 0 and r.readings.copter.shape == (k,) and len(r.readings.source) == k
    assert set(r.readings.source) <= {"own", "foreign_direct", "foreign_reflection", "none"}
    assert ((r.readings.metres >= 0.2) & (r.readings.metres <= 7.65)).all()
    counted = sum(s["readings"] for c in r.summary["copters"] for s in c["sonars"])
    assert counted == k


def test_crosstalk_shows_in_the_truth_labels():
    # V1 of the model: two parked copters in lockstep, front sonars facing, 2 m apart
    r = finken.run("fig7-pair", seed=1, duration=20.0)
    assert r.readings.corrupted().any()
    alone = finken.run("fig7-alone", seed=1, duration=20.0)
    assert not alone.readings.corrupted().any()


def test_scenario_errors_carry_file_line_and_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\narena = "finken-lab"\nduration_s = 5.0\n[[copters]]\nid = "a"\nposition = [9.0, 1.0]\n')
    with pytest.raises(finken.ScenarioError) as e:
        finken.run(bad)
    assert e.value.file == str(bad)
    assert e.value.line == 6
    assert e.value.field == "copters[0].position"
    assert isinstance(e.value, finken.FinkenError)
    with pytest.raises(finken.ScenarioError) as e:
        finken.check(bad)
    with pytest.raises(finken.ScenarioError, match="no built-in scenario"):
        finken.run("no-such-scenario")


def test_bad_arguments():
    with pytest.raises(TypeError):
        finken.run(42)
    with pytest.raises(ValueError):
        finken.run("sim-1", duration=-1.0)
    with pytest.raises(ValueError):
        finken.run("sim-1", seed=-3)
    with pytest.raises(ValueError):
        finken.run("sim-1", threads=0)
    with pytest.raises(TypeError):
        finken.run("sim-1", duration="long")


def test_another_thread_runs_while_simulating():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.perf_counter()
        finken.run("real-2", seed=1, duration=60.0, readings=False)
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    # the counter kept ticking through the run (it would stall if the GIL were held)
    assert len(during) > 10, f"{len(during)} ticks during a {end - start:.2f} s run"


def test_stubs_match_the_module():
    for name in ["FinkenError", "ScenarioError", "SimulationError", "scenarios", "scenario_toml", "check", "run"]:
        assert hasattr(_finken, name)
    with open(os.path.join(os.path.dirname(finken.__file__), "_finken.pyi")) as f:
        stub = f.read()
    for name in [n for n in dir(_finken) if not n.startswith("_")]:
        assert name in stub, f"{name} missing from _finken.pyi"
