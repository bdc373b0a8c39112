//! Cost of the sensors and the acoustic channel per copter per simulated second, and their
//! share of the step, at 100, 1,000 and 10,000 copters: the full model (400 Hz physics,
//! attitude loop, the firmware's sonar schedule with beams and the channel on, IR, IMU,
//! Wall-Avoid) in the hall at one copter per 4 square metres.
//!
//! `cargo bench -p finken-sim --bench sensors` (`-- 100 1000` for other sizes, `threads=2`
//! for the sensing stage on two threads). Timings are wall clock on this machine; compare
//! ratios from one run. "in rapier" counts the copters rapier simulates (near a contact);
//! the others fly free (finken's integrator, counted in "forces").

use std::time::Instant;

use finken_sim::Simulation;
use finken_sim::builtin::hall_scenario;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let threads: usize = args
        .iter()
        .find_map(|a| a.strip_prefix("threads=")?.parse().ok())
        .unwrap_or(1);
    let sizes = if sizes.is_empty() {
        vec![100, 1000, 10_000]
    } else {
        sizes
    };
    println!(
        "{:>7} {:>9} {:>12} {:>10} {:>9} {:>9} {:>9} {:>9} {:>14}",
        "copters",
        "sim s",
        "RTF",
        "Msteps/s",
        "sensing",
        "physics",
        "forces",
        "other",
        "sensing us/copter/sim-s",
    );
    println!("(threads: {threads})");
    for n in sizes {
        let mut sim = match Simulation::new(hall_scenario(n, 1.0e6, 1)) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        sim.set_threads(threads);
        // warm up one simulated second (the channel's emission log fills)
        for _ in 0..400 {
            sim.step();
        }
        let before = sim.timings();
        let secs = if n >= 10_000 { 1.0 } else { 3.0 };
        let steps = (secs * 400.0) as u64;
        let start = Instant::now();
        for _ in 0..steps {
            sim.step();
        }
        let wall = start.elapsed().as_secs_f64();
        let t = sim.timings();
        let part = |a: std::time::Duration, b: std::time::Duration| (a - b).as_secs_f64();
        let (se, ph, fo, bk) = (
            part(t.sensing, before.sensing),
            part(t.physics, before.physics),
            part(t.forces, before.forces),
            part(t.bookkeeping, before.bookkeeping),
        );
        let total = se + ph + fo + bk;
        println!(
            "{:>7} {:>9.1} {:>11.2}x {:>10.3} {:>8.1}% {:>8.1}% {:>8.1}% {:>8.1}% {:>14.1}",
            n,
            secs,
            secs / wall,
            (n as f64 * steps as f64) / wall / 1e6,
            100.0 * se / total,
            100.0 * ph / total,
            100.0 * fo / total,
            100.0 * bk / total,
            se / secs / n as f64 * 1e6,
        );
        println!("        in rapier at the end: {}", sim.copters_in_rapier());
    }
}
