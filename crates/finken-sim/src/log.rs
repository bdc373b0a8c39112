//! The MCAP log of a run: ground-truth poses at the tracking rate, the copters' sonar
//! readings and set-points, events and the telemetry the ground station received, as JSON
//! messages with JSON schemas; the scenario as metadata; and a Foxglove 3D scene (arena,
//! copters, their frames, their sonar rays) in the `foxglove` crate's protobuf schemas.
//! Chunks are zstd-compressed.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;

use crate::error::Error;
use crate::scene;
use crate::world::{EventKind, Simulation};

/// Rate of the scene's sonar rays, Hz (the 3D view needs no more).
const RAY_HZ: f64 = 10.0;

/// An open log.
pub struct Log {
    path: PathBuf,
    writer: crate::logwriter::Background,
    pose: u16,
    state: u16,
    events: u16,
    sonar: u16,
    telemetry: u16,
    tf: u16,
    scene_copters: u16,
    scene_sonars: u16,
    sequence: u32,
    events_written: usize,
    crashed_drawn: Vec<bool>,
    next_rays: u64,
}

const POSE_SCHEMA: &str = r#"{"type":"object","title":"finken.Pose","properties":{"copter":{"type":"string"},"t":{"type":"number"},"position":{"type":"array","items":{"type":"number"}},"orientation":{"type":"array","items":{"type":"number"},"description":"quaternion x, y, z, w, world from body (FLU)"},"velocity":{"type":"array","items":{"type":"number"}},"crashed":{"type":"boolean"}}}"#;
const STATE_SCHEMA: &str = r#"{"type":"object","title":"finken.OnboardState","properties":{"copter":{"type":"string"},"t":{"type":"number"},"sonar_raw":{"type":"array","items":{"type":"number"},"description":"front, right, back, left, m"},"sonar_filtered":{"type":"array","items":{"type":"number"}},"height_estimate":{"type":"number"},"setpoint_roll":{"type":"number"},"setpoint_pitch":{"type":"number"},"collective":{"type":"number"},"motors":{"type":"array","items":{"type":"number"}}}}"#;
const SONAR_SCHEMA: &str = r#"{"type":"object","title":"finken.SonarReading","properties":{"copter":{"type":"string"},"t":{"type":"number","description":"world time of the ping, s"},"sonar":{"type":"string"},"metres":{"type":"number"},"source":{"type":"string","description":"own, foreign_direct, foreign_reflection or none"},"emitter":{"type":["string","null"]}}}"#;
const TELEMETRY_SCHEMA: &str = r#"{"type":"object","title":"finken.FinkenSensorModel","description":"FINKEN_SENSOR_MODEL as the ground station received it over the 38400-baud link","properties":{"copter":{"type":"string"},"sent_t":{"type":"number","description":"world time the copter queued it, s"},"received_t":{"type":"number","description":"world time its last byte reached the ground station, s"},"sonars_cm":{"type":"array","items":{"type":"integer"},"description":"front, right, left, back (the message's order)"},"diff_cm":{"type":"array","items":{"type":"integer"},"description":"back - front, right - left (filtered, capped at 120 cm)"},"position":{"type":"array","items":{"type":"number"}},"attitude":{"type":"array","items":{"type":"number"},"description":"pitch, roll, yaw, rad"},"velocity":{"type":"array","items":{"type":"number"}},"rates":{"type":"array","items":{"type":"number"}},"accel":{"type":"array","items":{"type":"number"}}}}"#;
const EVENT_SCHEMA: &str = r#"{"type":"object","title":"finken.Event","properties":{"copter":{"type":"string"},"t":{"type":"number"},"kind":{"type":"string"},"cause":{"type":"string"},"speed":{"type":"number"}}}"#;

/// The high-volume messages as records, serialized straight to JSON (no `Value` tree, no
/// allocation per field). Fields are in alphabetical order and numbers widened to f64, so
/// the bytes are those `serde_json::json!` wrote for the same message (it sorts keys and
/// widens f32).
mod records {
    use serde::Serialize;

    /// Widens each element.
    pub fn wide<const N: usize>(v: [f32; N]) -> [f64; N] {
        v.map(f64::from)
    }

