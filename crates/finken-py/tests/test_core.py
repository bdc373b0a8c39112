"""finken-core from Python: the vectorised functions equal the scalar Rust ones and the
hand-computed values of the firmware's numbers."""

import math

import numpy as np
import pytest

import finken
from finken import _finken, core


def f32(x):
    return float(np.float32(x))


def test_ir_table_vectorised_equals_scalar_and_hand_values():
    counts = np.array([0.0, 800.0, 1000.0, 1150.0, 2700.0, 5000.0, np.nan, np.inf, -3.0])
    z = core.ir_adc_to_metres(counts)
    assert z.tolist() == [_finken.ir_adc_to_metres_scalar(c) for c in counts]
    # 1000 counts: between 900 -> 0.80 and 1150 -> 0.60, 100/250 of the way
    assert z[2] == pytest.approx(0.72, abs=1e-6)
    assert z[0] == pytest.approx(1.30) and z[4] == pytest.approx(0.20) and z[6] == pytest.approx(1.30)
    grid = np.linspace(0.25, 1.25, 11).reshape(11, 1)
    back = core.ir_adc_to_metres(core.ir_metres_to_adc(grid))
    assert back.shape == (11, 1) and np.allclose(back, grid, atol=1e-5)


def test_battery_compensation_equals_scalar_and_the_firmware_polynomial():
    thrust = np.array([0.5, 0.5, 0.5, 2.0, np.nan])
    volts = np.array([12.1, 10.5, 9.0, 12.1, 11.0])
    out = core.battery_compensate(thrust, volts)
    assert out.tolist() == [_finken.battery_compensate_scalar(t, v) for t, v in zip(thrust, volts)]
    p = 1 - 10.5 / 12.1
    factor = 1 + 37.854887 * p**3 - 8.288718 * p**2 + 2.542685 * p + 0.049967
    assert out[0] == pytest.approx(0.5 * 1.049967, rel=1e-6)
    assert out[1] == pytest.approx(0.5 * factor, rel=1e-5)
    assert out[2] == out[1]  # below 10.5 V clamps
    assert out[3] == 1.0 and out[4] == 0.25  # thrust clamps; NaN falls to the minimum
    assert core.battery_compensate(0.5, [12.1, 10.5]).shape == (2,)


def test_paper_displacement_equals_eq_1_2():
    r = np.array([[1.0, 3.0, 2.0, 3.0], [0.5, 1.0, 0.5, 2.0], [np.nan, 3.0, 3.0, 3.0]])
    d = core.paper_displacement(r)
    # D = front - back = -1: 4 exp(-1/1.5) * -1; right/left both at 3 m: nothing
    assert d[0, 0] == pytest.approx(-4 * math.exp(-1 / 1.5), rel=1e-6) and d[0, 1] == 0.0
    for row, out in zip(r, d):
        assert out[0] == _finken.paper_axis_scalar(0, 4, 1.5, 3, row[0], row[2])
        assert out[1] == _finken.paper_axis_scalar(0, 4, 1.5, 3, row[1], row[3])
    assert np.isfinite(d).all()
    d2 = core.paper_displacement(r, {"b": 2.0})
    assert d2[0, 0] == pytest.approx(d[0, 0] / 2, rel=1e-6)
    with pytest.raises(ValueError, match="unknown field"):
        core.paper_displacement(r, {"bee": 2.0})
    with pytest.raises(ValueError, match="4"):
        core.paper_displacement(np.zeros((3, 3)))


def test_firmware_filter_clamps_rounds_and_averages_three():
    r = np.array([[1.0, 0.0, 5.0, 1.234]] * 3)
    f = core.firmware_filter(r)
    # starts full of 300 cm: (100 + 300 + 300) // 3 = 233, then 166, then 100
    assert f[:, 0].tolist() == pytest.approx([2.33, 1.66, 1.00])
    assert f[2, 1] == pytest.approx(0.20)  # a failed fetch (0) reads 20 cm
    assert f[2, 2] == pytest.approx(3.00)  # clamped at 300 cm
    assert f[2, 3] == pytest.approx(1.23)  # whole centimetres
    assert core.capped_differences(f[2:])[0].tolist() == pytest.approx([1.2 - 1.0, 0.2 - 1.2])


