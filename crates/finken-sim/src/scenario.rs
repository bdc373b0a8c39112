//! Scenario files: which arena, which copters with which behaviour, sonar, schedule, filter
//! and mode, for how long, with which seed.
//!
//! Parsing rejects unknown keys; validation rejects impossible values with the reason. Every
//! error names the file, line, column and field ([`InputError`]).

use std::path::{Path, PathBuf};

use finken_core::flight_plan::FlightPlanParams;
use finken_core::repulsion::{PaperParams, PaperRepulsion, VrepParams, VrepRepulsion};
use finken_core::schedule::FiringSchedule;
use finken_core::wall_avoid::{WallAvoid, WallAvoidParams};
use serde::{Deserialize, Serialize};

use crate::arena::Arena;
use crate::copter::Airframe;
use crate::error::{InputError, Location};
use crate::toml_span::{Seg, line_col, path_at, path_string, span_of};

/// The arena of a scenario: a built-in name, a file path (relative to the scenario file),
/// or an inline table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ArenaRef {
    /// A built-in arena name (`finken-lab`, ...) or a path to an arena file.
    Name(String),
    /// The arena itself.
    Inline(Arena),
}

/// How a copter flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Flight plan, height loop and behaviour.
    #[default]
    Autonomous,
    /// Height and yaw automatic, roll and pitch from a (scripted) pilot, plus the behaviour
    /// if it is `firmware` (Wall-Avoid adds the pilot's input).
    MixedManual,
    /// Rotors off, held in place (sonars still ping); optionally turned about z.
    Parked,
}

/// How a copter's flight begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// On the floor: the firmware's flight plan (15 s idle, take-off, hover).
    #[default]
    Ground,
    /// Already hovering at the set-point at t = 0.
    Hover,
}

/// The behaviour that turns sonar readings into attitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BehaviourSpec {
    /// No behaviour: level (or the pilot's attitude).
    None,
    /// The paper's repulsion, eq. 1-3.
    Paper(PaperParams),
    /// The V-REP script's variant.
    Vrep(VrepParams),
    /// The firmware's Wall-Avoid.
    Firmware(WallAvoidParams),
}

impl Default for BehaviourSpec {
    fn default() -> Self {
        BehaviourSpec::Firmware(WallAvoidParams::default())
    }
}

/// A sonar firing schedule (times in milliseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ScheduleSpec {
    /// The firmware's 20 Hz round robin: each sonar every 200 ms.
    #[default]
    Firmware20hz,
    /// The firmware's older 40 Hz round robin.
    Firmware40hz,
    /// Lattice jitter: ping n at n slot + U[0, J].
    Lattice {
        /// Slot, ms.
        slot_ms: f64,
        /// Jitter bound J, ms.
        jitter_ms: f64,
    },
    /// Cumulative jitter: wait gap + U[0, J] after each ping.
    Cumulative {
        /// Gap, ms.
        gap_ms: f64,
        /// Jitter bound J, ms.
        jitter_ms: f64,
    },
    /// EERUF-style alternating delays.
    Eeruf {
        /// Gap, ms.
        gap_ms: f64,
        /// Delay bound, ms.
        jitter_ms: f64,
    },
    /// V-REP's proximity sensors: all four read at once every `period_ms` (V-REP's default
    /// step is 50 ms, firmware-facts), available at once; no firing order, no latency.
    Vrep {
        /// Period, ms.
        period_ms: f64,
    },
}

fn ms_to_us(ms: f64) -> u32 {
    (ms * 1000.0).round().clamp(0.0, u32::MAX as f64) as u32
}