    /// A `finken.Pose` message.
    #[derive(Serialize)]
    pub struct Pose<'a> {
        pub copter: &'a str,
        pub crashed: bool,
        pub orientation: [f64; 4],
        pub position: [f64; 3],
        pub t: f64,
        pub velocity: [f64; 3],
    }

    /// A `finken.OnboardState` message.
    #[derive(Serialize)]
    pub struct State<'a> {
        pub collective: f64,
        pub copter: &'a str,
        pub height_estimate: f64,
        pub imu_accel: [f64; 3],
        pub imu_attitude: [f64; 3],
        pub imu_rates: [f64; 3],
        pub motors: [f64; 4],
        pub setpoint_pitch: f64,
        pub setpoint_roll: f64,
        pub sonar_filtered: [f64; 4],
        pub sonar_raw: [f64; 4],
        pub t: f64,
    }

    /// A `finken.SonarReading` message.
    #[derive(Serialize)]
    pub struct Sonar<'a> {
        pub copter: &'a str,
        pub emitter: Option<&'a str>,
        pub metres: f64,
        pub sonar: &'static str,
        pub source: &'static str,
        pub t: f64,
    }

    /// A `finken.FinkenSensorModel` message.
    #[derive(Serialize)]
    pub struct Telemetry<'a> {
        pub accel: [f64; 3],
        pub attitude: [f64; 3],
        pub copter: &'a str,
        pub diff_cm: [i16; 2],
        pub position: [f64; 3],
        pub rates: [f64; 3],
        pub received_t: f64,
        pub sent_t: f64,
        pub sonars_cm: [u16; 4],
        pub velocity: [f64; 3],
    }
}

