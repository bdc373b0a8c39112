//! Fault injection: each fault does what it says, shows in the events and the summary, and
//! random faults are seeded.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{run_for, scenario};
use finken_core::Sonar;
use finken_sim::run::summarize;
use finken_sim::world::EventKind;

/// One hovering copter in the lab centre with Wall-Avoid, and `faults` (TOML array items).
fn hovering(faults: &str, seconds: f64) -> String {
    format!(
        r#"
name = "faulty"
arena = "finken-lab"
duration_s = {seconds}
seed = 3
{faults}
[[copters]]
id = "a"
position = [2.0, 1.5]
start = "hover"
behaviour = {{ kind = "firmware" }}
"#
    )
}

#[test]
fn a_sonar_returning_zero_reads_20_cm_through_the_firmware_filter() {
    let text = hovering(
        "[[faults]]\nkind = \"sonar_zero\"\ncopter = \"a\"\nsonar = \"front\"\nat_s = 2.0",
        5.0,
    );
    let mut before = f32::NAN;
    let sim = run_for(scenario(&text), 5.0, |sim| {
        if (sim.time_s() - 1.9).abs() < 1e-6 {
            before = sim.copters[0].onboard.raw_readings()[Sonar::Front];
        }
    });
    assert!(
        before > 1.0,
        "before the fault the front sonar saw the wall: {before}"
    );
    let c = &sim.copters[0];
    assert_eq!(c.onboard.raw_readings()[Sonar::Front], 0.0);
    // the firmware clamps a failed fetch to 20 cm
    assert!((c.onboard.filtered_readings()[Sonar::Front] - 0.20).abs() < 1e-6);
    // the other sonars still work
    assert!(c.onboard.raw_readings()[Sonar::Right] > 1.0);
    let ev: Vec<_> = sim
        .events()
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Fault { .. }))
        .collect();
    assert_eq!(ev.len(), 1);
    let s = summarize(&sim, std::time::Duration::from_secs(1));
    let f = &s.copters[0].faults;
    assert_eq!(f.len(), 1);
    assert_eq!(
        (f[0].kind, f[0].detail.as_str(), f[0].start_s, f[0].end_s),
        ("sonar_zero", "sonar_zero front", 2.0, None)
    );
}

#[test]
fn a_stuck_sonar_repeats_and_a_dropped_one_goes_silent_until_the_fault_ends() {
    let text = hovering(
        "[[faults]]\nkind = \"sonar_stuck\"\ncopter = \"a\"\nsonar = \"left\"\nat_s = 1.0\n\
         [[faults]]\nkind = \"sonar_dropout\"\ncopter = \"a\"\nsonar = \"back\"\nat_s = 1.0\nduration_s = 2.0",
        6.0,
    );
    let mut r = scenario(&text);
    // a copter drifting sideways: its left and back readings change all the time
    r.scenario.copters[0].behaviour = finken_sim::scenario::BehaviourSpec::None;
    let mut sim = finken_sim::Simulation::new(r).unwrap();
    sim.set_record_readings(true);
    sim.set_velocity(0, [0.15, 0.15, 0.0]);
    let mut left = Vec::new();
    let mut back_times = Vec::new();
    while sim.time_s() < 6.0 {
        sim.step();
        let t = sim.time_s();
        let c = &mut sim.copters[0];
        for rec in c.recent_readings.drain(..) {
            if rec.sonar == Sonar::Back {
                back_times.push(rec.t_s);
            }
        }
        if t > 1.5 {
            left.push(c.onboard.raw_readings()[Sonar::Left]);
        }
    }
    assert!(
        left.windows(2).all(|w| w[0] == w[1]),
        "the stuck sonar changed"
    );
    // the dropped sonar: readings before 1 s and after 3 s (+ latency), none in between
    assert!(back_times.iter().any(|t| *t < 1.0) && back_times.iter().any(|t| *t > 3.0));
    assert!(
        !back_times.iter().any(|t| (1.05..2.95).contains(t)),
        "{back_times:?}"
    );
    let s = summarize(&sim, std::time::Duration::from_secs(1));
    assert_eq!(s.copters[0].faults[1].end_s, Some(3.0));
}

