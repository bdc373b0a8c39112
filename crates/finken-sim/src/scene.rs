//! The run as a Foxglove 3D scene: the arena (walls, floor, boxes, obstacles) once, every
//! copter as an entity in its own frame, the copters' frames as transforms from `world` at
//! the tracking rate, and each copter's last sonar readings as rays coloured by where they
//! came from. The messages are the `foxglove` crate's schemas (protobuf), so Foxglove's 3D
//! panel draws them with no layout to set up.

use foxglove::schemas::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose, Quaternion,
    SceneEntity, SceneUpdate, TextPrimitive, TriangleListPrimitive, Vector3,
};
use foxglove::schemas::{Duration as FgDuration, Timestamp};

use crate::arena::Arena;
use crate::copter::AirframeParams;

/// The fixed frame of the scene: the arena's world frame (x, y on the floor, z up).
pub const WORLD_FRAME: &str = "world";

/// A foxglove timestamp for simulated time `t_s` (time from the run's start, s).
pub fn timestamp(t_s: f64) -> Timestamp {
    let ns = (t_s.max(0.0) * 1e9).round() as u64;
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new_checked(sec, (ns % 1_000_000_000) as u32).unwrap_or(Timestamp::MAX)
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn v3(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

fn pose(p: [f32; 3], yaw_rad: f32) -> Option<Pose> {
    let (s, c) = (f64::from(yaw_rad) / 2.0).sin_cos();
    Some(Pose {
        position: v3(p[0].into(), p[1].into(), p[2].into()),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }),
    })
}

fn cube(center: [f32; 3], size: [f32; 3], yaw_rad: f32, c: Option<Color>) -> CubePrimitive {
    CubePrimitive {
        pose: pose(center, yaw_rad),
        size: v3(size[0].into(), size[1].into(), size[2].into()),
        color: c,
    }
}

/// The arena as one entity: translucent walls (foil walls silver, nets grey), the floor, the
/// boxes and the convex obstacles (their hulls as triangles).
pub fn arena_update(arena: &Arena) -> SceneUpdate {
    use crate::arena::{Material, Surface};
    let [sx, sy, sz] = arena.size;
    let t = 0.02;
    let wall_color = |m: Material| match m {
        Material::Hard => color(0.55, 0.6, 0.7, 0.25),
        Material::Foil => color(0.85, 0.85, 0.9, 0.35),
        Material::Net => color(0.4, 0.4, 0.4, 0.15),
    };
    let walls = [
        (
            Surface::WallXMin,
            [-t / 2.0, sy / 2.0, sz / 2.0],
            [t, sy, sz],
        ),
        (
            Surface::WallXMax,
            [sx + t / 2.0, sy / 2.0, sz / 2.0],
            [t, sy, sz],
        ),
        (
            Surface::WallYMin,
            [sx / 2.0, -t / 2.0, sz / 2.0],
            [sx, t, sz],
        ),
        (
            Surface::WallYMax,
            [sx / 2.0, sy + t / 2.0, sz / 2.0],
            [sx, t, sz],
        ),
    ];
    let mut cubes: Vec<CubePrimitive> = walls
        .iter()
        .map(|(s, c, size)| cube(*c, *size, 0.0, wall_color(arena.wall(*s))))
        .collect();
    cubes.push(cube(
        [sx / 2.0, sy / 2.0, -t / 2.0],
        [sx, sy, t],
        0.0,
        color(0.3, 0.3, 0.3, 1.0),
    ));
    for b in &arena.boxes {
        cubes.push(cube(
            b.center,
            b.size,
            b.yaw_deg.to_radians(),
            color(0.8, 0.55, 0.3, 0.9),
        ));
    }
    let mut triangles = Vec::new();
    for o in &arena.obstacles {
        let pts: Vec<rapier3d::prelude::Vector> = o
            .points
            .iter()
            .map(|p| rapier3d::prelude::Vector::new(p[0], p[1], p[2]))
            .collect();
        let (vertices, faces) = rapier3d::parry::transformation::convex_hull(&pts);
        let points = faces
            .iter()
            .flat_map(|f| f.iter().map(|&k| vertices[k as usize]))
            .map(|v| Point3 {
                x: v.x.into(),
                y: v.y.into(),
                z: v.z.into(),
            })
            .collect();
        triangles.push(TriangleListPrimitive {
            pose: pose([0.0; 3], 0.0),
            points,
            color: color(0.8, 0.55, 0.3, 0.9),
            colors: Vec::new(),
            indices: Vec::new(),
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: Some(timestamp(0.0)),
            frame_id: WORLD_FRAME.into(),
            id: "arena".into(),
            lifetime: None,
            frame_locked: false,
            cubes,
            triangles,
            ..Default::default()
        }],
    }
}

