//! The `finken` command: run, list and check scenarios.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use finken_sim::builtin;
use finken_sim::run::{RunOptions, Summary, run};

/// finken: the FINken swarm simulator, with sonar crosstalk.
#[derive(Parser)]
#[command(name = "finken", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (a built-in name or a file; default: the paper's real experiment 2).
    Run {
        /// Built-in scenario name or path to a scenario file.
        scenario: Option<String>,
        /// Seed (overrides the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Simulated seconds (overrides the scenario's).
        #[arg(long)]
        duration: Option<f64>,
        /// Write an MCAP log.
        #[arg(long, value_name = "FILE.mcap")]
        out: Option<PathBuf>,
        /// Write the JSON summary to a file.
        #[arg(long, value_name = "FILE.json")]
        summary: Option<PathBuf>,
        /// Pace the simulation to the wall clock.
        #[arg(long)]
        realtime: bool,
        /// Print the summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Threads for sensing and flight software (results are identical for any count).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// With SCENARIO `hall`: this many copters hovering with Wall-Avoid in a hall sized
        /// for one per 4 square metres (default 100; 10 s unless --duration).
        #[arg(long)]
        copters: Option<usize>,
        /// With SCENARIO `hall`: the hall's side in metres (the copters spread evenly over
        /// it; at least 0.6 m per copter along a side).
        #[arg(long)]
        side: Option<f32>,
    },
    /// List the built-in scenarios.
    List,
    /// Validate a scenario or arena file.
    Check {
        /// The file.
        file: PathBuf,
    },
}

/// Ctrl-C and SIGTERM: the run stops at the next step and finishes its log.
#[cfg(unix)]
mod interrupt {
    use std::sync::atomic::{AtomicBool, Ordering};

    static STOP: AtomicBool = AtomicBool::new(false);
    const SIGINT: i32 = 2;
    const SIGTERM: i32 = 15;

    extern "C" fn on_signal(_signum: i32) {
        // an atomic store is async-signal-safe
        STOP.store(true, Ordering::SeqCst);
    }

    const SIGPIPE: i32 = 13;
    /// SIG_DFL: the default action.
    const SIG_DFL: usize = 0;

    unsafe extern "C" {
        // POSIX signal(2), from the C library every Rust program on unix links; the
        // handler is a function's address or SIG_DFL
        fn signal(signum: i32, handler: usize) -> usize;
    }

    /// Restores the default action of SIGPIPE (Rust ignores it), so that `finken ... | head`
    /// ends quietly when the reader goes away, as Unix tools do, instead of panicking.
    pub fn default_sigpipe() {
        // SAFETY: setting a signal's disposition to SIG_DFL is always valid.
        unsafe {
            signal(SIGPIPE, SIG_DFL);
        }
    }

    /// Installs the handler for SIGINT and SIGTERM.
    pub fn install() {
        // SAFETY: `on_signal` only stores to an atomic, which is allowed in a handler.
        unsafe {
            let handler = on_signal as extern "C" fn(i32) as usize;
            signal(SIGINT, handler);
            signal(SIGTERM, handler);
        }
    }

    /// Whether a signal asked the run to stop.
    pub fn requested() -> bool {
        STOP.load(Ordering::Relaxed)
    }
}

#[cfg(not(unix))]
mod interrupt {
    pub fn install() {}
    pub fn default_sigpipe() {}
    pub fn requested() -> bool {
        false
    }
}

fn print_summary(s: &Summary) {
    println!(
        "{}: seed {}, {:.1} s simulated in {:.2} s ({:.1}x real time), state hash {}",
        s.scenario, s.seed, s.sim_seconds, s.wall_seconds, s.real_time_factor, s.state_hash
    );
    println!(
        "  {:<10} {:>8} {:>14} {:>12} {:>12} {:>10} {:>10}",
        "copter", "crashed", "cause", "x mean/std", "y mean/std", "min wall", "min copter"
    );
    for c in &s.copters {
        let crash = c
            .crash_time
            .map_or("no".to_string(), |t| format!("{t:.2} s"));
        println!(
            "  {:<10} {:>8} {:>14} {:>5.2}/{:<5.2} {:>5.2}/{:<5.2} {:>9.2}m {:>10}",
            c.id,
            crash,
            c.crash_cause.as_deref().unwrap_or("-"),
            c.mean_x,
            c.std_x,
            c.mean_y,
            c.std_y,
            c.min_wall_distance,
            c.min_copter_distance
                .map_or("-".to_string(), |d| format!("{d:.2}m")),
        );
    }
}

