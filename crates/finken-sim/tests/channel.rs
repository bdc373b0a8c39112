//! The acoustic channel in the real simulator with real copters: the checks V1-V5 of the
//! model document (section 7), a Fig. 7-like rotation test, and determinism of readings.
//!
//! Geometry of V1-V4 (model section 7: T = 200 ms, two copters 2 m apart, front sonars
//! facing): copter 0 at (9, 10, 1) looking +x, copter 1 at (11.06, 10, 1) looking -x, both
//! parked (rotors off) in a 20 x 20 m hall, so the transducers (3 cm in front of each centre)
//! are 2.00 m apart and no wall is within reach. Noise is off, so readings are exact.
//!
//! Hand-computed, c = 343.2 m/s: the foreign ping arrives after d / c = 5.83 ms and reads
//! d / 2 = 100 cm. Copter 0's own echo off copter 1 (a sphere of 0.1 m whose centre is
//! 2.03 m from the transducer) comes back from 1.93 m after 11.25 ms, at
//! 110 - 2 TL(1.93) - 26 = 67.2 dB, above the 65 dB threshold. A foreign ping corrupts the
//! window when it arrives between the blanking time (1.17 ms) and the own echo (11.25 ms),
//! that is when it is fired between -4.66 ms and +5.42 ms from copter 0's ping: a 10.08 ms
//! wide target in each 200 ms period, 5.04 %.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scenario;
use finken_core::Sonar;
use finken_core::sonar_filter::ConsistencyCheck;
use finken_sim::Simulation;
use finken_sim::channel::Source;
use finken_sim::sensing::ReadingRecord;

const C: f64 = 343.2;
const OWN_US: f64 = 2.0 * 1.93 / C * 1e6;
const DIRECT_US: f64 = 2.0 / C * 1e6;
const BLANK_US: f64 = 1166.0;

fn facing(schedule: &str, boot: [f64; 2], ppm: [f64; 2], seed: u64, extra: &str) -> String {
    format!(
        r#"
name = "facing"
arena = "hall"
duration_s = 1.0
seed = {seed}
[[copters]]
id = "a"
position = [9.0, 10.0, 1.0]
mode = "parked"
sonar = {{ noise_m = 0.0 }}
schedule = {schedule}
boot_phase_ms = {b0}
clock_ppm = {p0}
[[copters]]
id = "b"
position = [11.06, 10.0, 1.0]
yaw_deg = 180.0
mode = "parked"
sonar = {{ noise_m = 0.0 }}
schedule = {schedule}
boot_phase_ms = {b1}
clock_ppm = {p1}
{extra}
"#,
        b0 = Float(boot[0]),
        b1 = Float(boot[1]),
        p0 = Float(ppm[0]),
        p1 = Float(ppm[1]),
    )
}

/// Formats a float as TOML does (always with a decimal point).
struct Float(f64);