/// One copter as an entity in its own frame: body, arms and rotors to scale, a red front
/// arrow-like marker, its id as a label; grey once it has crashed.
pub fn copter_entity(id: &str, a: &AirframeParams, crashed: bool, t_s: f64) -> SceneEntity {
    let body = if crashed {
        color(0.45, 0.45, 0.45, 1.0)
    } else {
        color(0.1, 0.45, 0.9, 1.0)
    };
    let [bx, by, bz] = a.body_size;
    let mut cubes = vec![cube([0.0; 3], [bx, by, bz], 0.0, body)];
    let arm_len = 2.0 * a.arm * std::f32::consts::SQRT_2;
    for angle in [std::f32::consts::FRAC_PI_4, -std::f32::consts::FRAC_PI_4] {
        cubes.push(cube([0.0; 3], [arm_len, 0.02, 0.01], angle, body));
    }
    // the front: a small red block ahead of the body (FLU: +x)
    cubes.push(cube(
        [bx / 2.0 + 0.01, 0.0, 0.0],
        [0.02, 0.02, 0.02],
        0.0,
        color(0.9, 0.1, 0.1, 1.0),
    ));
    let cylinders = a
        .rotor_positions()
        .iter()
        .map(|r| foxglove::schemas::CylinderPrimitive {
            pose: pose([r[0], r[1], bz / 2.0], 0.0),
            size: v3(a.rotor_diameter.into(), a.rotor_diameter.into(), 0.005),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: color(0.7, 0.7, 0.75, 0.5),
        })
        .collect();
    SceneEntity {
        timestamp: Some(timestamp(t_s)),
        frame_id: id.into(),
        id: id.into(),
        lifetime: None,
        frame_locked: true,
        cubes,
        cylinders,
        texts: vec![TextPrimitive {
            pose: pose([0.0, 0.0, 0.12], 0.0),
            billboard: true,
            font_size: 12.0,
            scale_invariant: true,
            color: color(1.0, 1.0, 1.0, 1.0),
            text: id.into(),
        }],
        ..Default::default()
    }
}

/// Where a sonar's last reading came from, for its colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RayKind {
    /// Its own echo: green.
    Own,
    /// Another copter's ping: red.
    Foreign,
    /// No echo (7.65 m): grey, drawn short.
    NoEcho,
}

/// The rays of one copter's sonars: `rays` are (axis in the FLU body frame, metres, kind).
/// They live in the copter's frame and are replaced by the next update.
pub fn sonar_entity(id: &str, rays: &[([f32; 3], f32, RayKind)], t_s: f64) -> SceneEntity {
    let lines = rays
        .iter()
        .map(|(axis, metres, kind)| {
            let (len, c) = match kind {
                RayKind::Own => (*metres, color(0.2, 0.85, 0.3, 0.9)),
                RayKind::Foreign => (*metres, color(0.95, 0.15, 0.15, 0.9)),
                RayKind::NoEcho => (0.3, color(0.6, 0.6, 0.6, 0.6)),
            };
            let start = 0.03f64;
            let end = f64::from(len);
            LinePrimitive {
                r#type: foxglove::schemas::line_primitive::Type::LineList as i32,
                pose: pose([0.0; 3], 0.0),
                thickness: 2.0,
                scale_invariant: true,
                points: vec![point(axis, start), point(axis, end.max(start))],
                color: c,
                colors: Vec::new(),
                indices: Vec::new(),
            }
        })
        .collect();
    SceneEntity {
        timestamp: Some(timestamp(t_s)),
        frame_id: id.into(),
        id: format!("{id}/sonars"),
        // a ray left over from a stopped copter fades after a second
        lifetime: Some(FgDuration::new_checked(1, 0).unwrap_or(FgDuration::MAX)),
        frame_locked: true,
        lines,
        ..Default::default()
    }
}

fn point(axis: &[f32; 3], d: f64) -> Point3 {
    Point3 {
        x: f64::from(axis[0]) * d,
        y: f64::from(axis[1]) * d,
        z: f64::from(axis[2]) * d,
    }
}

/// The transforms from `world` to each copter's frame (named by its id).
pub fn frame_transforms<'a>(
    t_s: f64,
    poses: impl Iterator<Item = (&'a str, [f32; 3], [f32; 4])>,
) -> FrameTransforms {
    FrameTransforms {
        transforms: poses
            .map(|(id, p, q)| FrameTransform {
                timestamp: Some(timestamp(t_s)),
                parent_frame_id: WORLD_FRAME.into(),
                child_frame_id: id.into(),
                translation: v3(p[0].into(), p[1].into(), p[2].into()),
                rotation: Some(Quaternion {
                    x: q[0].into(),
                    y: q[1].into(),
                    z: q[2].into(),
                    w: q[3].into(),
                }),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_split_seconds_and_nanoseconds() {
        let t = timestamp(12.25);
        assert_eq!((t.sec(), t.nsec()), (12, 250_000_000));
        assert_eq!(timestamp(-1.0).total_nanos(), 0);
        assert_eq!(timestamp(f64::NAN).total_nanos(), 0);
    }

    #[test]
    fn a_box_keeps_its_yaw_as_a_quaternion() {
        let c = cube(
            [1.0, 2.0, 3.0],
            [1.0, 1.0, 1.0],
            std::f32::consts::FRAC_PI_2,
            None,
        );
        let q = c.pose.and_then(|p| p.orientation).map(|q| (q.z, q.w));
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let (z, w) = q.unwrap_or_default();
        assert!((z - h).abs() < 1e-7 && (w - h).abs() < 1e-7);
    }
}
