//! The sensing stage of a step: for each copter, the sonar windows that closed, the pings
//! that fire, the IR sensor and the IMU, then its flight software. It reads the world as it
//! was at the start of the step and writes only the copter it works on, so copters can be
//! processed on any number of threads with bit-identical results.

use finken_core::Sonar;
use finken_core::attitude::Quat;
use finken_core::schedule::Ping;
use rapier3d::prelude::*;

use crate::arena::{Arena, Material, Plane, Surface};
use crate::channel::{self, Arrival, ChannelParams, Emission, Receiver, Source};
use crate::copter::{GRAVITY, frd_from_flu};
use crate::grid::Grid;
use crate::onboard::SensorInput;
use crate::sonar::{self, GeometryModel};
use crate::world::{BODY_BOTTOM, Copter, vec3};

/// The listening window's length, us.
pub const LISTEN_US: f64 = finken_core::sonar::maxbotix::LISTEN_WINDOW_US as f64;
/// How far inside the body the IR ray starts, m.
const IR_INSET: f32 = 0.01;
/// Range of the IR sensor's ray, m (the acceptance window ends at 3 m, firmware-facts).
const IR_MAX_RANGE: f32 = 3.0;

/// Counts of one sonar's readings by source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SonarCounts {
    /// All readings.
    pub readings: u64,
    /// Won by the sonar's own echo.
    pub own: u64,
    /// Won by another sonar's direct ping.
    pub foreign_direct: u64,
    /// Won by another sonar's ping reflected off a wall, the floor or the ceiling.
    pub foreign_reflection: u64,
    /// No echo above threshold (reads 7.65 m).
    pub none: u64,
}

impl SonarCounts {
    fn add(&mut self, s: Source) {
        self.readings += 1;
        match s {
            Source::Own => self.own += 1,
            Source::ForeignDirect { .. } => self.foreign_direct += 1,
            Source::ForeignReflection { .. } => self.foreign_reflection += 1,
            Source::None => self.none += 1,
        }
    }

    /// Readings corrupted by crosstalk.
    pub fn corrupted(&self) -> u64 {
        self.foreign_direct + self.foreign_reflection
    }
}

/// One reading with its truth, for the log and for analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadingRecord {
    /// World time of the ping, s.
    pub t_s: f64,
    /// The sonar.
    pub sonar: Sonar,
    /// What the sensor reported, m.
    pub metres: f32,
    /// What won the window.
    pub source: Source,
}

/// Where one copter's sensing stage spent its time, when profiling is on
/// ([`crate::Simulation::set_profiling`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Profile {
    /// Closing listening windows: the acoustic channel (foreign pings, their reflections,
    /// line-of-sight rays).
    pub channel: std::time::Duration,
    /// Firing pings (the own echo: beams, rays, copter echoes), the IR ray, the IMU.
    pub sensors: std::time::Duration,
    /// The flight software (filters, behaviour, height and attitude loops) and the pilot.
    pub control: std::time::Duration,
}

impl core::ops::AddAssign for Profile {
    fn add_assign(&mut self, o: Profile) {
        self.channel += o.channel;
        self.sensors += o.sensors;
        self.control += o.control;
    }
}

/// A stopwatch that reads the clock only when profiling.
#[derive(Clone, Copy)]
struct Clock(Option<std::time::Instant>);

impl Clock {
    fn start(on: bool) -> Clock {
        Clock(on.then(std::time::Instant::now))
    }

    /// Adds the time since the last lap to `to`.
    fn lap(self, to: &mut std::time::Duration) -> Clock {
        match self.0 {
            Some(t) => {
                let now = std::time::Instant::now();
                *to += now - t;
                Clock(Some(now))
            }
            None => self,
        }
    }
}

/// A listening window that has not closed yet.
#[derive(Debug, Clone, Copy)]
pub struct OpenWindow {
    ping: Ping,
    receiver: Receiver,
    own: Option<Arrival>,
    close_us: f64,
    wall_distance: f32,
}

