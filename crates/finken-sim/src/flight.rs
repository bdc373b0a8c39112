//! Free flight: a copter away from every surface is a rigid body under its rotor forces,
//! drag and gravity, integrated by finken itself (semi-implicit Euler, as rapier integrates
//! a body without contacts), copter by copter, in parallel and deterministically. A copter
//! near a wall, the floor, a box or another copter, a parked one and a crashed one is handed
//! to rapier, which resolves contacts; it comes back to free flight once clear.
//!
//! Why: rapier steps every enabled body through its island solver serially, about 1.4 us
//! per body and step on this machine (#7); most copters touch nothing most of the time.

use rapier3d::prelude::*;

/// Gap between a copter's bounding sphere and a surface or another copter's below which
/// rapier takes the copter, m, on top of twice the distance both can close in one step
/// ([`contact_margin`]): rapier then sees every contact coming at least a step ahead.
pub const CONTACT_MARGIN: f32 = 0.02;
/// Extra gap a copter in rapier must have before it flies free again, m (hysteresis).
pub const RELEASE_MARGIN: f32 = 0.02;

/// The gap below which two bodies (or a body and a wall) closing at `speed` m/s go to
/// rapier, with steps of `dt` s.
pub fn contact_margin(speed: f32, dt: f32) -> f32 {
    CONTACT_MARGIN + 2.0 * speed.max(0.0) * dt
}

/// The radius of the smallest sphere about the body origin that holds every part of a
/// compound shape (each part's bounding sphere, placed).
pub fn bounding_radius(shape: &SharedShape) -> f32 {
    match shape.as_compound() {
        Some(c) => c
            .shapes()
            .iter()
            .map(|(pose, part)| {
                let bs = part.compute_local_bounding_sphere();
                (*pose * bs.center()).length() + bs.radius()
            })
            .fold(0.0, f32::max),
        None => shape.compute_local_bounding_sphere().radius(),
    }
}

/// Position, orientation and velocities of a body (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Position and rotation (world from body).
    pub pose: Pose,
    /// Linear velocity, m/s.
    pub linvel: Vector,
    /// Angular velocity, rad/s (world frame).
    pub angvel: Vector,
}

impl BodyState {
    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pose.translation.is_finite()
            && self.pose.rotation.is_finite()
            && self.linvel.is_finite()
            && self.angvel.is_finite()
    }

    /// Reads a rapier body.
    pub fn of(body: &RigidBody) -> Self {
        BodyState {
            pose: *body.position(),
            linvel: body.linvel(),
            angvel: body.angvel(),
        }
    }

    /// Writes it into a rapier body.
    pub fn write(&self, body: &mut RigidBody) {
        body.set_position(self.pose, true);
        body.set_linvel(self.linvel, true);
        body.set_angvel(self.angvel, true);
    }
}

/// One step of `dt` under `force` and `torque` (world frame, at the centre of mass) and
/// gravity, for a body of `mass` and principal inertia `inertia` (body frame): velocities
/// first, then the pose with the new velocities (rapier's order and rotation update).
pub fn integrate(
    s: &mut BodyState,
    force: Vector,
    torque: Vector,
    mass: f32,
    inertia: [f32; 3],
    gravity: Vector,
    dt: f32,
) {
    s.linvel += (force / mass + gravity) * dt;
    let rot = s.pose.rotation;
    let t_body = rot.inverse() * torque;
    let acc_body = Vector::new(
        t_body.x / inertia[0],
        t_body.y / inertia[1],
        t_body.z / inertia[2],
    );
    s.angvel += rot * acc_body * dt;
    s.pose.translation += s.linvel * dt;
    s.pose.rotation = (Rotation::from_scaled_axis(s.angvel * dt) * rot).normalize();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest() -> BodyState {
        BodyState {
            pose: Pose::from_translation(Vector::new(1.0, 2.0, 3.0)),
            linvel: Vector::ZERO,
            angvel: Vector::ZERO,
        }
    }

    #[test]
    fn a_copters_bounding_radius_reaches_its_rotor_tips() {
        // a rotor disc of radius r at (a, a, z): |centre| + sqrt(r^2 + half-thickness^2)
        let disc = SharedShape::cylinder(0.005, 0.0637);
        let pose = Pose::from_parts(
            Vector::new(0.1, 0.1, 0.02),
            Rotation::from_rotation_x(core::f32::consts::FRAC_PI_2),
        );
        let c = SharedShape::compound(vec![
            (Pose::IDENTITY, SharedShape::cuboid(0.05, 0.05, 0.025)),
            (pose, disc),
        ]);
        let want =
            (0.1f32 * 0.1 * 2.0 + 0.02 * 0.02).sqrt() + (0.0637f32 * 0.0637 + 0.005 * 0.005).sqrt();
        assert!(
            (bounding_radius(&c) - want).abs() < 1e-4,
            "{}",
            bounding_radius(&c)
        );
    }

    #[test]
    fn a_free_body_falls_as_semi_implicit_euler_says() {
        // v_n = -g n dt, z_n = z0 - g dt^2 n (n + 1) / 2
        let mut s = at_rest();
        let (g, dt) = (9.81f32, 0.0025f32);
        for _ in 0..400 {
            integrate(
                &mut s,
                Vector::ZERO,
                Vector::ZERO,
                0.35,
                [1e-3; 3],
                Vector::new(0.0, 0.0, -g),
                dt,
            );
        }
        let n = 400.0f32;
        assert!((s.linvel.z + g * n * dt).abs() < 1e-3);
        assert!((s.pose.translation.z - (3.0 - g * dt * dt * n * (n + 1.0) / 2.0)).abs() < 1e-3);
    }

    #[test]
    fn hover_thrust_balances_gravity_and_a_torque_spins_about_its_axis() {
        let mut s = at_rest();
        let m = 0.35f32;
        let g = Vector::new(0.0, 0.0, -9.81);
        for _ in 0..100 {
            integrate(&mut s, -g * m, Vector::ZERO, m, [1e-3; 3], g, 0.0025);
        }
        assert!(s.linvel.length() < 1e-6 && (s.pose.translation.z - 3.0).abs() < 1e-6);
        // a constant yaw torque: omega = tau / I t about z only
        let mut s = at_rest();
        for _ in 0..40 {
            integrate(
                &mut s,
                Vector::ZERO,
                Vector::new(0.0, 0.0, 2.4e-4),
                m,
                [1e-3, 1e-3, 2.4e-3],
                Vector::ZERO,
                0.0025,
            );
        }
        assert!(
            (s.angvel.z - 0.1 * 40.0 * 0.0025).abs() < 1e-6,
            "{:?}",
            s.angvel
        );
        assert!(s.angvel.x.abs() < 1e-9 && s.angvel.y.abs() < 1e-9);
    }
}