impl ScheduleSpec {
    /// The finken-core schedule; `None` for the V-REP mode, which is not a firing schedule.
    pub fn to_core(self) -> Option<FiringSchedule> {
        Some(match self {
            ScheduleSpec::Vrep { .. } => return None,
            ScheduleSpec::Firmware20hz => FiringSchedule::FIRMWARE_20HZ,
            ScheduleSpec::Firmware40hz => FiringSchedule::FIRMWARE_40HZ,
            ScheduleSpec::Lattice { slot_ms, jitter_ms } => FiringSchedule::Lattice {
                slot_us: ms_to_us(slot_ms),
                jitter_us: ms_to_us(jitter_ms),
            },
            ScheduleSpec::Cumulative { gap_ms, jitter_ms } => FiringSchedule::Cumulative {
                gap_us: ms_to_us(gap_ms),
                jitter_us: ms_to_us(jitter_ms),
            },
            ScheduleSpec::Eeruf { gap_ms, jitter_ms } => FiringSchedule::Eeruf {
                gap_us: ms_to_us(gap_ms),
                jitter_us: ms_to_us(jitter_ms),
            },
        })
    }
}

/// The filter between the raw sonar readings and the firmware's average filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FilterSpec {
    /// No filter: the behaviour sees the raw readings, clamped to the firmware's
    /// [0.20, 3.00] m (as V-REP's sensors fed the script directly).
    None,
    /// The firmware's filter alone (clamp to [20, 300] cm, average of 3).
    #[default]
    Firmware,
    /// A consistency check of consecutive readings (5 cm), then the firmware's filter.
    Consistency,
    /// A Kalman filter with a 3-sigma gate, then the firmware's filter.
    Kalman,
}

/// The sonars of a copter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SonarSpec {
    /// Whether the sonars ping at all.
    pub enabled: bool,
    /// The sensor variant (beam width): `ez3` (MB1232, the FINken's) or `ez4`.
    pub variant: crate::channel::Variant,
    /// How the sonar sees its own echoes: `beam` (the piston beam and link budget), `ray`
    /// (one ray on the axis) or `vrep_cone` (V-REP's proximity cone).
    pub geometry: crate::sonar::GeometryModel,
    /// Gaussian range noise, m: 0.01 (datasheet, about 1 cm) or 0.05 (the paper's simulation).
    pub noise_m: f32,
    /// For `ray` and `vrep_cone`: the longest range a ray looks, m (default the MaxBotix's
    /// 7.65 m; V-REP's sensor and the gym-pybullet-drones comparison use 3 m). A miss reads
    /// 7.65 m as the real sensor's no-echo value. The `beam` model's reach is the link
    /// budget's.
    pub max_range_m: f32,
}

impl Default for SonarSpec {
    fn default() -> Self {
        SonarSpec {
            enabled: true,
            variant: crate::channel::Variant::Ez3,
            geometry: crate::sonar::GeometryModel::Beam,
            noise_m: 0.01,
            max_range_m: crate::sonar::MAX_RANGE,
        }
    }
}

/// A scripted pilot for Mixed-Manual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PilotSpec {
    /// Stick values held from each time on: `[t_s, roll, pitch, yaw]` in RC units
    /// (+-9600 full stick on Paparazzi; 13000 gives the full 10 degrees).
    Script {
        /// The steps, in time order.
        steps: Vec<[f64; 4]>,
    },
    /// A pilot who watches the copter, as in the arena: every `hold_s` a new random target
    /// inside the arena at least `margin_m` from the walls, flown to with a gentle PD on what
    /// the pilot sees (position, velocity). \[A\] gains 0.5 s^-2 and 1.0 s^-1.
    Wander {
        /// Seconds between targets.
        hold_s: f64,
        /// Distance of the targets from the walls, m.
        margin_m: f32,
        /// Keep the targets inside [x0, y0, x1, y1] (m) as well, e.g. clear of other copters.
        #[serde(default)]
        region: Option<[f32; 4]>,
    },
    /// A random pilot: new roll/pitch sticks, uniform in +-`max_stick`, every `hold_s`.
    Random {
        /// Seconds between stick changes.
        hold_s: f64,
        /// Largest stick value.
        max_stick: f32,
    },
}

/// The height gain preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeightPreset {
    /// FINken3 gains.
    #[default]
    Finken3,
    /// FINken2 gains.
    Finken2,
}

