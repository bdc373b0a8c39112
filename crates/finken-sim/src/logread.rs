//! Reading a finken MCAP log back: the tracking samples as arrays, every sonar reading with
//! its truth label, the events, the telemetry the ground station received, the scenario and
//! the summary. A log cut short (a killed run) is read up to its last complete chunk and
//! says so (`complete` is false).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::Error;

/// One sonar reading from `/sonar/readings`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadingRow {
    /// Copter index (order of the scenario's copters).
    pub copter: usize,
    /// World time of the ping, s.
    pub t: f64,
    /// Sonar index: 0 front, 1 right, 2 back, 3 left.
    pub sonar: usize,
    /// What the sensor reported, m.
    pub metres: f64,
    /// `own`, `foreign_direct`, `foreign_reflection` or `none`.
    pub source: String,
}

/// One event from `/events`.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRow {
    /// Copter index.
    pub copter: usize,
    /// When, s.
    pub t: f64,
    /// `crashed`, `fault`, ...
    pub kind: String,
    /// What: the crash cause or the fault.
    pub cause: String,
}

/// One FINKEN_SENSOR_MODEL from `/telemetry/finken_sensor_model`.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryRow {
    /// Copter index.
    pub copter: usize,
    /// When the copter queued it, s.
    pub sent: f64,
    /// When the ground station had it, s.
    pub received: f64,
    /// Sonars front, right, left, back (the message's order), cm.
    pub sonars_cm: [f64; 4],
    /// IR height (position z), m.
    pub height: f64,
    /// Pitch, roll, yaw, rad.
    pub attitude: [f64; 3],
}

/// A log read back. Per-sample arrays are flat, sample-major: index `(k * n + i) * width`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LogData {
    /// The scenario's name (metadata).
    pub scenario: String,
    /// Its seed.
    pub seed: u64,
    /// Its TOML.
    pub scenario_toml: String,
    /// The summary as JSON, if the run finished its log.
    pub summary_json: Option<String>,
    /// The copters' ids, in index order.
    pub copter_ids: Vec<String>,
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Positions, m (width 3).
    pub positions: Vec<f64>,
    /// Orientation quaternions x, y, z, w, world from FLU body (width 4).
    pub orientations: Vec<f64>,
    /// Velocities, m/s (width 3).
    pub velocities: Vec<f64>,
    /// Whether crashed at the sample (width 1).
    pub crashed: Vec<bool>,
    /// IMU roll, pitch, yaw, rad (width 3).
    pub attitudes: Vec<f64>,
    /// Raw sonar values front, right, back, left, m (width 4).
    pub sonar_raw: Vec<f64>,
    /// IR height estimate, m (width 1).
    pub height: Vec<f64>,
    /// Every sonar reading.
    pub readings: Vec<ReadingRow>,
    /// Every event.
    pub events: Vec<EventRow>,
    /// Every telemetry message received.
    pub telemetry: Vec<TelemetryRow>,
    /// False if the log was cut short; then `error` says where reading stopped.
    pub complete: bool,
    /// Why reading stopped early.
    pub error: Option<String>,
}

#[derive(Deserialize)]
struct PoseMsg {
    copter: String,
    t: f64,
    position: [f64; 3],
    orientation: [f64; 4],
    velocity: [f64; 3],
    crashed: bool,
}

#[derive(Deserialize)]
struct StateMsg {
    copter: String,
    sonar_raw: [f64; 4],
    height_estimate: f64,
    imu_attitude: [f64; 3],
}

#[derive(Deserialize)]
struct SonarMsg {
    copter: String,
    t: f64,
    sonar: String,
    metres: f64,
    source: String,
}

#[derive(Deserialize)]
struct EventMsg {
    copter: String,
    t: f64,
    kind: String,
    #[serde(default)]
    cause: String,
}

#[derive(Deserialize)]
struct TelemetryMsg {
    copter: String,
    sent_t: f64,
    received_t: f64,
    sonars_cm: [f64; 4],
    position: [f64; 3],
    attitude: [f64; 3],
}

