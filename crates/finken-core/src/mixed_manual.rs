//! Mixed-Manual mode: the pilot flies roll and pitch, the copter holds height and yaw
//! (firmware-facts).
//!
//! Roll/pitch: `stick / 13000 x 10 degrees`, clamped to +-10 degrees. Yaw: the same scale to
//! +-20 degrees with a 1 degree dead band [A: the yaw scale is taken as 20 degrees per 13000].

use crate::Attitude;
use crate::num::clamp_sym;

/// Stick value that gives the full roll/pitch angle.
pub const STICK_FULL: f32 = 13_000.0;
/// Roll/pitch limit, degrees.
pub const ATTITUDE_LIMIT_DEG: f32 = 10.0;
/// Yaw limit, degrees.
pub const YAW_LIMIT_DEG: f32 = 20.0;
/// Yaw dead band, degrees.
pub const YAW_DEAD_BAND_DEG: f32 = 1.0;

/// The pilot's attitude from the roll and pitch sticks (RC units, +-9600 on Paparazzi).
/// NaN sticks count as centred.
pub fn pilot_attitude(roll_stick: f32, pitch_stick: f32) -> Attitude {
    let a = |s: f32| clamp_sym(s / STICK_FULL * ATTITUDE_LIMIT_DEG, ATTITUDE_LIMIT_DEG);
    Attitude::from_deg(a(roll_stick), a(pitch_stick))
}

/// The pilot's yaw command in radians from the yaw stick: zero inside the dead band.
pub fn pilot_yaw(yaw_stick: f32) -> f32 {
    let deg = clamp_sym(yaw_stick / STICK_FULL * YAW_LIMIT_DEG, YAW_LIMIT_DEG);
    if libm::fabsf(deg) < YAW_DEAD_BAND_DEG {
        0.0
    } else {
        deg.to_radians()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_clamps_and_dead_band() {
        let a = pilot_attitude(6500.0, -13_000.0);
        assert!((a.roll.to_degrees() - 5.0).abs() < 1e-5);
        assert!((a.pitch.to_degrees() + 10.0).abs() < 1e-5);
        let a = pilot_attitude(1.0e9, f32::NAN);
        assert!((a.roll.to_degrees() - 10.0).abs() < 1e-5 && a.pitch == 0.0);
        assert_eq!(pilot_yaw(600.0), 0.0); // 0.92 degrees: inside the dead band
        assert!((pilot_yaw(650.0).to_degrees() - 1.0).abs() < 1e-5);
        assert!((pilot_yaw(-1.0e6).to_degrees() + 20.0).abs() < 1e-5);
    }
}