def test_consistency_check_drops_isolated_outliers():
    out = core.consistency_check([1.0, 1.02, 2.0, 1.03, 2.0, 2.01, np.nan])
    assert out.tolist() == pytest.approx([1.0, 1.02, 1.02, 1.02, 1.02, 2.01, 2.01])


def test_kalman_gate_rejects_crosstalk_and_follows_a_step():
    series = [1.0, 1.1, 3.0, 1.1, 3.0, 3.0, 3.0, 3.0, np.nan]
    est, outcome = core.kalman(series, dt=0.2)
    names = [core.KALMAN_OUTCOMES[o] for o in outcome]
    assert names == ["reset", "accepted", "rejected", "accepted", "rejected", "rejected", "rejected",
                     "reset", "missing"]
    # by hand: P = 0.02^2 + 0.05 * 0.2 = 0.0104, K = 0.0104 / 0.0108
    assert est[1] == pytest.approx(1.0 + 0.1 * 0.0104 / 0.0108, rel=1e-5)
    assert est[2] == est[1] and est[7] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="sigma_meas"):
        core.kalman(series, params={"sigma_meas": -1.0})


def test_wall_avoid_settles_at_its_dc_gain():
    # front 0.5 m, back 2.0 m (capped at 1.2): dx = 0.7 m, Kp 3.65 deg/m -> 2.555 deg pitch
    r = np.tile([0.5, 1.0, 2.0, 1.0], (200, 1))
    sp = core.wall_avoid(r)
    assert sp.shape == (200, 2)
    assert math.degrees(sp[-1, 1]) == pytest.approx(3.65 * 0.7, rel=1e-4)
    assert sp[-1, 0] == pytest.approx(0.0, abs=1e-7)
    assert np.abs(np.degrees(sp[:, 1])).max() <= 15.0 + 1e-4


def test_paper_repulsion_pd_step():
    r = np.tile([1.0, 3.0, 2.0, 3.0], (3, 1))
    sp = core.paper_repulsion(r)
    fx = -4 * math.exp(-1 / 1.5)  # displacement along x, m
    # P = 2 deg per metre, D on the change: 0 for a constant input; pitch = -fx P
    assert np.degrees(sp[:, 1]) == pytest.approx([-2 * fx] * 3, rel=1e-5)


def test_height_controller_holds_the_hover_thrust_at_zero_error():
    z = np.full(90, 0.6)
    t = core.height_controller(z, z)
    assert t == pytest.approx(np.full(90, 0.335))
    low = core.height_controller(np.full(90, 0.6), np.full(90, 0.3))
    assert (low > 0.335).all() and (low <= 1.0).all()
    assert core.height_controller(z, z, gains="finken2")[0] == pytest.approx(0.485)
    with pytest.raises(ValueError):
        core.height_controller(z, z, gains={"kp": 1.0})  # missing fields


def test_schedules_are_the_firmwares_and_jitter_is_seeded():
    rr = core.schedule_pings({"round_robin": {"tick_us": 50000}}, 8, phase_us=1000)
    assert rr["fire_us"].tolist() == [1000 + 50000 * k for k in range(8)]
    assert rr["sonar"].tolist() == [3, 0, 1, 2, 3, 0, 1, 2]  # the firmware: tick 0 fires left
    assert (rr["available_us"] - rr["fire_us"]).tolist() == [150000] * 8
    cum = {"cumulative": {"gap_us": 50000, "jitter_us": 50000}}
    a = core.schedule_pings(cum, 1000, seed=1, copter=0)
    gaps = np.diff(a["fire_us"])
    assert gaps.min() >= 50000 and gaps.max() <= 100000
    assert abs(gaps.mean() - 75000) < 2000  # U[0, 50 ms]: mean 25 ms over 1000 pings
    assert (core.schedule_pings(cum, 1000, seed=1, copter=0)["fire_us"] == a["fire_us"]).all()
    assert not (core.schedule_pings(cum, 1000, seed=1, copter=1)["fire_us"] == a["fire_us"]).all()
    with pytest.raises(ValueError, match="gap_us"):
        core.schedule_pings({"cumulative": {"gap_us": 1000, "jitter_us": 0}}, 3)
