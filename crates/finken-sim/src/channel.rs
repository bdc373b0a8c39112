//! The time-slotted acoustic channel (model sections 1-3): every ping is an emission at its
//! time; each listening window collects the sonar's own echoes (walls by image sources,
//! copters as spheres, boxes and obstacles by rays over the beam), direct pings of other
//! sonars and their first-order reflections off the room's walls, floor and ceiling; the
//! earliest arrival above the detection threshold is the reading.
//!
//! Geometry is frozen at the firing time (the receiver's pose then; each emitter's pose at
//! its own firing time). A window is evaluated once it has closed, so every emission that can
//! arrive in it is known. Candidates are ordered by (arrival time, emitter copter, emitter
//! sonar), so the result does not depend on evaluation order.

use serde::{Deserialize, Serialize};

use crate::arena::{Material, Plane, Surface};

/// Parameters of the channel; defaults from the model document (section 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelParams {
    /// Foreign pings and their reflections reach other sonars. Off: sonars hear only their
    /// own echoes (geometry only, as V-REP).
    pub enabled: bool,
    /// Source level, dB re 20 uPa at 1 m. \[A\] 110.
    pub source_level_db: f32,
    /// Detection threshold, dB. \[A\] 65: a normal-incidence wall at 7.65 m is just detected.
    pub threshold_db: f32,
    /// Air absorption at 42 kHz, dB/m (1.39 at 20 C, 50 % RH; ISO 9613-1 extrapolated).
    pub absorption_db_per_m: f32,
    /// A copter's target strength, dB (a sphere of radius 0.1 m: -26 dB).
    pub target_strength_db: f32,
    /// Speed of sound, m/s (343.2 at 20 C).
    pub speed_of_sound: f32,
    /// First-order reflections of foreign pings off the room's planes.
    pub reflections: bool,
    /// Extra range noise from foil curtains moving in a copter's airflow, m, at the wall;
    /// it fades linearly to 0 at `foil_noise_range_m`. \[A\] 0.03 m within 1 m (paper, Exp. 3:
    /// the foils "move once a copter is in their vicinity").
    pub foil_noise_m: f32,
    /// Distance from a foil wall within which the foil noise acts, m.
    pub foil_noise_range_m: f32,
    /// Standard deviation of the copters' clock errors, ppm. \[A\] 20 ppm (crystal).
    pub clock_ppm_sigma: f64,
}

impl Default for ChannelParams {
    fn default() -> Self {
        ChannelParams {
            enabled: true,
            source_level_db: 110.0,
            threshold_db: 65.0,
            absorption_db_per_m: 1.39,
            target_strength_db: -26.0,
            speed_of_sound: 343.2,
            reflections: true,
            foil_noise_m: 0.03,
            foil_noise_range_m: 1.0,
            clock_ppm_sigma: 20.0,
        }
    }
}

/// The sonar variant, which sets the beam (model section 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// MB1232 (I2CXL-MaxSonar-EZ3), the FINken's: piston radius 8 mm, -6 dB at 21 degrees.
    #[default]
    Ez3,
    /// MB1242 (EZ4), narrower: piston radius 10 mm, -6 dB at 17 degrees.
    Ez4,
}

/// [`ChannelParams::max_path`] for the default parameters, m: where
/// 20 log10 r + 1.39 r = 45 dB.
const DEFAULT_MAX_PATH: f32 = 15.32;

/// Wavelength at 42 kHz, m (model section 1).
pub const WAVELENGTH: f32 = 0.0082;
/// Directivity below this is cut off (a baffled piston radiates nothing backwards; its
/// sidelobes are tiny), dB. \[A\]
pub const DIRECTIVITY_FLOOR_DB: f32 = -40.0;
/// A copter as an acoustic target: a sphere of this radius around its centre, m.
pub const TARGET_RADIUS: f32 = 0.1;

