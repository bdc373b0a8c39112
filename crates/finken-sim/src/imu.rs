//! The IMU as the copter's telemetry reports it (Aspirin 2.1 class, model section 3 of the
//! sensors issue): attitude from the AHRS, body rates and accelerations, each with white
//! noise. \[A\] rates 0.1 deg/s (MPU-6000 noise density 0.005 deg/s/sqrt(Hz) over a 400 Hz
//! band), accelerations 0.02 m/s^2 (400 ug/sqrt(Hz)), attitude 0.1 degrees.
//!
//! The flight software reads the attitude and the rates every step; the accelerations only
//! reach telemetry and logs. Their noise is therefore drawn when they are read: the draws
//! are a pure function of the step's counter, so the numbers are the same as if they had
//! been drawn with the others, at two fifths less cost per step.

use finken_core::rng::{NO_SONAR, Purpose, Stream};

/// Rate noise, rad/s.
pub const RATE_NOISE: f32 = 0.1 * core::f32::consts::PI / 180.0;
/// Acceleration noise, m/s^2.
pub const ACCEL_NOISE: f32 = 0.02;
/// Attitude noise, rad.
pub const ATTITUDE_NOISE: f32 = 0.1 * core::f32::consts::PI / 180.0;

/// Box-Muller pairs drawn per sample: nine normal numbers (the tenth is unused).
const PAIRS: u64 = 5;

/// One sample as the IMU keeps it: the noisy attitude and rates, the noise-free
/// acceleration, and the counter of the sample's first draw.
#[derive(Debug, Clone, Copy)]
struct Sample {
    attitude: [f32; 3],
    rates: [f32; 3],
    accel: [f32; 3],
    k: u64,
}

/// The noise source of one copter's IMU, and its latest sample.
#[derive(Debug, Clone, Copy)]
pub struct Imu {
    stream: Stream,
    k: u64,
    last: Option<Sample>,
}

impl Imu {
    /// The IMU of copter `copter`.
    pub fn new(seed: u64, copter: u32) -> Self {
        Imu {
            stream: Stream::new(seed, copter, NO_SONAR, Purpose::IMU_NOISE),
            k: 0,
            last: None,
        }
    }

    /// Takes a sample of the true attitude (Euler angles, rad), body rates (rad/s) and
    /// specific force (m/s^2): returns the attitude and rates with their noise (normal
    /// numbers 0-2 and 3-5 of the sample's five Box-Muller pairs) and keeps the sample for
    /// [`Imu::output`].
    pub fn sample(
        &mut self,
        attitude: [f32; 3],
        rates: [f32; 3],
        accel: [f32; 3],
    ) -> ([f32; 3], [f32; 3]) {
        let [a, b] = self.stream.normal_pair_f32(self.k);
        let [c, d] = self.stream.normal_pair_f32(self.k + 1);
        let [e, f] = self.stream.normal_pair_f32(self.k + 2);
        let noisy = |v: [f32; 3], n: [f32; 3], sigma: f32| -> [f32; 3] {
            core::array::from_fn(|i| v[i] + sigma * n[i])
        };
        let attitude = noisy(attitude, [a, b, c], ATTITUDE_NOISE);
        let rates = noisy(rates, [d, e, f], RATE_NOISE);
        self.last = Some(Sample {
            attitude,
            rates,
            accel,
            k: self.k,
        });
        self.k += PAIRS;
        (attitude, rates)
    }

    /// The latest sample as telemetry reports it: attitude (roll, pitch, yaw), body rates,
    /// specific force, each with its noise (the acceleration's from normal numbers 6-8 of
    /// the sample's draws); zeros before the first sample.
    pub fn output(&self) -> [[f32; 3]; 3] {
        let Some(Sample {
            attitude,
            rates,
            accel,
            k,
        }) = self.last
        else {
            return [[0.0; 3]; 3];
        };
        let [g, h] = self.stream.normal_pair_f32(k + 3);
        let [i, _] = self.stream.normal_pair_f32(k + 4);
        let n = [g, h, i];
        let accel = core::array::from_fn(|j| accel[j] + ACCEL_NOISE * n[j]);
        [attitude, rates, accel]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_is_the_streams_draws_in_order() {
        let mut imu = Imu::new(3, 7);
        let s = Stream::new(3, 7, NO_SONAR, Purpose::IMU_NOISE);
        assert_eq!(imu.output(), [[0.0; 3]; 3]);
        for step in 0..3u64 {
            let (att, rates) = imu.sample([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [0.0, 0.0, 9.81]);
            let n: Vec<f32> = (0..5)
                .flat_map(|p| s.normal_pair_f32(step * 5 + p))
                .collect();
            for i in 0..3 {
                assert_eq!(att[i], [0.1, 0.2, 0.3][i] + ATTITUDE_NOISE * n[i]);
                assert_eq!(rates[i], [1.0, 2.0, 3.0][i] + RATE_NOISE * n[3 + i]);
            }
            let out = imu.output();
            assert_eq!(out[0], att);
            assert_eq!(out[1], rates);
            for i in 0..3 {
                assert_eq!(out[2][i], [0.0, 0.0, 9.81][i] + ACCEL_NOISE * n[6 + i]);
            }
            // reading twice gives the same numbers
            assert_eq!(imu.output(), out);
        }
    }
}
