//! Sonar filters: the firmware's, a consistency check, and a gated Kalman filter.

use crate::num::{clamp_nan, finite_or};
use crate::param::{self, ParamError};
use crate::sonar::{Sonar, SonarArray};

/// Lower clamp of the firmware filter, cm (firmware-facts, finken_sonar_filter.c).
pub const FIRMWARE_MIN_CM: i32 = 20;
/// Upper clamp of the firmware filter, cm; also the sonar maximum of the paper (3 m).
pub const FIRMWARE_MAX_CM: i32 = 300;
/// The firmware's goal distance that caps the difference signals, cm
/// (SONAR_DIFF_GOAL_DIST, firmware-facts).
pub const DIFF_GOAL_CM: i32 = 120;
/// Samples averaged by the firmware filter.
pub const FIRMWARE_AVERAGE: usize = 3;
const _: () = assert!(
    FIRMWARE_AVERAGE == 3,
    "the history array below holds 3 samples"
);

/// A raw reading in metres to the whole centimetres the I2C answer carries. Non-finite
/// and negative readings become 0, which is what a failed fetch returns.
pub fn to_whole_cm(reading_m: f32) -> i32 {
    let cm = libm::roundf(finite_or(reading_m, 0.0) * 100.0);
    clamp_nan(cm, 0.0, 65_535.0, 0.0) as i32
}

/// The firmware's sonar filter for all four sonars: each value clamped to [20, 300] cm in
/// whole centimetres, then averaged over its last 3 samples with integer division. A failed
/// fetch (0) therefore reads as 20 cm. Readings start at 300 cm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C)]
pub struct FirmwareSonarFilter {
    history_cm: [[i32; 3]; 4],
    next: [u8; 4],
}

impl Default for FirmwareSonarFilter {
    fn default() -> Self {
        Self::new()
    }
}

impl FirmwareSonarFilter {
    /// A filter whose history is full of 300 cm, as the firmware starts.
    pub const fn new() -> Self {
        FirmwareSonarFilter {
            history_cm: [[FIRMWARE_MAX_CM; FIRMWARE_AVERAGE]; 4],
            next: [0; 4],
        }
    }

    /// Adds a raw reading of one sonar (metres; NaN or 0 = failed fetch) and returns the
    /// filtered value of that sonar in metres.
    pub fn push(&mut self, sonar: Sonar, reading_m: f32) -> f32 {
        let i = sonar.index();
        let cm = to_whole_cm(reading_m).clamp(FIRMWARE_MIN_CM, FIRMWARE_MAX_CM);
        let slot = self.next[i] as usize % FIRMWARE_AVERAGE;
        self.history_cm[i][slot] = cm;
        self.next[i] = ((slot + 1) % FIRMWARE_AVERAGE) as u8;
        self.value_cm(sonar) as f32 / 100.0
    }

    /// The filtered value of one sonar in whole centimetres.
    pub fn value_cm(&self, sonar: Sonar) -> i32 {
        let h = &self.history_cm[sonar.index()];
        (h[0] + h[1] + h[2]) / FIRMWARE_AVERAGE as i32
    }

    /// The filtered values of all four sonars, metres.
    pub fn values(&self) -> SonarArray<f32> {
        let mut out = SonarArray::splat(0.0);
        for s in Sonar::ALL {
            out[s] = self.value_cm(s) as f32 / 100.0;
        }
        out
    }

    /// The firmware's difference signals in metres: `x = min(back, 1.2) - min(front, 1.2)`,
    /// `y = min(right, 1.2) - min(left, 1.2)`, computed in whole centimetres as the firmware
    /// does.
    pub fn differences(&self) -> [f32; 2] {
        let c = |s| self.value_cm(s).min(DIFF_GOAL_CM);
        let x = c(Sonar::Back) - c(Sonar::Front);
        let y = c(Sonar::Right) - c(Sonar::Left);
        [x as f32 / 100.0, y as f32 / 100.0]
    }
}

/// The firmware's difference signals from any four filtered readings (metres), each capped
/// at the 1.2 m goal distance. Non-finite readings count as "nothing seen" (the cap).
pub fn capped_differences(readings: &SonarArray<f32>) -> [f32; 2] {
    let cap = DIFF_GOAL_CM as f32 / 100.0;
    let c = |s| clamp_nan(readings[s], 0.0, cap, cap);
    [
        c(Sonar::Back) - c(Sonar::Front),
        c(Sonar::Right) - c(Sonar::Left),
    ]
}

