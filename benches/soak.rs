//! Soak: ten Wall-Avoid copters in a hall for one simulated hour with the full model, the
//! telemetry link and an MCAP log, watching memory and speed; then the log is read back.
//!
//! `cargo bench -p finken-sim --bench soak` (`-- SECONDS` for another length). Prints one
//! line per simulated five minutes (wall time, real-time factor, resident memory) and exits
//! with status 1 if memory grows by more than 8 MiB after the first segment or the log does
//! not read back complete with every sample. Speed is reported, not judged.

use std::time::Instant;

use finken_sim::builtin::hall_scenario;
use finken_sim::logread;
use finken_sim::run::{RunOptions, run};

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// What the soak watches, segment by segment.
struct Watch {
    steps: u64,
    segment_start: (f64, Instant),
    first_rss: Option<u64>,
    growth_kib: i64,
}

impl Watch {
    fn step(&mut self, per_segment: u64, hz: f64) {
        self.steps += 1;
        if !self.steps.is_multiple_of(per_segment) {
            return;
        }
        let sim_s = self.steps as f64 / hz;
        let wall = self.segment_start.1.elapsed().as_secs_f64();
        let rss = rss_kib();
        let base = *self.first_rss.get_or_insert(rss);
        self.growth_kib = self.growth_kib.max(rss as i64 - base as i64);
        println!(
            "{:>8.0} {:>9.2} {:>7.1}x {:>10.1}",
            sim_s,
            wall,
            (sim_s - self.segment_start.0) / wall,
            rss as f64 / 1024.0
        );
        self.segment_start = (sim_s, Instant::now());
    }
}

fn main() {
    let seconds: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(3600.0);
    let segment = 300.0f64.min(seconds);
    let mut r = hall_scenario(10, seconds, 1);
    r.scenario.telemetry.enabled = true;
    let dir = std::env::temp_dir().join(format!("finken-soak-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("soak: {}: {e}", dir.display());
        std::process::exit(2);
    }
    let log = dir.join("soak.mcap");
    println!(
        "{:>8} {:>9} {:>8} {:>10}",
        "sim s", "wall s", "RTF", "RSS MiB"
    );
    let steps_per_segment = (segment * r.scenario.physics_hz).round() as u64;
    let hz = r.scenario.physics_hz;
    let opts = RunOptions {
        log: Some(log.clone()),
        threads: 1,
        ..Default::default()
    };
    // run() polls its stop hook once per step: the hook counts steps and reports segments
    let watch = std::cell::RefCell::new(Watch {
        steps: 0,
        segment_start: (0.0, Instant::now()),
        first_rss: None,
        growth_kib: 0,
    });
    let hook = || {
        watch.borrow_mut().step(steps_per_segment, hz);
        false
    };
    let start = Instant::now();
    let summary = match run(r, &opts, &hook) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("soak: the run failed: {e}");
            std::process::exit(1);
        }
    };
    let worst_growth = watch.borrow().growth_kib;
    let total = start.elapsed().as_secs_f64();
    let back = match logread::read(&log) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("soak: the log does not read back: {e}");
            std::process::exit(1);
        }
    };
    let samples = (seconds * 50.0).round() as usize + 1;
    let crashed = summary.copters.iter().filter(|c| c.crashed).count();
    let size = std::fs::metadata(&log).map(|m| m.len()).unwrap_or(0);
    println!(
        "{seconds} s simulated in {total:.1} s ({:.1}x); {crashed} of 10 crashed; log {:.1} MiB, complete {}, {} samples, {} readings; RSS growth after the first segment {:.1} MiB",
        seconds / total,
        size as f64 / 1048576.0,
        back.complete,
        back.time.len(),
        back.readings.len(),
        worst_growth as f64 / 1024.0
    );
    let _ = std::fs::remove_dir_all(&dir);
    let ok = back.complete && back.time.len() == samples && worst_growth < 8 * 1024;
    if !ok {
        eprintln!("soak: FAILED (expected {samples} samples, growth < 8 MiB)");
        std::process::exit(1);
    }
}