/// One copter of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CopterSpec {
    /// A unique name.
    pub id: String,
    /// Initial position [x, y] on the floor, or [x, y, z], m.
    pub position: Vec<f32>,
    /// Initial heading about z (world frame, counter-clockwise from +x), degrees.
    #[serde(default)]
    pub yaw_deg: f32,
    /// The airframe preset.
    #[serde(default)]
    pub airframe: Airframe,
    /// Overrides the preset's total mass, kg.
    #[serde(default)]
    pub mass_kg: Option<f32>,
    /// How it flies.
    #[serde(default)]
    pub mode: Mode,
    /// How its flight begins.
    #[serde(default)]
    pub start: Start,
    /// Its behaviour.
    #[serde(default)]
    pub behaviour: BehaviourSpec,
    /// Its sonars.
    #[serde(default)]
    pub sonar: SonarSpec,
    /// Its sonar schedule.
    #[serde(default)]
    pub schedule: ScheduleSpec,
    /// Its sonar filter.
    #[serde(default)]
    pub filter: FilterSpec,
    /// Rate of the sonar filter and the behaviour, Hz (firmware: 5, every 6th call of the
    /// 30 Hz sensor model; V-REP: 20, its 50 ms step).
    #[serde(default = "default_control_hz")]
    pub control_hz: f64,
    /// Height gains.
    #[serde(default)]
    pub height_gains: HeightPreset,
    /// Flight plan parameters (set-point, take-off, landing).
    #[serde(default)]
    pub flight_plan: FlightPlanParams,
    /// The pilot, for Mixed-Manual.
    #[serde(default)]
    pub pilot: Option<PilotSpec>,
    /// Turn rate about z while parked, degrees per second.
    #[serde(default)]
    pub turn_deg_s: f32,
    /// The copter's clock error, ppm (default: drawn from N(0, channel.clock_ppm_sigma)).
    #[serde(default)]
    pub clock_ppm: Option<f64>,
    /// When its firmware booted, ms before the run's start: the phase of its sonar
    /// schedule (default: drawn uniformly from [0, 1000) ms).
    #[serde(default)]
    pub boot_phase_ms: Option<f64>,
    /// The IR sensor.
    #[serde(default)]
    pub ir: crate::ir::IrParams,
}

impl CopterSpec {
    /// The physical parameters: the preset with the mass override.
    pub fn airframe_params(&self) -> crate::copter::AirframeParams {
        let p = self.airframe.params();
        match self.mass_kg {
            Some(m) => crate::copter::AirframeParams { mass: m, ..p },
            None => p,
        }
    }
}

/// What the log records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogSpec {
    /// Ground-truth pose rate, Hz (the tracking system's 50 Hz, paper section 4).
    pub tracking_hz: f64,
}

impl Default for LogSpec {
    fn default() -> Self {
        LogSpec { tracking_hz: 50.0 }
    }
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A short name.
    pub name: String,
    /// What it reproduces.
    #[serde(default)]
    pub description: String,
    /// The arena.
    pub arena: ArenaRef,
    /// Simulated time, s.
    pub duration_s: f64,
    /// The seed of every random stream.
    #[serde(default)]
    pub seed: u64,
    /// Physics rate, Hz.
    #[serde(default = "default_physics_hz")]
    pub physics_hz: f64,
    /// Impact speed above which a contact is a crash, m/s. \[A\] 0.5 m/s: a brush against a
    /// wall at walking pace breaks a propeller.
    #[serde(default = "default_crash_speed")]
    pub crash_speed: f32,
    /// Log settings.
    #[serde(default)]
    pub log: LogSpec,
    /// The acoustic channel.
    #[serde(default)]
    pub channel: crate::channel::ChannelParams,
    /// Rotor downwash on copters below others (off by default).
    #[serde(default)]
    pub downwash: crate::downwash::DownwashParams,
    /// The telemetry link to the ground station (on by default).
    #[serde(default)]
    pub telemetry: crate::telemetry::TelemetryParams,
    /// Faults to inject (`[[faults]]`, see [`crate::fault`]).
    #[serde(default)]
    pub faults: Vec<crate::fault::FaultSpec>,
    /// The copters.
    pub copters: Vec<CopterSpec>,
}

