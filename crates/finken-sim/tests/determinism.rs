//! Determinism: the same scenario and seed give bit-identical results on every run and at
//! every thread count; golden hashes guard against unintended changes, as rapier's
//! snapshot tests do. Re-mint a golden hash only when a change is meant to alter the
//! simulation, and say so in the commit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scenario;
use finken_sim::{Simulation, builtin};

fn hash_of(name: &str, seconds: f64, threads: usize) -> String {
    let r = builtin::load(name).unwrap();
    let mut sim = Simulation::new(r).unwrap();
    sim.set_threads(threads);
    let steps = (seconds * sim.resolved.scenario.physics_hz) as u64;
    for _ in 0..steps {
        sim.step();
    }
    format!("{:016x}", sim.state_hash())
}

#[test]
fn golden_hashes() {
    // (scenario, seconds, hash)
    let golden = [
        ("sim-2", 5.0, "1d74b28f36d54935"),
        ("lab-boxes", 5.0, "643ed7cbaccc65f3"),
        ("lab-takeoff", 20.0, "ac1354c0b5b849d2"),
    ];
    let mut wrong = Vec::new();
    for (name, secs, want) in golden {
        let got = hash_of(name, secs, 1);
        if got != want {
            wrong.push(format!("{name} {secs} s: {got} (golden {want})"));
        }
    }
    assert!(
        wrong.is_empty(),
        "state hashes changed:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_channel_culls_change_nothing() {
    // 100 copters in the hall, channel on: this hash was minted when every window visited
    // every ping within 15.3 m and every room plane (session 2, before the half-disc
    // queries, the mirror-image wall passes, the time-distance test and the loss bound).
    // The culls are exact, so the hash must not move when they are tightened.
    // On two threads (every stage split: sensing, forces, downwash, hand-over), the same.
    for threads in [1, 2] {
        let mut sim = Simulation::new(builtin::hall_scenario_sized(100, None, 5.0, 1)).unwrap();
        sim.set_threads(threads);
        sim.set_parallel_threshold(8);
        for _ in 0..2000 {
            sim.step();
        }
        assert_eq!(
            format!("{:016x}", sim.state_hash()),
            "6976739d112fb40f",
            "{threads} threads"
        );
    }
}

#[test]
fn profiling_changes_nothing_and_times_every_part() {
    let mut sim = Simulation::new(builtin::load("sim-2").unwrap()).unwrap();
    sim.set_profiling(true);
    for _ in 0..(5.0 * sim.resolved.scenario.physics_hz) as u64 {
        sim.step();
    }
    assert_eq!(format!("{:016x}", sim.state_hash()), "1d74b28f36d54935");
    let p = sim.profile();
    let zero = std::time::Duration::ZERO;
    assert!(
        p.channel > zero && p.sensors > zero && p.control > zero,
        "{p:?}"
    );
    assert!(
        p.channel + p.sensors + p.control <= sim.timings().sensing,
        "{p:?}"
    );
}

#[test]
fn two_runs_agree() {
    assert_eq!(hash_of("sim-2", 10.0, 1), hash_of("sim-2", 10.0, 1));
}

#[test]
fn thread_counts_agree() {
    // 12 copters so that the work really splits over the threads
    let mut text =
        String::from("name = \"grid\"\narena = \"finken-lab\"\nduration_s = 4.0\nseed = 7\n");
    for i in 0..12 {
        let (x, y) = (0.5 + (i % 4) as f32 * 1.0, 0.6 + (i / 4) as f32 * 0.9);
        text += &format!("[[copters]]\nid = \"c{i}\"\nposition = [{x}, {y}]\nstart = \"hover\"\n");
    }
    let run = |threads: usize| {
        let mut sim = Simulation::new(scenario(&text)).unwrap();
        sim.set_threads(threads);
        sim.set_parallel_threshold(2);
        for _ in 0..1600 {
            sim.step();
        }
        sim.state_hash()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}