impl Variant {
    /// The piston's k a (2 pi a / lambda).
    pub fn ka(self) -> f32 {
        let a = match self {
            Variant::Ez3 => 0.008,
            Variant::Ez4 => 0.010,
        };
        core::f32::consts::TAU * a / WAVELENGTH
    }
}

/// One-way directivity of a circular piston, dB: `10 log10 [2 J1(ka sin t) / (ka sin t)]^2`
/// at `cos t` off the axis, floored, and the floor behind the baffle.
pub fn directivity_db(ka: f32, cos_theta: f32) -> f32 {
    if cos_theta.is_nan() || cos_theta <= 0.0 {
        return DIRECTIVITY_FLOOR_DB;
    }
    let sin = (1.0 - cos_theta.min(1.0) * cos_theta.min(1.0))
        .max(0.0)
        .sqrt();
    let x = ka * sin;
    if x < 1.0e-4 {
        return 0.0;
    }
    let d = 2.0 * libm::j1f(x) / x;
    (10.0 * (d * d).max(1.0e-12).log10()).max(DIRECTIVITY_FLOOR_DB)
}

/// Bins of cos(angle) in [0, 1] of the directivity bounds.
const BOUND_BINS: usize = 512;

/// Upper bounds of [`directivity_db`] over bins of cos(angle) for one k a: the largest of 33
/// samples across each bin plus 0.5 dB (the directivity changes by far less than that
/// between samples). They let the channel drop a path that cannot reach the threshold
/// without evaluating Bessel functions; a path that might is evaluated exactly, so the
/// results are the same as without them.
#[derive(Debug, Clone)]
pub struct DirectivityBound {
    ka: f32,
    bins: Vec<f32>,
}

impl DirectivityBound {
    /// The bounds for a piston of `ka`.
    pub fn new(ka: f32) -> Self {
        let bins = (0..BOUND_BINS)
            .map(|b| {
                (0..=32)
                    .map(|k| {
                        let c = (b as f32 + k as f32 / 32.0) / BOUND_BINS as f32;
                        directivity_db(ka, c.min(1.0))
                    })
                    .fold(DIRECTIVITY_FLOOR_DB, f32::max)
                    + 0.5
            })
            .collect();
        DirectivityBound { ka, bins }
    }

    /// At least the directivity at `cos` of this table's piston.
    #[inline]
    pub fn at(&self, cos: f32) -> f32 {
        if cos.is_nan() || cos <= 0.0 {
            return DIRECTIVITY_FLOOR_DB + 0.5;
        }
        let b = ((cos * BOUND_BINS as f32) as usize).min(BOUND_BINS - 1);
        self.bins[b]
    }
}

/// The bounds of the two sonar variants, computed once.
fn bounds() -> &'static [DirectivityBound; 2] {
    static B: std::sync::OnceLock<[DirectivityBound; 2]> = std::sync::OnceLock::new();
    B.get_or_init(|| {
        [
            DirectivityBound::new(Variant::Ez3.ka()),
            DirectivityBound::new(Variant::Ez4.ka()),
        ]
    })
}

/// An upper bound of the directivity of a piston of `ka` at `cos` off its axis.
#[inline]
fn directivity_bound(ka: f32, cos: f32) -> f32 {
    let b = bounds();
    match b.iter().find(|t| t.ka == ka) {
        Some(t) => t.at(cos),
        None => 0.0, // another piston: no bound below the on-axis 0 dB
    }
}

impl ChannelParams {
    /// Transmission loss over `r` metres, dB: `20 log10 r + alpha r` (r at least 1 cm).
    pub fn tl(&self, r: f32) -> f32 {
        let r = r.max(0.01);
        20.0 * r.log10() + self.absorption_db_per_m * r
    }

    /// Reflection loss of a material, dB. \[A\] hard 0, foil 1, net 12.
    pub fn material_loss(&self, m: Material) -> f32 {
        match m {
            Material::Hard => 0.0,
            Material::Foil => 1.0,
            Material::Net => 12.0,
        }
    }

    /// Microseconds for sound to travel `r` metres.
    pub fn flight_us(&self, r: f32) -> f64 {
        r as f64 / self.speed_of_sound as f64 * 1.0e6
    }

