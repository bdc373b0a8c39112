//! The autopilot's inner loop: quaternion attitude stabilisation with a second-order
//! reference model and X mixing to the four motors, as on the FINken's Paparazzi
//! (firmware-facts, conf/airframes/ovgu/fink3.xml; Paparazzi's integer quaternion
//! stabilisation).
//!
//! Per axis, the feedback command in Paparazzi units (full scale `MAX_PPRZ` = 9600) is
//! `12 P q_err / 4 + 3 D rate_err / 16`, where `q_err` is the vector part of the error
//! quaternion (about half the angle), `rate_err` the reference minus the measured body rate
//! (rad/s), and 12 and 3 are Paparazzi's P and D gain prescalers. The reference model is
//! `accel = -2 zeta omega rate_ref - omega^2 err` with omega 800 deg/s and zeta 0.85; the set-point
//! is limited to 45 degrees. The airframe's feed-forward gains are not in the facts, so
//! there is no feed-forward (\[A\]).
//!
//! Mixing, motor order NE, SE, SW, NW (front-right, back-right, back-left, front-left):
//! roll {-, -, +, +}, pitch {+, -, -, +}, yaw {-, +, -, +}; each motor command is
//! `thrust + sum coef x cmd / MAX_PPRZ`, clamped to [0, 1].
//!
//! All vectors here are in Paparazzi's frames: body FRD, local NED.

use crate::num::{clamp_nan, clamp_sym};
use crate::param::{self, ParamError};

/// Paparazzi's full-scale command.
pub const MAX_PPRZ: f32 = 9600.0;
/// Paparazzi's P gain prescaler (integer quaternion stabilisation).
pub const GAIN_PRESCALER_P: f32 = 12.0;
/// Paparazzi's D gain prescaler.
pub const GAIN_PRESCALER_D: f32 = 3.0;

/// Roll, pitch and yaw mixing coefficients per motor (NE, SE, SW, NW), fink3.xml.
pub const MIX_ROLL: [f32; 4] = [-1.0, -1.0, 1.0, 1.0];
/// Pitch mixing coefficients.
pub const MIX_PITCH: [f32; 4] = [1.0, -1.0, -1.0, 1.0];
/// Yaw mixing coefficients.
pub const MIX_YAW: [f32; 4] = [-1.0, 1.0, -1.0, 1.0];

/// A unit quaternion `w + x i + y j + z k`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Quat {
    /// Scalar part.
    pub w: f32,
    /// i part.
    pub x: f32,
    /// j part.
    pub y: f32,
    /// k part.
    pub z: f32,
}

