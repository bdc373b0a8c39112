//! Running a scenario to the end: the loop, pacing, progress, the log and the summary.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::log::Log;
use crate::scenario::Resolved;
use crate::world::Simulation;

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    /// Overrides the scenario's duration, s.
    pub duration_s: Option<f64>,
    /// Pace the simulation to the wall clock.
    pub realtime: bool,
    /// Show a progress bar on stderr if it is a terminal.
    pub progress: bool,
    /// Write an MCAP log here.
    pub log: Option<PathBuf>,
    /// The scenario's TOML, stored in the log.
    pub scenario_toml: String,
    /// Threads for the sensing and flight-software stage (results do not depend on it).
    pub threads: usize,
}

/// One copter in the summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CopterSummary {
    /// Its id.
    pub id: String,
    /// Whether it crashed.
    pub crashed: bool,
    /// When, s.
    pub crash_time: Option<f64>,
    /// What it hit (`wall x_min`, `floor`, `copter 1`, ...).
    pub crash_cause: Option<String>,
    /// Mean x over the run (tracking rate), m.
    pub mean_x: f64,
    /// Mean y, m.
    pub mean_y: f64,
    /// Standard deviation of x, m.
    pub std_x: f64,
    /// Standard deviation of y, m.
    pub std_y: f64,
    /// Smallest distance from its centre to a wall, m.
    pub min_wall_distance: f32,
    /// Smallest distance to another copter, m (null alone).
    pub min_copter_distance: Option<f32>,
    /// Per sonar (front, right, back, left): readings and where they came from.
    pub sonars: Vec<SonarSummary>,
    /// Its telemetry link: messages queued, dropped, delivered, delays (null with the
    /// link off).
    pub telemetry: Option<crate::telemetry::LinkCounts>,
    /// The faults that hit it during the run, in scenario order.
    pub faults: Vec<FaultSummary>,
}

/// One injected fault, in its copter's summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FaultSummary {
    /// `sonar_dropout`, `motor_loss`, ...
    pub kind: &'static str,
    /// What exactly (`sonar_zero front`, `battery_sag 10.80 V`).
    pub detail: String,
    /// When it began, s.
    pub start_s: f64,
    /// When it ended, s (null: it lasted to the end).
    pub end_s: Option<f64>,
}

/// One sonar's readings by source, in the summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SonarSummary {
    /// `front`, `right`, `back` or `left`.
    pub sonar: &'static str,
    /// All readings.
    pub readings: u64,
    /// Readings won by another sonar's ping (direct or reflected): crosstalk.
    pub corrupted: u64,
    /// Of those, direct.
    pub foreign_direct: u64,
    /// Of those, reflected off a wall, the floor or the ceiling.
    pub foreign_reflection: u64,
    /// Readings with no echo above threshold (765 cm).
    pub no_echo: u64,
}

/// The summary of a run (`finken run --json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed used.
    pub seed: u64,
    /// Simulated time, s.
    pub sim_seconds: f64,
    /// Wall-clock time of the simulation loop, s.
    pub wall_seconds: f64,
    /// sim_seconds / wall_seconds.
    pub real_time_factor: f64,
    /// Physics steps.
    pub steps: u64,
    /// Whether the run reached its duration (false: interrupted).
    pub completed: bool,
    /// Per copter.
    pub copters: Vec<CopterSummary>,
    /// Hash of the final state and the order of events, as 16 hex digits.
    pub state_hash: String,
}

/// Builds the summary of a simulation.
pub fn summarize(sim: &Simulation, wall: Duration) -> Summary {
    let sim_seconds = sim.time_s();
    let wall_seconds = wall.as_secs_f64();
    Summary {
        scenario: sim.resolved.scenario.name.clone(),
        seed: sim.resolved.scenario.seed,
        sim_seconds,
        wall_seconds,
        real_time_factor: if wall_seconds > 0.0 {
            sim_seconds / wall_seconds
        } else {
            f64::INFINITY
        },
        steps: sim.steps(),
        completed: sim.steps() >= sim.total_steps(),
        copters: sim
            .copters
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let [mx, my] = c.stats.mean();
                let [sx, sy] = c.stats.std();
                CopterSummary {
                    id: c.spec.id.clone(),
                    crashed: c.crash.is_some(),
                    crash_time: c.crash.map(|k| k.time_s),
                    crash_cause: c.crash.map(|k| k.cause.describe()),
                    mean_x: mx,
                    mean_y: my,
                    std_x: sx,
                    std_y: sy,
                    min_wall_distance: c.stats.min_wall_distance,
                    min_copter_distance: c
                        .stats
                        .min_copter_distance
                        .is_finite()
                        .then_some(c.stats.min_copter_distance),
                    sonars: finken_core::Sonar::ALL
                        .iter()
                        .map(|s| {
                            let k = c.sonar_counts[s.index()];
                            SonarSummary {
                                sonar: s.name(),
                                readings: k.readings,
                                corrupted: k.corrupted(),
                                foreign_direct: k.foreign_direct,
                                foreign_reflection: k.foreign_reflection,
                                no_echo: k.none,
                            }
                        })
                        .collect(),
                    telemetry: sim.link().map(|l| l.counts[i]),
                    faults: sim
                        .faults()
                        .iter()
                        .zip(sim.fault_states())
                        .filter(|(f, st)| f.copter as usize == i && (st.active || st.ended))
                        .map(|(f, st)| FaultSummary {
                            kind: f.kind.name(),
                            detail: f.describe(),
                            start_s: f.start_s,
                            end_s: st.ended.then_some(f.end_s),
                        })
                        .collect(),
                }
            })
            .collect(),
        state_hash: format!("{:016x}", sim.state_hash()),
    }
}

