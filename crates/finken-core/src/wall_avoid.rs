//! The firmware's Wall-Avoid: one lead-lag controller per axis fed by capped sonar
//! differences (firmware-facts, finken_wall_avoid.c).
//!
//! Pitch comes from `x = min(back, 1.2) - min(front, 1.2)` and roll from
//! `y = min(right, 1.2) - min(left, 1.2)` (metres in, degrees out), through
//! `Kp (1 + Tv s) / (1 + T1 s)`, Tustin at 5 Hz, clamped to +-15 degrees. The pilot's RC
//! attitude is added; pilot input that opposes the correction is meant to be scaled down
//! between the guard (0.84 m) and free (1.08 m) distances, but a unit mix in the firmware
//! makes that factor always 0 (`faithful_bug`). With the bypass switch (RC AUX3 < 0) the
//! pilot's attitude passes through unchanged.

use crate::Attitude;
use crate::discrete::FirstOrder;
use crate::num::{clamp_nan, clamp_sym};
use crate::param::{self, ParamError};
use crate::sonar::{Sonar, SonarArray};
use crate::sonar_filter::{DIFF_GOAL_CM, capped_differences};

/// Parameters of [`WallAvoid`]; the defaults are the firmware's.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct WallAvoidParams {
    /// Proportional gain, degrees per metre (firmware: 3.65).
    pub kp: f32,
    /// Lead time constant, s (firmware: 2.29).
    pub tv: f32,
    /// Lag time constant, s (firmware: 0.213).
    pub t1: f32,
    /// Sample period, s (firmware: 0.2, i.e. 5 Hz).
    pub period: f32,
    /// Clamp of the correction, degrees (firmware: 15).
    pub limit_deg: f32,
    /// Reproduce the firmware's always-zero scaling of opposing pilot input (default true,
    /// as the firmware flies).
    pub faithful_bug: bool,
}

impl Default for WallAvoidParams {
    fn default() -> Self {
        WallAvoidParams {
            kp: 3.65,
            tv: 2.29,
            t1: 0.213,
            period: 0.2,
            limit_deg: 15.0,
            faithful_bug: true,
        }
    }
}

/// The guard distance: 0.7 x the 1.2 m goal (firmware-facts), metres.
pub const GUARD_M: f32 = 0.7 * DIFF_GOAL_CM as f32 / 100.0;
/// The free distance: 0.9 x the 1.2 m goal (firmware-facts), metres.
pub const FREE_M: f32 = 0.9 * DIFF_GOAL_CM as f32 / 100.0;

/// The airframe's largest attitude set-point, degrees (fink3.xml, firmware-facts): the
/// pilot's input and the sum are clamped to it.
pub const MAX_SETPOINT_DEG: f32 = 45.0;

/// The Wall-Avoid controller state (two lead-lag blocks).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct WallAvoid {
    params: WallAvoidParams,
    pitch: FirstOrder,
    roll: FirstOrder,
}

