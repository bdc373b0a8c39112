//! The copter's airframe: mass, inertia, rotors with their thrust table and motor lag,
//! drag, and its colliders.
//!
//! Frames: the simulator's body frame is FLU (x forward, y left, z up) in a z-up world;
//! finken-core and the autopilot use Paparazzi's FRD body frame and NED. [`frd_from_flu`]
//! converts. Rotors (Paparazzi order NE, SE, SW, NW = front-right, back-right, back-left,
//! front-left) sit at (+-0.1, +-0.1) m.

use serde::{Deserialize, Serialize};

/// Per-motor thrust table of the CoppeliaSim plugin (firmware-facts): command -> N.
pub const THRUST_TABLE: [(f32, f32); 6] = [
    (0.0, 0.0),
    (0.5, 0.92),
    (0.65, 1.13),
    (0.75, 1.44),
    (0.85, 1.77),
    (1.0, 2.03),
];

/// Standard gravity, m/s^2.
pub const GRAVITY: f32 = 9.81;

/// The airframe preset of a copter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Airframe {
    /// The CoppeliaSim scene's copter: 0.25 kg body + 4 x 0.025 kg rotors = 0.35 kg, the
    /// paper's 350 g (firmware-facts).
    #[default]
    Coppeliasim,
    /// FINken3 as weighed: 214 g body + 4 x 25 g motors + 82 g battery, about 0.40 kg.
    Finken3,
}

/// Physical parameters of an airframe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirframeParams {
    /// Total mass, kg.
    pub mass: f32,
    /// Mass of each motor with its propeller, kg (25 g, firmware-facts).
    pub motor_mass: f32,
    /// Rotor position along x and y, m (the CoppeliaSim scene's (+-0.1, +-0.1)).
    pub arm: f32,
    /// Rotor diameter, m (0.1274: 5 inch props).
    pub rotor_diameter: f32,
    /// Central body as a box, full size, m. \[A\] 0.10 x 0.10 x 0.05 (Lisa/MX, battery).
    pub body_size: [f32; 3],
    /// First-order motor time constant, s. \[A\] 0.02 s, typical of 18xx-size brushless motors
    /// with 5 inch props. finken's first guess was 0.05 s; at that lag the fink3 yaw loop
    /// (P 4000, D 350 on this thrust table) has negative effective damping: with
    /// P_eff = 0.046 N m/rad, D_eff = 1.0e-3 N m s/rad and I_zz = 2.4e-3 kg m^2 it rings at
    /// 4.4 rad/s with zeta = 0.047, and a lag tau removes about omega tau / 2 = 0.11 of it. The
    /// real copter's motor lag has not been measured; it decides whether the yaw loop holds.
    pub motor_tau: f32,
    /// Yaw reaction torque per newton of thrust, m. \[A\] 0.01 m (C_Q D / C_T of a 5x3 prop).
    pub yaw_torque_per_newton: f32,
    /// Linear drag, N per m/s. \[A\] 0.1 (rotor induced drag of a small quadrotor).
    pub linear_drag: f32,
    /// Angular drag, N m per rad/s. \[A\] 5e-4.
    pub angular_drag: f32,
}

impl Airframe {
    /// Its parameters.
    pub fn params(self) -> AirframeParams {
        let base = AirframeParams {
            mass: 0.35,
            motor_mass: 0.025,
            arm: 0.1,
            rotor_diameter: 0.1274,
            body_size: [0.10, 0.10, 0.05],
            motor_tau: 0.02,
            yaw_torque_per_newton: 0.01,
            linear_drag: 0.1,
            angular_drag: 5.0e-4,
        };
        match self {
            Airframe::Coppeliasim => base,
            Airframe::Finken3 => AirframeParams { mass: 0.40, ..base },
        }
    }

    /// Radius of the copter's footprint (rotor centre plus rotor radius), m.
    pub fn radius(self) -> f32 {
        let p = self.params();
        p.arm * std::f32::consts::SQRT_2 + p.rotor_diameter / 2.0
    }
}