fn default_control_hz() -> f64 {
    5.0
}

fn default_physics_hz() -> f64 {
    400.0
}

fn default_crash_speed() -> f32 {
    0.5
}

/// A scenario with its arena resolved, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The scenario.
    pub scenario: Scenario,
    /// Its arena.
    pub arena: Arena,
}

/// A parsed input file: its text and origin, for locating errors.
pub struct Source<'a> {
    /// The text.
    pub text: &'a str,
    /// The file name (or `<built-in NAME>`).
    pub origin: PathBuf,
}

impl Source<'_> {
    /// An error at the field `path`.
    pub fn error_at(&self, path: &[Seg], message: impl Into<String>) -> InputError {
        let (line, column) =
            span_of(self.text, path).map_or((1, 1), |s| line_col(self.text, s.start));
        InputError {
            location: Location {
                file: self.origin.clone(),
                line,
                column,
            },
            field: path_string(path),
            message: message.into(),
        }
    }

    /// Converts a TOML parse or schema error.
    pub fn toml_error(&self, e: &toml::de::Error) -> InputError {
        let start = e.span().map_or(0, |s| s.start);
        let (line, column) = line_col(self.text, start);
        let mut field = path_string(&path_at(self.text, start));
        if field.is_empty() {
            field = "<document>".into();
        }
        InputError {
            location: Location {
                file: self.origin.clone(),
                line,
                column,
            },
            field,
            message: e.message().trim().to_string(),
        }
    }

    /// Parses any serde type from this source.
    pub fn parse<T: for<'de> Deserialize<'de>>(&self) -> Result<T, InputError> {
        toml::from_str(self.text).map_err(|e| self.toml_error(&e))
    }
}

fn key(k: &str) -> Seg {
    Seg::Key(k.into())
}

impl Scenario {
    /// Parses and validates a scenario; `resolve_arena` loads a named arena.
    pub fn load(
        src: &Source<'_>,
        resolve_arena: &dyn Fn(&str) -> Result<Arena, InputError>,
    ) -> Result<Resolved, InputError> {
        let scenario: Scenario = src.parse()?;
        let arena = match &scenario.arena {
            ArenaRef::Inline(a) => a.clone(),
            ArenaRef::Name(n) => resolve_arena(n).map_err(|e| {
                if e.location.file == src.origin {
                    e
                } else {
                    // an error inside the arena file names that file; say where it was named
                    InputError {
                        message: format!("{} (arena named here)", e),
                        ..src.error_at(&[key("arena")], "")
                    }
                }
            })?,
        };
        validate_arena(&arena, &|path, msg| {
            src.error_at(&prefixed("arena", path), msg)
        })?;
        scenario.validate(src, &arena)?;
        Ok(Resolved { scenario, arena })
    }

