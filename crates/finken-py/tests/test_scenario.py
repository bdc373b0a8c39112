"""Scenarios as Python objects: load, change, validate, run, save; errors name the field."""

import pytest

import finken


def test_a_builtin_round_trips_unchanged():
    s = finken.Scenario.load("real-2")
    assert s.name == "real-2" and [c["id"] for c in s.copters] == ["a", "b"]
    # the object runs exactly as the built-in does
    assert finken.run(s, seed=5, duration=2.0).state_hash == finken.run("real-2", seed=5, duration=2.0).state_hash
    again = finken.Scenario.from_toml(s.to_toml())
    assert again.data == s.data


def test_changes_take_effect(tmp_path):
    s = finken.Scenario.load("real-2")
    s.set("copters[1].position", [3.0, 1.0]).channel(False)
    s.copter("a")["schedule"] = {"kind": "cumulative", "gap_ms": 50.0, "jitter_ms": 50.0}
    s.add_copter("c", [2.0, 2.5], behaviour={"kind": "firmware"})
    s.validate()
    r = finken.run(s, seed=1, duration=2.0)
    assert r.positions.shape[1] == 3 and r.copter_ids == ["a", "b", "c"]
    assert abs(r.positions[0, 1, 0] - 3.0) < 0.05 and abs(r.positions[0, 2, 1] - 2.5) < 0.05
    assert not r.readings.corrupted().any()  # the channel is off
    # saved as a file, the program's scenario is the same
    path = tmp_path / "changed.toml"
    s.save(path)
    assert finken.run(str(path), seed=1, duration=2.0).state_hash == r.state_hash
    # removing a copter
    assert [c["id"] for c in s.remove_copter("c").copters] == ["a", "b"]


def test_a_scenario_from_nothing():
    s = finken.Scenario({"name": "mine", "arena": "finken-lab", "duration_s": 3.0})
    s.add_copter("x", [2.0, 1.5], start="hover")
    r = finken.run(s, seed=2)
    assert r.summary["scenario"] == "mine" and r.positions.shape == (151, 1, 3)


def test_bad_changes_raise_scenario_errors_naming_the_field():
    s = finken.Scenario.load("real-2").set("copters[0].behaviour.kind", "teleport")
    with pytest.raises(finken.ScenarioError) as e:
        s.validate()
    assert e.value.field.startswith("copters[0].behaviour")
    s = finken.Scenario.load("real-2").set("duration_s", -1.0)
    with pytest.raises(finken.ScenarioError) as e:
        finken.run(s)
    assert e.value.field == "duration_s"
    with pytest.raises(KeyError):
        finken.Scenario.load("real-2").copter("nobody")
    with pytest.raises(IndexError):
        finken.Scenario.load("real-2").set("copters[7].position", [1.0, 1.0])
    with pytest.raises(ValueError):
        finken.Scenario.load("real-2").set("copters[0]..x", 1)
    with pytest.raises(ValueError):
        finken.Scenario.load("real-2").set("duration_s", float("nan")).to_toml()
    with pytest.raises(finken.ScenarioError):
        finken.Scenario.load("no-such-scenario")
    with pytest.raises(finken.ScenarioError) as e:
        finken.Scenario.from_toml("name = [", "bad.toml")
    assert e.value.file == "bad.toml" and e.value.line == 1


def test_a_simulation_takes_a_scenario_object():
    s = finken.Scenario.load("sim-1").set("copters[0].position", [2.0, 1.5])
    sim = finken.Simulation(s, seed=1)
    sim.step(0.5)
    assert abs(sim.positions()[0, 0] - 2.0) < 0.1
    with pytest.raises(TypeError):
        finken.Simulation(42)


def test_progress_is_reported_and_can_stop_a_run():
    seen = []
    finken.run("sim-1", seed=1, duration=20.0, progress=lambda t, total: seen.append((t, total)))
    assert seen[0] == (0.0, 20.0) and seen[-1][0] == pytest.approx(20.0)
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))
    with pytest.raises(finken.SimulationError):
        finken.run("sim-1", duration=20.0, progress=lambda t, total: t < 1.0)

    def boom(t, total):
        if t > 0:
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        finken.run("sim-1", duration=600.0, progress=boom)
    with pytest.raises(TypeError):
        finken.run("sim-1", duration=1.0, progress=3)


def test_the_fuzz_corpus_gives_python_only_scenario_errors():
    import pathlib

    from finken import _finken

    corpus = pathlib.Path(__file__).resolve().parents[3] / "fuzz" / "corpus" / "scenario"
    files = sorted(corpus.iterdir())
    assert len(files) > 100
    accepted = refused = 0
    for f in files:
        try:
            text = f.read_bytes().decode("utf-8")
        except UnicodeDecodeError:
            continue
        try:
            _finken.check_text(text, "fuzz.toml")
            accepted += 1
        except finken.ScenarioError as e:
            assert e.file == "fuzz.toml" and e.line >= 1, f.name
            refused += 1
    assert accepted > 10 and refused > 100
