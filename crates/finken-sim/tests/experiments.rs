//! The paper's findings, each as a numeric criterion over several seeds, in finken's
//! built-in scenarios. Where finken disagrees with the paper the test records what finken
//! does (see docs/paper-vs-finken.md for why). Durations are shortened from the paper's
//! (90 s simulation, about 9 min real) to keep the suite fast; the crashes seen in finken
//! happen within the first minute or so.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use finken_sim::run::{RunOptions, Summary, run};
use finken_sim::{Resolved, builtin};

fn summary(mut r: Resolved, seed: u64, seconds: f64) -> Summary {
    r.scenario.seed = seed;
    r.scenario.duration_s = seconds;
    run(
        r,
        &RunOptions {
            threads: 1,
            ..Default::default()
        },
        &|| false,
    )
    .unwrap()
}

/// Runs seeds 1..=n; returns (runs with a crash, runs with a wall crash, copter-copter
/// collisions, mean corrupted fraction of all readings).
fn outcomes(
    make: impl Fn() -> Resolved + Sync,
    n: u64,
    seconds: f64,
) -> (usize, usize, usize, f64) {
    let o = outcomes_worst(make, n, seconds);
    (o.0, o.1, o.2, o.3)
}

/// As [`outcomes`], and the corrupted fraction of the worst run.
fn outcomes_worst(
    make: impl Fn() -> Resolved + Sync,
    n: u64,
    seconds: f64,
) -> (usize, usize, usize, f64, f64) {
    let (mut crashed, mut walls, mut collisions, mut corrupted) = (0, 0, 0, 0.0);
    let mut worst = 0.0f64;
    // the runs are independent: two threads, results taken in seed order
    let make = &make;
    let summaries: Vec<Summary> = std::thread::scope(|scope| {
        let halves: Vec<_> = (0..2u64)
            .map(|h| {
                scope.spawn(move || {
                    (1..=n)
                        .filter(|s| s % 2 == h)
                        .map(|seed| (seed, summary(make(), seed, seconds)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<(u64, Summary)> =
            halves.into_iter().flat_map(|h| h.join().unwrap()).collect();
        all.sort_by_key(|(seed, _)| *seed);
        all.into_iter().map(|(_, s)| s).collect()
    });
    for s in summaries {
        let causes: Vec<&str> = s
            .copters
            .iter()
            .filter_map(|c| c.crash_cause.as_deref())
            .collect();
        crashed += usize::from(!causes.is_empty());
        walls += usize::from(causes.iter().any(|c| c.starts_with("wall")));
        collisions += usize::from(causes.iter().any(|c| c.starts_with("copter")));
        let (bad, all) = s
            .copters
            .iter()
            .flat_map(|c| &c.sonars)
            .fold((0, 0), |(b, a), x| (b + x.corrupted, a + x.readings));
        let fraction = bad as f64 / all.max(1) as f64;
        corrupted += fraction / n as f64;
        worst = worst.max(fraction);
    }
    (crashed, walls, collisions, corrupted, worst)
}

fn builtin(name: &str) -> impl Fn() -> Resolved + '_ {
    move || builtin::load(name).unwrap()
}

fn channel_off(name: &str) -> impl Fn() -> Resolved + '_ {
    move || {
        let mut r = builtin::load(name).unwrap();
        r.scenario.channel.enabled = false;
        r
    }
}

#[test]
fn simulation_experiment_1_is_stable() {
    // paper: the single simulated copter moves close to its start and behaves stably
    let (crashed, ..) = outcomes(builtin("sim-1"), 5, 90.0);
    assert_eq!(crashed, 0);
}

#[test]
fn simulation_experiment_2_disagrees_with_the_paper() {
    // paper: two simulated copters fly stably. finken: under the same V-REP assumptions the
    // repulsion pulls both towards the middle (each is pushed away from its nearer wall),
    // the PD's weak damping lets them overshoot, and they collide: recorded, not hidden.
    let (crashed, walls, collisions, _) = outcomes(builtin("sim-2"), 5, 30.0);
    assert!(
        collisions >= 4,
        "collisions in {collisions} of 5 runs (crashed {crashed}, walls {walls})"
    );
}

#[test]
fn real_experiment_1_is_stable() {
    // paper: one autonomous copter in Wall-Avoid avoids the walls reliably
    let (crashed, _, _, corrupted) = outcomes(builtin("real-1"), 5, 240.0);
    assert_eq!(crashed, 0);
    assert_eq!(corrupted, 0.0, "a lone copter hears no foreign ping");
}

#[test]
fn real_experiment_2_crosstalk_crashes_copters_into_walls() {
    // paper: two autonomous copters are very unstable and mostly crash into the walls, not
    // into each other. finken, 32 seeds of 240 s: with the channel on, crashes (into walls)
    // are clearly more frequent than with the channel off, where the behaviour alone
    // sometimes fails too (measured: on 23 of 32, 21 into walls; off 14 of 32, 12 into
    // walls; with 8 seeds the difference drowns in the noise: on 5, off 4).
    let n = 32;
    let (on, on_walls, _, on_corrupted, on_worst) = outcomes_worst(builtin("real-2"), n, 240.0);
    let (off, off_walls, _, off_corrupted) = outcomes(channel_off("real-2"), n, 240.0);
    assert_eq!(off_corrupted, 0.0);
    assert!(on_corrupted > 0.0);
    assert!(on >= off + 6, "crashed runs: channel on {on}, off {off}");
    assert!(
        on_walls >= n as usize / 2 && on_walls > off_walls,
        "wall crashes: on {on_walls}, off {off_walls}"
    );
    // The paper's proposed mitigation (cumulative jitter, Kalman gate) does NOT help in
    // finken: jitter lowers each sonar's rate (mean period 300 ms instead of 200 ms) and the
    // gate holds values, both adding delay to Wall-Avoid's lead-lag, which was tuned for the
    // firmware's 5 Hz; the mitigated copters crash at least as often as with no crosstalk at
    // all (measured: 30 of 32, 22 into walls, the rest into each other). Recorded, see
    // docs/paper-vs-finken.md.
    let (mit, _, _, mit_corrupted, mit_worst) =
        outcomes_worst(builtin("real-2-mitigated"), n, 240.0);
    assert!(mit >= off, "mitigated {mit}, channel off {off}");
    // Jitter does not lower the mean corruption (finken: 2.5 % of readings against 2.2 %
    // with the fixed schedule) but spreads it: no run locks in phase. The fixed schedule's
    // worst run loses 17 % of its readings, the jittered worst 7.5 %.
    assert!(
        mit_worst < 0.6 * on_worst,
        "worst runs: jittered {mit_worst:.3}, fixed {on_worst:.3}"
    );
    assert!(
        (mit_corrupted - on_corrupted).abs() < 0.5 * on_corrupted,
        "mean corruption: jittered {mit_corrupted:.4}, fixed {on_corrupted:.4}"
    );
}

#[test]
fn real_experiment_3_has_no_crosstalk_but_the_autonomous_copter_crashes_in_some_runs() {
    // paper: with the second copter flown in Mixed-Manual with its sonars off, the
    // autonomous copter is very stable. finken: no crosstalk at all, but the Wall-Avoid copter
    // (which holds no position) wanders towards the piloted one in some runs and crashes
    // (its sonars see the other copter; its IR sees it when it passes overhead): recorded.
    // 2 of 5 before finken integrated free flight itself, 3 of 5 since (other noise draws).
    let mut auto_crashes = 0;
    for seed in 1..=5 {
        let s = summary(builtin::load("real-3").unwrap(), seed, 240.0);
        auto_crashes += usize::from(s.copters[0].crashed);
        let corrupted: u64 = s
            .copters
            .iter()
            .flat_map(|c| &c.sonars)
            .map(|x| x.corrupted)
            .sum();
        assert_eq!(
            corrupted, 0,
            "seed {seed}: crosstalk with the other copter's sonars off"
        );
    }
    assert!(
        (1..=3).contains(&auto_crashes),
        "the autonomous copter crashed in {auto_crashes} of 5 runs"
    );
}

#[test]
fn real_experiment_4_shows_disturbances() {
    // paper: a parked copter with its sonars on, turned slowly, disturbs the autonomous
    // copter's sonars heavily. finken: several percent of all readings are corrupted
    let (_, _, _, corrupted) = outcomes(builtin("real-4"), 3, 120.0);
    assert!(corrupted > 0.03, "corrupted {corrupted:.3}");
}

#[test]
fn every_builtin_scenario_runs() {
    // shortened to 2 s each: every built-in builds, steps and summarises
    for name in builtin::scenario_names() {
        let s = summary(builtin::load(name).unwrap(), 1, 2.0);
        assert_eq!(s.scenario, name);
        let hz = builtin::load(name).unwrap().scenario.physics_hz;
        assert_eq!(s.steps, (2.0 * hz).round() as u64, "{name}");
        assert!(!s.copters.is_empty());
    }
}