    fn validate(&self, src: &Source<'_>, arena: &Arena) -> Result<(), InputError> {
        let err = |path: &[Seg], msg: &str| Err(src.error_at(path, msg));
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return err(&[key("duration_s")], "must be a positive number of seconds");
        }
        if self.duration_s > 1.0e7 {
            return err(&[key("duration_s")], "must be at most 10 000 000 s");
        }
        if !(self.physics_hz.is_finite() && self.physics_hz >= 50.0 && self.physics_hz <= 10_000.0)
        {
            return err(
                &[key("physics_hz")],
                "must lie between 50 and 10 000 Hz (the attitude loop runs at this rate)",
            );
        }
        if !(self.crash_speed.is_finite() && self.crash_speed > 0.0) {
            return err(&[key("crash_speed")], "must be a positive speed in m/s");
        }
        if !(self.log.tracking_hz.is_finite()
            && self.log.tracking_hz > 0.0
            && self.log.tracking_hz <= self.physics_hz)
        {
            return err(
                &[key("log"), key("tracking_hz")],
                "must be positive and at most physics_hz",
            );
        }
        let ch = &self.channel;
        let finite = [
            ch.source_level_db,
            ch.threshold_db,
            ch.absorption_db_per_m,
            ch.target_strength_db,
            ch.foil_noise_m,
            ch.foil_noise_range_m,
        ];
        if finite.iter().any(|v| !v.is_finite())
            || !(ch.speed_of_sound > 100.0 && ch.speed_of_sound < 1000.0)
        {
            return err(
                &[key("channel")],
                "levels must be finite and speed_of_sound between 100 and 1000 m/s",
            );
        }
        if !(ch.source_level_db > ch.threshold_db
            && ch.absorption_db_per_m >= 0.0
            && ch.foil_noise_range_m > 0.0)
        {
            return err(
                &[key("channel")],
                "source_level_db must exceed threshold_db, absorption >= 0, foil_noise_range_m > 0",
            );
        }
        if let Some((field, msg)) = self.telemetry.check() {
            let mut path = vec![key("telemetry")];
            for part in field.split('.') {
                match part.split_once('[') {
                    Some((name, idx)) => {
                        path.push(key(name));
                        path.push(Seg::Index(idx.trim_end_matches(']').parse().unwrap_or(0)));
                    }
                    None => path.push(key(part)),
                }
            }
            return err(&path, msg);
        }
        let ids: Vec<&str> = self.copters.iter().map(|c| c.id.as_str()).collect();
        for (i, f) in self.faults.iter().enumerate() {
            if let Err((field, msg)) = f.check(&ids) {
                return Err(src.error_at(&[key("faults"), Seg::Index(i), key(field)], msg));
            }
        }
        let dw = &self.downwash;
        if [
            dw.decay,
            dw.spread,
            dw.drag_coefficient,
            dw.drag_area,
            dw.range,
        ]
        .iter()
        .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return err(
                &[key("downwash")],
                "every parameter must be finite and >= 0",
            );
        }
        if !(ch.clock_ppm_sigma.is_finite() && ch.clock_ppm_sigma >= 0.0) {
            return err(
                &[key("channel"), key("clock_ppm_sigma")],
                "must be finite and >= 0",
            );
        }
        if self.copters.is_empty() {
            return err(
                &[key("copters")],
                "a scenario needs at least one copter ([[copters]])",
            );
        }
        let mut seen: Vec<(&str, usize)> = Vec::new();
        for (i, c) in self.copters.iter().enumerate() {
            let at = |field: &str| vec![key("copters"), Seg::Index(i), key(field)];
            if let Some((_, first)) = seen.iter().find(|(id, _)| *id == c.id) {
                return err(
                    &at("id"),
                    &format!("`{}` is already the id of copters[{first}]", c.id),
                );
            }
            seen.push((&c.id, i));
            let p = &c.position;
            if !(p.len() == 2 || p.len() == 3) || p.iter().any(|v| !v.is_finite()) {
                return err(&at("position"), "must be [x, y] or [x, y, z] in metres");
            }
            let z = p.get(2).copied().unwrap_or(0.0);
            if !arena.is_free([p[0], p[1], z], c.airframe.radius()) {
                return err(
                    &at("position"),
                    &format!(
                        "({}, {}, {z}) is outside the {} x {} x {} m arena or inside an obstacle (the copter needs {:.2} m of clearance)",
                        p[0],
                        p[1],
                        arena.size[0],
                        arena.size[1],
                        arena.size[2],
                        c.airframe.radius()
                    ),
                );
            }
            if c.clock_ppm
                .is_some_and(|v| !(v.is_finite() && v.abs() <= 10_000.0))
            {
                return err(
                    &at("clock_ppm"),
                    "must be a finite clock error within +-10 000 ppm",
                );
            }
            if c.boot_phase_ms
                .is_some_and(|v| !(v.is_finite() && (0.0..=1.0e6).contains(&v)))
            {
                return err(&at("boot_phase_ms"), "must lie between 0 and 1 000 000 ms");
            }
            if !(c.ir.noise_mv.is_finite()
                && c.ir.noise_mv >= 0.0
                && (0.0..0.5).contains(&c.ir.gain_spread))
            {
                return err(
                    &at("ir"),
                    "noise_mv must be >= 0 and gain_spread in [0, 0.5)",
                );
            }
            if !c.yaw_deg.is_finite() {
                return err(&at("yaw_deg"), "must be a finite angle in degrees");
            }
            if !c.turn_deg_s.is_finite() || (c.turn_deg_s != 0.0 && c.mode != Mode::Parked) {
                return err(
                    &at("turn_deg_s"),
                    "is a finite turn rate, and only for mode = \"parked\"",
                );
            }
            if let Err(e) = c.airframe_params().validate() {
                return err(
                    &at(if c.mass_kg.is_some() {
                        "mass_kg"
                    } else {
                        "airframe"
                    }),
                    &e,
                );
            }
            let behaviour = match &c.behaviour {
                BehaviourSpec::None => Ok(()),
                BehaviourSpec::Paper(p) => PaperRepulsion::new(*p).map(|_| ()),
                BehaviourSpec::Vrep(p) => VrepRepulsion::new(*p, 0, 0).map(|_| ()),
                BehaviourSpec::Firmware(p) => WallAvoid::new(*p).map(|_| ()),
            };
            if let Err(e) = behaviour {
                let mut path = at("behaviour");
                path.push(key(e.field));
                return err(&path, e.reason);
            }
            if !(c.control_hz.is_finite() && c.control_hz > 0.0 && c.control_hz <= self.physics_hz)
            {
                return err(&at("control_hz"), "must be positive and at most physics_hz");
            }
            if let ScheduleSpec::Vrep { period_ms } = c.schedule
                && !(period_ms.is_finite() && period_ms >= 1.0)
            {
                let mut path = at("schedule");
                path.push(key("period_ms"));
                return err(&path, "must be at least 1 ms");
            }
            if let Some(Err(e)) = c.schedule.to_core().map(|s| s.validate()) {
                let field = match e.field {
                    "jitter_us" => "jitter_ms",
                    "gap_us" => "gap_ms",
                    "tick_us" => "kind",
                    _ => "slot_ms",
                };
                let mut path = at("schedule");
                path.push(key(field));
                return err(&path, &e.reason.replace("slot_us", "slot_ms"));
            }
            if !(c.sonar.noise_m.is_finite() && (0.0..=1.0).contains(&c.sonar.noise_m)) {
                let mut path = at("sonar");
                path.push(key("noise_m"));
                return err(&path, "must lie between 0 and 1 m");
            }
            let r = c.sonar.max_range_m;
            if !(r.is_finite() && (0.2..=crate::sonar::MAX_RANGE).contains(&r)) {
                let mut path = at("sonar");
                path.push(key("max_range_m"));
                return err(
                    &path,
                    "must lie between 0.2 and 7.65 m (the MaxBotix range)",
                );
            }
            if let Err(e) = finken_core::flight_plan::FlightPlan::new(c.flight_plan) {
                let mut path = at("flight_plan");
                path.push(key(e.field));
                return err(&path, e.reason);
            }
            match (&c.pilot, c.mode) {
                (Some(_), Mode::Autonomous | Mode::Parked) => {
                    return err(
                        &at("pilot"),
                        "a pilot flies only in mode = \"mixed_manual\"",
                    );
                }
                (None, Mode::MixedManual) => {
                    return err(
                        &at("mode"),
                        "mixed_manual needs a `pilot` (script or random)",
                    );
                }
                (
                    Some(PilotSpec::Wander {
                        hold_s,
                        margin_m,
                        region,
                    }),
                    _,
                ) => {
                    if region.is_some_and(|r| {
                        r.iter().any(|v| !v.is_finite()) || r[2] <= r[0] || r[3] <= r[1]
                    }) {
                        return err(
                            &at("pilot"),
                            "wander pilot: region is [x0, y0, x1, y1] with x1 > x0, y1 > y0",
                        );
                    }
                    let fits = 2.0 * margin_m < arena.size[0].min(arena.size[1]);
                    if !(hold_s.is_finite()
                        && *hold_s > 0.0
                        && margin_m.is_finite()
                        && *margin_m >= 0.0
                        && fits)
                    {
                        return err(
                            &at("pilot"),
                            "wander pilot: hold_s > 0 and 0 <= margin_m < half the arena",
                        );
                    }
                }
                (Some(PilotSpec::Random { hold_s, max_stick }), _) => {
                    if !(hold_s.is_finite() && *hold_s > 0.0 && max_stick.is_finite()) {
                        return err(
                            &at("pilot"),
                            "random pilot: hold_s > 0 and a finite max_stick",
                        );
                    }
                }
                (Some(PilotSpec::Script { steps }), _) => {
                    let ordered = steps.windows(2).all(|w| w[0][0] <= w[1][0]);
                    if !ordered || steps.iter().flatten().any(|v| !v.is_finite()) {
                        return err(
                            &at("pilot"),
                            "script steps are finite [t, roll, pitch, yaw] in time order",
                        );
                    }
                }
                (None, _) => {}
            }
        }
        // copters must not start inside one another
        for (i, a) in self.copters.iter().enumerate() {
            for (j, b) in self.copters.iter().enumerate().skip(i + 1) {
                let d = ((a.position[0] - b.position[0]).powi(2)
                    + (a.position[1] - b.position[1]).powi(2))
                .sqrt();
                let dz =
                    (a.position.get(2).unwrap_or(&0.0) - b.position.get(2).unwrap_or(&0.0)).abs();
                if d < a.airframe.radius() + b.airframe.radius() && dz < 0.1 {
                    return err(
                        &[key("copters"), Seg::Index(j), key("position")],
                        &format!("overlaps copters[{i}] (`{}`): {d:.3} m apart", a.id),
                    );
                }
            }
        }
        Ok(())
    }
}