/// Applies seed and duration overrides.
pub fn apply_overrides(mut r: Resolved, opts: &RunOptions) -> Resolved {
    if let Some(s) = opts.seed {
        r.scenario.seed = s;
    }
    if let Some(d) = opts.duration_s {
        r.scenario.duration_s = d;
    }
    r
}

struct Progress {
    enabled: bool,
    last: Instant,
}

impl Progress {
    fn update(&mut self, sim: &Simulation, total: u64, start: Instant, force: bool) {
        if !self.enabled || (!force && self.last.elapsed() < Duration::from_millis(250)) {
            return;
        }
        self.last = Instant::now();
        let frac = sim.steps() as f64 / total.max(1) as f64;
        let width = 30;
        let filled = (frac * width as f64).round() as usize;
        let rtf = sim.time_s() / start.elapsed().as_secs_f64().max(1e-9);
        let crashed = sim.copters.iter().filter(|c| c.crash.is_some()).count();
        eprint!(
            "\r[{}{}] {:5.1}% {:8.1}/{:.1} s sim  {:7.1}x real time  crashed {}/{}",
            "#".repeat(filled.min(width)),
            "-".repeat(width - filled.min(width)),
            frac * 100.0,
            sim.time_s(),
            total as f64 * sim.dt() as f64,
            rtf,
            crashed,
            sim.copters.len()
        );
        if force {
            eprintln!();
        }
        let _ = std::io::stderr().flush();
    }
}

/// Runs a resolved scenario to its end. `stop` is polled every step (Ctrl-C); a stopped
/// or failed run still finishes its log with what it had.
pub fn run(
    resolved: Resolved,
    opts: &RunOptions,
    stop: &dyn Fn() -> bool,
) -> crate::Result<Summary> {
    let resolved = apply_overrides(resolved, opts);
    let mut sim = Simulation::new(resolved)?;
    sim.set_threads(opts.threads);
    sim.set_record_readings(opts.log.is_some());
    let mut log = match &opts.log {
        Some(p) => Some(Log::create(p, &opts.scenario_toml, &sim)?),
        None => None,
    };
    let total = sim.total_steps();
    let track_hz = sim.resolved.scenario.log.tracking_hz;
    let mut next_sample = 0u64;
    let start = Instant::now();
    let mut progress = Progress {
        enabled: opts.progress && std::io::stderr().is_terminal(),
        last: start,
    };
    let mut result = Ok(());
    while sim.steps() < total && !stop() {
        sim.step();
        if let Some(l) = log.as_mut() {
            if let Err(e) = l.readings(&mut sim) {
                result = Err(e);
                break;
            }
            while next_sample as f64 / track_hz <= sim.time_s() {
                next_sample += 1;
                if let Err(e) = l.sample(&sim) {
                    result = Err(e);
                    break;
                }
            }
            if result.is_err() {
                break;
            }
        }
        if opts.realtime {
            let ahead = Duration::from_secs_f64(sim.time_s()).saturating_sub(start.elapsed());
            if ahead > Duration::from_millis(1) {
                std::thread::sleep(ahead);
            }
        }
        progress.update(&sim, total, start, false);
    }
    let wall = start.elapsed();
    progress.update(&sim, total, start, true);
    let summary = summarize(&sim, wall);
    if let Some(l) = log {
        // finish the log even if writing failed midway, so what it has is readable
        let finished = l.finish(Some(&summary));
        result = result.and(finished);
    }
    result?;
    Ok(summary)
}
