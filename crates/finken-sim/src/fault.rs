//! Fault injection: a scenario's `[[faults]]`, each hitting one copter at a set time or at a
//! random (seeded) time within a span, for a duration or to the end of the run.
//!
//! | kind | what happens |
//! |---|---|
//! | `sonar_dropout` | the sonar stops answering: no new reading reaches the filters |
//! | `sonar_stuck` | the sonar repeats the reading it had when the fault began |
//! | `sonar_zero` | every fetch returns 0 (a failed I2C read; the firmware filter makes it 20 cm) |
//! | `ir_failure` | the IR sensor's output reads 0 ADC counts (a broken wire) |
//! | `motor_loss` | one motor stops |
//! | `thrust_loss` | one motor gives `factor` of its thrust (a chipped propeller) |
//! | `battery_sag` | the battery falls to `volts` (at once, or linearly over `ramp_s`): the motors' thrust at a given command goes with the voltage squared \[A\], and the firmware's battery compensation, which sees the voltage, raises the command |
//! | `link_loss` | the telemetry link is down: messages are lost |
//! | `clock_drift` | the copter's clock runs `ppm` fast (positive) or slow from then on |
//!
//! Each start and end is an event in the log (`/events`, kind `fault_start` / `fault_end`) and
//! each fault is listed in its copter's summary.

use finken_core::Sonar;
use finken_core::rng::{NO_SONAR, Purpose, Stream};
use serde::{Deserialize, Serialize};

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The sonar stops answering.
    SonarDropout,
    /// The sonar repeats its last reading.
    SonarStuck,
    /// The sonar returns 0.
    SonarZero,
    /// The IR sensor reads 0 counts.
    IrFailure,
    /// One motor stops.
    MotorLoss,
    /// One motor loses part of its thrust.
    ThrustLoss,
    /// The battery voltage drops.
    BatterySag,
    /// The telemetry link is down.
    LinkLoss,
    /// The clock's rate changes.
    ClockDrift,
}

impl FaultKind {
    /// Its name in scenario files and logs.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::SonarDropout => "sonar_dropout",
            FaultKind::SonarStuck => "sonar_stuck",
            FaultKind::SonarZero => "sonar_zero",
            FaultKind::IrFailure => "ir_failure",
            FaultKind::MotorLoss => "motor_loss",
            FaultKind::ThrustLoss => "thrust_loss",
            FaultKind::BatterySag => "battery_sag",
            FaultKind::LinkLoss => "link_loss",
            FaultKind::ClockDrift => "clock_drift",
        }
    }
}

/// Which sonar a sonar fault hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SonarName {
    /// Front.
    Front,
    /// Right.
    Right,
    /// Back.
    Back,
    /// Left.
    Left,
}

impl SonarName {
    /// The finken-core sonar.
    pub fn sonar(self) -> Sonar {
        match self {
            SonarName::Front => Sonar::Front,
            SonarName::Right => Sonar::Right,
            SonarName::Back => Sonar::Back,
            SonarName::Left => Sonar::Left,
        }
    }
}

/// One `[[faults]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What goes wrong.
    pub kind: FaultKind,
    /// The copter's id; `"random"` picks one with the seed.
    pub copter: String,
    /// Start, s. Give this or `random_start`.
    #[serde(default)]
    pub at_s: Option<f64>,
    /// A span `[t0, t1]` s in which the start is drawn (uniform, seeded).
    #[serde(default)]
    pub random_start: Option<[f64; 2]>,
    /// How long, s (default: to the end of the run).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// The sonar, for sonar faults.
    #[serde(default)]
    pub sonar: Option<SonarName>,
    /// The motor 0..3 (NE, SE, SW, NW), for motor faults.
    #[serde(default)]
    pub motor: Option<u8>,
    /// The thrust left, for `thrust_loss` (0..1).
    #[serde(default)]
    pub factor: Option<f32>,
    /// The battery voltage, for `battery_sag`, V.
    #[serde(default)]
    pub volts: Option<f32>,
    /// The clock's new error, for `clock_drift`, ppm.
    #[serde(default)]
    pub ppm: Option<f64>,
    /// For `battery_sag`: the time over which the voltage falls from 12.1 V to `volts`, s
    /// (default 0: at once).
    #[serde(default)]
    pub ramp_s: Option<f64>,
}