impl Quat {
    /// No rotation.
    pub const IDENTITY: Quat = Quat {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    /// The Hamilton product `self * o`.
    pub fn compose(self, o: Quat) -> Quat {
        Quat {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }

    /// The inverse of a unit quaternion.
    pub fn conj(self) -> Quat {
        Quat {
            w: self.w,
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// Normalised; a degenerate or non-finite quaternion becomes the identity.
    pub fn normalized(self) -> Quat {
        let n = libm::sqrtf(self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z);
        if !(n.is_finite() && n > 1e-6) {
            return Quat::IDENTITY;
        }
        Quat {
            w: self.w / n,
            x: self.x / n,
            y: self.y / n,
            z: self.z / n,
        }
    }

    /// The same rotation with a non-negative scalar part (the shorter way round).
    pub fn shortest(self) -> Quat {
        if self.w < 0.0 {
            Quat {
                w: -self.w,
                x: -self.x,
                y: -self.y,
                z: -self.z,
            }
        } else {
            self
        }
    }

    /// From Euler angles (roll, pitch, yaw; ZYX order as Paparazzi).
    pub fn from_euler(roll: f32, pitch: f32, yaw: f32) -> Quat {
        let (sr, cr) = libm::sincosf(roll / 2.0);
        let (sp, cp) = libm::sincosf(pitch / 2.0);
        let (sy, cy) = libm::sincosf(yaw / 2.0);
        Quat {
            w: cr * cp * cy + sr * sp * sy,
            x: sr * cp * cy - cr * sp * sy,
            y: cr * sp * cy + sr * cp * sy,
            z: cr * cp * sy - sr * sp * cy,
        }
    }

    /// Euler angles (roll, pitch, yaw; ZYX).
    pub fn to_euler(self) -> [f32; 3] {
        let q = self;
        let roll = libm::atan2f(
            2.0 * (q.w * q.x + q.y * q.z),
            1.0 - 2.0 * (q.x * q.x + q.y * q.y),
        );
        let sp = clamp_nan(2.0 * (q.w * q.y - q.z * q.x), -1.0, 1.0, 0.0);
        let pitch = libm::asinf(sp);
        let yaw = libm::atan2f(
            2.0 * (q.w * q.z + q.x * q.y),
            1.0 - 2.0 * (q.y * q.y + q.z * q.z),
        );
        [roll, pitch, yaw]
    }

    /// Integrates the body rate `omega` (rad/s) over `dt`.
    pub fn integrate(self, omega: [f32; 3], dt: f32) -> Quat {
        let [p, q, r] = omega;
        let dq = Quat {
            w: 0.0,
            x: p * dt / 2.0,
            y: q * dt / 2.0,
            z: r * dt / 2.0,
        };
        let d = self.compose(dq);
        Quat {
            w: self.w + d.w,
            x: self.x + d.x,
            y: self.y + d.y,
            z: self.z + d.z,
        }
        .normalized()
    }
}

/// Gains of the attitude loop; the defaults are fink3.xml's.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AttitudeGains {
    /// P gains, roll, pitch, yaw (650, 650, 4000).
    pub p: [f32; 3],
    /// D gains, roll, pitch, yaw (300, 300, 350).
    pub d: [f32; 3],
    /// Reference model natural frequency, rad/s (800 deg/s).
    pub ref_omega: f32,
    /// Reference model damping (0.85).
    pub ref_zeta: f32,
    /// Largest roll/pitch set-point, rad (45 degrees).
    pub max_setpoint: f32,
}

impl Default for AttitudeGains {
    fn default() -> Self {
        AttitudeGains {
            p: [650.0, 650.0, 4000.0],
            d: [300.0, 300.0, 350.0],
            ref_omega: 800.0f32.to_radians(),
            ref_zeta: 0.85,
            max_setpoint: 45.0f32.to_radians(),
        }
    }
}

/// The attitude loop state: the reference attitude and rate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct AttitudeLoop {
    gains: AttitudeGains,
    ref_quat: Quat,
    ref_rate: [f32; 3],
}

impl AttitudeLoop {
    /// A loop whose reference starts at `attitude` (NED to body).
    pub fn new(gains: AttitudeGains, attitude: Quat) -> Result<Self, ParamError> {
        for (i, v) in gains.p.iter().chain(gains.d.iter()).enumerate() {
            param::finite(if i < 3 { "p" } else { "d" }, *v)?;
        }
        param::positive("ref_omega", gains.ref_omega)?;
        param::positive("ref_zeta", gains.ref_zeta)?;
        param::positive("max_setpoint", gains.max_setpoint)?;
        Ok(AttitudeLoop {
            gains,
            ref_quat: attitude.normalized(),
            ref_rate: [0.0; 3],
        })
    }

    /// The reference attitude.
    pub fn reference(&self) -> Quat {
        self.ref_quat
    }

    /// One step of `dt` seconds towards the set-point (roll, pitch, yaw in rad, NED/FRD)
    /// from the measured attitude (NED to body) and body rates (rad/s, FRD). Returns the
    /// roll, pitch and yaw commands in Paparazzi units, each within +-9600.
    pub fn step(
        &mut self,
        setpoint: [f32; 3],
        attitude: Quat,
        rates: [f32; 3],
        dt: f32,
    ) -> [f32; 3] {
        let g = self.gains;
        let dt = clamp_nan(dt, 0.0, 0.1, 0.0);
        let roll = clamp_sym(setpoint[0], g.max_setpoint);
        let pitch = clamp_sym(setpoint[1], g.max_setpoint);
        let yaw = clamp_sym(setpoint[2], 4.0 * core::f32::consts::PI);
        let sp = Quat::from_euler(roll, pitch, yaw);
        // Reference model: second order towards the set-point.
        let err = self.ref_quat.conj().compose(sp).shortest();
        let w2 = g.ref_omega * g.ref_omega;
        for (i, e) in [err.x, err.y, err.z].iter().enumerate() {
            let accel = w2 * 2.0 * e - 2.0 * g.ref_zeta * g.ref_omega * self.ref_rate[i];
            self.ref_rate[i] = clamp_sym(self.ref_rate[i] + accel * dt, 20.0);
        }
        self.ref_quat = self.ref_quat.integrate(self.ref_rate, dt);
        // Feedback.
        let att = attitude.normalized();
        let q_err = att.conj().compose(self.ref_quat).shortest();
        let q_err = [q_err.x, q_err.y, q_err.z];
        let mut cmd = [0.0f32; 3];
        for i in 0..3 {
            let rate = clamp_sym(rates[i], 100.0);
            let p = GAIN_PRESCALER_P * g.p[i] * q_err[i] / 4.0;
            let d = GAIN_PRESCALER_D * g.d[i] * (self.ref_rate[i] - rate) / 16.0;
            cmd[i] = clamp_sym(p + d, MAX_PPRZ);
        }
        cmd
    }
}

/// X mixing: motor commands in [0, 1] (NE, SE, SW, NW) from the collective `thrust` in
/// [0, 1] and the roll, pitch, yaw commands in Paparazzi units.
pub fn mix(thrust: f32, cmd: [f32; 3]) -> [f32; 4] {
    let t = clamp_nan(thrust, 0.0, 1.0, 0.0);
    let c = [
        clamp_sym(cmd[0], MAX_PPRZ),
        clamp_sym(cmd[1], MAX_PPRZ),
        clamp_sym(cmd[2], MAX_PPRZ),
    ];
    core::array::from_fn(|i| {
        let m = t + (MIX_ROLL[i] * c[0] + MIX_PITCH[i] * c[1] + MIX_YAW[i] * c[2]) / MAX_PPRZ;
        clamp_nan(m, 0.0, 1.0, 0.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        let q = Quat::from_euler(0.1, -0.2, 0.3);
        let [r, p, y] = q.to_euler();
        assert!((r - 0.1).abs() < 1e-5 && (p + 0.2).abs() < 1e-5 && (y - 0.3).abs() < 1e-5);
    }

    #[test]
    fn commands_push_towards_the_setpoint() {
        let mut a = AttitudeLoop::new(AttitudeGains::default(), Quat::IDENTITY).unwrap();
        let mut cmd = [0.0; 3];
        for _ in 0..40 {
            cmd = a.step([0.1, -0.1, 0.0], Quat::IDENTITY, [0.0; 3], 0.0025);
        }
        // positive roll wanted: positive roll command; negative pitch: negative. (The yaw
        // command is not zero: a ZYX roll-and-pitch set-point has a small z component.)
        assert!(
            cmd[0] > 0.0 && cmd[1] < 0.0 && cmd[2].abs() < cmd[0].abs() / 2.0,
            "{cmd:?}"
        );
        // settled reference: command = 12 x 650 / 4 x sin(0.05) ~ 97.5 (by hand)
        for _ in 0..4000 {
            cmd = a.step([0.1, 0.0, 0.0], Quat::IDENTITY, [0.0; 3], 0.0025);
        }
        let expect = 12.0 * 650.0 / 4.0 * (0.05f32).sin();
        assert!((cmd[0] - expect).abs() < 0.5, "{} vs {expect}", cmd[0]);
    }

    #[test]
    fn mixing_signs() {
        // positive roll (right side down) raises the left motors SW, NW
        let m = mix(0.5, [960.0, 0.0, 0.0]);
        assert_eq!(m, [0.4, 0.4, 0.6, 0.6]);
        // positive pitch (nose up) raises the front motors NE, NW
        let m = mix(0.5, [0.0, 960.0, 0.0]);
        assert_eq!(m, [0.6, 0.4, 0.4, 0.6]);
        let m = mix(0.99, [9600.0, 9600.0, 9600.0]);
        assert!(m.iter().all(|x| (0.0..=1.0).contains(x)));
    }
}
