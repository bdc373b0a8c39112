//! The full model's cost at 1 to 10,000 copters, and where the time goes: 400 Hz physics,
//! attitude loop, the firmware's sonar schedule with beams and the channel on, IR, IMU,
//! Wall-Avoid, in the hall at one copter per 4 square metres; without and with an MCAP log.
//!
//! `cargo bench -p finken-sim --bench sensors` (`-- 100 1000` for other sizes, `threads=2`
//! for two threads, `log` to add the run with a log, `secs=S` for the measured span). Each
//! size first flies one simulated second (the channel's emission log fills), then the
//! measured span. Timings are wall clock on this machine; compare ratios from one run.
//!
//! Columns: real-time factor, million copter-steps per second; the step's wall time by
//! stage (sensing = sensors + channel + flight software, physics = rapier, forces = rotor
//! forces and finken's free-flight integration, other = emission log, crash checks,
//! hand-over, statistics, and the log when there is one); the sensing stage by part (CPU
//! time, from `Simulation::set_profiling`); the copters rapier simulates at the end (near
//! a contact or wrecked) and the wrecks. Memory per copter: `benches/scaling.py`. The swarm is the firmware's Wall-Avoid at 2 m
//! spacing: with crosstalk it does not stay put, copters collide and the wrecks pile up
//! (the paper: a larger swarm needs a larger arena), so later seconds cost more physics.

use std::time::Instant;

use finken_sim::Simulation;
use finken_sim::builtin::hall_scenario;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let arg = |key: &str| {
        args.iter()
            .find_map(|a| a.strip_prefix(key)?.parse::<f64>().ok())
    };
    let threads = arg("threads=").unwrap_or(1.0) as usize;
    let with_log = args.iter().any(|a| a == "log");
    let sizes = if sizes.is_empty() {
        vec![1, 10, 100, 1000, 10_000]
    } else {
        sizes
    };
    println!("(threads: {threads}; sensing parts are CPU time summed over threads)");
    println!(
        "{:>7} {:>5} {:>4} {:>9} {:>8} | {:>7} {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>6} {:>6}",
        "copters",
        "sim s",
        "log",
        "RTF",
        "Msteps/s",
        "sensing",
        "physics",
        "forces",
        "other",
        "channel",
        "sensors",
        "control",
        "rapier",
        "wrecks",
    );
    for n in sizes {
        for log in [false, true] {
            if log && !with_log {
                continue;
            }
            measure(n, threads, log, arg("secs="));
        }
    }
}

fn measure(n: usize, threads: usize, log: bool, secs: Option<f64>) {
    let mut sim = match Simulation::new(hall_scenario(n, 1.0e6, 1)) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    sim.set_threads(threads);
    sim.set_profiling(true);
    let path = std::env::temp_dir().join(format!("finken-bench-{n}.mcap"));
    let mut writer = if log {
        sim.set_record_readings(true);
        match finken_sim::log::Log::create(&path, "", &sim) {
            Ok(l) => Some(l),
            Err(e) => panic!("{e}"),
        }
    } else {
        None
    };
    let track_hz = sim.resolved.scenario.log.tracking_hz;
    let mut next_sample = 0u64;
    let mut step = |sim: &mut Simulation| {
        sim.step();
        if let Some(l) = writer.as_mut() {
            let t = Instant::now();
            let mut ok = l.readings(sim).is_ok();
            while next_sample as f64 / track_hz <= sim.time_s() {
                next_sample += 1;
                ok &= l.sample(sim).is_ok();
            }
            assert!(ok, "writing the log failed");
            t.elapsed()
        } else {
            std::time::Duration::ZERO
        }
    };
    // warm up one simulated second (the channel's emission log fills)
    for _ in 0..400 {
        step(&mut sim);
    }
    let (before, pbefore) = (sim.timings(), sim.profile());
    let secs = secs.unwrap_or(if n >= 10_000 { 1.0 } else { 3.0 });
    let steps = (secs * 400.0) as u64;
    let mut logging = std::time::Duration::ZERO;
    let start = Instant::now();
    for _ in 0..steps {
        logging += step(&mut sim);
    }
    let wall = start.elapsed().as_secs_f64();
    let (t, p) = (sim.timings(), sim.profile());
    let d = |a: std::time::Duration, b: std::time::Duration| (a - b).as_secs_f64();
    let (se, ph, fo) = (
        d(t.sensing, before.sensing),
        d(t.physics, before.physics),
        d(t.forces, before.forces),
    );
    let other = d(t.bookkeeping, before.bookkeeping) + logging.as_secs_f64();
    let total = se + ph + fo + other;
    let (ch, sn, co) = (
        d(p.channel, pbefore.channel),
        d(p.sensors, pbefore.sensors),
        d(p.control, pbefore.control),
    );
    let parts = ch + sn + co;
    let pct = |x: f64, of: f64| 100.0 * x / of.max(1e-12);
    let wrecks = sim.copters.iter().filter(|c| c.crash.is_some()).count();
    println!(
        "{:>7} {:>5.1} {:>4} {:>8.2}x {:>8.3} | {:>6.1}% {:>6.1}% {:>6.1}% {:>6.1}% | {:>6.1}% {:>6.1}% {:>6.1}% | {:>6} {:>6}",
        n,
        secs,
        if log { "yes" } else { "no" },
        secs / wall,
        (n as f64 * steps as f64) / wall / 1e6,
        pct(se, total),
        pct(ph, total),
        pct(fo, total),
        pct(other, total),
        pct(ch, parts),
        pct(sn, parts),
        pct(co, parts),
        sim.copters_in_rapier(),
        wrecks,
    );
    drop(sim);
    let _ = std::fs::remove_file(&path);
}