impl Copter {
    /// The sonar schedule's clock at world time `world_us`: it counts from the copter's boot,
    /// at the copter's own rate.
    pub fn sonar_clock_us(&self, world_us: u64) -> u64 {
        let (ow, ol) = self.clock_origin;
        // the cast truncates: the floor for non-negative values, and 0 for negative ones
        // and NaN, as floor-then-cast gives (without SSE4.1 `floor` is a library call)
        ((world_us as f64 - ow) / self.clock_scale) as u64 + ol
    }

    /// World time of a time on the sonar schedule's clock, us (negative before the start).
    pub fn world_time_us(&self, sonar_us: u64) -> f64 {
        let (ow, ol) = self.clock_origin;
        (sonar_us as f64 - ol as f64) * self.clock_scale + ow
    }
}

/// What the sensing stage reads: the world as it was at the start of the step.
pub struct SenseContext<'a> {
    /// The physics world.
    pub world: &'a PhysicsWorld,
    /// Ray directions of a V-REP cone / the beam.
    pub cones: &'a [[f32; 3]],
    /// World time, us.
    pub now_us: u64,
    /// Physics step, s.
    pub dt: f32,
    /// Channel parameters.
    pub channel: &'a ChannelParams,
    /// The room's planes.
    pub planes: &'a [Plane],
    /// How far foreign paths reach ([`ChannelParams::reach`]).
    pub reach: channel::Reach,
    /// How far a copter's echo reaches ([`ChannelParams::copter_echo_reach`]), m.
    pub echo_reach: f32,
    /// Recent emissions, all copters, indexed by position.
    pub pings: &'a crate::pings::PingIndex,
    /// Every copter's centre at the start of the step.
    pub centres: &'a [[f32; 3]],
    /// The centres, gridded.
    pub copter_grid: &'a Grid,
    /// The arena.
    pub arena: &'a Arena,
    /// Every copter's pose at the start of the step.
    pub poses: &'a [Pose],
    /// Every copter's collision shape.
    pub shapes: &'a [SharedShape],
    /// The largest bounding-sphere radius of any copter, m.
    pub max_radius: f32,
    /// Every copter's half-height in its own frame (the largest |z| of its shape), m.
    pub half_heights: &'a [f32],
    /// Keep each reading for the log.
    pub record_readings: bool,
    /// Time the parts of each copter's sensing stage ([`Profile`]).
    pub profile: bool,
}

const NO_ECHO: Arrival = Arrival {
    delay_us: f64::INFINITY,
    level_db: f32::NEG_INFINITY,
    source: Source::None,
    surface: None,
};

