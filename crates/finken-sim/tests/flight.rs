//! The copter flies as the real one does: it takes off and hovers at the set-point, a
//! pitch or roll set-point moves it the right way, and flying into a wall crashes it.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{piloted, run_for, scenario};
use finken_sim::arena::Surface;

fn hover_heights(ir: &str) -> (f64, Vec<f32>, finken_sim::Simulation) {
    let r = scenario(&format!(
        r#"
name = "hover"
arena = "finken-lab"
duration_s = 45.0
[[copters]]
id = "c"
position = [2.0, 1.5]
behaviour = {{ kind = "none" }}
ir = {ir}
"#
    ));
    let mut lift = None;
    let mut heights = Vec::new();
    let sim = run_for(r, 45.0, |sim| {
        let z = sim.pose(0).translation.z;
        if lift.is_none() && z > 0.1 {
            lift = Some(sim.time_s());
        }
        if sim.time_s() >= 30.0 {
            heights.push(z - finken_sim::world::BODY_BOTTOM);
        }
    });
    (lift.expect("never took off"), heights, sim)
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len() as f32
}

#[test]
fn takes_off_and_hovers_near_the_setpoint() {
    // The firmware's flight plan: 15 s idle, take-off, height loop at 0.6 m (FINken3 gains).
    // The real copter hovered at about 0.56 m for a 0.6 m set-point (firmware-facts, flight
    // log). With an IR unit of exact gain, finken's true height of the IR sensor above the
    // floor from 30 s on must average within 0.55..0.65 m (finken: about 0.575 m), with its
    // 5th and 95th percentiles within 0.48..0.70 m: the IR's voltage noise, through the
    // loop's strong D term (Tv = 2.186 s), moves the copter by several centimetres.
    let (lift, heights, sim) = hover_heights("{ gain_spread = 0.0 }");
    assert!(
        (15.0..17.0).contains(&lift),
        "took off at {lift} s (flight plan: after 15 s idle)"
    );
    let mut sorted = heights.clone();
    sorted.sort_by(f32::total_cmp);
    let (lo, hi) = (sorted[sorted.len() / 20], sorted[sorted.len() * 19 / 20]);
    assert!(
        (0.55..=0.65).contains(&mean(&heights)),
        "mean height {:.3} m",
        mean(&heights)
    );
    assert!(
        lo >= 0.48 && hi <= 0.70,
        "5th..95th percentile from 30 s: {lo:.3}..{hi:.3} m, mean {:.3}",
        mean(&heights)
    );
    assert!(sim.copters[0].crash.is_none());
}

#[test]
fn an_ir_unit_with_a_gain_error_hovers_where_its_reading_says_0_6_m() {
    // With the default +-10 % unit gain spread the height loop holds the IR's reading at
    // 0.6 m, so the true height is z* with adc_to_metres(gain x metres_to_adc(z*)) = 0.6.
    use finken_core::ir::{adc_to_metres, metres_to_adc};
    let (_, heights, sim) = hover_heights("{ gain_spread = 0.1 }");
    let gain = sim.copters[0].ir_gain();
    let z_star = (0..=1000)
        .map(|i| 0.3 + i as f32 * 0.0006)
        .min_by(|a, b| {
            let f = |z: f32| (adc_to_metres(gain * metres_to_adc(z)) - 0.6).abs();
            f(*a).total_cmp(&f(*b))
        })
        .unwrap();
    assert!(
        (mean(&heights) - z_star).abs() < 0.03,
        "gain {gain}: mean {:.3} m, z* {z_star:.3} m",
        mean(&heights)
    );
}

#[test]
fn pitch_and_roll_setpoints_move_the_copter_the_right_way() {
    // Stick -6500 is -5 degrees of pitch: nose down, so the copter flies forwards (+x at yaw
    // 0). Stick +6500 is +5 degrees of roll: right side down, it flies to its right (-y).
    let pitch = scenario(&piloted(
        1.0,
        1.5,
        "[[1.0, 0.0, -6500.0, 0.0], [2.5, 0.0, 0.0, 0.0]]",
    ));
    let sim = run_for(pitch, 4.0, |_| {});
    let p = sim.pose(0).translation;
    assert!(p.x > 1.3, "x {} after a forward pitch", p.x);
    assert!((p.y - 1.5).abs() < 0.15, "y drifted to {}", p.y);
    let roll = scenario(&piloted(
        2.0,
        2.0,
        "[[1.0, 6500.0, 0.0, 0.0], [2.5, 0.0, 0.0, 0.0]]",
    ));
    let sim = run_for(roll, 4.0, |_| {});
    let p = sim.pose(0).translation;
    assert!(p.y < 1.7, "y {} after a right roll", p.y);
    assert!((p.x - 2.0).abs() < 0.15, "x drifted to {}", p.x);
}