/// Consistency check of consecutive readings (the comparison half of EERUF, model
/// section 4): a reading is passed on only if it is within `tolerance` of the reading
/// before it; otherwise the last passed value is held. An isolated outlier is therefore
/// dropped, and a real step is followed one sample late.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct ConsistencyCheck {
    tolerance: f32,
    last_raw: f32,
    output: f32,
    primed: bool,
}

impl ConsistencyCheck {
    /// The model's tolerance, 5 cm (model section 4).
    pub const DEFAULT_TOLERANCE: f32 = 0.05;

    /// A check with `tolerance` in metres, which is to output `initial` until it has
    /// seen a reading.
    pub fn new(tolerance: f32, initial: f32) -> Result<Self, ParamError> {
        param::positive("tolerance", tolerance)?;
        let initial = param::finite("initial", initial)?;
        Ok(ConsistencyCheck {
            tolerance,
            last_raw: initial,
            output: initial,
            primed: false,
        })
    }

    /// Adds a reading (metres; non-finite readings are ignored) and returns the output.
    pub fn push(&mut self, reading: f32) -> f32 {
        if !reading.is_finite() {
            return self.output;
        }
        if !self.primed || libm::fabsf(reading - self.last_raw) <= self.tolerance {
            self.output = reading;
            self.primed = true;
        }
        self.last_raw = reading;
        self.output
    }

    /// The current output.
    pub fn output(&self) -> f32 {
        self.output
    }
}

/// Parameters of [`SonarKalman`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct KalmanParams {
    /// Measurement noise standard deviation, m. \[A\] 2 cm: the datasheet's 1 cm noise plus
    /// quantisation and foil motion (model section 1).
    pub sigma_meas: f32,
    /// Process noise as a variance rate, m^2/s (random-walk model). \[A\] 0.05 m^2/s: a copter
    /// drifting at up to about 0.5 m/s relative to a wall.
    pub process_var_rate: f32,
    /// Innovation gate in standard deviations (model section 4: 3).
    pub gate_sigmas: f32,
    /// After this many consecutive rejections the filter re-initialises on the reading, so
    /// that a real step is followed. \[A\] 3.
    pub max_rejects: u32,
    /// Readings are clamped to `[min_range, max_range]` metres on output.
    pub min_range: f32,
    /// Upper output clamp, metres.
    pub max_range: f32,
}

impl Default for KalmanParams {
    fn default() -> Self {
        KalmanParams {
            sigma_meas: 0.02,
            process_var_rate: 0.05,
            gate_sigmas: 3.0,
            max_rejects: 3,
            min_range: 0.20,
            max_range: 7.65,
        }
    }
}

/// A one-state Kalman filter on one sonar's distance with a 3-sigma innovation gate that
/// rejects crosstalk outliers (model section 4).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct SonarKalman {
    params: KalmanParams,
    x: f32,
    p: f32,
    rejects: u32,
    primed: bool,
}

/// What the Kalman filter did with a reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum KalmanOutcome {
    /// The reading updated the estimate.
    Accepted = 0,
    /// The reading failed the gate and was ignored.
    Rejected = 1,
    /// Too many rejections in a row: the filter restarted from the reading.
    Reset = 2,
    /// The reading was not finite and was ignored.
    Missing = 3,
}

impl SonarKalman {
    /// A filter with these parameters; refuses non-finite or non-positive ones.
    pub fn new(params: KalmanParams) -> Result<Self, ParamError> {
        param::positive("sigma_meas", params.sigma_meas)?;
        param::non_negative("process_var_rate", params.process_var_rate)?;
        param::positive("gate_sigmas", params.gate_sigmas)?;
        param::positive("min_range", params.min_range)?;
        param::positive("max_range", params.max_range)?;
        if params.max_range <= params.min_range {
            return Err(ParamError {
                field: "max_range",
                reason: "must exceed min_range",
            });
        }
        Ok(SonarKalman {
            params,
            x: params.max_range,
            p: 1.0,
            rejects: 0,
            primed: false,
        })
    }

    /// Predicts `dt` seconds ahead and updates with `reading` (metres). Returns the estimate
    /// (clamped to the range) and what happened to the reading.
    pub fn push(&mut self, reading: f32, dt: f32) -> (f32, KalmanOutcome) {
        let dt = clamp_nan(dt, 0.0, 10.0, 0.0);
        let pr = &self.params;
        let r = pr.sigma_meas * pr.sigma_meas;
        if !reading.is_finite() {
            self.p = (self.p + pr.process_var_rate * dt).min(1.0e3);
            return (self.estimate(), KalmanOutcome::Missing);
        }
        let z = clamp_nan(reading, pr.min_range, pr.max_range, pr.max_range);
        if !self.primed {
            self.x = z;
            self.p = r;
            self.primed = true;
            return (self.estimate(), KalmanOutcome::Reset);
        }
        self.p = (self.p + pr.process_var_rate * dt).min(1.0e3);
        let s = self.p + r;
        let innovation = z - self.x;
        let outcome = if libm::fabsf(innovation) > pr.gate_sigmas * libm::sqrtf(s) {
            self.rejects += 1;
            if self.rejects > pr.max_rejects {
                self.x = z;
                self.p = r;
                self.rejects = 0;
                KalmanOutcome::Reset
            } else {
                KalmanOutcome::Rejected
            }
        } else {
            let k = self.p / s;
            self.x += k * innovation;
            self.p *= 1.0 - k;
            self.rejects = 0;
            KalmanOutcome::Accepted
        };
        (self.estimate(), outcome)
    }