impl SenseContext<'_> {
    /// The first copter (not `skip`) a ray meets within `max`: distance, normal, index.
    /// Copters are found by the grid and hit on their exact collision shapes.
    fn copter_hit(
        &self,
        origin: Vector,
        dir: Vector,
        max: f32,
        skip: [Option<u32>; 2],
    ) -> Option<(f32, Vector, u32)> {
        let end = origin + dir * max;
        let r2 = self.max_radius * self.max_radius;
        let mut best: Option<(f32, Vector, u32)> = None;
        self.copter_grid
            .for_each_along(origin.to_array(), end.to_array(), self.max_radius, |j| {
                let limit = best.map_or(max, |b| b.0);
                if skip.contains(&Some(j)) {
                    return limit;
                }
                let pose = &self.poses[j as usize];
                let oc = pose.translation - origin;
                let along = oc.dot(dir);
                if along - self.max_radius > limit {
                    return limit; // beyond the nearest hit so far
                }
                let t = along.clamp(0.0, limit);
                if (oc - dir * t).length_squared() > r2 {
                    return limit; // the ray passes outside the bounding sphere
                }
                // a copter is flat: a ray that misses the slab of its thickness misses it
                let inv = pose.rotation.inverse();
                let (o, d) = (inv * (origin - pose.translation), inv * dir);
                let h = self.half_heights[j as usize];
                if d.z.abs() < 1e-9 {
                    if o.z.abs() > h {
                        return limit;
                    }
                } else {
                    let (t0, t1) = ((-h - o.z) / d.z, (h - o.z) / d.z);
                    if t0.max(t1) < 0.0 || t0.min(t1) > limit {
                        return limit;
                    }
                }
                if let Some(hit) = self.shapes[j as usize].cast_ray_and_get_normal(
                    pose,
                    &Ray::new(origin, dir),
                    limit,
                    true,
                ) && best.is_none_or(|b| (hit.time_of_impact, j) < (b.0, b.2))
                {
                    best = Some((hit.time_of_impact, hit.normal, j));
                }
                // items farther along than the nearest hit cannot be nearer
                best.map_or(max, |b| b.0)
            });
        best
    }

    /// The first static surface (walls, floor, ceiling, boxes, obstacles) a ray meets: the
    /// room's planes analytically (a ray from inside the room meets their inner faces),
    /// boxes and obstacles through rapier's query pipeline.
    fn static_hit(&self, origin: Vector, dir: Vector, max: f32) -> Option<(f32, Vector, Surface)> {
        let (o, d) = (origin.to_array(), dir.to_array());
        let mut best: Option<(f32, Vector, Surface)> = None;
        for pl in self.planes {
            let dist = channel::plane_distance(pl, o);
            let nd = pl.normal[0] * d[0] + pl.normal[1] * d[1] + pl.normal[2] * d[2];
            let t = if dist <= 0.0 {
                0.0 // the ray starts in the wall
            } else if nd < 0.0 {
                dist / -nd
            } else {
                continue;
            };
            if t <= max && best.is_none_or(|b| t < b.0) {
                best = Some((t, vec3(pl.normal), pl.surface));
            }
        }
        if !(self.arena.boxes.is_empty() && self.arena.obstacles.is_empty()) {
            let limit = best.map_or(max, |b| b.0);
            let qp = self
                .world
                .query_pipeline_with_filter(QueryFilter::only_fixed());
            if let Some((h, hit)) = qp.cast_ray_and_get_normal(&Ray::new(origin, dir), limit, true)
                && best.is_none_or(|b| hit.time_of_impact < b.0)
            {
                let surface = self
                    .world
                    .colliders
                    .get(h)
                    .map_or(Surface::Floor, |co| Surface::from_user_data(co.user_data));
                best = Some((hit.time_of_impact, hit.normal, surface));
            }
        }
        best
    }

    /// The first surface or other copter a ray meets: distance and normal.
    fn first_hit(&self, origin: Vector, dir: Vector, max: f32, own: u32) -> Option<(f32, Vector)> {
        let s = self.static_hit(origin, dir, max).map(|(t, n, _)| (t, n));
        let limit = s.map_or(max, |h| h.0);
        match self.copter_hit(origin, dir, limit, [Some(own), None]) {
            Some((t, n, _)) if s.is_none_or(|h| t < h.0) => Some((t, n)),
            _ => s,
        }
    }

    /// Distance along a ray to the first surface or copter other than `own`.
    fn cast(&self, origin: Vector, dir: Vector, max: f32, own: u32) -> Option<f32> {
        self.first_hit(origin, dir, max, own).map(|h| h.0)
    }

    /// The range a geometry-only sonar reports (`ray`, `vrep_cone`; `beam` casts its axis).
    fn geometric_range(
        &self,
        origin: Vector,
        dir: Vector,
        up: Vector,
        model: GeometryModel,
        own: u32,
        max_range: f32,
    ) -> Option<f32> {
        match model {
            GeometryModel::Ray | GeometryModel::Beam => self.cast(origin, dir, max_range, own),
            GeometryModel::VrepCone => {
                let side = up.cross(dir);
                let cos_max = sonar::VREP_MAX_NORMAL_ANGLE.cos();
                self.cones
                    .iter()
                    .filter_map(|d| {
                        let ray_dir = dir * d[0] + side * d[1] + up * d[2];
                        let (toi, normal) = self.first_hit(origin, ray_dir, max_range, own)?;
                        (normal.dot(-ray_dir) >= cos_max && toi >= 0.1).then_some(toi)
                    })
                    .min_by(f32::total_cmp)
            }
        }
    }

    /// Whether the straight line from `a` to `b` is clear, ignoring `own` and the copter
    /// `target` (if any).
    fn clear(&self, a: Vector, b: Vector, own: u32, target: Option<u32>) -> bool {
        let v = b - a;
        let d = v.length();
        if d < 1e-4 {
            return true;
        }
        let dir = v / d;
        let reach = d - 0.02;
        if self.static_hit(a, dir, d).is_some_and(|h| h.0 < reach) {
            return false;
        }
        self.copter_hit(a, dir, reach, [Some(own), target])
            .is_none()
    }

    /// The sonar's own echo by the beam: the room's planes by image sources, other copters
    /// as spheres, boxes and obstacles by rays over the beam; the earliest above threshold.
    fn own_echo(&self, c: &Copter, r: &Receiver, up: Vector) -> Option<Arrival> {
        let ch = self.channel;
        let pos = vec3(r.pos);
        let mut best: Option<Arrival> = None;
        // line-of-sight rays only for echoes that would win
        for plane in self.planes {
            if let Some(a) = ch.plane_echo(r, plane)
                && a.beats(best)
            {
                let range = channel::plane_distance(plane, r.pos);
                let foot = pos - vec3(plane.normal) * range;
                if self.clear(pos, foot, c.index, None) {
                    best = Some(a);
                }
            }
        }
        // an echo off a copter farther than this is below the threshold (`copter_echo`
        // would return None), and beyond the sensor's range
        let reach = self
            .echo_reach
            .min(sonar::MAX_RANGE + channel::TARGET_RADIUS)
            + 0.01;
        self.copter_grid.for_each_near(r.pos, reach, |j| {
            if j == c.index {
                return;
            }
            let centre = self.centres[j as usize];
            let d = [
                centre[0] - r.pos[0],
                centre[1] - r.pos[1],
                centre[2] - r.pos[2],
            ];
            if d.iter().any(|v| v.abs() > reach) {
                return;
            }
            if let Some(a) = ch.copter_echo(r, centre, j)
                && a.beats(best)
                && self.clear(pos, vec3(centre), c.index, Some(j))
            {
                best = Some(a);
            }
        });
        if !(self.arena.boxes.is_empty() && self.arena.obstacles.is_empty()) {
            let axis = vec3(r.axis);
            let side = up.cross(axis).normalize_or_zero();
            let up = axis.cross(side);
            let qp = self
                .world
                .query_pipeline_with_filter(QueryFilter::only_fixed());
            for d in self.cones {
                let dir = axis * d[0] + side * d[1] + up * d[2];
                let Some((h, hit)) =
                    qp.cast_ray_and_get_normal(&Ray::new(pos, dir), sonar::MAX_RANGE, true)
                else {
                    continue;
                };
                let Some(co) = self.world.colliders.get(h) else {
                    continue;
                };
                let surface = Surface::from_user_data(co.user_data);
                let material = match surface {
                    Surface::Box(i) => self.arena.boxes.get(i as usize).map(|b| b.material),
                    Surface::Obstacle(i) => {
                        self.arena.obstacles.get(i as usize).map(|o| o.material)
                    }
                    _ => None,
                };
                let Some(material) = material else { continue };
                let cos_incidence = hit.normal.dot(-dir);
                if let Some(a) = ch.ray_echo(
                    r,
                    hit.time_of_impact,
                    d[0],
                    cos_incidence,
                    surface,
                    material,
                ) {
                    best = Arrival::earliest(best, a);
                }
            }
        }
        best
    }

    /// Closes a window: its own echo against every foreign emission that can arrive in it.
    /// The direct, floor and ceiling paths are searched from the receiver, each wall's
    /// reflections from the receiver's mirror image in that wall (the same path, unfolded),
    /// each over the half-disc that the receiver can hear from ([`crate::pings`]); every
    /// candidate is judged by the exact path functions.
    fn close_window(&self, c: &Copter, w: &OpenWindow) -> Arrival {
        let ch = self.channel;
        let mut best = w.own;
        if !ch.enabled || self.pings.is_empty() {
            return best.unwrap_or(NO_ECHO);
        }
        let reach = self.reach;
        let ceiling_z = self.arena.ceiling.then_some(self.arena.size[2]);
        let r = &w.receiver;
        let (z_lo, z_hi) = self.pings.z_range();
        let rz = r.pos[2];
        // the largest height difference of a direct path (`wall`), and of a direct, floor
        // or ceiling path, between this receiver and any emitter
        let wall_dz = (z_hi - rz).abs().max((z_lo - rz).abs());
        let mut dz = wall_dz.max(z_hi + rz);
        if let Some(h) = ceiling_z {
            dz = dz.max((2.0 * h - z_lo - rz).abs());
        }
        let (blank, listen) = (finken_core::sonar::maxbotix::BLANK_US as f64, LISTEN_US);
        // arrivals are ranked by time first: one later than the earliest found so far
        // cannot win, so that is where the window's search ends
        let horizon = |best: Option<Arrival>| best.map_or(listen, |b| b.delay_us.min(listen));
        let hearing = |best: Option<Arrival>, dz: f32| crate::pings::Hearing {
            t_us: r.t_us,
            blank_us: blank,
            horizon_us: horizon(best),
            dz,
        };
        let region = |centre: [f32; 3], axis: [f32; 3], dz: f32| crate::pings::Region {
            centre: [centre[0], centre[1]],
            radius: reach.max,
            // a path longer than the behind reach must enter the piston from the front:
            // axis . v > 0, and the horizontal part of that is at least -|axis z| dz
            cut: ([axis[0], axis[1]], axis[2].abs() * dz),
            near: reach.behind,
        };
        let target = |e: &Emission| Some(e.copter);
        let floor_or_ceiling = |p: &&Plane| matches!(p.surface, Surface::Floor | Surface::Ceiling);
        let direct_region = region(r.pos, r.axis, dz);
        self.pings
            .for_each_heard(&direct_region, &hearing(best, dz), |e| {
                if e.copter == r.copter && e.sonar == r.sonar
                    || ch.vertical_paths_silent(r, e, reach, ceiling_z)
                {
                    return horizon(best);
                }
                // the line of sight (a ray) only for an arrival that would win
                if let Some(a) = ch.direct(r, e, reach)
                    && a.beats(best)
                    && self.clear(vec3(r.pos), vec3(e.pos), c.index, target(e))
                {
                    best = Some(a);
                }
                if ch.reflections {
                    for plane in self.planes.iter().filter(floor_or_ceiling) {
                        if let Some(a) = ch.reflected(r, e, plane, reach) {
                            best = Arrival::earliest(best, a);
                        }
                    }
                }
                horizon(best)
            });
        if ch.reflections {
            for plane in self.planes.iter().filter(|p| !floor_or_ceiling(p)) {
                let d = channel::plane_distance(plane, r.pos);
                if d <= 0.0 || d > reach.max {
                    continue; // `reflected` needs the receiver in front, within reach
                }
                let image = channel::reflect_point(r.pos, plane);
                let axis = channel::reflect_dir(r.axis, plane);
                let image_region = region(image, axis, wall_dz);
                self.pings
                    .for_each_heard(&image_region, &hearing(best, wall_dz), |e| {
                        if !(e.copter == r.copter && e.sonar == r.sonar)
                            && let Some(a) = ch.reflected(r, e, plane, reach)
                        {
                            best = Arrival::earliest(best, a);
                        }
                        horizon(best)
                    });
            }
        }
        best.unwrap_or(NO_ECHO)
    }

    /// The reading a sonar reports for the winning arrival: range, noise, foil noise.
    fn reading(&self, c: &mut Copter, sonar_index: usize, a: &Arrival, wall_distance: f32) -> f32 {
        let ch = self.channel;
        let range = a
            .delay_us
            .is_finite()
            .then(|| (a.delay_us * 1e-6 * ch.speed_of_sound as f64 / 2.0) as f32);
        let foil = match a.surface {
            Some(s)
                if self
                    .planes
                    .iter()
                    .any(|p| p.surface == s && p.material == Material::Foil) =>
            {
                ch.foil_noise_m * (1.0 - wall_distance / ch.foil_noise_range_m).max(0.0)
            }
            _ => 0.0,
        };
        let sigma = (c.spec.sonar.noise_m.powi(2) + foil * foil).sqrt();
        let out = sonar::report(range, sigma, &c.noise[sonar_index], c.noise_k[sonar_index]);
        c.noise_k[sonar_index] += 1;
        out
    }

    fn record(&self, c: &mut Copter, ping: &Ping, t_us: f64, winner: &Arrival, wall_distance: f32) {
        let s = ping.sonar.index();
        let metres = self.reading(c, s, winner, wall_distance);
        // a faulty sensor: no answer, a stuck value or zero instead of the reading
        let Some(metres) = c.afflictions.sonar_reading(ping.sonar, metres) else {
            return;
        };
        c.sonar_counts[s].add(winner.source);
        c.last_source[s] = winner.source;
        if self.record_readings {
            c.recent_readings.push(ReadingRecord {
                t_s: t_us * 1e-6,
                sonar: ping.sonar,
                metres,
                source: winner.source,
            });
        }
        let available = c.world_time_us(ping.available_us).max(0.0) as u64;
        c.onboard.deliver(ping, metres, available);
    }

    /// One copter's sensors and flight software for this step.
    pub fn sense_and_control(&self, c: &mut Copter) {
        if c.crash.is_some() {
            c.commands = [0.0; 4];
            return;
        }
        let pose = c.state.pose;
        let (linvel, angvel) = (c.state.linvel, c.state.angvel);
        let sonar_now = c.sonar_clock_us(self.now_us);
        let dt_us = self.dt as f64 * 1.0e6;
        // Windows that closed before this step: every emission that can reach them is known.
        let clock = Clock::start(self.profile);
        // (`next_close_us` spares a look into the vector, a cache miss in large swarms)
        if c.next_close_us + dt_us <= self.now_us as f64 {
            let mut i = 0;
            while i < c.windows.len() {
                if c.windows[i].close_us + dt_us <= self.now_us as f64 {
                    let w = c.windows.remove(i);
                    let winner = self.close_window(c, &w);
                    self.record(c, &w.ping, w.receiver.t_us, &winner, w.wall_distance);
                } else {
                    i += 1;
                }
            }
            c.next_close_us = c
                .windows
                .iter()
                .map(|w| w.close_us)
                .fold(f64::INFINITY, f64::min);
        }
        let clock = clock.lap(&mut c.profile.channel);
        // Pings due now: geometry frozen at the firing time (model section 3).
        let up = pose.rotation * Vector::Z;
        while let Some(ping) = c.onboard.take_due_ping(sonar_now) {
            if ping.fire_us < c.boot_us {
                continue; // fired before the run began
            }
            let s = ping.sonar.index();
            let dir = pose.rotation * vec3(sonar::axis_flu(ping.sonar));
            let origin = pose.translation + dir * sonar::MOUNT_OFFSET;
            let t_us = c.world_time_us(ping.fire_us);
            let receiver = Receiver {
                copter: c.index,
                sonar: s as u8,
                t_us,
                pos: origin.to_array(),
                axis: dir.to_array(),
                ka: c.ka,
            };
            let wall_distance = self
                .planes
                .iter()
                .map(|p| channel::plane_distance(p, receiver.pos))
                .fold(f32::INFINITY, f32::min);
            let geometry = c.spec.sonar.geometry;
            let own = match geometry {
                GeometryModel::Beam => self.own_echo(c, &receiver, up),
                g => self
                    .geometric_range(origin, dir, up, g, c.index, c.spec.sonar.max_range_m)
                    .map(|r| Arrival {
                        delay_us: self.channel.flight_us(2.0 * r),
                        level_db: f32::INFINITY,
                        source: Source::Own,
                        surface: None,
                    }),
            };
            if !self.channel.enabled {
                // no crosstalk: the reading needs nothing but the own echo
                self.record(c, &ping, t_us, &own.unwrap_or(NO_ECHO), wall_distance);
                continue;
            }
            c.new_emissions.push(Emission {
                t_us,
                copter: c.index,
                sonar: s as u8,
                pos: receiver.pos,
                axis: receiver.axis,
                ka: c.ka,
            });
            c.next_close_us = c.next_close_us.min(t_us + LISTEN_US);
            c.windows.push(OpenWindow {
                ping,
                receiver,
                own,
                close_us: t_us + LISTEN_US,
                wall_distance,
            });
        }
        let clock = clock.lap(&mut c.profile.sensors);
        // A pilot who watches the copter (Mixed-Manual, `wander`).
        if let Some(crate::scenario::PilotSpec::Wander {
            hold_s,
            margin_m,
            region,
        }) = c.spec.pilot
            && !c.onboard.has_external_pilot()
        {
            let k = (self.now_us as f64 * 1e-6 / hold_s).floor() as u64;
            let stream = finken_core::rng::Stream::new(
                c.pilot_seed,
                c.index,
                finken_core::rng::NO_SONAR,
                finken_core::rng::Purpose::PILOT,
            );
            let [sx, sy, _] = self.arena.size;
            let [x0, y0, x1, y1] = region.unwrap_or([0.0, 0.0, sx, sy]);
            let span = |i: u64, lo: f32, hi: f32| {
                let (lo, hi) = (lo.max(margin_m), hi.min([sx, sy][i as usize] - margin_m));
                lo + stream.unit_f32(1000 + 2 * k + i) * (hi - lo).max(0.0)
            };
            let target = Vector::new(span(0, x0, x1), span(1, y0, y1), 0.0);
            let mut a = (target - pose.translation) * 0.5 - linvel * 1.0;
            a.z = 0.0;
            let a_body = pose.rotation.inverse() * a;
            let stick = |deg: f32| {
                (deg / 10.0 * finken_core::mixed_manual::STICK_FULL).clamp(-13_000.0, 13_000.0)
            };
            // forwards needs nose down (negative pitch); to the right (FLU -y) positive roll
            let pitch = -(a_body.x / GRAVITY).atan().to_degrees();
            let roll = (-a_body.y / GRAVITY).atan().to_degrees();
            c.onboard.set_pilot(Some([stick(roll), stick(pitch), 0.0]));
        }
        let clock = clock.lap(&mut c.profile.control);
        // IR
        let down = -up;
        // The ray starts 1 cm inside the body so that a copter resting on the floor (contacts
        // let it sink a few millimetres) still sees the floor.
        let ir_origin = pose.translation + down * (BODY_BOTTOM - IR_INSET);
        let ir_counts = if c.afflictions.ir_failed {
            0.0 // a broken wire: the ADC reads nothing
        } else if c.ir.due(self.now_us) {
            // the ray only when the sensor refreshes; it holds its output in between
            let ir_range = self
                .cast(ir_origin, down, IR_MAX_RANGE, c.index)
                .map(|r| (r - IR_INSET).max(0.0));
            c.ir.read(self.now_us, ir_range)
        } else {
            c.ir.read(self.now_us, None)
        };
        // IMU
        let q = pose.rotation;
        let rates_flu = q.inverse() * angvel;
        let attitude = Quat {
            w: q.w,
            x: q.x,
            y: -q.y,
            z: -q.z,
        };
        let accel_world = (linvel - c.prev_linvel) / self.dt - Vector::new(0.0, 0.0, -GRAVITY);
        let (euler, rates) = c.imu.sample(
            attitude.to_euler(),
            frd_from_flu(rates_flu.to_array()),
            frd_from_flu((q.inverse() * accel_world).to_array()),
        );
        let input = SensorInput {
            attitude: Quat::from_euler(euler[0], euler[1], euler[2]),
            rates,
            ir_counts,
        };
        let clock = clock.lap(&mut c.profile.sensors);
        c.commands = c.onboard.step(self.now_us, self.dt, &input);
        clock.lap(&mut c.profile.control);
        c.prev_linvel = linvel;
    }
}