#[test]
fn flying_into_a_wall_crashes_and_the_run_goes_on() {
    // Full forward stick (-10 degrees) from the middle towards the wall at x = 4.
    let r = scenario(&piloted(2.0, 1.5, "[[0.5, 0.0, -13000.0, 0.0]]"));
    let sim = run_for(r, 6.0, |_| {});
    let crash = sim.copters[0].crash.expect("no crash");
    assert_eq!(crash.cause, Surface::WallXMax);
    assert!(crash.speed > 0.5, "impact {} m/s", crash.speed);
    // rotors stopped, it fell: on the floor at the end
    assert!(
        sim.pose(0).translation.z < 0.15,
        "z {}",
        sim.pose(0).translation.z
    );
    assert_eq!(sim.events().len(), 1);
}

#[test]
fn a_gentle_touch_is_not_a_crash() {
    // Parked copters stand on the floor; a copter resting there is not crashed.
    let r = scenario(
        r#"
name = "rest"
arena = "finken-lab"
duration_s = 5.0
[[copters]]
id = "a"
position = [2.0, 1.5]
behaviour = { kind = "none" }
"#,
    );
    let sim = run_for(r, 5.0, |_| {});
    assert!(sim.copters[0].crash.is_none());
}

fn stacked(dx: f32, downwash: bool) -> String {
    // a copter hovering at 1.6 m above (or beside) one hovering at 0.6 m; sonars off. The
    // upper one's IR sees the lower copter, 1 m below it, so its set-point is 1.0 m.
    format!(
        r#"
name = "stack"
arena = "finken-lab"
duration_s = 12.0
downwash = {{ enabled = {downwash} }}
[[copters]]
id = "low"
position = [2.0, 1.5]
start = "hover"
behaviour = {{ kind = "none" }}
sonar = {{ enabled = false }}
ir = {{ gain_spread = 0.0 }}
[[copters]]
id = "high"
position = [{x}, 1.5, 1.625]
start = "hover"
behaviour = {{ kind = "none" }}
sonar = {{ enabled = false }}
ir = {{ gain_spread = 0.0 }}
flight_plan = {{ hover_setpoint = 1.0 }}
"#,
        x = 2.0 + dx
    )
}

#[test]
fn downwash_pushes_the_copter_below_down_and_leaves_side_by_side_alone() {
    // Directly below: the wake of the upper copter (about 0.7 m above) costs the lower one
    // thrust; it sinks before its height loop catches up.
    let lowest = |text: &str| {
        let mut low = f32::MAX;
        run_for(scenario(text), 6.0, |sim| {
            low = low.min(sim.pose(0).translation.z)
        });
        low
    };
    let with = lowest(&stacked(0.0, true));
    let without = lowest(&stacked(0.0, false));
    assert!(
        with < without - 0.05,
        "lowest with downwash {with:.3} m, without {without:.3} m"
    );
    // 1.5 m to the side, beyond the 1 m range: bit-identical to no downwash
    let side = |on: bool| run_for(scenario(&stacked(1.5, on)), 3.0, |_| {}).state_hash();
    assert_eq!(side(true), side(false));
}

#[test]
fn a_non_finite_copter_is_taken_out_and_poisons_nothing() {
    let text = r#"
name = "nan"
arena = "finken-lab"
duration_s = 4.0
[[copters]]
id = "bad"
position = [1.5, 1.5]
start = "hover"
[[copters]]
id = "good"
position = [2.5, 1.5]
start = "hover"
"#;
    let mut sim = finken_sim::Simulation::new(scenario(text)).unwrap();
    for _ in 0..400 {
        sim.step();
    }
    sim.set_velocity(0, [f32::NAN, 0.0, 0.0]);
    for _ in 0..800 {
        sim.step();
        let p = sim.pose(1).translation;
        assert!(
            p.is_finite(),
            "the good copter was poisoned at {} s",
            sim.time_s()
        );
    }
    let bad = sim.copters[0].crash.expect("not marked");
    assert_eq!(bad.cause, Surface::NonFinite);
    assert!((bad.time_s - 1.0).abs() < 0.01, "{}", bad.time_s);
    assert!(sim.copters[1].crash.is_none());
    let s = finken_sim::run::summarize(&sim, std::time::Duration::from_secs(1));
    assert_eq!(
        s.copters[0].crash_cause.as_deref(),
        Some("non-finite state")
    );
    assert!(s.copters[0].mean_x.is_finite() && s.copters[1].mean_x.is_finite());
    let json = serde_json::to_string(&s).unwrap();
    assert!(json.contains("non-finite state"));
}
