//! Rotor downwash on a copter below another (model section 6; optional, off by default).
//!
//! Far below (more than 2.5 nozzle diameters) the wake of a copter is a round turbulent
//! jet: centreline speed `w_c = B U_H d / dz` with a Gaussian radial profile whose width
//! grows with `dz`; closer, the wake keeps its exit speed `U_H`. `U_H = sqrt(T / (2 rho A))`
//! from momentum theory (about 5.3 m/s per rotor for the hovering FINken). The copter below
//! loses thrust `T w / U_H` and feels the drag `1/2 rho C_D A w^2`, both downwards.
//! gym-pybullet-drones' empirical Crazyflie fit is deliberately not used (model section 6).

use serde::{Deserialize, Serialize};

/// Air density, kg/m^3.
pub const RHO: f32 = 1.204;

/// Downwash parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DownwashParams {
    /// Whether the model runs.
    pub enabled: bool,
    /// Round-jet centreline decay constant B. \[A\] 6 (classic round-jet value 5-6).
    pub decay: f32,
    /// Jet half-width growth: the Gaussian's sigma is `spread x dz`. \[A\] 0.1.
    pub spread: f32,
    /// Drag coefficient of the copter below in the vertical flow. \[A\] 1.0.
    pub drag_coefficient: f32,
    /// Its area facing the flow, m^2. \[A\] 0.02 (frame and body).
    pub drag_area: f32,
    /// Copters further apart than this (horizontally) do not interact, m.
    pub range: f32,
}

impl Default for DownwashParams {
    fn default() -> Self {
        DownwashParams {
            enabled: false,
            decay: 6.0,
            spread: 0.1,
            drag_coefficient: 1.0,
            drag_area: 0.02,
            range: 1.0,
        }
    }
}

impl DownwashParams {
    /// Exit speed of the wake of a copter whose rotors (total disc area `area`) carry
    /// `thrust` N.
    pub fn exit_speed(thrust: f32, area: f32) -> f32 {
        (thrust.max(0.0) / (2.0 * RHO * area.max(1e-6))).sqrt()
    }

    /// Wake speed at a point `dz` below and `r` beside a copter with exit speed `u_h` and
    /// equivalent nozzle diameter `d`, m/s (downwards).
    pub fn wake_speed(&self, u_h: f32, d: f32, dz: f32, r: f32) -> f32 {
        if dz <= 0.0 {
            return 0.0;
        }
        let sigma = (self.spread * dz).max(d / 2.0);
        let centre = if dz > 2.5 * d {
            (self.decay * u_h * d / dz).min(u_h)
        } else {
            u_h
        };
        centre * (-r * r / (2.0 * sigma * sigma)).exp()
    }

    /// The downward force on a copter of hover thrust `thrust` (its exit speed `u_h_below`)
    /// in a wake of speed `w`: thrust loss plus drag, N.
    pub fn force(&self, thrust: f32, u_h_below: f32, w: f32) -> f32 {
        let loss = (thrust * w / u_h_below.max(1e-3)).min(thrust);
        loss + 0.5 * RHO * self.drag_coefficient * self.drag_area * w * w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn momentum_theory_and_jet_decay_by_hand() {
        // one rotor of a hovering 0.35 kg FINken: T = 0.858 N, A = pi 0.0637^2 = 0.012748 m^2:
        // U_H = sqrt(0.858 / (2 x 1.204 x 0.012748)) = 5.29 m/s (model: about 6 m/s)
        let u = DownwashParams::exit_speed(0.858, std::f32::consts::PI * 0.0637 * 0.0637);
        assert!((u - 5.29).abs() < 0.02, "{u}");
        let p = DownwashParams::default();
        // 2 m below a 0.255 m equivalent nozzle: 6 x 5.29 x 0.255 / 2 = 4.05 m/s on the axis
        let w = p.wake_speed(5.29, 0.255, 2.0, 0.0);
        assert!((w - 4.047).abs() < 0.01, "{w}");
        // beside the wake: nothing; side by side (dz = 0): nothing
        assert!(p.wake_speed(5.29, 0.255, 2.0, 1.0) < 0.01);
        assert_eq!(p.wake_speed(5.29, 0.255, 0.0, 0.0), 0.0);
        // close below: the exit speed
        assert_eq!(p.wake_speed(5.29, 0.255, 0.3, 0.0), 5.29);
    }
}
