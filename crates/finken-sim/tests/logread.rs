//! A log read back equals what was simulated; a log cut short reads up to where it stops.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use finken_sim::builtin::{self, SCENARIOS};
use finken_sim::logread;
use finken_sim::run::{self, RunOptions};

fn run_logged(dir: &std::path::Path, seconds: f64) -> (std::path::PathBuf, run::Summary) {
    let path = dir.join("real-2.mcap");
    let text = SCENARIOS.iter().find(|(n, _)| *n == "real-2").unwrap().1;
    let opts = RunOptions {
        seed: Some(3),
        duration_s: Some(seconds),
        log: Some(path.clone()),
        scenario_toml: text.to_string(),
        threads: 1,
        ..Default::default()
    };
    let summary = run::run(builtin::load("real-2").unwrap(), &opts, &|| false).unwrap();
    (path, summary)
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("finken-logread-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_log_reads_back_as_it_was_simulated() {
    let dir = tmpdir("full");
    let (path, summary) = run_logged(&dir, 6.0);
    let log = logread::read(&path).unwrap();
    assert!(log.complete, "{:?}", log.error);
    assert_eq!((log.scenario.as_str(), log.seed), ("real-2", 3));
    let ids: Vec<&str> = summary.copters.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(log.copter_ids, ids);
    // 50 Hz over 6 s, both ends
    assert_eq!(log.time.len(), 301);
    assert_eq!(log.positions.len(), 301 * 2 * 3);
    assert!((log.time[300] - 6.0).abs() < 1e-9);
    let readings: u64 = summary
        .copters
        .iter()
        .flat_map(|c| &c.sonars)
        .map(|s| s.readings)
        .sum();
    assert_eq!(log.readings.len() as u64, readings);
    let corrupted: u64 = summary
        .copters
        .iter()
        .flat_map(|c| &c.sonars)
        .map(|s| s.corrupted)
        .sum();
    let foreign = log
        .readings
        .iter()
        .filter(|r| r.source.starts_with("foreign"))
        .count();
    assert_eq!(foreign as u64, corrupted);
    let delivered: u64 = summary
        .copters
        .iter()
        .map(|c| c.telemetry.unwrap().delivered)
        .sum();
    assert_eq!(log.telemetry.len() as u64, delivered);
    // the summary in the log is the run's
    let stored: serde_json::Value =
        serde_json::from_str(log.summary_json.as_ref().unwrap()).unwrap();
    assert_eq!(stored["state_hash"], summary.state_hash.as_str());
    // copter 0's last sampled x matches its mean roughly (it hovers near its start)
    let last_x = log.positions[(300 * 2) * 3];
    assert!((last_x - summary.copters[0].mean_x).abs() < 1.0, "{last_x}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_log_cut_short_reads_up_to_the_cut() {
    let dir = tmpdir("cut");
    let (path, _) = run_logged(&dir, 20.0);
    let bytes = std::fs::read(&path).unwrap();
    let full = logread::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let log = logread::read(&cut).unwrap();
    assert!(!log.complete);
    assert!(log.summary_json.is_none());
    assert!(!log.time.is_empty() && log.time.len() < full.time.len());
    // what it has is what the full log has
    assert_eq!(log.time[..], full.time[..log.time.len()]);
    assert_eq!(log.positions[..], full.positions[..log.positions.len()]);
    // not an MCAP file at all: an error naming it
    std::fs::write(&cut, b"hello").unwrap();
    let e = logread::read(&cut).unwrap_err().to_string();
    assert!(e.contains("cut.mcap"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}