    /// The longest path a sound can travel and still be detected: where the source level
    /// minus the transmission loss meets the threshold (15.3 m with the defaults).
    pub fn max_path(&self) -> f32 {
        if *self == ChannelParams::default() {
            return DEFAULT_MAX_PATH;
        }
        self.solve_max_path()
    }

    /// How far paths can reach: [`ChannelParams::max_path`], and the shorter reach of a
    /// path that leaves or enters a piston from behind (its directivity at the -40 dB floor):
    /// computed once per window by the caller.
    pub fn reach(&self) -> Reach {
        let floor = if *self == ChannelParams::default() {
            static F: std::sync::OnceLock<f32> = std::sync::OnceLock::new();
            *F.get_or_init(|| ChannelParams::default().solve_path(DIRECTIVITY_FLOOR_DB))
        } else {
            self.solve_path(DIRECTIVITY_FLOOR_DB)
        };
        Reach {
            max: self.max_path(),
            behind: floor,
        }
    }

    fn solve_max_path(&self) -> f32 {
        self.solve_path(0.0)
    }

    /// The path length at which the source level plus `gain_db` minus the transmission loss
    /// meets the threshold.
    fn solve_path(&self, gain_db: f32) -> f32 {
        self.inverse_tl(self.source_level_db - self.threshold_db + gain_db)
    }

    /// The farthest copter whose echo can be detected, centre distance, m: where the echo
    /// of a sphere on the beam's axis, `SL - 2 TL(r) + TS`, meets the threshold (2.2 m with
    /// the defaults, model section 2), plus the sphere's radius.
    pub fn copter_echo_reach(&self) -> f32 {
        let budget = (self.source_level_db + self.target_strength_db - self.threshold_db) / 2.0;
        self.inverse_tl(budget) + TARGET_RADIUS
    }

    /// A lower bound of [`ChannelParams::tl`] without a logarithm, within 0.54 dB of it:
    /// for `r = 2^e (1 + f)`, `log2 r >= e + f` (less 0.01 dB for rounding).
    #[inline]
    pub fn tl_lower_bound(&self, r: f32) -> f32 {
        let r = r.max(0.01);
        let bits = r.to_bits();
        let e = ((bits >> 23) & 0xff) as i32 - 127;
        let f = (bits & 0x7f_ffff) as f32 / (1u32 << 23) as f32;
        // 20 log10 2 = 6.0206
        6.020_6 * (e as f32 + f) - 0.01 + self.absorption_db_per_m * r
    }

    /// The `r` at which [`ChannelParams::tl`] equals `budget` dB.
    fn inverse_tl(&self, budget: f32) -> f32 {
        // solve 20 log10 r + a r = budget by bisection (monotonic)
        let (mut lo, mut hi) = (0.01f32, 1000.0f32);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.tl(mid) > budget {
                hi = mid
            } else {
                lo = mid
            }
        }
        lo
    }
}

/// How far foreign paths reach, from [`ChannelParams::reach`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// The longest detectable path, m.
    pub max: f32,
    /// The longest detectable path that leaves the emitter's piston or meets the receiver's
    /// from behind, m: its directivity is then at the floor.
    pub behind: f32,
}

/// Where a reading came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Source {
    /// The sonar's own echo (a wall, the floor, an obstacle or a copter).
    Own,
    /// Another sonar's ping, heard directly.
    ForeignDirect {
        /// The emitting copter's index.
        copter: u32,
        /// The emitting sonar.
        sonar: u8,
    },
    /// Another sonar's ping after one reflection off a wall, the floor or the ceiling.
    ForeignReflection {
        /// The emitting copter's index.
        copter: u32,
        /// The emitting sonar.
        sonar: u8,
    },
    /// Nothing above the threshold: the sensor reports its maximum.
    None,
}

impl Source {
    /// Whether the reading is corrupted by crosstalk.
    pub fn is_foreign(&self) -> bool {
        matches!(
            self,
            Source::ForeignDirect { .. } | Source::ForeignReflection { .. }
        )
    }