impl FaultSpec {
    /// Checks the entry against the copters' ids; the error names the field and says why.
    pub fn check(&self, ids: &[&str]) -> Result<(), (&'static str, String)> {
        if self.copter != "random" && !ids.contains(&self.copter.as_str()) {
            return Err((
                "copter",
                format!(
                    "no copter `{}` (the ids are {ids:?}, or \"random\")",
                    self.copter
                ),
            ));
        }
        match (self.at_s, self.random_start) {
            (Some(t), None) if t.is_finite() && t >= 0.0 => {}
            (None, Some([a, b])) if a.is_finite() && b.is_finite() && 0.0 <= a && a <= b => {}
            (Some(_), Some(_)) => {
                return Err(("at_s", "give at_s or random_start, not both".into()));
            }
            (None, None) => {
                return Err(("at_s", "a fault needs at_s or random_start".into()));
            }
            (Some(_), None) => return Err(("at_s", "must be a time >= 0 s".into())),
            (None, Some(_)) => {
                return Err(("random_start", "must be [t0, t1] with 0 <= t0 <= t1".into()));
            }
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err(("duration_s", "must be a positive time in s".into()));
        }
        let needs = |field: &'static str, present: bool| {
            if present {
                Ok(())
            } else {
                Err((
                    field,
                    format!("a {} fault needs `{field}`", self.kind.name()),
                ))
            }
        };
        match self.kind {
            FaultKind::SonarDropout | FaultKind::SonarStuck | FaultKind::SonarZero => {
                needs("sonar", self.sonar.is_some())?
            }
            FaultKind::MotorLoss => needs("motor", self.motor.is_some())?,
            FaultKind::ThrustLoss => {
                needs("motor", self.motor.is_some())?;
                needs("factor", self.factor.is_some())?;
            }
            FaultKind::BatterySag => needs("volts", self.volts.is_some())?,
            FaultKind::ClockDrift => needs("ppm", self.ppm.is_some())?,
            FaultKind::IrFailure | FaultKind::LinkLoss => {}
        }
        if let Some(m) = self.motor
            && m > 3
        {
            return Err(("motor", "must be 0..3 (NE, SE, SW, NW)".into()));
        }
        if let Some(f) = self.factor
            && !(f.is_finite() && (0.0..=1.0).contains(&f))
        {
            return Err(("factor", "must lie between 0 and 1".into()));
        }
        if let Some(v) = self.volts
            && !(v.is_finite() && (6.0..=13.0).contains(&v))
        {
            return Err((
                "volts",
                "must lie between 6 and 13 V (a 3-cell LiPo)".into(),
            ));
        }
        if let Some(r) = self.ramp_s
            && !(r.is_finite() && r >= 0.0)
        {
            return Err(("ramp_s", "must be a time >= 0 s".into()));
        }
        if let Some(p) = self.ppm
            && !(p.is_finite() && p.abs() <= 100_000.0)
        {
            return Err(("ppm", "must lie within +-100 000 ppm".into()));
        }
        Ok(())
    }
}

/// A fault resolved for a run: its copter and its times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// Index in the scenario's `faults`.
    pub index: u32,
    /// What.
    pub kind: FaultKind,
    /// The copter.
    pub copter: u32,
    /// Start, s.
    pub start_s: f64,
    /// End, s (infinite: to the end).
    pub end_s: f64,
    /// The sonar (sonar faults).
    pub sonar: Option<Sonar>,
    /// The motor (motor faults).
    pub motor: usize,
    /// Thrust left (motor faults: 0 for a loss).
    pub factor: f32,
    /// Volts (battery sag).
    pub volts: f32,
    /// ppm (clock drift).
    pub ppm: f64,
    /// Battery sag ramp, s.
    pub ramp_s: f64,
}