impl std::fmt::Display for Float {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

const FIRMWARE: &str = r#"{ kind = "firmware20hz" }"#;

/// Runs a scenario text for `seconds`; returns copter 0's front-sonar readings.
fn front_readings(text: &str, seconds: f64) -> Vec<ReadingRecord> {
    let mut sim = Simulation::new(scenario(text)).unwrap();
    sim.set_record_readings(true);
    let steps = (seconds * 400.0) as u64;
    for _ in 0..steps {
        sim.step();
    }
    sim.copters[0]
        .recent_readings
        .iter()
        .filter(|r| r.sonar == Sonar::Front)
        .copied()
        .collect()
}

fn longest_burst(r: &[ReadingRecord]) -> usize {
    let (mut best, mut run) = (0, 0);
    for x in r {
        run = if x.source.is_foreign() { run + 1 } else { 0 };
        best = best.max(run);
    }
    best
}

#[test]
fn v1_lockstep_reads_half_the_distance() {
    let r = front_readings(&facing(FIRMWARE, [0.0, 0.0], [0.0, 0.0], 1, ""), 10.0);
    assert!(r.len() >= 45, "{} readings", r.len());
    for x in &r {
        assert!((x.metres - 1.00).abs() <= 0.01, "{x:?}");
        assert_eq!(
            x.source,
            Source::ForeignDirect {
                copter: 1,
                sonar: Sonar::Front as u8
            }
        );
    }
}

#[test]
fn v1_alone_reads_the_other_copter() {
    // channel off: only the own echo off copter 1, 1.93 m
    let text = facing(
        FIRMWARE,
        [0.0, 0.0],
        [0.0, 0.0],
        1,
        "[channel]\nenabled = false",
    );
    for x in front_readings(&text, 5.0) {
        assert!((x.metres - 1.93).abs() <= 0.01, "{x:?}");
        assert_eq!(x.source, Source::Own);
    }
}

#[test]
fn v2_random_boot_phase_is_clean_or_corrupted_and_about_5_percent() {
    let seeds = 400;
    let mut corrupted_runs = 0;
    for seed in 0..seeds {
        // boot phases drawn from the seed; clocks exact over this short run
        let text =
            facing(FIRMWARE, [0.0, 0.0], [0.0, 0.0], seed, "").replace("boot_phase_ms = 0.0\n", "");
        let r = front_readings(&text, 2.2);
        let bad = r.iter().filter(|x| x.source.is_foreign()).count();
        let frac = bad as f64 / r.len() as f64;
        assert!(
            frac == 0.0 || frac > 0.85,
            "seed {seed}: {bad} of {} corrupted",
            r.len()
        );
        if frac > 0.85 {
            corrupted_runs += 1;
        }
    }
    let p = corrupted_runs as f64 / seeds as f64;
    // expected (11.25 - 1.17) / 200 = 5.04 %; 400 runs give a standard error of 1.1 %
    let expected = (OWN_US - BLANK_US) / 200_000.0;
    assert!(
        (p - expected).abs() < 0.025,
        "{corrupted_runs} of {seeds} runs corrupted ({p:.3}), expected {expected:.3}"
    );
}

#[test]
fn v3_drift_gives_one_long_burst() {
    // in phase, copter 1's clock 20 ppm slow: its pings slide later by 4 us per cycle, from
    // 0 to the own echo's edge: (11.25 - 5.83) ms / 4 us = 1355 cycles of corruption
    let text = facing(FIRMWARE, [0.0, 0.0], [0.0, 20.0], 1, "");
    let r = front_readings(&text, 300.0);
    let burst = r.iter().take_while(|x| x.source.is_foreign()).count();
    let expected = (OWN_US - DIRECT_US) / (200_000.0 * 20e-6);
    assert!(
        (burst as f64 - expected).abs() < 0.02 * expected,
        "burst {burst}, expected {expected:.0}"
    );
    assert!(
        r[burst..].iter().all(|x| x.source == Source::Own),
        "clean after the burst"
    );
    for x in &r[..burst] {
        assert!((0.99..=1.94).contains(&x.metres), "false reading {x:?}");
    }
    assert!(
        r[burst - 1].metres > 1.85,
        "the burst ends near the true range"
    );
}

#[test]
fn v4_cumulative_jitter_breaks_bursts_into_outliers() {
    // cumulative jitter U[0, 50 ms]: each ping waits 50 ms + U[0, 50 ms], so a sonar's period
    // is four such waits (mean 300 ms): the random-phase rate is 10.08 / 300 = 3.36 %
    let sched = r#"{ kind = "cumulative", gap_ms = 50.0, jitter_ms = 50.0 }"#;
    let r = front_readings(&facing(sched, [0.0, 0.0], [0.0, 0.0], 3, ""), 450.0);
    let bad = r.iter().filter(|x| x.source.is_foreign()).count();
    let frac = bad as f64 / r.len() as f64;
    let expected = (OWN_US - BLANK_US) / 300_000.0;
    assert!(
        (frac - expected).abs() < 0.012,
        "{bad} of {} ({frac:.3}), expected {expected:.3}",
        r.len()
    );
    assert!(
        longest_burst(&r) <= 15,
        "longest burst {}",
        longest_burst(&r)
    );
    // after the 5 cm consistency check, at most 0.5 % of outputs are off the true 1.93 m
    let mut check = ConsistencyCheck::new(0.05, 1.93).unwrap();
    let off = r
        .iter()
        .filter(|x| (check.push(x.metres) - 1.93).abs() > 0.05)
        .count();
    assert!(
        (off as f64) <= 0.005 * r.len() as f64,
        "{off} of {} outputs off after the check",
        r.len()
    );
}

#[test]
fn v4_lattice_jitter_still_leaves_about_45_percent() {
    // lattice with J = 20 ms (slot 65 ms so slots cannot overlap), from lockstep: the offset
    // is the difference of two U[0, 20 ms], triangular; P(-4.66 ms < offset < 5.42 ms) = 44.0 %
    let sched = r#"{ kind = "lattice", slot_ms = 65.0, jitter_ms = 20.0 }"#;
    let r = front_readings(&facing(sched, [0.0, 0.0], [0.0, 0.0], 5, ""), 130.0);
    let frac = r.iter().filter(|x| x.source.is_foreign()).count() as f64 / r.len() as f64;
    assert!((frac - 0.44).abs() < 0.07, "{frac:.3} of {}", r.len());
}

fn alone_facing_wall(distance: f32) -> Vec<ReadingRecord> {
    // one parked copter in the hall, its front transducer `distance` from the wall x = 20
    let x = 20.0 - distance - 0.03;
    let text = format!(
        "name = \"wall\"\narena = \"hall\"\nduration_s = 1.0\n[[copters]]\nid = \"a\"\nposition = [{x}, 10.0, 1.0]\nmode = \"parked\"\nsonar = {{ noise_m = 0.0 }}\n"
    );
    front_readings(&text, 3.0)
}

#[test]
fn v5_walls_and_range_limits() {
    // a wall at 3 m: the echo arrives after 2 x 3 / 343.2 = 17.48 ms and reads 300 cm
    let r = alone_facing_wall(3.0);
    assert!(!r.is_empty());
    assert!(
        r.iter()
            .all(|x| (x.metres - 3.00).abs() < 0.005 && x.source == Source::Own),
        "{r:?}"
    );
    // a wall at 10 m is beyond the 7.65 m range: no echo, reads 765 cm
    let r = alone_facing_wall(10.0);
    assert!(
        r.iter()
            .all(|x| (x.metres - 7.65).abs() < 0.005 && x.source == Source::None),
        "{r:?}"
    );
    // the arrival time itself, and an object at 10 cm reading 20 cm
    use finken_sim::arena::{Material, Plane, Surface};
    use finken_sim::channel::{ChannelParams, Receiver, Variant};
    let ch = ChannelParams::default();
    let wall = Plane {
        surface: Surface::WallXMax,
        normal: [-1.0, 0.0, 0.0],
        offset: -20.0,
        material: Material::Hard,
    };
    let rx = |x: f32| Receiver {
        copter: 0,
        sonar: 0,
        t_us: 0.0,
        pos: [x, 10.0, 1.0],
        axis: [1.0, 0.0, 0.0],
        ka: Variant::Ez3.ka(),
    };
    let a = ch.plane_echo(&rx(17.0), &wall).unwrap();
    assert!((a.delay_us - 17_482.5).abs() < 1.0, "{}", a.delay_us);
    let near = ch.plane_echo(&rx(19.9), &wall).unwrap();
    let n = finken_sim::sonar::noise_stream(0, 0, Sonar::Front);
    let range = (near.delay_us * 1e-6 * 343.2 / 2.0) as f32;
    assert_eq!(finken_sim::sonar::report(Some(range), 0.0, &n, 0), 0.20);
}

#[test]
fn readings_are_identical_at_any_thread_count_and_with_far_copters() {
    // copter 0 and 1 as in V2 (seeded phases), plus 10 copters far away in a 100 m hall
    let base = facing(FIRMWARE, [0.0, 37.0], [3.0, -11.0], 9, "").replace(
        "arena = \"hall\"",
        "arena = { name = \"big\", size = [100.0, 100.0, 4.0], wall_material = \"hard\" }",
    );
    let mut far = base.clone();
    for i in 0..10 {
        far += &format!(
            "[[copters]]\nid = \"f{i}\"\nposition = [{}, 80.0, 1.0]\nmode = \"parked\"\n",
            10.0 + 5.0 * i as f32
        );
    }
    let run = |text: &str, threads: usize| {
        let mut sim = Simulation::new(scenario(text)).unwrap();
        sim.set_record_readings(true);
        sim.set_threads(threads);
        sim.set_parallel_threshold(2);
        for _ in 0..4000 {
            sim.step();
        }
        sim.copters[0].recent_readings.clone()
    };
    let one = run(&base, 1);
    assert!(one.len() > 30);
    assert_eq!(one, run(&base, 2));
    assert_eq!(one, run(&far, 1));
    assert_eq!(one, run(&far, 2));
}

#[test]
fn fig7_rotation_alone_reads_walls_with_a_second_copter_shows_long_disturbances() {
    // A parked copter turned 360 degrees at 12 degrees/s in the lab (paper, Fig. 7).
    let rotating = r#"
name = "fig7"
arena = "finken-lab"
duration_s = 30.0
[[copters]]
id = "rot"
position = [2.0, 1.5, 0.6]
mode = "parked"
turn_deg_s = 12.0
boot_phase_ms = 0.0
"#;
    let second = "[[copters]]\nid = \"other\"\nposition = [1.0, 0.8, 0.6]\nmode = \"parked\"\nboot_phase_ms = 0.0\n";
    let run = |text: &str| {
        let mut sim = Simulation::new(scenario(text)).unwrap();
        sim.set_record_readings(true);
        for _ in 0..12_000 {
            sim.step();
        }
        sim.copters[0].recent_readings.clone()
    };
    let alone = run(rotating);
    assert!(
        alone.iter().all(|r| !r.source.is_foreign()),
        "crosstalk with no other copter"
    );
    // facing a wall (within 10 degrees of 0 or 180), front + back is the room length 4 m
    // minus the two 3 cm mounts, within the foil noise
    let mut checked = 0;
    for pair in alone.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if a.sonar == Sonar::Front && b.sonar == Sonar::Right {
            let heading = (12.0 * a.t_s) % 180.0;
            if !(10.0..=170.0).contains(&heading)
                && let Some(back) = alone
                    .iter()
                    .find(|r| r.sonar == Sonar::Back && (r.t_s - a.t_s).abs() < 0.11)
            {
                assert!(
                    (a.metres + back.metres - 3.94).abs() < 0.12,
                    "t {}: {} + {}",
                    a.t_s,
                    a.metres,
                    back.metres
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 5,
        "only {checked} front/back pairs facing the walls"
    );
    let with = run(&format!("{rotating}{second}"));
    let bad = with.iter().filter(|r| r.source.is_foreign()).count();
    assert!(
        bad as f64 > 0.05 * with.len() as f64,
        "{bad} of {} corrupted",
        with.len()
    );
    let burst = Sonar::ALL
        .iter()
        .map(|s| {
            longest_burst(
                &with
                    .iter()
                    .filter(|r| r.sonar == *s)
                    .copied()
                    .collect::<Vec<_>>(),
            )
        })
        .max()
        .unwrap();
    assert!(burst >= 3, "longest burst {burst} windows");
}