#[test]
fn a_broken_ir_sensor_makes_the_height_loop_think_it_is_high_and_sink() {
    // 0 counts read 1.30 m through the table; the loop cuts thrust and the copter descends
    let text = hovering(
        "[[faults]]\nkind = \"ir_failure\"\ncopter = \"a\"\nat_s = 2.0",
        8.0,
    );
    let mut z_at_2 = 0.0;
    let sim = run_for(scenario(&text), 8.0, |sim| {
        if (sim.time_s() - 2.0).abs() < 1e-6 {
            z_at_2 = sim.pose(0).translation.z;
        }
    });
    assert!((sim.copters[0].onboard.height_estimate() - 1.30).abs() < 1e-3);
    let z = sim.pose(0).translation.z;
    assert!(z < z_at_2 - 0.2, "it did not sink: {z_at_2} -> {z}");
}

#[test]
fn losing_a_motor_brings_the_copter_down_and_a_full_factor_changes_nothing() {
    let text = hovering(
        "[[faults]]\nkind = \"motor_loss\"\ncopter = \"a\"\nmotor = 0\nat_s = 2.0",
        6.0,
    );
    let sim = run_for(scenario(&text), 6.0, |_| {});
    let crash = sim.copters[0]
        .crash
        .expect("a copter on three motors must come down");
    assert!(crash.time_s > 2.0 && crash.time_s < 5.0, "{crash:?}");
    // thrust_loss to 0 is a motor loss; to 100 % is no fault at all
    let zero = hovering(
        "[[faults]]\nkind = \"thrust_loss\"\ncopter = \"a\"\nmotor = 0\nfactor = 0.0\nat_s = 2.0",
        6.0,
    );
    let same = run_for(scenario(&zero), 6.0, |_| {});
    assert_eq!(same.pose(0), sim.pose(0));
    let full = hovering(
        "[[faults]]\nkind = \"thrust_loss\"\ncopter = \"a\"\nmotor = 0\nfactor = 1.0\nat_s = 2.0",
        6.0,
    );
    let healthy = run_for(scenario(&hovering("", 6.0)), 6.0, |_| {});
    assert_eq!(
        run_for(scenario(&full), 6.0, |_| {}).pose(0),
        healthy.pose(0)
    );
}

#[test]
fn a_sagging_battery_raises_the_command_but_the_copter_sinks() {
    // 12.1 -> 10.5 V over 60 s. The firmware raises the command by its polynomial (the
    // inverse of the V^2 law finken's motors follow), but the thrust table is not linear in
    // the command (x1.33 command gives ~x1.29 thrust near hover), and the height loop's
    // small P (4.7 % per metre) and slow integrator let the copter sink. This records what
    // finken does; the real copter's thrust curve decides (docs/paper-vs-finken.md).
    let slow = "[[faults]]\nkind = \"battery_sag\"\ncopter = \"a\"\nvolts = 10.5\nat_s = 5.0\nramp_s = 60.0";
    let (mut before, mut later) = (Vec::new(), Vec::new());
    let mut collective = (Vec::new(), Vec::new());
    let sim = run_for(scenario(&hovering(slow, 40.0)), 40.0, |sim| {
        let z = sim.pose(0).translation.z;
        let t = sim.time_s();
        let u = sim.copters[0].onboard.collective();
        if (1.0..5.0).contains(&t) {
            before.push(z);
            collective.0.push(u);
        } else if t > 35.0 {
            later.push(z);
            collective.1.push(u);
        }
    });
    assert!(sim.copters[0].crash.is_none());
    let m = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    assert!(
        m(&later) < m(&before) - 0.08,
        "{} -> {}",
        m(&before),
        m(&later)
    );
    // at 35-40 s the battery is at 11.3-11.2 V: compensation about 1.19-1.22
    let rise = m(&collective.1) / m(&collective.0);
    assert!((1.1..1.35).contains(&rise), "{rise}");
    // at once, the same sag drops the copter at least 30 cm within 6 s
    let step = "[[faults]]\nkind = \"battery_sag\"\ncopter = \"a\"\nvolts = 10.5\nat_s = 2.0";
    let mut lowest = f32::INFINITY;
    run_for(scenario(&hovering(step, 8.0)), 8.0, |sim| {
        if sim.time_s() > 2.0 {
            lowest = lowest.min(sim.pose(0).translation.z);
        }
    });
    assert!(lowest < m(&before) - 0.3, "lowest {lowest}");
}

