//! The IMU as the copter's telemetry reports it (Aspirin 2.1 class, model section 3 of the
//! sensors issue): attitude from the AHRS, body rates and accelerations, each with white
//! noise. \[A\] rates 0.1 deg/s (MPU-6000 noise density 0.005 deg/s/sqrt(Hz) over a 400 Hz
//! band), accelerations 0.02 m/s^2 (400 ug/sqrt(Hz)), attitude 0.1 degrees.

use finken_core::rng::{NO_SONAR, Purpose, Stream};

/// Rate noise, rad/s.
pub const RATE_NOISE: f32 = 0.1 * core::f32::consts::PI / 180.0;
/// Acceleration noise, m/s^2.
pub const ACCEL_NOISE: f32 = 0.02;
/// Attitude noise, rad.
pub const ATTITUDE_NOISE: f32 = 0.1 * core::f32::consts::PI / 180.0;

/// The noise source of one copter's IMU.
#[derive(Debug, Clone, Copy)]
pub struct Imu {
    stream: Stream,
    k: u64,
}

impl Imu {
    /// The IMU of copter `copter`.
    pub fn new(seed: u64, copter: u32) -> Self {
        Imu {
            stream: Stream::new(seed, copter, NO_SONAR, Purpose::IMU_NOISE),
            k: 0,
        }
    }

    /// Adds noise of `sigma[j]` to each component of the vector `v[j]`: nine normal
    /// numbers from five draws of the stream (Box-Muller pairs).
    pub fn noisy(&mut self, v: [[f32; 3]; 3], sigma: [f32; 3]) -> [[f32; 3]; 3] {
        let mut n = [0.0f32; 10];
        for p in 0..5 {
            let [a, b] = self.stream.normal_pair_f32(self.k + p as u64);
            n[2 * p] = a;
            n[2 * p + 1] = b;
        }
        self.k += 5;
        core::array::from_fn(|j| core::array::from_fn(|i| v[j][i] + sigma[j] * n[3 * j + i]))
    }
}