    /// The current estimate, metres.
    pub fn estimate(&self) -> f32 {
        clamp_nan(
            self.x,
            self.params.min_range,
            self.params.max_range,
            self.params.max_range,
        )
    }

    /// The current estimate's variance, m^2.
    pub fn variance(&self) -> f32 {
        self.p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn firmware_filter_clamps_and_averages_in_whole_cm() {
        let mut f = FirmwareSonarFilter::new();
        // start at 300; one 1.00 m reading: (300 + 300 + 100) / 3 = 233 cm
        assert_eq!(f.push(Sonar::Front, 1.0), 2.33);
        // 0.999 m rounds to 100 cm; (300 + 100 + 100) / 3 = 166 (integer division)
        assert_eq!(f.push(Sonar::Front, 0.999), 1.66);
        // a failed fetch (0) reads as 20 cm: (100 + 100 + 20) / 3 = 73
        assert_eq!(f.push(Sonar::Front, 0.0), 0.73);
        // NaN is a failed fetch too: (20 + 100 + 20) / 3 = 46
        assert_eq!(f.push(Sonar::Front, f32::NAN), 0.46);
        // 7.65 m clamps to 300
        let mut g = FirmwareSonarFilter::new();
        for _ in 0..3 {
            g.push(Sonar::Back, 7.65);
        }
        assert_eq!(g.value_cm(Sonar::Back), 300);
        assert_eq!(g.value_cm(Sonar::Left), 300);
    }

    #[test]
    fn differences_are_capped_at_the_goal_distance() {
        let mut f = FirmwareSonarFilter::new();
        for _ in 0..3 {
            f.push(Sonar::Front, 0.5);
            f.push(Sonar::Back, 2.5);
            f.push(Sonar::Right, 1.0);
            f.push(Sonar::Left, 3.0);
        }
        // x = min(250, 120) - min(50, 120) = 70 cm; y = 100 - 120 = -20 cm
        assert_eq!(f.differences(), [0.70, -0.20]);
        let r = SonarArray::new(0.5, 1.0, 2.5, 3.0);
        let d = capped_differences(&r);
        assert!((d[0] - 0.70).abs() < 1e-6 && (d[1] + 0.20).abs() < 1e-6);
    }

    #[test]
    fn consistency_check_drops_a_single_outlier_and_follows_a_step() {
        let mut c = ConsistencyCheck::new(ConsistencyCheck::DEFAULT_TOLERANCE, 3.0).unwrap();
        for _ in 0..5 {
            assert_eq!(c.push(2.0), 2.0);
        }
        assert_eq!(c.push(1.0), 2.0, "outlier passed");
        assert_eq!(c.push(2.0), 2.0, "recovery");
        assert_eq!(c.push(2.01), 2.01);
        // a real step to 1.5 m is followed one sample late
        assert_eq!(c.push(1.5), 2.01);
        assert_eq!(c.push(1.5), 1.5);
    }

    #[test]
    fn kalman_gate_rejects_a_single_outlier_and_follows_a_step() {
        let mut k = SonarKalman::new(KalmanParams::default()).unwrap();
        for _ in 0..20 {
            k.push(2.0, 0.2);
        }
        let (est, outcome) = k.push(1.0, 0.2);
        assert_eq!(outcome, KalmanOutcome::Rejected);
        assert!((est - 2.0).abs() < 1e-3);
        let (_, outcome) = k.push(2.0, 0.2);
        assert_eq!(outcome, KalmanOutcome::Accepted);
        // a real step of -0.5 m is followed within max_rejects + 1 = 4 samples: the gate
        // widens while the prediction's variance grows, or the filter restarts
        let mut followed_at = None;
        for i in 1..=10 {
            let (est, _) = k.push(1.5, 0.2);
            if (est - 1.5).abs() < 0.01 {
                followed_at = Some(i);
                break;
            }
        }
        assert!(followed_at.is_some_and(|i| i <= 4), "{followed_at:?}");
    }
}