    /// A short name: `own`, `foreign_direct`, `foreign_reflection`, `none`.
    pub fn kind(&self) -> &'static str {
        match self {
            Source::Own => "own",
            Source::ForeignDirect { .. } => "foreign_direct",
            Source::ForeignReflection { .. } => "foreign_reflection",
            Source::None => "none",
        }
    }
}

/// A candidate arrival in a listening window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    /// Microseconds after the window's ping.
    pub delay_us: f64,
    /// Level, dB.
    pub level_db: f32,
    /// Its source.
    pub source: Source,
    /// The surface that echoed it (own echoes), for foil noise.
    pub surface: Option<Surface>,
}

impl Arrival {
    /// Ordering key: time, then emitter, then path (direct before reflections, these in
    /// the order of the room's planes), so ties resolve the same way on every run and in
    /// whatever order the candidates are visited.
    fn key(&self) -> (f64, u32, u8, u8) {
        let path = self.surface.map_or(0, |s| match s {
            Surface::WallXMin => 1,
            Surface::WallXMax => 2,
            Surface::WallYMin => 3,
            Surface::WallYMax => 4,
            Surface::Floor => 5,
            Surface::Ceiling => 6,
            _ => 7,
        });
        match self.source {
            Source::ForeignDirect { copter, sonar }
            | Source::ForeignReflection { copter, sonar } => (self.delay_us, copter, sonar, path),
            _ => (self.delay_us, u32::MAX, u8::MAX, u8::MAX),
        }
    }

    /// The earlier of two arrivals (by time, then emitter).
    pub fn earliest(a: Option<Arrival>, b: Arrival) -> Option<Arrival> {
        if b.beats(a) { Some(b) } else { a }
    }

    /// Whether this arrival would replace `best` as the earliest.
    #[inline]
    pub fn beats(&self, best: Option<Arrival>) -> bool {
        match best {
            Some(x) => x.key().partial_cmp(&self.key()) == Some(core::cmp::Ordering::Greater),
            None => true,
        }
    }
}

/// One ping of one sonar: when, from where, along which axis. As an [`Emission`] it is a
/// sound in the air; as a [`Receiver`] it is the listening window that the ping opens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transducer {
    /// World time of the ping, us.
    pub t_us: f64,
    /// The copter.
    pub copter: u32,
    /// The sonar.
    pub sonar: u8,
    /// Transducer position, world.
    pub pos: [f32; 3],
    /// Beam axis, world, unit.
    pub axis: [f32; 3],
    /// The piston's k a.
    pub ka: f32,
}

/// A ping in the air.
pub type Emission = Transducer;

/// The receiving side of a window: where the sonar was and where it looked when it pinged.
pub type Receiver = Transducer;

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f32; 3]) -> f32 {
    dot(a, a).sqrt()
}

/// The mirror image of point `p` in `plane`.
pub fn reflect_point(p: [f32; 3], plane: &Plane) -> [f32; 3] {
    let d = dot(plane.normal, p) - plane.offset;
    [
        p[0] - 2.0 * d * plane.normal[0],
        p[1] - 2.0 * d * plane.normal[1],
        p[2] - 2.0 * d * plane.normal[2],
    ]
}

/// The mirror image of direction `v` in `plane`.
pub fn reflect_dir(v: [f32; 3], plane: &Plane) -> [f32; 3] {
    let d = dot(plane.normal, v);
    [
        v[0] - 2.0 * d * plane.normal[0],
        v[1] - 2.0 * d * plane.normal[1],
        v[2] - 2.0 * d * plane.normal[2],
    ]
}