impl Fault {
    /// Resolves entry `index` of a checked scenario: the random copter and start time come
    /// from the fault's own stream (seed, fault index).
    pub fn resolve(spec: &FaultSpec, index: u32, ids: &[&str], seed: u64) -> Fault {
        let stream = Stream::new(seed, index, NO_SONAR, Purpose::FAULT);
        let copter = if spec.copter == "random" {
            stream.up_to(0, ids.len().saturating_sub(1) as u64) as u32
        } else {
            ids.iter().position(|i| *i == spec.copter).unwrap_or(0) as u32
        };
        let start_s = match (spec.at_s, spec.random_start) {
            (Some(t), _) => t,
            (None, Some([a, b])) => a + (b - a) * stream.unit_f64(1),
            (None, None) => 0.0,
        };
        Fault {
            index,
            kind: spec.kind,
            copter,
            start_s,
            end_s: spec.duration_s.map_or(f64::INFINITY, |d| start_s + d),
            sonar: spec.sonar.map(SonarName::sonar),
            motor: spec.motor.unwrap_or(0) as usize,
            factor: match spec.kind {
                FaultKind::MotorLoss => 0.0,
                _ => spec.factor.unwrap_or(1.0),
            },
            volts: spec.volts.unwrap_or(finken_core::battery::V_MAX),
            ppm: spec.ppm.unwrap_or(0.0),
            ramp_s: spec.ramp_s.unwrap_or(0.0),
        }
    }
}

impl Fault {
    /// The battery voltage `t_s` into the run while this (battery sag) fault is active.
    pub fn volts_at(&self, t_s: f64) -> f32 {
        let full = finken_core::battery::V_MAX;
        if self.ramp_s <= 0.0 {
            return self.volts;
        }
        let k = ((t_s - self.start_s) / self.ramp_s).clamp(0.0, 1.0) as f32;
        full + (self.volts - full) * k
    }

    /// What it is, for logs and summaries: `sonar_zero front`, `thrust_loss motor 2 at 50 %`.
    pub fn describe(&self) -> String {
        let sonar = self.sonar.map_or("", |s| s.name());
        match self.kind {
            FaultKind::SonarDropout | FaultKind::SonarStuck | FaultKind::SonarZero => {
                format!("{} {sonar}", self.kind.name())
            }
            FaultKind::MotorLoss => format!("motor_loss motor {}", self.motor),
            FaultKind::ThrustLoss => format!(
                "thrust_loss motor {} at {:.0} %",
                self.motor,
                self.factor * 100.0
            ),
            FaultKind::BatterySag => format!("battery_sag {:.2} V", self.volts),
            FaultKind::ClockDrift => format!("clock_drift {:+} ppm", self.ppm),
            FaultKind::IrFailure | FaultKind::LinkLoss => self.kind.name().to_string(),
        }
    }
}

/// What a copter suffers from now: the sum of its active faults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Afflictions {
    /// Per sonar: dropped, stuck at a value, or returning zero.
    pub sonar: [SonarState; 4],
    /// The IR sensor is broken.
    pub ir_failed: bool,
    /// Per motor: the thrust factor.
    pub motor_factor: [f32; 4],
    /// The battery voltage, V.
    pub battery_v: f32,
    /// The telemetry link is up.
    pub link_up: bool,
}

/// A sonar's health.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SonarState {
    /// Working.
    Ok,
    /// No answer.
    Dropout,
    /// Repeats this value, m (NaN: the value it reads next).
    Stuck(f32),
    /// Returns 0.
    Zero,
}

impl Default for Afflictions {
    fn default() -> Self {
        Afflictions {
            sonar: [SonarState::Ok; 4],
            ir_failed: false,
            motor_factor: [1.0; 4],
            battery_v: finken_core::battery::V_MAX,
            link_up: true,
        }
    }
}

impl Afflictions {
    /// The battery's factor on the motors' thrust: `(V / 12.1)^2` at a given command \[A\]
    /// (rotor speed with the voltage, thrust with its square). The firmware's compensation
    /// polynomial is this law's inverse within 0.1 % at 10.5 V, so its authors measured
    /// (or assumed) the same; the thrust table was taken at full voltage.
    pub fn battery_thrust_factor(&self) -> f32 {
        let v = self.battery_v / finken_core::battery::V_MAX;
        v * v
    }