fn main() -> ExitCode {
    interrupt::default_sigpipe();
    let cli = Cli::parse();
    let result: finken_sim::Result<()> = (|| match cli.command {
        Command::List => {
            for (name, text) in builtin::SCENARIOS {
                let desc = toml::from_str::<toml::Table>(text)
                    .ok()
                    .and_then(|t| {
                        t.get("description")
                            .and_then(|d| d.as_str().map(String::from))
                    })
                    .unwrap_or_default();
                let mark = if *name == builtin::DEFAULT_SCENARIO {
                    " (default)"
                } else {
                    ""
                };
                println!("{name:<14} {desc}{mark}");
            }
            Ok(())
        }
        Command::Check { file } => {
            println!("{}", builtin::check(&file)?);
            Ok(())
        }
        Command::Run {
            scenario,
            seed,
            duration,
            out,
            summary,
            realtime,
            json,
            threads,
            copters,
            side,
        } => {
            let name = scenario.unwrap_or_else(|| builtin::DEFAULT_SCENARIO.to_string());
            let cli_error = |field: &str, message: &str| {
                finken_sim::Error::Input(finken_sim::InputError {
                    location: finken_sim::error::Location {
                        file: "<command line>".into(),
                        line: 1,
                        column: 1,
                    },
                    field: field.into(),
                    message: message.into(),
                })
            };
            let (resolved, text) = if name == "hall" {
                let n = copters.unwrap_or(100);
                if n == 0 || n > 1_000_000 {
                    return Err(cli_error("--copters", "must be between 1 and 1 000 000"));
                }
                if let Some(sd) = side
                    && !(sd.is_finite() && sd >= builtin::min_hall_side(n) && sd <= 10_000.0)
                {
                    return Err(cli_error(
                        "--side",
                        &format!(
                            "must lie between {:.1} m (0.6 m per copter along a side) and 10 km",
                            builtin::min_hall_side(n)
                        ),
                    ));
                }
                let r = builtin::hall_scenario_sized(
                    n,
                    side,
                    duration.unwrap_or(10.0),
                    seed.unwrap_or(1),
                );
                // the scenario's TOML goes only into a log (serialising 10,000 copters takes
                // seconds with the toml crate)
                let text = if out.is_some() {
                    toml::to_string(&r.scenario).unwrap_or_default()
                } else {
                    String::new()
                };
                (r, text)
            } else {
                if copters.is_some() {
                    return Err(cli_error("--copters", "applies only to `finken run hall`"));
                }
                if side.is_some() {
                    return Err(cli_error("--side", "applies only to `finken run hall`"));
                }
                let r = builtin::load(&name)?;
                let text = builtin::SCENARIOS
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, t)| t.to_string())
                    .or_else(|| std::fs::read_to_string(&name).ok())
                    .unwrap_or_default();
                (r, text)
            };
            if let Some(d) = duration
                && !(d.is_finite() && d > 0.0)
            {
                return Err(finken_sim::Error::Input(finken_sim::InputError {
                    location: finken_sim::error::Location {
                        file: "<command line>".into(),
                        line: 1,
                        column: 1,
                    },
                    field: "--duration".into(),
                    message: "must be a positive number of seconds".into(),
                }));
            }
            let opts = RunOptions {
                seed,
                duration_s: duration,
                realtime,
                progress: !json,
                log: out,
                scenario_toml: text,
                threads,
            };
            interrupt::install();
            let s = run(resolved, &opts, &interrupt::requested)?;
            let text = serde_json::to_string_pretty(&s).unwrap_or_default();
            if let Some(p) = summary {
                std::fs::write(&p, &text).map_err(|source| finken_sim::Error::Io {
                    path: p.clone(),
                    source,
                })?;
            }
            if json {
                println!("{text}");
            } else {
                print_summary(&s);
            }
            if !s.completed {
                eprintln!(
                    "finken: interrupted at {:.2} s of simulated time; the log and summary hold what ran",
                    s.sim_seconds
                );
                return Err(finken_sim::Error::Interrupted);
            }
            Ok(())
        }
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // interrupted: the message is out, the log finished; 130 as a shell reports SIGINT
        Err(finken_sim::Error::Interrupted) => ExitCode::from(130),
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                finken_sim::Error::Input(_) | finken_sim::Error::UnknownScenario { .. } => {
                    ExitCode::from(2)
                }
                _ => ExitCode::FAILURE,
            }
        }
    }
}