#[test]
fn the_link_goes_down_and_comes_back() {
    let text = hovering(
        "[[faults]]\nkind = \"link_loss\"\ncopter = \"a\"\nat_s = 2.0\nduration_s = 3.0",
        8.0,
    );
    let sim = run_for(scenario(&text), 8.0, |_| {});
    let l = sim.link().unwrap().counts[0];
    // FINKEN_SENSOR_MODEL at 10 Hz: 30 messages in the 3 s outage (+-1 at the edges)
    assert!((29..=31).contains(&l.lost_link_down), "{l:?}");
    assert_eq!(
        l.queued,
        l.lost_link_down + l.delivered + l.dropped_onboard + l.dropped_ground
    );
    assert!(l.delivered >= 45);
}

#[test]
fn a_drifting_clock_pings_at_its_own_rate() {
    // +50 000 ppm: the clock runs 5 % slow against world time, so the 20 Hz round robin
    // fires 1/1.05 as often
    let pings = |faults: &str| {
        let mut sim = finken_sim::Simulation::new(scenario(&hovering(faults, 22.0))).unwrap();
        sim.set_record_readings(true);
        let mut n = 0usize;
        while sim.time_s() < 22.0 {
            sim.step();
            let c = &mut sim.copters[0];
            n += c.recent_readings.drain(..).filter(|r| r.t_s >= 2.0).count();
        }
        n as f64
    };
    let normal = pings("");
    let slow =
        pings("[[faults]]\nkind = \"clock_drift\"\ncopter = \"a\"\nppm = 50000.0\nat_s = 2.0");
    assert!((normal - 400.0).abs() <= 2.0, "{normal}");
    assert!(
        (slow / normal - 1.0 / 1.05).abs() < 0.01,
        "{slow} vs {normal}"
    );
}

#[test]
fn random_faults_are_drawn_from_the_seed() {
    let two = |seed: u64| {
        let text = format!(
            r#"
name = "random-faults"
arena = "finken-lab"
duration_s = 20.0
seed = {seed}
[[faults]]
kind = "link_loss"
copter = "random"
random_start = [5.0, 15.0]
duration_s = 1.0
[[copters]]
id = "a"
position = [1.0, 1.5]
start = "hover"
[[copters]]
id = "b"
position = [3.0, 1.5]
start = "hover"
"#
        );
        let sim = finken_sim::Simulation::new(scenario(&text)).unwrap();
        let f = sim.faults()[0];
        (f.copter, f.start_s)
    };
    assert_eq!(two(1), two(1));
    let draws: Vec<(u32, f64)> = (0..40).map(two).collect();
    assert!(draws.iter().all(|(_, t)| (5.0..=15.0).contains(t)));
    assert!(draws.iter().any(|d| d.0 == 0) && draws.iter().any(|d| d.0 == 1));
}

#[test]
fn faults_show_in_the_log() {
    let text = hovering(
        "[[faults]]\nkind = \"link_loss\"\ncopter = \"a\"\nat_s = 1.0\nduration_s = 1.0",
        3.0,
    );
    let dir = std::env::temp_dir().join(format!("finken-faults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("faults.mcap");
    let opts = finken_sim::run::RunOptions {
        log: Some(path.clone()),
        scenario_toml: text.clone(),
        threads: 1,
        ..Default::default()
    };
    let summary = finken_sim::run::run(scenario(&text), &opts, &|| false).unwrap();
    let log = finken_sim::logread::read(&path).unwrap();
    let kinds: Vec<(&str, &str, f64)> = log
        .events
        .iter()
        .map(|e| (e.kind.as_str(), e.cause.as_str(), e.t))
        .collect();
    assert_eq!(
        kinds,
        [
            ("fault_start", "link_loss", 1.0),
            ("fault_end", "link_loss", 2.0)
        ]
    );
    assert_eq!(summary.copters[0].faults[0].end_s, Some(2.0));
    std::fs::remove_dir_all(dir).ok();
}