impl ChannelParams {
    /// The wall echo of a room plane by its image source (None if below threshold or the
    /// sonar is behind the plane).
    pub fn plane_echo(&self, r: &Receiver, plane: &Plane) -> Option<Arrival> {
        let range = dot(plane.normal, r.pos) - plane.offset;
        if range <= 0.0 {
            return None;
        }
        let to_wall = [-plane.normal[0], -plane.normal[1], -plane.normal[2]];
        let level = self.source_level_db + 2.0 * directivity_db(r.ka, dot(r.axis, to_wall))
            - self.tl(2.0 * range)
            - self.material_loss(plane.material);
        (level >= self.threshold_db).then_some(Arrival {
            delay_us: self.flight_us(2.0 * range),
            level_db: level,
            source: Source::Own,
            surface: Some(plane.surface),
        })
    }

    /// The echo off another copter, a sphere at `centre`.
    pub fn copter_echo(&self, r: &Receiver, centre: [f32; 3], index: u32) -> Option<Arrival> {
        let v = sub(centre, r.pos);
        let d = norm(v);
        let range = (d - TARGET_RADIUS).max(0.01);
        let cos = dot(r.axis, v) / d.max(1e-6);
        let level = self.source_level_db + 2.0 * directivity_db(r.ka, cos) - 2.0 * self.tl(range)
            + self.target_strength_db;
        (level >= self.threshold_db).then_some(Arrival {
            delay_us: self.flight_us(2.0 * range),
            level_db: level,
            source: Source::Own,
            surface: Some(Surface::Copter(index)),
        })
    }

    /// The echo of a surface hit by a ray of the beam at `range`, `cos_incidence` from its
    /// normal, `cos_off_axis` from the beam axis: specular only within 10 degrees of normal
    /// incidence \[A\].
    pub fn ray_echo(
        &self,
        r: &Receiver,
        range: f32,
        cos_off_axis: f32,
        cos_incidence: f32,
        surface: Surface,
        material: Material,
    ) -> Option<Arrival> {
        if cos_incidence < SPECULAR_COS {
            return None;
        }
        let level = self.source_level_db + 2.0 * directivity_db(r.ka, cos_off_axis)
            - self.tl(2.0 * range)
            - self.material_loss(material);
        (level >= self.threshold_db).then_some(Arrival {
            delay_us: self.flight_us(2.0 * range),
            level_db: level,
            source: Source::Own,
            surface: Some(surface),
        })
    }

    /// The path of a ping from a source at `pos` looking along `axis` (the emitter, or its
    /// image in a wall) to the receiver: arrival delay in the window and level before any
    /// wall loss, or None if it is too long or outside the window.
    fn foreign_path(
        &self,
        r: &Receiver,
        e: &Emission,
        pos: [f32; 3],
        axis: [f32; 3],
        reach: Reach,
    ) -> Option<(f64, f32)> {
        let v = sub(pos, r.pos);
        let d2 = dot(v, v);
        if d2 > reach.max * reach.max {
            return None;
        }
        // cheapest first: a path that meets either piston from behind has the -40 dB floor
        // there and at most 0 dB at the other, so it is heard only within `reach.behind`
        if (dot(r.axis, v) <= 0.0 || dot(axis, v) >= 0.0) && d2 > reach.behind * reach.behind {
            return None;
        }
        let d = d2.sqrt();
        let delay = e.t_us + self.flight_us(d) - r.t_us;
        if !in_window(delay) {
            return None;
        }
        let cos_rx = dot(r.axis, v) / d.max(1e-6);
        let cos_tx = -dot(axis, v) / d.max(1e-6);
        // cheap first: a path that cannot reach the threshold even at the bounds is dropped
        // (the callers drop it too once its exact level is known), first with a bound of
        // the transmission loss that needs no logarithm
        let budget = self.source_level_db - self.threshold_db
            + directivity_bound(e.ka, cos_tx)
            + directivity_bound(r.ka, cos_rx);
        if self.tl_lower_bound(d) > budget {
            return None;
        }
        let tl = self.tl(d);
        if tl > budget {
            return None;
        }
        let level =
            self.source_level_db + directivity_db(e.ka, cos_tx) + directivity_db(r.ka, cos_rx) - tl;
        Some((delay, level))
    }