    /// The reading the sonar delivers for a true reading `metres`; None if it does not answer.
    pub fn sonar_reading(&mut self, s: Sonar, metres: f32) -> Option<f32> {
        match &mut self.sonar[s.index()] {
            SonarState::Ok => Some(metres),
            SonarState::Dropout => None,
            SonarState::Zero => Some(0.0),
            SonarState::Stuck(v) => {
                if v.is_nan() {
                    *v = metres;
                }
                Some(*v)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: FaultKind) -> FaultSpec {
        FaultSpec {
            kind,
            copter: "a".into(),
            at_s: Some(1.0),
            random_start: None,
            duration_s: None,
            sonar: None,
            motor: None,
            factor: None,
            volts: None,
            ppm: None,
            ramp_s: None,
        }
    }

    #[test]
    fn entries_are_checked_field_by_field() {
        let ids = ["a", "b"];
        assert_eq!(
            spec(FaultKind::SonarZero).check(&ids).map_err(|e| e.0),
            Err("sonar")
        );
        assert_eq!(
            spec(FaultKind::ThrustLoss).check(&ids).map_err(|e| e.0),
            Err("motor")
        );
        assert_eq!(spec(FaultKind::IrFailure).check(&ids), Ok(()));
        let mut s = spec(FaultKind::IrFailure);
        s.copter = "c".into();
        assert_eq!(s.check(&ids).map_err(|e| e.0), Err("copter"));
        let mut s = spec(FaultKind::IrFailure);
        s.random_start = Some([1.0, 2.0]);
        assert_eq!(s.check(&ids).map_err(|e| e.0), Err("at_s"));
        let mut s = spec(FaultKind::MotorLoss);
        s.motor = Some(4);
        assert_eq!(s.check(&ids).map_err(|e| e.0), Err("motor"));
    }

    #[test]
    fn random_faults_are_seeded_and_inside_their_span() {
        let mut s = spec(FaultKind::LinkLoss);
        s.at_s = None;
        s.random_start = Some([10.0, 20.0]);
        s.copter = "random".into();
        let ids = ["a", "b", "c"];
        let f = Fault::resolve(&s, 0, &ids, 7);
        assert_eq!(f, Fault::resolve(&s, 0, &ids, 7));
        assert!((10.0..=20.0).contains(&f.start_s));
        let starts: Vec<f64> = (0..50)
            .map(|k| Fault::resolve(&s, 0, &ids, k).start_s)
            .collect();
        assert!(starts.iter().any(|t| *t < 15.0) && starts.iter().any(|t| *t > 15.0));
        let copters: Vec<u32> = (0..50)
            .map(|k| Fault::resolve(&s, 0, &ids, k).copter)
            .collect();
        assert!((0..3).all(|c| copters.contains(&c)));
    }

    #[test]
    fn the_firmwares_battery_compensation_is_the_inverse_square_of_the_voltage() {
        // the firmware's polynomial at 10.5 V is (12.1 / 10.5)^2 within 0.1 %: the V^2 law
        // finken's motors follow [A]
        let f = finken_core::battery::compensation_factor(10.5);
        let a = Afflictions {
            battery_v: 10.5,
            ..Afflictions::default()
        };
        assert!((f * a.battery_thrust_factor() - 1.0).abs() < 1e-3, "{f}");
    }

    #[test]
    fn a_ramped_sag_falls_linearly() {
        let mut s = spec(FaultKind::BatterySag);
        s.volts = Some(10.5);
        s.ramp_s = Some(10.0);
        let f = Fault::resolve(&s, 0, &["a"], 0);
        assert_eq!(f.volts_at(1.0), 12.1);
        assert!((f.volts_at(6.0) - 11.3).abs() < 1e-5);
        assert_eq!(f.volts_at(30.0), 10.5);
    }
}
