//! Arenas: a closed room with walls of a material, static boxes and convex obstacles.
//!
//! World frame: x along the room's length from 0 to `size[0]`, y across from 0 to `size[1]`,
//! z up from the floor at 0 to the ceiling at `size[2]`, as the paper's arena coordinates
//! (x in [0, 4], y in [0, 3]).

use serde::{Deserialize, Serialize};

/// What a surface is made of; it decides how it reflects sound (sensors model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Material {
    /// A hard wall: a strong specular reflector.
    #[default]
    Hard,
    /// An ultrasound-reflecting foil curtain (the FINken arena, paper 3.1), which moves in
    /// the airflow of a copter nearby.
    Foil,
    /// A spectator net: large openings, a weak reflector.
    Net,
}

/// The materials of the four walls; each defaults to the arena's `wall_material`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// The wall at x = 0.
    pub x_min: Option<Material>,
    /// The wall at x = size x.
    pub x_max: Option<Material>,
    /// The wall at y = 0.
    pub y_min: Option<Material>,
    /// The wall at y = size y.
    pub y_max: Option<Material>,
}

/// A static box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxObstacle {
    /// Centre, m.
    pub center: [f32; 3],
    /// Full size, m.
    pub size: [f32; 3],
    /// Rotation about z, degrees.
    #[serde(default)]
    pub yaw_deg: f32,
    /// Its material.
    #[serde(default)]
    pub material: Material,
}

/// A static convex obstacle: the convex hull of its points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvexObstacle {
    /// The points, m, world frame.
    pub points: Vec<[f32; 3]>,
    /// Its material.
    #[serde(default)]
    pub material: Material,
}

/// An arena file (`arenas/*.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    /// A short name.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Room size x, y, z (height), m.
    pub size: [f32; 3],
    /// The material of all walls unless `walls` says otherwise.
    #[serde(default)]
    pub wall_material: Material,
    /// Per-wall materials.
    #[serde(default)]
    pub walls: Walls,
    /// The floor's material.
    #[serde(default)]
    pub floor_material: Material,
    /// Whether the room has a ceiling (a collider at z = size z).
    #[serde(default = "yes")]
    pub ceiling: bool,
    /// Static boxes.
    #[serde(default)]
    pub boxes: Vec<BoxObstacle>,
    /// Static convex obstacles.
    #[serde(default)]
    pub obstacles: Vec<ConvexObstacle>,
}

fn yes() -> bool {
    true
}

/// One of the room's planar surfaces, for sensors (image sources) and distances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Which surface.
    pub surface: Surface,
    /// Unit normal pointing into the room.
    pub normal: [f32; 3],
    /// Offset: points p on the plane satisfy `normal . p = offset`.
    pub offset: f32,
    /// Material.
    pub material: Material,
}

/// What a collider is, for crash causes and sensor truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Surface {
    /// The wall at x = 0.
    WallXMin,
    /// The wall at x = size x.
    WallXMax,
    /// The wall at y = 0.
    WallYMin,
    /// The wall at y = size y.
    WallYMax,
    /// The floor.
    Floor,
    /// The ceiling.
    Ceiling,
    /// Box number n.
    Box(u32),
    /// Convex obstacle number n.
    Obstacle(u32),
    /// Copter number n (index in the scenario).
    Copter(u32),
    /// Not a surface: the copter's state became NaN or infinite (an absurd parameter, a
    /// fault); it was taken out of the simulation so that it poisons nothing else.
    NonFinite,
}

impl Surface {
    /// A short description: `wall x_min`, `floor`, `box 2`, `copter 1`.
    pub fn describe(&self) -> String {
        match self {
            Surface::WallXMin => "wall x_min".into(),
            Surface::WallXMax => "wall x_max".into(),
            Surface::WallYMin => "wall y_min".into(),
            Surface::WallYMax => "wall y_max".into(),
            Surface::Floor => "floor".into(),
            Surface::Ceiling => "ceiling".into(),
            Surface::Box(i) => format!("box {i}"),
            Surface::Obstacle(i) => format!("obstacle {i}"),
            Surface::Copter(i) => format!("copter {i}"),
            Surface::NonFinite => "non-finite state".into(),
        }
    }

    /// Packs into a collider's user data.
    pub fn to_user_data(self) -> u128 {
        let (kind, n) = match self {
            Surface::WallXMin => (0u128, 0u32),
            Surface::WallXMax => (1, 0),
            Surface::WallYMin => (2, 0),
            Surface::WallYMax => (3, 0),
            Surface::Floor => (4, 0),
            Surface::Ceiling => (5, 0),
            Surface::Box(n) => (6, n),
            Surface::Obstacle(n) => (7, n),
            Surface::Copter(n) => (8, n),
            Surface::NonFinite => (9, 0),
        };
        (kind << 32) | n as u128
    }

    /// Unpacks from a collider's user data.
    pub fn from_user_data(d: u128) -> Surface {
        let n = (d & 0xffff_ffff) as u32;
        match d >> 32 {
            0 => Surface::WallXMin,
            1 => Surface::WallXMax,
            2 => Surface::WallYMin,
            3 => Surface::WallYMax,
            4 => Surface::Floor,
            5 => Surface::Ceiling,
            6 => Surface::Box(n),
            7 => Surface::Obstacle(n),
            9 => Surface::NonFinite,
            _ => Surface::Copter(n),
        }
    }
}