    /// Whether the direct path of `e` to `r` and its images in the floor (z = 0) and the
    /// ceiling (at `ceiling_z`, if any) are all certainly unheard, from horizontal geometry
    /// alone: each is at least the horizontal distance long, and if either piston faces away
    /// horizontally by more than its tilt can make up, all three meet it from behind (the
    /// -40 dB floor) and must be shorter than `reach.behind`. A quick test before the paths.
    pub fn vertical_paths_silent(
        &self,
        r: &Receiver,
        e: &Emission,
        reach: Reach,
        ceiling_z: Option<f32>,
    ) -> bool {
        let (vx, vy) = (e.pos[0] - r.pos[0], e.pos[1] - r.pos[1]);
        if vx * vx + vy * vy <= reach.behind * reach.behind {
            return false;
        }
        let (ez, rz) = (e.pos[2], r.pos[2]);
        let mut w = (ez - rz).abs().max(ez + rz);
        if let Some(h) = ceiling_z {
            w = w.max((2.0 * h - ez - rz).abs());
        }
        let h_r = r.axis[0] * vx + r.axis[1] * vy;
        let h_e = e.axis[0] * vx + e.axis[1] * vy;
        h_r + r.axis[2].abs() * w <= 0.0 || h_e - e.axis[2].abs() * w >= 0.0
    }

    /// A foreign emission heard directly, if it arrives inside the window and above the
    /// threshold, as if the line of sight were clear: the caller checks that (only for an
    /// arrival that would win the window, since the check costs a ray). `reach` is
    /// [`ChannelParams::reach`], computed once by the caller.
    pub fn direct(&self, r: &Receiver, e: &Emission, reach: Reach) -> Option<Arrival> {
        let (delay, level) = self.foreign_path(r, e, e.pos, e.axis, reach)?;
        (level >= self.threshold_db).then_some(Arrival {
            delay_us: delay,
            level_db: level,
            source: Source::ForeignDirect {
                copter: e.copter,
                sonar: e.sonar,
            },
            surface: None,
        })
    }

    /// A foreign emission after one reflection off `plane` (image source).
    pub fn reflected(
        &self,
        r: &Receiver,
        e: &Emission,
        plane: &Plane,
        reach: Reach,
    ) -> Option<Arrival> {
        // both must be in front of the plane, and the image path, at least the sum of their
        // distances from it, within reach
        let (de, dr) = (
            dot(plane.normal, e.pos) - plane.offset,
            dot(plane.normal, r.pos) - plane.offset,
        );
        if de <= 0.0 || dr <= 0.0 || de + dr > reach.max {
            return None;
        }
        let img = reflect_point(e.pos, plane);
        let img_axis = reflect_dir(e.axis, plane);
        let (delay, level) = self.foreign_path(r, e, img, img_axis, reach)?;
        let level = level - self.material_loss(plane.material);
        (level >= self.threshold_db).then_some(Arrival {
            delay_us: delay,
            level_db: level,
            source: Source::ForeignReflection {
                copter: e.copter,
                sonar: e.sonar,
            },
            surface: Some(plane.surface),
        })
    }
}

/// Distance from a point to a room plane (positive inside the room).
pub fn plane_distance(plane: &Plane, p: [f32; 3]) -> f32 {
    dot(plane.normal, p) - plane.offset
}

/// Cosine of the largest incidence angle at which a surface hit by a beam ray echoes back
/// (10 degrees). \[A\]
pub const SPECULAR_COS: f32 = 0.984_807_8;