fn log_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Log {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl Log {
    /// Creates the log, writes the scenario as metadata and the scene's arena and copters.
    pub fn create(path: &Path, scenario_toml: &str, sim: &Simulation) -> crate::Result<Log> {
        let scenario_name = sim.resolved.scenario.name.as_str();
        let seed = sim.resolved.scenario.seed;
        let file = File::create(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // zstd's fastest level: the default (3) took a fifth of a logged run's time;
            // level 1 writes the hall's 100-copter log about 10 % larger
            .compression_level(1)
            .compression_threads(0)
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
        let telemetry = channel(
            "/telemetry/finken_sensor_model",
            "finken.FinkenSensorModel",
            TELEMETRY_SCHEMA,
        )?;
        let mut fg = |topic: &str, schema: Option<foxglove::Schema>, encoding: String| {
            let schema = schema.ok_or_else(|| log_err(path, "foxglove schema missing"))?;
            let sid = writer
                .add_schema(&schema.name, &schema.encoding, &schema.data)
                .map_err(|e| log_err(path, e))?;
            writer
                .add_channel(sid, topic, &encoding, &BTreeMap::new())
                .map_err(|e| log_err(path, e))
        };
        use foxglove::schemas::{FrameTransforms, SceneUpdate};
        let (transforms, scenes) = (
            (
                FrameTransforms::get_schema(),
                FrameTransforms::get_message_encoding(),
            ),
            (
                SceneUpdate::get_schema(),
                SceneUpdate::get_message_encoding(),
            ),
        );
        let tf = fg("/tf", transforms.0, transforms.1)?;
        let scene_arena = fg("/scene/arena", scenes.0.clone(), scenes.1.clone())?;
        let scene_copters = fg("/scene/copters", scenes.0.clone(), scenes.1.clone())?;
        let scene_sonars = fg("/scene/sonars", scenes.0, scenes.1)?;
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
        let writer = crate::logwriter::Background::start(writer).map_err(|e| log_err(path, e))?;
        let mut log = Log {
            path: path.to_path_buf(),
            writer,
            pose,
            state,
            events,
            sonar,
            telemetry,
            tf,
            scene_copters,
            scene_sonars,
            sequence: 0,
            events_written: 0,
            crashed_drawn: vec![false; sim.copters.len()],
            next_rays: 0,
        };
        log.write_fg(scene_arena, 0.0, &scene::arena_update(&sim.resolved.arena))?;
        let copters = sim
            .copters
            .iter()
            .map(|c| scene::copter_entity(&c.spec.id, &c.airframe, false, 0.0))
            .collect();
        log.write_fg(
            scene_copters,
            0.0,
            &foxglove::schemas::SceneUpdate {
                deletions: Vec::new(),
                entities: copters,
            },
        )?;
        Ok(log)
    }

    fn header(&mut self, channel: u16, t_s: f64) -> mcap::records::MessageHeader {
        let ns = (t_s.max(0.0) * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        header
    }

    fn write_fg(&mut self, channel: u16, t_s: f64, msg: &impl Encode) -> crate::Result<()> {
        let header = self.header(channel, t_s);
        self.writer
            .message(header, |buf| msg.encode(buf))
            .map_err(|e| log_err(&self.path, e))
    }

    fn write(
        &mut self,
        channel: u16,
        t_s: f64,
        value: &impl serde::Serialize,
    ) -> crate::Result<()> {
        let header = self.header(channel, t_s);
        self.writer
            .message(header, |buf| serde_json::to_writer(buf, value))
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
                        ids.get(copter as usize).map(String::as_str)
                    }
                    _ => None,
                };
                let msg = records::Sonar {
                    copter: &ids[i],
                    emitter,
                    metres: r.metres.into(),
                    sonar: r.sonar.name(),
                    source: r.source.kind(),
                    t: r.t_s,
                };
                self.write(self.sonar, r.t_s.max(0.0), &msg)?;
            }
        }
        let received = sim
            .link_mut()
            .map(|l| std::mem::take(&mut l.received))
            .unwrap_or_default();
        for r in received {
            let Some(m) = r.content else { continue };
            let msg = records::Telemetry {
                accel: records::wide(m.accel),
                attitude: records::wide(m.attitude),
                copter: &ids[r.copter as usize],
                diff_cm: m.diff_cm,
                position: records::wide(m.position),
                rates: records::wide(m.rates),
                received_t: r.received_s,
                sent_t: r.sent_s,
                sonars_cm: m.sonars_cm,
                velocity: records::wide(m.velocity),
            };
            self.write(self.telemetry, r.received_s, &msg)?;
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
            let msg = records::Pose {
                copter: &c.spec.id,
                crashed: c.crash.is_some(),
                orientation: records::wide([r.x, r.y, r.z, r.w]),
                position: records::wide(pose.translation.to_array()),
                t,
                velocity: records::wide(v.to_array()),
            };
            self.write(self.pose, t, &msg)?;
            let sp = c.onboard.setpoint();
            let imu = c.imu_output();
            let msg = records::State {
                collective: c.onboard.collective().into(),
                copter: &c.spec.id,
                height_estimate: c.onboard.height_estimate().into(),
                imu_accel: records::wide(imu[2]),
                imu_attitude: records::wide(imu[0]),
                imu_rates: records::wide(imu[1]),
                motors: records::wide(c.commands),
                setpoint_pitch: sp.pitch.into(),
                setpoint_roll: sp.roll.into(),
                sonar_filtered: records::wide(c.onboard.filtered_readings().values),
                sonar_raw: records::wide(c.onboard.raw_readings().values),
                t,
            };
            self.write(self.state, t, &msg)?;
        }
        let tf = scene::frame_transforms(
            t,
            sim.copters.iter().enumerate().map(|(i, c)| {
                let p = sim.pose(i);
                let r = p.rotation;
                (
                    c.spec.id.as_str(),
                    p.translation.to_array(),
                    [r.x, r.y, r.z, r.w],
                )
            }),
        );
        self.write_fg(self.tf, t, &tf)?;
        let mut redraw = Vec::new();
        for (i, c) in sim.copters.iter().enumerate() {
            if c.crash.is_some() && !self.crashed_drawn[i] {
                self.crashed_drawn[i] = true;
                redraw.push(scene::copter_entity(&c.spec.id, &c.airframe, true, t));
            }
        }
        if !redraw.is_empty() {
            let update = foxglove::schemas::SceneUpdate {
                deletions: Vec::new(),
                entities: redraw,
            };
            self.write_fg(self.scene_copters, t, &update)?;
        }
        if self.next_rays as f64 / RAY_HZ <= t {
            self.next_rays = (t * RAY_HZ).floor() as u64 + 1;
            let entities = sim
                .copters
                .iter()
                .filter(|c| c.crash.is_none())
                .map(|c| {
                    let rays: Vec<_> = finken_core::Sonar::ALL
                        .iter()
                        .map(|s| {
                            let kind = match c.last_source[s.index()] {
                                crate::channel::Source::None => scene::RayKind::NoEcho,
                                crate::channel::Source::Own => scene::RayKind::Own,
                                _ => scene::RayKind::Foreign,
                            };
                            let axis = crate::sonar::axis_flu(*s);
                            (axis, c.onboard.raw_readings()[*s], kind)
                        })
                        .collect();
                    scene::sonar_entity(&c.spec.id, &rays, t)
                })
                .collect();
            let update = foxglove::schemas::SceneUpdate {
                deletions: Vec::new(),
                entities,
            };
            self.write_fg(self.scene_sonars, t, &update)?;
        }
        let events = sim.events();
        for e in &events[self.events_written..] {
            let id = &sim.copters[e.copter as usize].spec.id;
            let (t, msg) = match e.kind {
                EventKind::Crashed(c) => (
                    c.time_s,
                    serde_json::json!({
                        "copter": id, "t": c.time_s,
                        "kind": "crashed", "cause": c.cause.describe(), "speed": c.speed,
                    }),
                ),
                EventKind::Fault {
                    index,
                    started,
                    time_s,
                    ..
                } => (
                    time_s,
                    serde_json::json!({
                        "copter": id, "t": time_s,
                        "kind": if started { "fault_start" } else { "fault_end" },
                        "cause": sim.faults()[index as usize].describe(),
                        "fault": index,
                    }),
                ),
            };
            self.write(self.events, t, &msg)?;
        }
        self.events_written = events.len();
        Ok(())
    }

    /// Finishes the log (the run's summary as metadata `summary`, then MCAP's summary and
    /// index); call it, since dropping swallows errors.
    pub fn finish(self, summary: Option<&crate::run::Summary>) -> crate::Result<()> {
        let meta = match summary {
            Some(s) => {
                let json = serde_json::to_string(s).map_err(|e| log_err(&self.path, e))?;
                let mut meta = BTreeMap::new();
                meta.insert("json".to_string(), json);
                Some(("summary".to_string(), meta))
            }
            None => None,
        };
        self.writer.finish(meta).map_err(|e| log_err(&self.path, e))
    }
}
