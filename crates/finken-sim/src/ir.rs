//! The Sharp GP2Y0A60SZ IR height sensor (model section 5): a ray down the body, the slant
//! range mapped to ADC counts through the FINken table, refreshed every 16.5 ms with a
//! per-unit random phase and held in between, voltage noise (so distance noise grows with
//! range), a per-unit gain spread, and the fold-back below 10 cm.

use finken_core::ir::metres_to_adc;
use finken_core::rng::{NO_SONAR, Purpose, Stream};
use serde::{Deserialize, Serialize};

/// The sensor's refresh period, us (about 60 Hz: 16.5 ms, datasheet).
pub const REFRESH_US: u64 = 16_500;
/// Below this the output folds back, m (datasheet).
pub const FOLD_BACK_M: f32 = 0.10;
/// ADC counts per millivolt: 12 bits over 3.3 V.
pub const COUNTS_PER_MV: f32 = 4096.0 / 3300.0;

/// IR sensor parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IrParams {
    /// Voltage noise, mV (model: 10-20; \[A\] 15).
    pub noise_mv: f32,
    /// Unit gain spread: each unit's gain is uniform in 1 +- this (model: 10 %).
    pub gain_spread: f32,
}

impl Default for IrParams {
    fn default() -> Self {
        IrParams {
            noise_mv: 15.0,
            gain_spread: 0.10,
        }
    }
}

/// One unit's state.
#[derive(Debug, Clone, Copy)]
pub struct IrSensor {
    params: IrParams,
    gain: f32,
    next_refresh_us: u64,
    held: f32,
    stream: Stream,
    k: u64,
}

impl IrSensor {
    /// The sensor of copter `copter`.
    pub fn new(params: IrParams, seed: u64, copter: u32) -> Self {
        let stream = Stream::new(seed, copter, NO_SONAR, Purpose::IR_NOISE);
        let gain = 1.0 + params.gain_spread * (2.0 * stream.unit_f32(0) - 1.0);
        let phase = stream.up_to(1, REFRESH_US - 1);
        IrSensor {
            params,
            gain,
            next_refresh_us: phase,
            held: f32::NAN,
            stream,
            k: 2,
        }
    }

    /// The distance the sensor's optics see for a true range (fold-back mirrors ranges
    /// below 10 cm about the peak of the curve \[A\]); None (no return) reads as far away.
    pub fn apparent(range: Option<f32>) -> f32 {
        match range {
            None => 10.0,
            Some(d) if d < FOLD_BACK_M => 2.0 * FOLD_BACK_M - d.max(0.0),
            Some(d) => d,
        }
    }

    /// Whether a read at `now_us` takes a new sample (else it returns the held output and
    /// ignores the range).
    pub fn due(&self, now_us: u64) -> bool {
        now_us >= self.next_refresh_us || self.held.is_nan()
    }

    /// The ADC counts at world time `now_us` for the current true slant range.
    pub fn read(&mut self, now_us: u64, range: Option<f32>) -> f32 {
        if self.due(now_us) {
            while self.next_refresh_us <= now_us {
                self.next_refresh_us += REFRESH_US;
            }
            let counts = metres_to_adc(Self::apparent(range)) * self.gain;
            let noise = self.params.noise_mv * COUNTS_PER_MV * self.stream.normal_f32(self.k);
            self.k += 1;
            self.held = (counts + noise).clamp(0.0, 4095.0);
        }
        self.held
    }

    /// This unit's gain.
    pub fn gain(&self) -> f32 {
        self.gain
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use finken_core::ir::adc_to_metres;

    #[test]
    fn noise_grows_with_range_and_holds_between_refreshes() {
        let p = IrParams {
            noise_mv: 15.0,
            gain_spread: 0.0,
        };
        let spread = |d: f32| {
            let mut s = IrSensor::new(p, 3, 0);
            let v: Vec<f32> = (0..400)
                .map(|k| adc_to_metres(s.read(k * REFRESH_US, Some(d))))
                .collect();
            let m = v.iter().sum::<f32>() / v.len() as f32;
            (v.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / v.len() as f32).sqrt()
        };
        let (near, far) = (spread(0.3), spread(1.0));
        assert!(far > 2.0 * near, "sd at 0.3 m {near}, at 1.0 m {far}");
        let mut s = IrSensor::new(p, 3, 0);
        let a = s.read(0, Some(0.5));
        assert_eq!(s.read(1, Some(0.9)), a, "held between refreshes");
        assert_eq!(IrSensor::apparent(Some(0.04)), 0.16);
    }
}