/// Whether a delay after the ping lies in the listening window [t_blank, t_max].
pub fn in_window(delay_us: f64) -> bool {
    use finken_core::sonar::maxbotix::{BLANK_US, LISTEN_WINDOW_US};
    delay_us >= BLANK_US as f64 && delay_us <= LISTEN_WINDOW_US as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piston_beam_widths_match_the_model() {
        // model section 1: a = 8 mm: -6 dB at 21 degrees, -20 dB at 34 degrees (one way);
        // a = 10 mm: 17 / 27 degrees
        let at = |ka: f32, deg: f32| directivity_db(ka, deg.to_radians().cos());
        let ez3 = Variant::Ez3.ka();
        assert!((at(ez3, 21.0) + 6.0).abs() < 0.6, "{}", at(ez3, 21.0));
        assert!((at(ez3, 34.0) + 20.0).abs() < 2.0, "{}", at(ez3, 34.0));
        let ez4 = Variant::Ez4.ka();
        assert!((at(ez4, 17.0) + 6.0).abs() < 0.6, "{}", at(ez4, 17.0));
        assert!((at(ez4, 27.0) + 20.0).abs() < 2.0, "{}", at(ez4, 27.0));
        assert_eq!(at(ez3, 0.0), 0.0);
        assert_eq!(at(ez3, 120.0), DIRECTIVITY_FLOOR_DB);
    }

    #[test]
    fn directivity_bounds_hold_everywhere() {
        for v in [Variant::Ez3, Variant::Ez4] {
            let ka = v.ka();
            for k in 0..=200_000 {
                let c = k as f32 / 200_000.0 * 1.2 - 0.1;
                assert!(
                    directivity_bound(ka, c) >= directivity_db(ka, c),
                    "{v:?} at cos {c}"
                );
            }
            // and they are tight enough to be of use: within 1 dB in the main lobe
            assert!(directivity_bound(ka, 0.99) - directivity_db(ka, 0.99) < 1.0);
        }
    }

    #[test]
    fn link_budget_margins_match_the_model() {
        // model section 2 [C]: a direct foreign ping is +44 dB at 1 m, +36 dB at 2 m, +16 at
        // 8 m; a copter echo +16 dB at 1 m, +1 dB at 2 m; a wall at 7.65 m is just detected.
        let c = ChannelParams::default();
        let direct = |d: f32| c.source_level_db - c.tl(d) - c.threshold_db;
        assert!((direct(1.0) - 43.6).abs() < 0.5, "{}", direct(1.0));
        assert!((direct(2.0) - 36.2).abs() < 0.5, "{}", direct(2.0));
        assert!((direct(8.0) - 15.8).abs() < 0.5, "{}", direct(8.0));
        let echo =
            |r: f32| c.source_level_db - 2.0 * c.tl(r) + c.target_strength_db - c.threshold_db;
        assert!((echo(1.0) - 16.2).abs() < 0.5, "{}", echo(1.0));
        assert!((echo(2.0) - 1.3).abs() < 0.5, "{}", echo(2.0));
        let wall = c.source_level_db - c.tl(2.0 * 7.65) - c.threshold_db;
        assert!(wall.abs() < 0.3, "{wall}");
        assert!(
            (c.solve_max_path() - DEFAULT_MAX_PATH).abs() < 0.01,
            "{}",
            c.solve_max_path()
        );
        assert_eq!(c.max_path(), DEFAULT_MAX_PATH);
        // a copter echo: 2 TL(r) = 110 - 26 - 65 = 19 dB: r = 2.13 m from the sphere
        let echo_reach = c.copter_echo_reach();
        assert!(
            (echo(echo_reach - TARGET_RADIUS)).abs() < 0.01,
            "{echo_reach}"
        );
        assert!((echo_reach - 2.23).abs() < 0.01, "{echo_reach}");
        // the logarithm-free bound is below the loss, and close to it
        for k in 0..100_000 {
            let r = 0.005 + k as f32 * 0.0003;
            let (lb, tl) = (c.tl_lower_bound(r), c.tl(r));
            assert!(lb <= tl && tl - lb < 0.55, "{r}: {lb} {tl}");
        }
        // from behind: 20 log10 r + 1.39 r = 45 - 40 dB: r = 1.42 m (3.05 + 1.97)
        let behind = c.reach().behind;
        assert!(
            (c.tl(behind) - 5.0).abs() < 0.01 && (behind - 1.42).abs() < 0.01,
            "{behind}"
        );
    }
}