fn prefixed(first: &str, rest: &[Seg]) -> Vec<Seg> {
    let mut v = vec![key(first)];
    v.extend_from_slice(rest);
    v
}

/// Validates an arena; `err` builds the error for a field path inside the arena.
pub fn validate_arena(
    a: &Arena,
    err: &dyn Fn(&[Seg], &str) -> InputError,
) -> Result<(), InputError> {
    if a.size
        .iter()
        .any(|v| !(v.is_finite() && *v > 0.3 && *v <= 10_000.0))
    {
        return Err(err(
            &[key("size")],
            "each side must lie between 0.3 m and 10 km",
        ));
    }
    for (i, b) in a.boxes.iter().enumerate() {
        let at = |f: &str| vec![key("boxes"), Seg::Index(i), key(f)];
        if b.size.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(err(&at("size"), "each side must be a positive length"));
        }
        if b.center.iter().any(|v| !v.is_finite()) || !b.yaw_deg.is_finite() {
            return Err(err(&at("center"), "must be finite"));
        }
    }
    for (i, o) in a.obstacles.iter().enumerate() {
        let at = vec![key("obstacles"), Seg::Index(i), key("points")];
        if o.points.len() < 4 || o.points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(err(&at, "a convex obstacle needs at least 4 finite points"));
        }
        let pts: Vec<rapier3d::math::Vector> = o
            .points
            .iter()
            .map(|p| rapier3d::math::Vector::new(p[0], p[1], p[2]))
            .collect();
        if rapier3d::prelude::ColliderBuilder::convex_hull(&pts).is_none() {
            return Err(err(
                &at,
                "the points do not span a volume (they are flat or repeated)",
            ));
        }
    }
    Ok(())
}

/// Loads an arena file.
pub fn load_arena(src: &Source<'_>) -> Result<Arena, InputError> {
    let a: Arena = src.parse()?;
    validate_arena(&a, &|path, msg| src.error_at(path, msg))?;
    Ok(a)
}

/// Reads a file, naming it in the error.
pub fn read(path: &Path) -> crate::Result<String> {
    std::fs::read_to_string(path).map_err(|source| crate::Error::Io {
        path: path.to_path_buf(),
        source,
    })
}
