"""Step-wise control: a Simulation stepped from Python, with a pilot in the loop."""

import numpy as np
import pytest

import finken


def test_stepping_equals_a_whole_run():
    sim = finken.Simulation("real-2", seed=5)
    for _ in range(40):
        sim.step(0.1)
    assert abs(sim.time - 4.0) < 1e-9
    assert sim.state_hash == finken.run("real-2", seed=5, duration=4.0).state_hash
    assert sim.positions().shape == (2, 3)
    assert sim.sonars().shape == (2, 4)
    assert sim.crashed() == [False, False]
    assert sim.ids == ["a", "b"]


def test_a_pilot_in_the_loop_flies_the_copter():
    # two identical runs to 20 s (15 s idle, take-off, hover); then one pilot pushes the
    # stick forward (5 degrees nose down) for a second, the other holds it centred
    def after(sticks):
        sim = finken.Simulation("real-3", seed=1)
        sim.step(20.0)
        sim.set_pilot(1, sticks)
        sim.step(1.0)
        sim.set_pilot(1, (0.0, 0.0, 0.0))
        sim.step(0.5)
        return sim

    forward = after((0.0, -6500.0, 0.0))
    centred = after((0.0, 0.0, 0.0))
    dx = forward.positions()[1, 0] - centred.positions()[1, 0]
    assert dx > 0.2, f"forward stick moved the copter {dx:.3f} m along +x"
    sim = forward
    with pytest.raises(ValueError, match="not in mode mixed_manual"):
        sim.set_pilot(0, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="out of range"):
        sim.set_pilot(7, None)
    with pytest.raises(ValueError):
        sim.step(-1.0)
    with pytest.raises(finken.ScenarioError):
        finken.Simulation("no-such")
    assert np.isfinite(sim.positions()).all()