impl AirframeParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.mass.is_finite() && self.mass > 4.0 * self.motor_mass) {
            return Err(format!(
                "mass {} kg must exceed the four motors' {} kg",
                self.mass,
                4.0 * self.motor_mass
            ));
        }
        let hover = self.mass * GRAVITY / 4.0;
        if hover >= THRUST_TABLE[THRUST_TABLE.len() - 1].1 {
            return Err(format!(
                "a mass of {} kg cannot hover on the thrust table (max 2.03 N per motor)",
                self.mass
            ));
        }
        Ok(())
    }

    /// Principal inertia (FLU body axes), kg m^2: the body box plus the four motors as point
    /// masses.
    pub fn inertia(&self) -> [f32; 3] {
        let mb = self.mass - 4.0 * self.motor_mass;
        let [a, b, c] = self.body_size;
        let r2 = self.arm * self.arm;
        let mm = self.motor_mass;
        [
            mb * (b * b + c * c) / 12.0 + 4.0 * mm * r2,
            mb * (a * a + c * c) / 12.0 + 4.0 * mm * r2,
            mb * (a * a + b * b) / 12.0 + 4.0 * mm * 2.0 * r2,
        ]
    }

    /// Rotor positions in the FLU body frame, Paparazzi order NE, SE, SW, NW.
    pub fn rotor_positions(&self) -> [[f32; 3]; 4] {
        let a = self.arm;
        [[a, -a, 0.0], [-a, -a, 0.0], [-a, a, 0.0], [a, a, 0.0]]
    }

    /// The motor command at which four rotors carry the copter's weight.
    pub fn hover_command(&self) -> f32 {
        command_for_thrust(self.mass * GRAVITY / 4.0)
    }
}

/// Thrust of one rotor at a motor command in [0, 1], N, linear between table points.
pub fn thrust_of_command(cmd: f32) -> f32 {
    let c = if cmd.is_nan() {
        0.0
    } else {
        cmd.clamp(0.0, 1.0)
    };
    for w in THRUST_TABLE.windows(2) {
        let ((c0, f0), (c1, f1)) = (w[0], w[1]);
        if c <= c1 {
            return f0 + (c - c0) / (c1 - c0) * (f1 - f0);
        }
    }
    THRUST_TABLE[THRUST_TABLE.len() - 1].1
}

/// The command that gives `thrust` N (the inverse of [`thrust_of_command`]).
pub fn command_for_thrust(thrust: f32) -> f32 {
    let f = thrust.clamp(0.0, THRUST_TABLE[THRUST_TABLE.len() - 1].1);
    for w in THRUST_TABLE.windows(2) {
        let ((c0, f0), (c1, f1)) = (w[0], w[1]);
        if f <= f1 {
            return c0 + (f - f0) / (f1 - f0) * (c1 - c0);
        }
    }
    1.0
}

/// Four first-order motors: thrust follows the table's thrust for the command with time
/// constant `tau`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motors {
    /// Current thrust of each rotor, N.
    pub thrust: [f32; 4],
}

impl Motors {
    /// Advances by `dt` towards the thrusts of `commands`. Exact discretisation of the lag.
    pub fn step(&mut self, commands: [f32; 4], tau: f32, dt: f32) {
        let alpha = 1.0 - (-dt / tau).exp();
        for (t, c) in self.thrust.iter_mut().zip(commands) {
            *t += alpha * (thrust_of_command(c) - *t);
        }
    }
}

/// Converts a vector between the FLU and FRD body frames (its own inverse).
pub fn frd_from_flu(v: [f32; 3]) -> [f32; 3] {
    [v[0], -v[1], -v[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thrust_table_and_hover() {
        assert_eq!(thrust_of_command(0.5), 0.92);
        assert!((thrust_of_command(0.7) - 1.285).abs() < 1e-5);
        assert_eq!(thrust_of_command(2.0), 2.03);
        // 0.35 kg needs 0.35 x 9.81 / 4 = 0.8584 N per motor (firmware-facts: about 0.86 N)
        let p = Airframe::Coppeliasim.params();
        let hover = p.hover_command();
        assert!((thrust_of_command(hover) - 0.858_375).abs() < 1e-5);
        assert!((hover - 0.5 * 0.858_375 / 0.92).abs() < 1e-5);
        for c in [0.1, 0.55, 0.7, 0.8, 0.95] {
            assert!((command_for_thrust(thrust_of_command(c)) - c).abs() < 1e-5);
        }
    }

    #[test]
    fn motor_lag_is_first_order() {
        let mut m = Motors { thrust: [0.0; 4] };
        let tau = 0.05;
        let dt = 0.0025;
        for _ in 0..20 {
            m.step([1.0; 4], tau, dt);
        }
        // after t = tau: 1 - e^-1 of the target
        assert!((m.thrust[0] - 2.03 * (1.0 - (-1.0f32).exp())).abs() < 1e-4);
    }

    #[test]
    fn inertia_by_hand() {
        let i = Airframe::Coppeliasim.params().inertia();
        // body 0.25 kg box 0.1 x 0.1 x 0.05: (0.01 + 0.0025) / 12 x 0.25 = 2.604e-4
        // motors: 4 x 0.025 x 0.01 = 1.0e-3
        assert!((i[0] - (2.604_167e-4 + 1.0e-3)).abs() < 1e-7);
        assert!((i[2] - (0.25 * 0.02 / 12.0 + 2.0e-3)).abs() < 1e-7);
    }
}
