//! The sonar as geometry: the nearest surface seen along the sonar's axis (`ray`), or within
//! the cone of V-REP's proximity sensor (`vrep_cone`: 30 degree cone, surfaces seen at up to
//! 45 degrees from their normal, firmware-facts); Gaussian noise, whole centimetres,
//! clamped to the MaxBotix range [20, 765] cm (model section 1).

use finken_core::Sonar;
use finken_core::rng::{Purpose, Stream};
use finken_core::sonar::maxbotix;

/// Mount offset of each sonar from the body centre along its axis, m (V-REP model: about
/// 3 cm, firmware-facts).
pub const MOUNT_OFFSET: f32 = 0.03;
/// Longest range, m.
pub const MAX_RANGE: f32 = maxbotix::MAX_CM as f32 / 100.0;

/// How a sonar sees geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GeometryModel {
    /// The piston beam and link budget of the acoustic channel (model sections 1-2).
    #[default]
    Beam,
    /// One ray along the axis.
    Ray,
    /// V-REP's proximity cone: the nearest hit over rays filling a 30 degree cone whose
    /// surface normal is within 45 degrees of the ray (firmware-facts).
    VrepCone,
}

/// Half-angle of V-REP's sonar cone, rad (30 degree cone, firmware-facts).
pub const VREP_HALF_ANGLE: f32 = 15.0 * std::f32::consts::PI / 180.0;
/// Largest angle between a V-REP ray and the surface normal it detects, rad (45 degrees).
pub const VREP_MAX_NORMAL_ANGLE: f32 = 45.0 * std::f32::consts::PI / 180.0;
/// Rays per ring of a cone.
pub const RING_RAYS: usize = 8;

/// Unit directions filling a cone of `half_angle` about +x (sensor frame: x along the axis):
/// the axis and two rings of [`RING_RAYS`] at half and full angle.
pub fn cone_directions(half_angle: f32) -> Vec<[f32; 3]> {
    let mut d = vec![[1.0, 0.0, 0.0]];
    for ring in [half_angle / 2.0, half_angle] {
        let (s, c) = ring.sin_cos();
        for k in 0..RING_RAYS {
            let phi = k as f32 * std::f32::consts::TAU / RING_RAYS as f32;
            d.push([c, s * phi.cos(), s * phi.sin()]);
        }
    }
    d
}

/// The sonar axis in the FLU body frame (finken-core's sonars are in FRD: y flips).
pub fn axis_flu(s: Sonar) -> [f32; 3] {
    let [x, y] = s.axis();
    [x, -y, 0.0]
}

/// The reading a sonar reports for a true range (None: no echo), with noise draw `k` of its
/// noise stream: metres in whole centimetres within [0.20, 7.65]. No echo reads 7.65 m.
pub fn report(range: Option<f32>, noise_sigma: f32, noise: &Stream, k: u64) -> f32 {
    let cm = match range {
        None => maxbotix::MAX_CM as f32,
        Some(r) => {
            let noisy = r + noise_sigma * noise.normal_f32(k);
            (noisy * 100.0)
                .round()
                .clamp(maxbotix::MIN_CM as f32, maxbotix::MAX_CM as f32)
        }
    };
    cm / 100.0
}

/// The noise stream of one sonar of one copter.
pub fn noise_stream(seed: u64, copter: u32, sonar: Sonar) -> Stream {
    Stream::new(seed, copter, sonar.index() as u8, Purpose::SONAR_NOISE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cone_fills_its_angle() {
        let d = cone_directions(VREP_HALF_ANGLE);
        assert_eq!(d.len(), 1 + 2 * RING_RAYS);
        for v in &d {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            assert!((n - 1.0).abs() < 1e-6);
            assert!(v[0].acos() <= VREP_HALF_ANGLE + 1e-6);
        }
    }

    #[test]
    fn clamps_and_quantises() {
        let n = noise_stream(1, 0, Sonar::Front);
        assert_eq!(report(Some(3.0), 0.0, &n, 0), 3.0);
        assert_eq!(report(Some(3.004), 0.0, &n, 0), 3.0);
        assert_eq!(report(Some(0.1), 0.0, &n, 0), 0.2);
        assert_eq!(report(None, 0.0, &n, 0), 7.65);
        assert_eq!(report(Some(10.0), 0.0, &n, 0), 7.65);
        let r = report(Some(2.0), 0.05, &n, 3);
        assert!((r - 2.0).abs() < 0.3 && ((r * 100.0).round() - r * 100.0).abs() < 1e-3);
    }
}
