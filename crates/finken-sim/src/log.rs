//! The MCAP log of a run: ground-truth poses at the tracking rate, the copters' sonar
//! readings and set-points, and events, as JSON messages with JSON schemas; the scenario as
//! metadata. Chunks are zstd-compressed.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::error::Error;
use crate::world::{EventKind, Simulation};

/// An open log.
pub struct Log {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    pose: u16,
    state: u16,
    events: u16,
    sonar: u16,
    sequence: u32,
    events_written: usize,
}

const POSE_SCHEMA: &str = r#"{"type":"object","title":"finken.Pose","properties":{"copter":{"type":"string"},"t":{"type":"number"},"position":{"type":"array","items":{"type":"number"}},"orientation":{"type":"array","items":{"type":"number"},"description":"quaternion x, y, z, w, world from body (FLU)"},"velocity":{"type":"array","items":{"type":"number"}},"crashed":{"type":"boolean"}}}"#;
const STATE_SCHEMA: &str = r#"{"type":"object","title":"finken.OnboardState","properties":{"copter":{"type":"string"},"t":{"type":"number"},"sonar_raw":{"type":"array","items":{"type":"number"},"description":"front, right, back, left, m"},"sonar_filtered":{"type":"array","items":{"type":"number"}},"height_estimate":{"type":"number"},"setpoint_roll":{"type":"number"},"setpoint_pitch":{"type":"number"},"collective":{"type":"number"},"motors":{"type":"array","items":{"type":"number"}}}}"#;
const SONAR_SCHEMA: &str = r#"{"type":"object","title":"finken.SonarReading","properties":{"copter":{"type":"string"},"t":{"type":"number","description":"world time of the ping, s"},"sonar":{"type":"string"},"metres":{"type":"number"},"source":{"type":"string","description":"own, foreign_direct, foreign_reflection or none"},"emitter":{"type":["string","null"]}}}"#;
const EVENT_SCHEMA: &str = r#"{"type":"object","title":"finken.Event","properties":{"copter":{"type":"string"},"t":{"type":"number"},"kind":{"type":"string"},"cause":{"type":"string"},"speed":{"type":"number"}}}"#;

fn log_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Log {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl Log {
    /// Creates the log and writes the scenario as metadata.
    pub fn create(
        path: &Path,
        scenario_toml: &str,
        scenario_name: &str,
        seed: u64,
    ) -> crate::Result<Log> {
        let file = File::create(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(256 * 1024))
            .profile("finken");
        let mut writer = opts
            .create(BufWriter::new(file))
            .map_err(|e| log_err(path, e))?;
        let mut channel = |topic: &str, schema_name: &str, schema: &str| -> crate::Result<u16> {
            let sid = writer
                .add_schema(schema_name, "jsonschema", schema.as_bytes())
                .map_err(|e| log_err(path, e))?;
            writer
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(|e| log_err(path, e))
        };
        let pose = channel("/truth/pose", "finken.Pose", POSE_SCHEMA)?;
        let state = channel("/onboard/state", "finken.OnboardState", STATE_SCHEMA)?;
        let events = channel("/events", "finken.Event", EVENT_SCHEMA)?;
        let sonar = channel("/sonar/readings", "finken.SonarReading", SONAR_SCHEMA)?;
        let mut meta = BTreeMap::new();
        meta.insert("name".to_string(), scenario_name.to_string());
        meta.insert("seed".to_string(), seed.to_string());
        meta.insert("toml".to_string(), scenario_toml.to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "scenario".into(),
                metadata: meta,
            })
            .map_err(|e| log_err(path, e))?;
        Ok(Log {
            path: path.to_path_buf(),
            writer,
            pose,
            state,
            events,
            sonar,
            sequence: 0,
            events_written: 0,
        })
    }

    fn write(&mut self, channel: u16, t_s: f64, value: &serde_json::Value) -> crate::Result<()> {
        let ns = (t_s * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let bytes = serde_json::to_vec(value).map_err(|e| log_err(&self.path, e))?;
        self.writer
            .write_to_known_channel(&header, &bytes)
            .map_err(|e| log_err(&self.path, e))
    }

    /// Writes every sonar reading since the last call, with its truth label, and takes them
    /// from the copters.
    pub fn readings(&mut self, sim: &mut Simulation) -> crate::Result<()> {
        let ids: Vec<String> = sim.copters.iter().map(|c| c.spec.id.clone()).collect();
        for i in 0..sim.copters.len() {
            let recs = std::mem::take(&mut sim.copters[i].recent_readings);
            for r in recs {
                let emitter = match r.source {
                    crate::channel::Source::ForeignDirect { copter, .. }
                    | crate::channel::Source::ForeignReflection { copter, .. } => {
                        ids.get(copter as usize).cloned()
                    }
                    _ => None,
                };
                let msg = serde_json::json!({
                    "copter": ids[i], "t": r.t_s, "sonar": r.sonar.name(), "metres": r.metres,
                    "source": r.source.kind(), "emitter": emitter,
                });
                self.write(self.sonar, r.t_s.max(0.0), &msg)?;
            }
        }
        Ok(())
    }

    /// Writes one sample of every copter's pose and onboard state, and new events.
    pub fn sample(&mut self, sim: &Simulation) -> crate::Result<()> {
        let t = sim.time_s();
        for (i, c) in sim.copters.iter().enumerate() {
            let pose = sim.pose(i);
            let (v, _) = sim.velocity(i);
            let r = pose.rotation;
            let msg = serde_json::json!({
                "copter": c.spec.id, "t": t,
                "position": pose.translation.to_array(),
                "orientation": [r.x, r.y, r.z, r.w],
                "velocity": v.to_array(),
                "crashed": c.crash.is_some(),
            });
            self.write(self.pose, t, &msg)?;
            let sp = c.onboard.setpoint();
            let msg = serde_json::json!({
                "copter": c.spec.id, "t": t,
                "sonar_raw": c.onboard.raw_readings().values,
                "sonar_filtered": c.onboard.filtered_readings().values,
                "height_estimate": c.onboard.height_estimate(),
                "setpoint_roll": sp.roll, "setpoint_pitch": sp.pitch,
                "collective": c.onboard.collective(),
                "motors": c.commands,
                "imu_attitude": c.imu_output[0], "imu_rates": c.imu_output[1], "imu_accel": c.imu_output[2],
            });
            self.write(self.state, t, &msg)?;
        }
        let events = sim.events();
        for e in &events[self.events_written..] {
            let EventKind::Crashed(c) = e.kind;
            let msg = serde_json::json!({
                "copter": sim.copters[e.copter as usize].spec.id, "t": c.time_s,
                "kind": "crashed", "cause": c.cause.describe(), "speed": c.speed,
            });
            self.write(self.events, c.time_s, &msg)?;
        }
        self.events_written = events.len();
        Ok(())
    }

    /// Finishes the log (summary, index); call it, since dropping swallows errors.
    pub fn finish(mut self) -> crate::Result<()> {
        self.writer.finish().map_err(|e| log_err(&self.path, e))?;
        Ok(())
    }
}