impl Arena {
    /// A large hall for scaling studies: hard walls, `side_x` by `side_y` m, 4 m high.
    pub fn hall(side_x: f32, side_y: f32) -> Arena {
        Arena {
            name: "hall".into(),
            description: format!("parametric hall {side_x} x {side_y} x 4 m, hard walls"),
            size: [side_x, side_y, 4.0],
            wall_material: Material::Hard,
            walls: Walls::default(),
            floor_material: Material::Hard,
            ceiling: true,
            boxes: Vec::new(),
            obstacles: Vec::new(),
        }
    }

    /// The material of one wall.
    pub fn wall(&self, s: Surface) -> Material {
        let w = &self.walls;
        let m = match s {
            Surface::WallXMin => w.x_min,
            Surface::WallXMax => w.x_max,
            Surface::WallYMin => w.y_min,
            Surface::WallYMax => w.y_max,
            Surface::Floor => Some(self.floor_material),
            _ => None,
        };
        m.unwrap_or(self.wall_material)
    }

    /// The room's planes: four walls, the floor, and the ceiling if there is one.
    pub fn planes(&self) -> Vec<Plane> {
        let [sx, sy, sz] = self.size;
        let mut p = vec![
            Plane {
                surface: Surface::WallXMin,
                normal: [1.0, 0.0, 0.0],
                offset: 0.0,
                material: self.wall(Surface::WallXMin),
            },
            Plane {
                surface: Surface::WallXMax,
                normal: [-1.0, 0.0, 0.0],
                offset: -sx,
                material: self.wall(Surface::WallXMax),
            },
            Plane {
                surface: Surface::WallYMin,
                normal: [0.0, 1.0, 0.0],
                offset: 0.0,
                material: self.wall(Surface::WallYMin),
            },
            Plane {
                surface: Surface::WallYMax,
                normal: [0.0, -1.0, 0.0],
                offset: -sy,
                material: self.wall(Surface::WallYMax),
            },
            Plane {
                surface: Surface::Floor,
                normal: [0.0, 0.0, 1.0],
                offset: 0.0,
                material: self.floor_material,
            },
        ];
        if self.ceiling {
            p.push(Plane {
                surface: Surface::Ceiling,
                normal: [0.0, 0.0, -1.0],
                offset: -sz,
                material: Material::Hard,
            });
        }
        p
    }

    /// Distance from a point to the nearest of the four walls (in the horizontal plane).
    pub fn wall_distance(&self, x: f32, y: f32) -> f32 {
        x.min(self.size[0] - x).min(y).min(self.size[1] - y)
    }

    /// Whether the horizontal disc of `radius` at (x, y) at height z lies inside the room
    /// and clear of every box (obstacles are checked by their bounding boxes).
    pub fn is_free(&self, p: [f32; 3], radius: f32) -> bool {
        let [sx, sy, sz] = self.size;
        if !(p[0] - radius >= 0.0
            && p[0] + radius <= sx
            && p[1] - radius >= 0.0
            && p[1] + radius <= sy)
        {
            return false;
        }
        if p[2] < 0.0 || p[2] > sz {
            return false;
        }
        let clear_of = |c: [f32; 3], half: [f32; 3], yaw: f32| {
            // point in the box frame
            let (s, co) = yaw.sin_cos();
            let dx = p[0] - c[0];
            let dy = p[1] - c[1];
            let lx = co * dx + s * dy;
            let ly = -s * dx + co * dy;
            lx.abs() > half[0] + radius
                || ly.abs() > half[1] + radius
                || (p[2] - c[2]).abs() > half[2] + 0.05
        };
        let boxes_ok = self.boxes.iter().all(|b| {
            clear_of(
                b.center,
                [b.size[0] / 2.0, b.size[1] / 2.0, b.size[2] / 2.0],
                b.yaw_deg.to_radians(),
            )
        });
        let obstacles_ok = self.obstacles.iter().all(|o| {
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for q in &o.points {
                for i in 0..3 {
                    lo[i] = lo[i].min(q[i]);
                    hi[i] = hi[i].max(q[i]);
                }
            }
            let c = [
                (lo[0] + hi[0]) / 2.0,
                (lo[1] + hi[1]) / 2.0,
                (lo[2] + hi[2]) / 2.0,
            ];
            clear_of(
                c,
                [
                    (hi[0] - lo[0]) / 2.0,
                    (hi[1] - lo[1]) / 2.0,
                    (hi[2] - lo[2]) / 2.0,
                ],
                0.0,
            )
        });
        boxes_ok && obstacles_ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_data_round_trip() {
        for s in [
            Surface::WallXMin,
            Surface::Ceiling,
            Surface::Box(7),
            Surface::Obstacle(3),
            Surface::Copter(9999),
        ] {
            assert_eq!(Surface::from_user_data(s.to_user_data()), s);
        }
    }

    #[test]
    fn free_space() {
        let mut a = Arena::hall(4.0, 3.0);
        assert!(a.is_free([2.0, 1.5, 0.0], 0.2));
        assert!(!a.is_free([0.1, 1.5, 0.0], 0.2));
        a.boxes.push(BoxObstacle {
            center: [2.0, 1.5, 0.25],
            size: [0.5, 0.5, 0.5],
            yaw_deg: 0.0,
            material: Material::Hard,
        });
        assert!(!a.is_free([2.0, 1.5, 0.0], 0.2));
        assert!(a.is_free([3.0, 1.5, 0.0], 0.2));
        assert_eq!(a.wall_distance(1.0, 2.5), 0.5);
    }
}