/// Reads a log.
pub fn read(path: &Path) -> crate::Result<LogData> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let err = |m: String| Error::Log {
        path: path.to_path_buf(),
        message: m,
    };
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(err(
            "not an MCAP file (it does not start with MCAP's magic)".into(),
        ));
    }
    let mut out = LogData {
        complete: true,
        ..LogData::default()
    };
    // Metadata records lie outside the chunks: one pass over the records.
    let opts = enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic);
    let records = mcap::read::LinearReader::new_with_options(&bytes, opts)
        .map_err(|e| err(format!("not an MCAP file: {e}")))?;
    let mut ended = false;
    for r in records {
        match r {
            Ok(mcap::records::Record::Metadata(m)) if m.name == "scenario" => {
                out.scenario = m.metadata.get("name").cloned().unwrap_or_default();
                out.seed = m
                    .metadata
                    .get("seed")
                    .and_then(|s| s.parse().ok())
                    .unwrap_or(0);
                out.scenario_toml = m.metadata.get("toml").cloned().unwrap_or_default();
            }
            Ok(mcap::records::Record::Metadata(m)) if m.name == "summary" => {
                out.summary_json = m.metadata.get("json").cloned();
            }
            Ok(mcap::records::Record::DataEnd(_)) => ended = true,
            Ok(_) => {}
            Err(e) => {
                out.complete = false;
                out.error = Some(e.to_string());
                break;
            }
        }
    }
    if !ended {
        out.complete = false;
    }
    out.copter_ids = ids_from_toml(&out.scenario_toml);
    let mut index: BTreeMap<String, usize> = out
        .copter_ids
        .iter()
        .enumerate()
        .map(|(i, id)| (id.clone(), i))
        .collect();
    let stream = mcap::MessageStream::new_with_options(&bytes, opts)
        .map_err(|e| err(format!("not an MCAP file: {e}")))?;
    let mut poses: Vec<(usize, PoseMsg)> = Vec::new();
    let mut states: Vec<(usize, StateMsg)> = Vec::new();
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                out.complete = false;
                out.error.get_or_insert(e.to_string());
                break;
            }
        };
        let data: &[u8] = &m.data;
        let bad = |e: serde_json::Error| err(format!("{}: bad message: {e}", m.channel.topic));
        let mut copter = |id: &str| -> usize {
            let next = index.len();
            *index.entry(id.to_string()).or_insert(next)
        };
        match m.channel.topic.as_str() {
            "/truth/pose" => {
                let p: PoseMsg = serde_json::from_slice(data).map_err(bad)?;
                poses.push((copter(&p.copter), p));
            }
            "/onboard/state" => {
                let s: StateMsg = serde_json::from_slice(data).map_err(bad)?;
                states.push((copter(&s.copter), s));
            }
            "/sonar/readings" => {
                let s: SonarMsg = serde_json::from_slice(data).map_err(bad)?;
                let sonar = ["front", "right", "back", "left"]
                    .iter()
                    .position(|n| *n == s.sonar)
                    .unwrap_or(0);
                out.readings.push(ReadingRow {
                    copter: copter(&s.copter),
                    t: s.t,
                    sonar,
                    metres: s.metres,
                    source: s.source,
                });
            }
            "/events" => {
                let e: EventMsg = serde_json::from_slice(data).map_err(bad)?;
                out.events.push(EventRow {
                    copter: copter(&e.copter),
                    t: e.t,
                    kind: e.kind,
                    cause: e.cause,
                });
            }
            "/telemetry/finken_sensor_model" => {
                let t: TelemetryMsg = serde_json::from_slice(data).map_err(bad)?;
                out.telemetry.push(TelemetryRow {
                    copter: copter(&t.copter),
                    sent: t.sent_t,
                    received: t.received_t,
                    sonars_cm: t.sonars_cm,
                    height: t.position[2],
                    attitude: t.attitude,
                });
            }
            _ => {}
        }
    }
    // copters first seen in messages (no scenario metadata) join in order of appearance
    let mut by_index: Vec<(usize, String)> = index.into_iter().map(|(k, v)| (v, k)).collect();
    by_index.sort();
    out.copter_ids = by_index.into_iter().map(|(_, k)| k).collect();
    fill_samples(&mut out, poses, states);
    Ok(out)
}

/// Lays the per-sample messages out as arrays; a sample cut off by the end of a short log
/// (not every copter's pose) is left out.
fn fill_samples(out: &mut LogData, poses: Vec<(usize, PoseMsg)>, states: Vec<(usize, StateMsg)>) {
    let n = out.copter_ids.len();
    if n == 0 {
        return;
    }
    let samples = poses.len() / n;
    out.time = (0..samples).map(|k| poses[k * n].1.t).collect();
    out.positions = vec![f64::NAN; samples * n * 3];
    out.orientations = vec![f64::NAN; samples * n * 4];
    out.velocities = vec![f64::NAN; samples * n * 3];
    out.crashed = vec![false; samples * n];
    out.attitudes = vec![f64::NAN; samples * n * 3];
    out.sonar_raw = vec![f64::NAN; samples * n * 4];
    out.height = vec![f64::NAN; samples * n];
    for (j, (i, p)) in poses.into_iter().enumerate().take(samples * n) {
        let k = j / n;
        let at = k * n + i.min(n - 1);
        out.positions[at * 3..at * 3 + 3].copy_from_slice(&p.position);
        out.orientations[at * 4..at * 4 + 4].copy_from_slice(&p.orientation);
        out.velocities[at * 3..at * 3 + 3].copy_from_slice(&p.velocity);
        out.crashed[at] = p.crashed;
    }
    for (j, (i, s)) in states.into_iter().enumerate().take(samples * n) {
        let k = j / n;
        let at = k * n + i.min(n - 1);
        out.attitudes[at * 3..at * 3 + 3].copy_from_slice(&s.imu_attitude);
        out.sonar_raw[at * 4..at * 4 + 4].copy_from_slice(&s.sonar_raw);
        out.height[at] = s.height_estimate;
    }
}

/// The copters' ids from a scenario's TOML, in order (empty if it does not parse).
fn ids_from_toml(text: &str) -> Vec<String> {
    let Ok(t) = toml::from_str::<toml::Table>(text) else {
        return Vec::new();
    };
    t.get("copters")
        .and_then(|c| c.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|c| c.get("id").and_then(|v| v.as_str()).map(String::from))
                .collect()
        })
        .unwrap_or_default()
}