impl WallAvoid {
    /// A controller with these parameters.
    pub fn new(params: WallAvoidParams) -> Result<Self, ParamError> {
        param::positive("limit_deg", params.limit_deg)?;
        let block = FirstOrder::lead_lag(params.kp, params.tv, params.t1, params.period)?;
        Ok(WallAvoid {
            params,
            pitch: block,
            roll: block,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &WallAvoidParams {
        &self.params
    }

    /// One 5 Hz step: `readings` are the filtered sonar values (metres), `pilot` the pilot's
    /// attitude (radians), `bypass` the RC AUX3 switch. Returns the attitude set-point.
    pub fn step(&mut self, readings: &SonarArray<f32>, pilot: Attitude, bypass: bool) -> Attitude {
        let [dx, dy] = capped_differences(readings);
        let lim = self.params.limit_deg;
        let pitch_corr = clamp_sym(self.pitch.step(dx), lim);
        let roll_corr = clamp_sym(self.roll.step(dy), lim);
        let pilot_pitch = clamp_sym(pilot.pitch.to_degrees(), MAX_SETPOINT_DEG);
        let pilot_roll = clamp_sym(pilot.roll.to_degrees(), MAX_SETPOINT_DEG);
        if bypass {
            return Attitude::from_deg(pilot_roll, pilot_pitch);
        }
        // Pilot pitch < 0 flies forwards, towards the front sonar; roll > 0 to the right.
        let toward = |angle: f32, neg: Sonar, pos: Sonar| if angle < 0.0 { neg } else { pos };
        let pitch_dist = readings[toward(pilot_pitch, Sonar::Front, Sonar::Back)];
        let roll_dist = readings[toward(pilot_roll, Sonar::Left, Sonar::Right)];
        let pitch =
            pitch_corr + self.pilot_share(pilot_pitch, pitch_corr, pitch_dist) * pilot_pitch;
        let roll = roll_corr + self.pilot_share(pilot_roll, roll_corr, roll_dist) * pilot_roll;
        Attitude::from_deg(
            clamp_sym(roll, MAX_SETPOINT_DEG),
            clamp_sym(pitch, MAX_SETPOINT_DEG),
        )
    }

    /// How much of the pilot's input passes: all of it unless it opposes the correction;
    /// then 0 at the guard distance and closer, 1 at the free distance and beyond, linear in
    /// between, or always 0 with `faithful_bug`.
    fn pilot_share(&self, pilot: f32, correction: f32, distance: f32) -> f32 {
        let opposes = pilot * correction < 0.0;
        if !opposes {
            1.0
        } else if self.params.faithful_bug {
            0.0
        } else {
            clamp_nan((distance - GUARD_M) / (FREE_M - GUARD_M), 0.0, 1.0, 0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(a: Attitude) -> (f32, f32) {
        (a.roll.to_degrees(), a.pitch.to_degrees())
    }

    #[test]
    fn wall_in_front_pitches_up_to_fly_backwards() {
        let mut w = WallAvoid::new(WallAvoidParams::default()).unwrap();
        let r = SonarArray::new(0.5, 3.0, 3.0, 3.0);
        let (roll, pitch) = deg(w.step(&r, Attitude::LEVEL, false));
        assert!(pitch > 0.0 && roll == 0.0, "pitch {pitch} roll {roll}");
        // a wall on the left rolls right
        let mut w = WallAvoid::new(WallAvoidParams::default()).unwrap();
        let r = SonarArray::new(3.0, 3.0, 3.0, 0.4);
        let (roll, _) = deg(w.step(&r, Attitude::LEVEL, false));
        assert!(roll > 0.0);
    }

    #[test]
    fn step_response_against_the_continuous_lead_lag_at_5hz() {
        // A 0.1 m step of x: continuous response Kp 0.1 (1 + (Tv - T1) / T1 e^(-t / T1))
        // degrees. Tustin at T = 0.2 s (close to T1) cannot follow the fast mode in the first
        // samples; from t = 1.2 s on, the 5 Hz output is within 4 % of the continuous one
        // (the rest of the fast mode, 3.5 %, is what remains), and the steady state is
        // exactly Kp x (0.365 degrees).
        let p = WallAvoidParams::default();
        let mut w = WallAvoid::new(p).unwrap();
        let stepped = SonarArray::new(1.1, 1.2, 1.2, 1.2); // x = 1.2 - 1.1 = 0.1
        for k in 0..50 {
            let (_, pitch) = deg(w.step(&stepped, Attitude::LEVEL, false));
            let t = k as f32 * p.period;
            let exact = p.kp * 0.1 * (1.0 + (p.tv - p.t1) / p.t1 * libm::expf(-t / p.t1));
            assert!(pitch.abs() <= 15.0);
            if t >= 1.2 {
                assert!(
                    (pitch - exact).abs() / exact < 0.04,
                    "t {t}: {pitch} vs {exact}"
                );
            }
            if k == 49 {
                assert!((pitch - 0.365).abs() < 1e-3, "steady {pitch}");
            }
        }
    }

    #[test]
    fn clamp_bypass_and_pilot_input() {
        let p = WallAvoidParams::default();
        let mut w = WallAvoid::new(p).unwrap();
        let close = SonarArray::new(0.2, 3.0, 3.0, 3.0);
        let (_, pitch) = deg(w.step(&close, Attitude::LEVEL, false));
        assert!((pitch - 15.0).abs() < 1e-4, "clamped to 15, got {pitch}");
        // bypass: pure pass-through
        let pilot = Attitude::from_deg(3.0, -4.0);
        let (roll, pitch) = deg(w.step(&close, pilot, true));
        assert!((roll - 3.0).abs() < 1e-4 && (pitch + 4.0).abs() < 1e-4);
        // pilot pushing forward (pitch < 0) against the correction is cancelled (faithful)
        let mut w = WallAvoid::new(p).unwrap();
        let mid = SonarArray::new(1.0, 3.0, 3.0, 3.0);
        let (_, alone) = deg(w.step(&mid, Attitude::LEVEL, false));
        let mut w = WallAvoid::new(p).unwrap();
        let (_, with_pilot) = deg(w.step(&mid, Attitude::from_deg(0.0, -5.0), false));
        assert_eq!(alone, with_pilot);
        // without the bug, at 1.0 m (between guard 0.84 and free 1.08) the share is
        // (1.0 - 0.84) / (1.08 - 0.84) = 2/3, so -5 degrees adds -3.333 degrees
        let mut w = WallAvoid::new(WallAvoidParams {
            faithful_bug: false,
            ..p
        })
        .unwrap();
        let (_, fixed) = deg(w.step(&mid, Attitude::from_deg(0.0, -5.0), false));
        assert!(
            (fixed - (alone - 5.0 * 2.0 / 3.0)).abs() < 1e-3,
            "{fixed} vs {alone}"
        );
        // pilot input along the correction is added in full
        let mut w = WallAvoid::new(p).unwrap();
        let (_, along) = deg(w.step(&mid, Attitude::from_deg(0.0, 2.0), false));
        assert!((along - (alone + 2.0)).abs() < 1e-4);
    }
}
