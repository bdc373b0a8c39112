//! The simulation: copters as rapier3d rigid bodies in the arena, stepped at the physics
//! rate with their flight software, crash detection and the statistics of the summary.
//!
//! Determinism: copters are processed in scenario order; rapier runs single-threaded with
//! `enhanced-determinism`; every random number comes from a counter-based stream keyed by
//! (seed, copter, sonar, purpose, k); nothing that affects state iterates a hash map.

use finken_core::Sonar;
use finken_core::rng::{NO_SONAR, Purpose, Stream};
use rapier3d::prelude::*;

use crate::arena::{Arena, Plane, Surface};
use crate::channel::Emission;
use crate::copter::{AirframeParams, GRAVITY, Motors};
use crate::downwash::DownwashParams;
use crate::fault::{Fault, FaultKind, SonarState};
use crate::flight::{BodyState, RELEASE_MARGIN};
use crate::grid::Grid;
use crate::imu::Imu;
use crate::ir::IrSensor;
use crate::onboard::Onboard;
use crate::pool::Pool;
use crate::scenario::{CopterSpec, Mode, Resolved, Start};
use crate::sensing::{LISTEN_US, OpenWindow, ReadingRecord, SenseContext, SonarCounts};
use crate::sonar;
use crate::telemetry::{Link, Message, SensorModel};

/// Cell size of the spatial grid over emissions, m (a ping reaches 15 m).
const GRID_CELL: f32 = 4.0;
/// Below this many copters per thread the sensing stage runs on one thread: starting the
/// threads each step costs more than it saves (measured: 10 and 100 copters ran slower on
/// two threads than on one). Results are the same either way.
const MIN_COPTERS_PER_THREAD: usize = 128;
/// Cell size of the spatial grid over copters, m: contact checks reach half a metre and
/// sonar rays a few metres, so small cells keep each query to a few copters.
const COPTER_CELL: f32 = 1.0;
/// Thickness of the room's walls, floor and ceiling colliders, m.
const WALL_THICKNESS: f32 = 0.5;
/// Distance from the body centre down to the IR sensor and the landing gear, m. \[A\]
pub const BODY_BOTTOM: f32 = 0.025;
/// Impact speed on the floor above which a contact is a crash, m/s. \[A\] 3 m/s: a fall from
/// about 0.45 m; the flight plan cuts the motors at 0.25 m when landing.
pub const FLOOR_CRASH_SPEED: f32 = 3.0;

/// Why and when a copter crashed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crash {
    /// Simulated time, s.
    pub time_s: f64,
    /// What it hit.
    pub cause: Surface,
    /// The impact speed along the contact normal, m/s.
    pub speed: f32,
}

/// Something that happened, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Physics step.
    pub step: u64,
    /// Copter index.
    pub copter: u32,
    /// What.
    pub kind: EventKind,
}

/// The kinds of events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    /// A crash.
    Crashed(Crash),
    /// Fault number `index` of the scenario began (`started`) or ended.
    Fault {
        /// Index in the scenario's faults.
        index: u32,
        /// What.
        kind: crate::fault::FaultKind,
        /// Began (true) or ended.
        started: bool,
        /// When, s.
        time_s: f64,
    },
}

/// Running statistics of one copter, sampled at the tracking rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackStats {
    /// Samples taken.
    pub n: u64,
    mean: [f64; 2],
    m2: [f64; 2],
    /// Smallest distance from the centre to a wall, m.
    pub min_wall_distance: f32,
    /// Smallest centre distance to another copter, m (infinite alone).
    pub min_copter_distance: f32,
}

impl TrackStats {
    fn new() -> Self {
        TrackStats {
            n: 0,
            mean: [0.0; 2],
            m2: [0.0; 2],
            min_wall_distance: f32::INFINITY,
            min_copter_distance: f32::INFINITY,
        }
    }

    fn add(&mut self, x: f32, y: f32) {
        self.n += 1;
        for (i, v) in [x as f64, y as f64].into_iter().enumerate() {
            let d = v - self.mean[i];
            self.mean[i] += d / self.n as f64;
            self.m2[i] += d * (v - self.mean[i]);
        }
    }

    /// Mean of x and y, m.
    pub fn mean(&self) -> [f64; 2] {
        self.mean
    }

    /// Standard deviation of x and y, m (population).
    pub fn std(&self) -> [f64; 2] {
        let n = self.n.max(1) as f64;
        [(self.m2[0] / n).sqrt(), (self.m2[1] / n).sqrt()]
    }
}

/// One simulated copter.
pub struct Copter {
    /// Index in the scenario.
    pub index: u32,
    /// Its scenario entry.
    pub spec: CopterSpec,
    /// The rigid body.
    pub body: RigidBodyHandle,
    /// Its (compound) collider.
    pub collider: ColliderHandle,
    /// Physical parameters.
    pub airframe: AirframeParams,
    /// Its flight software.
    pub onboard: Onboard,
    /// Rotor thrusts.
    pub motors: Motors,
    /// The last motor commands.
    pub commands: [f32; 4],
    /// Set once it has crashed.
    pub crash: Option<Crash>,
    /// Tracking statistics.
    pub stats: TrackStats,
    /// Readings per sonar by where they came from.
    pub sonar_counts: [SonarCounts; 4],
    /// Readings since the log last took them.
    pub recent_readings: Vec<ReadingRecord>,
    /// Where each sonar's last reading came from (front, right, back, left).
    pub last_source: [crate::channel::Source; 4],
    /// The clock's rate against world time: 1 + its error.
    pub clock_scale: f64,
    /// How long before the run's start the copter booted: its sonar schedule's phase, us.
    pub boot_us: u64,
    /// A point of the copter's clock: (world us, clock us); the clock runs at
    /// `1 / clock_scale` from there. At the start (0, boot_us); a clock-drift fault moves it.
    pub clock_origin: (f64, u64),
    /// What its active faults do to it.
    pub afflictions: crate::fault::Afflictions,
    /// Its pose and velocities (finken's, whether it flies free or rapier has it).
    pub state: BodyState,
    /// Whether rapier simulates it this step (near a contact, parked or crashed).
    pub in_rapier: bool,
    /// Its pose at the start of the step (to fall back on if its state goes non-finite).
    pub(crate) last_pose: Pose,
    /// The scenario's seed, for the watching pilot's targets.
    pub(crate) pilot_seed: u64,
    pub(crate) noise: [Stream; 4],
    pub(crate) noise_k: [u64; 4],
    turn_rate: f32,
    yaw: f32,
    pub(crate) prev_linvel: Vector,
    pub(crate) ka: f32,
    pub(crate) windows: Vec<OpenWindow>,
    /// Where this copter's sensing stage spent its time (when profiling).
    pub(crate) profile: crate::sensing::Profile,
    /// The earliest `close_us` of `windows` (infinite if none).
    pub(crate) next_close_us: f64,
    pub(crate) new_emissions: Vec<Emission>,
    /// This step's rotor force and torque for rapier (copters it simulates), world.
    rapier_wrench: Option<(Vector, Vector)>,
    pub(crate) ir: IrSensor,
    pub(crate) imu: Imu,
}

impl Copter {
    /// The IMU as telemetry reports it: attitude (roll, pitch, yaw; NED to FRD), body rates
    /// (FRD, rad/s), specific force (FRD, m/s^2), from the latest step (zeros before the
    /// first).
    pub fn imu_output(&self) -> [[f32; 3]; 3] {
        self.imu.output()
    }

    /// Its IR unit's gain (1 +- the spread).
    pub fn ir_gain(&self) -> f32 {
        self.ir.gain()
    }
}

/// What the hand-over needs of a copter, taken where the copter is in the cache anyway (at
/// the end of its forces stage, after rapier's step, after a crash), so that the hand-over
/// reads compact vectors instead of every copter again.
#[derive(Debug, Clone, Copy)]
struct Brief {
    pose: Pose,
    speed: f32,
    non_finite: bool,
    in_rapier: bool,
    parked: bool,
    status: Status,
}

/// Whether a copter flies, for the hand-over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Flying,
    /// Crashed on something: rapier lets it fall and lie.
    Wreck,
    /// Taken out for a non-finite state: out of rapier for good.
    TakenOut,
}

impl Brief {
    fn of(c: &Copter) -> Brief {
        let status = match c.crash {
            Some(k) if k.cause == Surface::NonFinite => Status::TakenOut,
            Some(_) => Status::Wreck,
            None => Status::Flying,
        };
        Brief {
            pose: c.state.pose,
            speed: c.state.linvel.length(),
            non_finite: !c.state.is_finite(),
            in_rapier: c.in_rapier,
            parked: c.spec.mode == Mode::Parked,
            status,
        }
    }
}

/// A running simulation.
pub struct Simulation {
    /// The scenario and its arena.
    pub resolved: Resolved,
    world: PhysicsWorld,
    /// The copters, in scenario order.
    pub copters: Vec<Copter>,
    step: u64,
    dt: f32,
    events: Vec<Event>,
    next_track: u64,
    cones: Vec<[f32; 3]>,
    pool: Pool,
    planes: Vec<Plane>,
    emissions: std::collections::VecDeque<Emission>,
    pings: crate::pings::PingIndex,
    timings: StepTimings,
    link: Option<Link>,
    record_readings: bool,
    faults: Vec<Fault>,
    fault_state: Vec<FaultState>,
    shapes: Vec<SharedShape>,
    radii: Vec<f32>,
    half_heights: Vec<f32>,
    max_radius: f32,
    static_boxes: Vec<([f32; 3], [f32; 3])>,
    copter_grid: Grid,
    /// Every copter's pose and centre as the last hand-over saw them (they do not change
    /// before the next step's sensing).
    poses: Vec<Pose>,
    centres: Vec<[f32; 3]>,
    /// The copters rapier simulates or moves (in rapier or parked), ascending: the serial
    /// stages visit only these, not all copters (at 10,000 copters each pass over all of
    /// them is 10,000 cache misses).
    rapier_list: Vec<u32>,
    per_thread: usize,
    profiling: bool,
    /// The channel's reaches, computed once (they solve for path lengths).
    reach: crate::channel::Reach,
    echo_reach: f32,
}

/// Where a fault stands in the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultState {
    /// Active now.
    pub active: bool,
    /// Over.
    pub ended: bool,
    /// The value a stuck sonar repeats (set when it sticks).
    pub stuck_m: f32,
}

/// Where the time of the steps so far went (wall clock).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimings {
    /// Sensors, acoustic channel and flight software.
    pub sensing: std::time::Duration,
    /// Rotor forces and drag.
    pub forces: std::time::Duration,
    /// The rapier step.
    pub physics: std::time::Duration,
    /// Crash detection, statistics and the emission log.
    pub bookkeeping: std::time::Duration,
}

pub(crate) fn vec3(a: [f32; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

fn build_arena(world: &mut PhysicsWorld, arena: &Arena) {
    let [sx, sy, sz] = arena.size;
    let t = WALL_THICKNESS;
    let h = t / 2.0;
    let m = t; // walls reach past the corners
    let mut slab = |half: [f32; 3], center: [f32; 3], s: Surface| {
        let c = ColliderBuilder::cuboid(half[0], half[1], half[2])
            .translation(vec3(center))
            .user_data(s.to_user_data())
            .build();
        world.colliders.insert(c);
    };
    slab(
        [h, sy / 2.0 + m, sz / 2.0 + m],
        [-h, sy / 2.0, sz / 2.0],
        Surface::WallXMin,
    );
    slab(
        [h, sy / 2.0 + m, sz / 2.0 + m],
        [sx + h, sy / 2.0, sz / 2.0],
        Surface::WallXMax,
    );
    slab(
        [sx / 2.0 + m, h, sz / 2.0 + m],
        [sx / 2.0, -h, sz / 2.0],
        Surface::WallYMin,
    );
    slab(
        [sx / 2.0 + m, h, sz / 2.0 + m],
        [sx / 2.0, sy + h, sz / 2.0],
        Surface::WallYMax,
    );
    slab(
        [sx / 2.0 + m, sy / 2.0 + m, h],
        [sx / 2.0, sy / 2.0, -h],
        Surface::Floor,
    );
    if arena.ceiling {
        slab(
            [sx / 2.0 + m, sy / 2.0 + m, h],
            [sx / 2.0, sy / 2.0, sz + h],
            Surface::Ceiling,
        );
    }
    for (i, b) in arena.boxes.iter().enumerate() {
        let c = ColliderBuilder::cuboid(b.size[0] / 2.0, b.size[1] / 2.0, b.size[2] / 2.0)
            .translation(vec3(b.center))
            .rotation(Vector::new(0.0, 0.0, b.yaw_deg.to_radians()))
            .user_data(Surface::Box(i as u32).to_user_data())
            .build();
        world.colliders.insert(c);
    }
    for (i, o) in arena.obstacles.iter().enumerate() {
        let pts: Vec<Vector> = o.points.iter().map(|p| vec3(*p)).collect();
        // validated: the hull exists
        if let Some(b) = ColliderBuilder::convex_hull(&pts) {
            world.colliders.insert(
                b.user_data(Surface::Obstacle(i as u32).to_user_data())
                    .build(),
            );
        }
    }
}

/// The world-aligned boxes around the arena's boxes and obstacles, for the contact check.
fn static_aabbs(world: &PhysicsWorld, arena: &Arena) -> Vec<([f32; 3], [f32; 3])> {
    if arena.boxes.is_empty() && arena.obstacles.is_empty() {
        return Vec::new();
    }
    world
        .colliders
        .iter()
        .filter(|(_, co)| {
            matches!(
                Surface::from_user_data(co.user_data),
                Surface::Box(_) | Surface::Obstacle(_)
            )
        })
        .map(|(_, co)| {
            let a = co.compute_aabb();
            (a.mins.to_array(), a.maxs.to_array())
        })
        .collect()
}

/// The copter's colliders: the body box, two arms and four rotor discs, as one compound.
fn copter_shape(a: &AirframeParams) -> SharedShape {
    let [bx, by, bz] = a.body_size;
    let arm_len = a.arm * std::f32::consts::SQRT_2;
    let mut parts = vec![(
        Pose::IDENTITY,
        SharedShape::cuboid(bx / 2.0, by / 2.0, bz / 2.0),
    )];
    for angle in [std::f32::consts::FRAC_PI_4, -std::f32::consts::FRAC_PI_4] {
        let pose = Pose::from_rotation(Rotation::from_rotation_z(angle));
        parts.push((pose, SharedShape::cuboid(arm_len, 0.01, 0.005)));
    }
    let disc = SharedShape::cylinder(0.005, a.rotor_diameter / 2.0);
    for r in a.rotor_positions() {
        let pose = Pose::from_parts(
            Vector::new(r[0], r[1], bz / 2.0 - 0.005),
            Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2),
        );
        parts.push((pose, disc.clone()));
    }
    SharedShape::compound(parts)
}

impl Simulation {
    /// Builds the simulation of a validated scenario.
    pub fn new(resolved: Resolved) -> Result<Self, crate::error::InputError> {
        let s = &resolved.scenario;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -GRAVITY);
        let dt = (1.0 / s.physics_hz) as f32;
        world.integration_parameters.dt = dt;
        build_arena(&mut world, &resolved.arena);
        let mut copters = Vec::with_capacity(s.copters.len());
        let mut shapes = Vec::with_capacity(s.copters.len());
        for (i, spec) in s.copters.iter().enumerate() {
            let index = i as u32;
            let airframe = spec.airframe_params();
            let hover_z = spec.flight_plan.hover_setpoint + BODY_BOTTOM;
            let z = match (spec.position.get(2), spec.start, spec.mode) {
                (Some(z), _, _) => z.max(BODY_BOTTOM + 0.001),
                (None, Start::Hover, Mode::Autonomous | Mode::MixedManual) => hover_z,
                _ => BODY_BOTTOM + 0.001,
            };
            let yaw = spec.yaw_deg.to_radians();
            let inertia = airframe.inertia();
            let builder = if spec.mode == Mode::Parked {
                RigidBodyBuilder::kinematic_position_based()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let body = builder
                .translation(Vector::new(spec.position[0], spec.position[1], z))
                .rotation(Vector::new(0.0, 0.0, yaw))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    airframe.mass,
                    vec3(inertia),
                ))
                .user_data(Surface::Copter(index).to_user_data())
                .build();
            let body = world.bodies.insert(body);
            let shape = copter_shape(&airframe);
            shapes.push(shape.clone());
            let collider = ColliderBuilder::new(shape)
                .density(0.0)
                .friction(0.8)
                .restitution(0.1)
                .user_data(Surface::Copter(index).to_user_data())
                .build();
            let collider = world
                .colliders
                .insert_with_parent(collider, body, &mut world.bodies);
            // boot phase and clock error: the copter's own streams
            let boot = Stream::new(s.seed, index, NO_SONAR, Purpose::BOOT_PHASE);
            let phase_us = match spec.boot_phase_ms {
                Some(ms) => (ms * 1000.0).round() as u64,
                None => boot.up_to(0, 999_999),
            };
            let clock = Stream::new(s.seed, index, NO_SONAR, Purpose::CLOCK_ERROR);
            let ppm = spec
                .clock_ppm
                .unwrap_or_else(|| s.channel.clock_ppm_sigma * clock.normal_f32(0) as f64);
            let onboard = Onboard::new(spec, index, s.seed, &airframe, -yaw).map_err(|e| {
                crate::error::InputError {
                    location: crate::error::Location {
                        file: format!("<scenario {}>", s.name).into(),
                        line: 1,
                        column: 1,
                    },
                    field: format!("copters[{i}].{}", e.field),
                    message: e.reason.into(),
                }
            })?;
            let hover_thrust = if onboard.motors_on() {
                airframe.mass * GRAVITY / 4.0
            } else {
                0.0
            };
            copters.push(Copter {
                index,
                spec: spec.clone(),
                body,
                collider,
                airframe,
                onboard,
                motors: Motors {
                    thrust: [hover_thrust; 4],
                },
                commands: [0.0; 4],
                crash: None,
                stats: TrackStats::new(),
                noise: Sonar::ALL.map(|so| sonar::noise_stream(s.seed, index, so)),
                noise_k: [0; 4],
                turn_rate: spec.turn_deg_s.to_radians(),
                yaw,
                prev_linvel: Vector::ZERO,
                sonar_counts: [SonarCounts::default(); 4],
                recent_readings: Vec::new(),
                last_source: [crate::channel::Source::None; 4],
                clock_scale: 1.0 + ppm * 1.0e-6,
                boot_us: phase_us,
                clock_origin: (0.0, phase_us),
                state: BodyState::of(&world.bodies[body]),
                in_rapier: true,
                last_pose: *world.bodies[body].position(),
                afflictions: crate::fault::Afflictions::default(),
                pilot_seed: s.seed,
                ka: spec.sonar.variant.ka(),
                windows: Vec::new(),
                new_emissions: Vec::new(),
                profile: Default::default(),
                next_close_us: f64::INFINITY,
                rapier_wrench: None,
                ir: IrSensor::new(spec.ir, s.seed, index),
                imu: Imu::new(s.seed, index),
            });
        }
        // Fill the broad phase now, so that the first step's ray casts see the arena and the
        // copters (rapier indexes colliders only when it updates collision detection).
        world.detect_collisions(&(), &());
        let planes = resolved.arena.planes();
        let link = s
            .telemetry
            .enabled
            .then(|| Link::new(&s.telemetry, copters.len()));
        let ids: Vec<&str> = s.copters.iter().map(|c| c.id.as_str()).collect();
        let faults: Vec<Fault> = s
            .faults
            .iter()
            .enumerate()
            .map(|(k, f)| Fault::resolve(f, k as u32, &ids, s.seed))
            .collect();
        let fault_state = vec![
            FaultState {
                active: false,
                ended: false,
                stuck_m: f32::NAN,
            };
            faults.len()
        ];
        let radii: Vec<f32> = shapes.iter().map(crate::flight::bounding_radius).collect();
        let max_radius = radii.iter().copied().fold(0.0, f32::max);
        let half_heights: Vec<f32> = shapes
            .iter()
            .map(|sh| {
                let a = sh.compute_local_aabb();
                a.maxs.z.max(-a.mins.z)
            })
            .collect();
        let static_boxes = static_aabbs(&world, &resolved.arena);
        let mut sim = Simulation {
            shapes,
            radii,
            half_heights,
            max_radius,
            static_boxes,
            copter_grid: Grid::default(),
            poses: Vec::new(),
            centres: Vec::new(),
            rapier_list: Vec::new(),
            per_thread: MIN_COPTERS_PER_THREAD,
            profiling: false,
            reach: resolved.scenario.channel.reach(),
            echo_reach: resolved.scenario.channel.copter_echo_reach(),
            link,
            faults,
            fault_state,
            record_readings: false,
            planes,
            emissions: std::collections::VecDeque::new(),
            pings: crate::pings::PingIndex::default(),
            timings: StepTimings::default(),
            resolved,
            world,
            copters,
            step: 0,
            dt,
            events: Vec::new(),
            next_track: 0,
            cones: sonar::cone_directions(sonar::VREP_HALF_ANGLE),
            pool: Pool::new(1),
        };
        let briefs = sim.copters.iter().map(Brief::of).collect();
        sim.hand_over(briefs);
        Ok(sim)
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.step as f64 / self.resolved.scenario.physics_hz
    }

    /// Simulated time of step `k`, integer microseconds.
    fn time_us(&self, k: u64) -> u64 {
        // (the cast truncates, the floor of this non-negative value)
        (k as f64 * 1.0e6 / self.resolved.scenario.physics_hz) as u64
    }

    /// Physics steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The physics step, s.
    pub fn dt(&self) -> f32 {
        self.dt
    }

    /// Number of steps for the scenario's duration.
    pub fn total_steps(&self) -> u64 {
        (self.resolved.scenario.duration_s * self.resolved.scenario.physics_hz).round() as u64
    }

    /// The events so far, in order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Pose of copter `i`: position and rotation (world from FLU body).
    pub fn pose(&self, i: usize) -> Pose {
        self.copters[i].state.pose
    }

    /// Linear and angular velocity (world frame) of copter `i`.
    pub fn velocity(&self, i: usize) -> (Vector, Vector) {
        let s = &self.copters[i].state;
        (s.linvel, s.angvel)
    }

    /// Sets how many copters each thread must have at least before the sensing stage is
    /// split over threads (default 128); for tests of the parallel path and benchmarks.
    /// Results do not depend on it.
    pub fn set_parallel_threshold(&mut self, copters_per_thread: usize) {
        self.per_thread = copters_per_thread.max(1);
    }

    /// Sets how many threads the per-copter stages use (sensing and flight software,
    /// forces and free flight, downwash, the hand-over to rapier; 1 = this thread). The
    /// threads live until the next call or the end of the simulation. Results are
    /// bit-identical for every count: each copter's work reads the world and writes only
    /// that copter.
    pub fn set_threads(&mut self, threads: usize) {
        if threads.max(1) != self.pool.threads() {
            self.pool = Pool::new(threads);
        }
    }

    /// The threads the per-copter stages use.
    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    fn split(&self) -> Split<'_> {
        Split {
            pool: &self.pool,
            per_thread: self.per_thread,
        }
    }

    /// Advances one physics step.
    pub fn step(&mut self) {
        let now_us = self.time_us(self.step);
        let dt = self.dt;
        // 0. Faults that begin or end now.
        self.update_faults(now_us);
        // 1. Sensing and flight software (reads the world, writes each copter's own state).
        let t0 = std::time::Instant::now();
        // the poses and the grid over the copters that the last hand-over took: the
        // positions have not changed since
        let centres = std::mem::take(&mut self.centres);
        let poses = std::mem::take(&mut self.poses);
        let copter_grid = std::mem::take(&mut self.copter_grid);
        let ctx = SenseContext {
            world: &self.world,
            cones: &self.cones,
            now_us,
            dt,
            channel: &self.resolved.scenario.channel,
            planes: &self.planes,
            pings: &self.pings,
            reach: self.reach,
            echo_reach: self.echo_reach,
            centres: &centres,
            copter_grid: &copter_grid,
            arena: &self.resolved.arena,
            record_readings: self.record_readings,
            profile: self.profiling,
            poses: &poses,
            shapes: &self.shapes,
            max_radius: self.max_radius,
            half_heights: &self.half_heights,
        };
        let split = Split {
            pool: &self.pool,
            per_thread: self.per_thread,
        };
        let emitted = split.map_mut(&mut self.copters, |_, c| {
            c.last_pose = c.state.pose;
            ctx.sense_and_control(c);
            !c.new_emissions.is_empty()
        });
        // New emissions join the log in copter order; those too old to arrive anywhere leave.
        let t1 = std::time::Instant::now();
        let mut changed = false;
        for (i, _) in emitted.iter().enumerate().filter(|(_, e)| **e) {
            changed = true;
            self.emissions
                .extend(self.copters[i].new_emissions.drain(..));
        }
        // The log is in firing order, give or take a step, so the stale ones are at its
        // front: taking them from there moves nothing (one left behind a fresher one stays a
        // little longer, and the windows' time test skips it).
        let keep_after = now_us as f64 - 2.0 * LISTEN_US - 20_000.0;
        while self.emissions.front().is_some_and(|e| e.t_us < keep_after) {
            self.emissions.pop_front();
            changed = true;
        }
        // the grid holds indices into the log: rebuild it whenever the log changed
        if changed || self.pings.len() != self.emissions.len() {
            self.pings = crate::pings::PingIndex::build(
                GRID_CELL,
                self.resolved.scenario.channel.speed_of_sound as f64 * 1.0e-6,
                now_us as f64,
                self.emissions.iter(),
            );
        }
        let t2 = std::time::Instant::now();
        // 2. Forces, and free flight integrated by finken; copters near a contact go to
        // rapier with their forces.
        let dt = self.dt;
        let downwash = self.downwash_forces(&copter_grid, &centres);
        let gravity = self.world.gravity;
        let any_in_rapier = self
            .rapier_list
            .iter()
            .any(|&i| self.copters[i as usize].in_rapier);
        // each copter's own forces and free flight, on any number of threads; rapier's
        // bodies are written afterwards, in copter order
        // (each copter also gives what the hand-over needs of it, taken while it is in the
        // cache; those rapier moves give it again after its step)
        let mut briefs = split.map_mut(&mut self.copters, |i, c| {
            c.rapier_wrench = None;
            if c.spec.mode == Mode::Parked || c.crash.is_some() {
                // a wreck's rotors stopped with the crash; rapier lets it fall and, once it
                // lies still, sleep
                return Brief::of(c);
            }
            let a = &c.airframe;
            c.motors.step(c.commands, a.motor_tau, dt);
            let battery = c.afflictions.battery_thrust_factor();
            let f: [f32; 4] = core::array::from_fn(|k| {
                c.motors.thrust[k] * c.afflictions.motor_factor[k] * battery
            });
            let mut torque_flu = Vector::ZERO;
            for (k, r) in a.rotor_positions().iter().enumerate() {
                torque_flu.x += r[1] * f[k];
                torque_flu.y -= r[0] * f[k];
                // reaction torque: the yaw mixing sign says which way (FRD), z flips to FLU
                torque_flu.z -= finken_core::attitude::MIX_YAW[k] * a.yaw_torque_per_newton * f[k];
            }
            let st = &mut c.state;
            let rot = st.pose.rotation;
            let thrust = rot * Vector::new(0.0, 0.0, f.iter().sum::<f32>());
            let force = thrust - st.linvel * a.linear_drag - Vector::Z * downwash[i];
            let torque = rot * torque_flu - st.angvel * a.angular_drag;
            if c.in_rapier {
                c.rapier_wrench = Some((force, torque));
            } else {
                crate::flight::integrate(st, force, torque, a.mass, a.inertia(), gravity, dt);
            }
            Brief::of(c)
        });
        for &i in &self.rapier_list {
            let c = &mut self.copters[i as usize];
            if c.spec.mode == Mode::Parked {
                c.yaw += c.turn_rate * dt;
                self.world.bodies[c.body]
                    .set_next_kinematic_rotation(Rotation::from_rotation_z(c.yaw));
            } else if let Some((force, torque)) = c.rapier_wrench {
                let b = &mut self.world.bodies[c.body];
                b.reset_forces(false);
                b.reset_torques(false);
                b.add_force(force, true);
                b.add_torque(torque, true);
            }
        }
        // 3. Physics: rapier for the copters near contacts (skipped when there are none).
        let t3 = std::time::Instant::now();
        if any_in_rapier {
            self.world.step();
            for &i in &self.rapier_list {
                let c = &mut self.copters[i as usize];
                if c.in_rapier {
                    c.state = BodyState::of(&self.world.bodies[c.body]);
                    briefs[i as usize] = Brief::of(c);
                }
            }
        }
        let t4 = std::time::Instant::now();
        self.step += 1;
        // 4. Crashes, then who needs rapier next step.
        self.detect_crashes(&mut briefs);
        self.hand_over(briefs);
        // 5. Telemetry: what is due on each copter's clock goes onto the link.
        self.step_telemetry();
        // 6. Tracking statistics at the tracking rate.
        let track_hz = self.resolved.scenario.log.tracking_hz;
        while (self.next_track as f64) / track_hz <= self.time_s() {
            self.next_track += 1;
            self.sample_stats();
        }
        let t5 = std::time::Instant::now();
        let tm = &mut self.timings;
        tm.sensing += t1 - t0;
        tm.forces += t3 - t2;
        tm.physics += t4 - t3;
        tm.bookkeeping += (t2 - t1) + (t5 - t4);
    }

    /// The downward force of the wakes of copters above on each copter, N (zero with the
    /// model off, for parked and crashed copters, and for copters side by side).
    fn downwash_forces(&self, grid: &Grid, centres: &[[f32; 3]]) -> Vec<f32> {
        let p = &self.resolved.scenario.downwash;
        if !p.enabled {
            return vec![0.0; self.copters.len()];
        }
        let area =
            |a: &AirframeParams| 4.0 * std::f32::consts::PI * (a.rotor_diameter / 2.0).powi(2);
        let flying = |c: &Copter| c.crash.is_none() && c.spec.mode != Mode::Parked;
        self.split().map(self.copters.len(), |i| {
            let below = &self.copters[i];
            if !flying(below) {
                return 0.0;
            }
            let me = centres[below.index as usize];
            let mut w = 0.0f32;
            grid.for_each_near(me, p.range, |j| {
                let above = &self.copters[j as usize];
                let c = centres[j as usize];
                let dz = c[2] - me[2];
                if j == below.index || !flying(above) || dz <= 0.0 {
                    return;
                }
                let r = ((c[0] - me[0]).powi(2) + (c[1] - me[1]).powi(2)).sqrt();
                if r > p.range {
                    return;
                }
                let t: f32 = above.motors.thrust.iter().sum();
                let u_h = DownwashParams::exit_speed(t, area(&above.airframe));
                w += p.wake_speed(u_h, 2.0 * above.airframe.rotor_diameter, dz, r);
            });
            let t: f32 = below.motors.thrust.iter().sum();
            let u_below = DownwashParams::exit_speed(t, area(&below.airframe));
            if w > 0.0 { p.force(t, u_below, w) } else { 0.0 }
        })
    }

    /// Keep every sonar reading in `Copter::recent_readings` until someone takes them (the
    /// log does); off by default, so a run without a log does not grow.
    pub fn set_record_readings(&mut self, on: bool) {
        self.record_readings = on;
    }

    /// The telemetry link (None with `[telemetry] enabled = false`).
    pub fn link(&self) -> Option<&Link> {
        self.link.as_ref()
    }

    /// The telemetry link, to take its received messages.
    pub fn link_mut(&mut self) -> Option<&mut Link> {
        self.link.as_mut()
    }

    fn step_telemetry(&mut self) {
        let now_us = self.time_us(self.step);
        let Some(link) = self.link.as_mut() else {
            return;
        };
        for (i, c) in self.copters.iter().enumerate() {
            let local_s = c.sonar_clock_us(now_us) as f64 * 1e-6;
            let due = link.due(i, local_s, |t| {
                c.world_time_us((t * 1e6).round() as u64) * 1e-6
            });
            for (message, t_s) in due {
                if t_s < 0.0 {
                    continue; // before the run started
                }
                let content = (message == Message::FinkenSensorModel).then(|| sensor_model(c));
                link.send(i, message, t_s, content, c.afflictions.link_up);
            }
        }
        link.advance(now_us as f64 * 1e-6);
    }

    /// Where the time of the steps so far went.
    pub fn timings(&self) -> StepTimings {
        self.timings
    }

    /// Times the parts of the sensing stage of every copter (a few clock reads per copter
    /// and step, so a little slower); see [`Simulation::profile`]. Off by default.
    pub fn set_profiling(&mut self, on: bool) {
        self.profiling = on;
    }

    /// The sensing stage's time by part, summed over the copters (zero unless
    /// [`Simulation::set_profiling`]). With several threads the sum is CPU time, more than
    /// the stage's wall time.
    pub fn profile(&self) -> crate::sensing::Profile {
        let mut p = crate::sensing::Profile::default();
        for c in &self.copters {
            p += c.profile;
        }
        p
    }

    /// The scenario's faults as resolved for this run (random copters and times drawn).
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// Where each fault stands.
    pub fn fault_states(&self) -> &[FaultState] {
        &self.fault_state
    }

    fn update_faults(&mut self, now_us: u64) {
        let t = now_us as f64 * 1e-6;
        let mut changed: Vec<u32> = Vec::new();
        for (k, f) in self.faults.iter().enumerate() {
            let st = &mut self.fault_state[k];
            let c = &mut self.copters[f.copter as usize];
            let (start, end) = (
                !st.active && !st.ended && t >= f.start_s,
                st.active && t >= f.end_s,
            );
            if !(start || end) {
                continue;
            }
            if start {
                st.active = true;
                if let Some(s) = f.sonar {
                    st.stuck_m = c.onboard.raw_readings()[s];
                }
            } else {
                st.active = false;
                st.ended = true;
            }
            if f.kind == FaultKind::ClockDrift {
                // re-anchor the clock where it stands, then run at the new rate
                let local = c.sonar_clock_us(now_us);
                c.clock_origin = (now_us as f64, local);
                let ppm = if start {
                    f.ppm
                } else {
                    c.spec.clock_ppm.unwrap_or(0.0)
                };
                c.clock_scale = 1.0 + ppm * 1.0e-6;
            }
            self.events.push(Event {
                step: self.step,
                copter: f.copter,
                kind: EventKind::Fault {
                    index: f.index,
                    kind: f.kind,
                    started: start,
                    time_s: t,
                },
            });
            changed.push(f.copter);
        }
        // a ramping battery sag changes every step
        for (k, f) in self.faults.iter().enumerate() {
            if f.kind == FaultKind::BatterySag && f.ramp_s > 0.0 && self.fault_state[k].active {
                changed.push(f.copter);
            }
        }
        changed.sort_unstable();
        changed.dedup();
        for i in changed {
            // what the copter suffers: every active fault of it, in scenario order
            let mut a = crate::fault::Afflictions::default();
            for (k, f) in self.faults.iter().enumerate() {
                if f.copter != i || !self.fault_state[k].active {
                    continue;
                }
                let sonar = |a: &mut crate::fault::Afflictions, st: SonarState| {
                    if let Some(s) = f.sonar {
                        a.sonar[s.index()] = st;
                    }
                };
                match f.kind {
                    FaultKind::SonarDropout => sonar(&mut a, SonarState::Dropout),
                    FaultKind::SonarStuck => {
                        sonar(&mut a, SonarState::Stuck(self.fault_state[k].stuck_m))
                    }
                    FaultKind::SonarZero => sonar(&mut a, SonarState::Zero),
                    FaultKind::IrFailure => a.ir_failed = true,
                    FaultKind::MotorLoss | FaultKind::ThrustLoss => {
                        a.motor_factor[f.motor] *= f.factor
                    }
                    FaultKind::BatterySag => a.battery_v = a.battery_v.min(f.volts_at(t)),
                    FaultKind::LinkLoss => a.link_up = false,
                    FaultKind::ClockDrift => {}
                }
            }
            let c = &mut self.copters[i as usize];
            c.onboard.set_battery_v(a.battery_v);
            c.afflictions = a;
        }
    }

    /// Sets a copter's linear velocity (world frame, m/s): for fault injection and tests.
    pub fn set_velocity(&mut self, i: usize, linvel: [f32; 3]) {
        if let Some(c) = self.copters.get_mut(i) {
            c.state.linvel = vec3(linvel);
            if c.in_rapier {
                self.world.bodies[c.body].set_linvel(vec3(linvel), true);
            }
        }
    }

    /// Marks copters whose state went non-finite as failed. rapier quarantines such bodies
    /// itself (disables them, rolls back their pose, zeroes their velocity, so no contact
    /// carries the NaN to others) and reports them; finken records them, in copter order.
    fn isolate_non_finite(&mut self, briefs: &mut [Brief]) {
        let time_s = self.time_s();
        let mut failed: Vec<usize> = self
            .world
            .quarantine()
            .bodies()
            .iter()
            .filter_map(
                |h| match Surface::from_user_data(self.world.bodies.get(*h)?.user_data) {
                    Surface::Copter(i) => Some(i as usize),
                    _ => None,
                },
            )
            .collect();
        // a free-flying copter whose state went non-finite: back to its last finite pose,
        // at rest (as rapier's quarantine does)
        for i in (0..briefs.len()).filter(|&i| briefs[i].non_finite) {
            let c = &mut self.copters[i];
            let pose = self.world.bodies[c.body].position();
            c.state = BodyState {
                pose: if c.last_pose.translation.is_finite() && c.last_pose.rotation.is_finite() {
                    c.last_pose
                } else {
                    *pose
                },
                linvel: Vector::ZERO,
                angvel: Vector::ZERO,
            };
            failed.push(i);
        }
        failed.sort_unstable();
        failed.dedup();
        failed.retain(|&i| i < self.copters.len());
        for &i in &failed {
            if self.copters[i].crash.is_some() {
                continue;
            }
            let c = &mut self.copters[i];
            c.in_rapier = false;
            self.world.bodies[c.body].set_enabled(false);
            self.mark_crashed(
                i,
                Crash {
                    time_s,
                    cause: Surface::NonFinite,
                    speed: 0.0,
                },
            );
        }
        for i in failed {
            briefs[i] = Brief::of(&self.copters[i]);
        }
    }

    /// Decides which copters rapier simulates next step: parked and crashed ones (not those
    /// taken out for a non-finite state), and any whose bounding sphere comes within
    /// [`crate::flight::contact_margin`] of a room plane, a box, an obstacle or another
    /// copter's (plus [`RELEASE_MARGIN`] to leave). A copter entering rapier takes its state
    /// along.
    fn hand_over(&mut self, briefs: Vec<Brief>) {
        let poses: Vec<Pose> = briefs.iter().map(|b| b.pose).collect();
        let speeds: Vec<f32> = briefs.iter().map(|b| b.speed).collect();
        let centres: Vec<[f32; 3]> = poses.iter().map(|p| p.translation.to_array()).collect();
        self.copter_grid = Grid::build(COPTER_CELL, centres.iter().copied());
        let fastest = speeds.iter().copied().fold(0.0, f32::max);
        let dt = self.dt;
        let reach = 2.0 * self.max_radius
            + crate::flight::contact_margin(2.0 * fastest, dt)
            + RELEASE_MARGIN;
        // whether rapier should simulate each copter, whether that changes, and whether it
        // belongs on the list of copters rapier moves (from the briefs: at 10,000 copters a
        // look into each copter is a cache miss)
        let wanted: Vec<(bool, bool, bool)> = self.split().map(self.copters.len(), |i| {
            let b = &briefs[i];
            let want = self.wants_rapier(i, b, &centres, &speeds, reach);
            (want, want != b.in_rapier, want || b.parked)
        });
        self.rapier_list.clear();
        for (i, &(want, change, listed)) in wanted.iter().enumerate() {
            if listed {
                self.rapier_list.push(i as u32);
            }
            if !change {
                continue;
            }
            let c = &mut self.copters[i];
            let b = &mut self.world.bodies[c.body];
            if want {
                c.state.write(b);
                b.set_enabled(true);
            } else {
                b.set_enabled(false);
            }
            c.in_rapier = want;
        }
        self.poses = poses;
        self.centres = centres;
    }

    /// Whether rapier should simulate copter `i` next step (see [`Simulation::hand_over`]).
    fn wants_rapier(
        &self,
        i: usize,
        b: &Brief,
        centres: &[[f32; 3]],
        speeds: &[f32],
        reach: f32,
    ) -> bool {
        let dt = self.dt;
        let grid = &self.copter_grid;
        match b.status {
            Status::TakenOut => return false,
            Status::Wreck => return true,
            Status::Flying if b.parked => return true,
            Status::Flying => {}
        }
        let hysteresis = if b.in_rapier { RELEASE_MARGIN } else { 0.0 };
        let p = centres[i];
        let r = self.radii[i] + crate::flight::contact_margin(speeds[i], dt) + hysteresis;
        if self
            .planes
            .iter()
            .any(|pl| crate::channel::plane_distance(pl, p) < r)
        {
            return true;
        }
        if self
            .static_boxes
            .iter()
            .any(|(lo, hi)| (0..3).all(|k| p[k] > lo[k] - r && p[k] < hi[k] + r))
        {
            return true;
        }
        let mut near = false;
        grid.for_each_near(p, reach, |j| {
            let j = j as usize;
            if j == i || near {
                return;
            }
            let q = centres[j];
            let d2 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>();
            let lim = self.radii[i]
                + self.radii[j]
                + crate::flight::contact_margin(speeds[i] + speeds[j], dt)
                + hysteresis;
            near = d2 < lim * lim;
        });
        near
    }

    /// How many copters rapier simulates now.
    pub fn copters_in_rapier(&self) -> usize {
        self.copters.iter().filter(|c| c.in_rapier).count()
    }

    /// Records a crash of copter `i` and its event.
    fn mark_crashed(&mut self, i: usize, crash: Crash) {
        let c = &mut self.copters[i];
        c.crash = Some(crash);
        // the rotors stop: no thrust from now on (rapier keeps applied forces until reset)
        c.motors.thrust = [0.0; 4];
        let b = &mut self.world.bodies[c.body];
        b.reset_forces(false);
        b.reset_torques(false);
        self.events.push(Event {
            step: self.step,
            copter: i as u32,
            kind: EventKind::Crashed(crash),
        });
    }

    fn detect_crashes(&mut self, briefs: &mut [Brief]) {
        self.isolate_non_finite(briefs);
        let crash_speed = self.resolved.scenario.crash_speed;
        let time_s = self.time_s();
        // only copters in rapier have contacts (the list holds all of them)
        for k in 0..self.rapier_list.len() {
            let i = self.rapier_list[k] as usize;
            let c = &self.copters[i];
            if c.crash.is_some() || c.spec.mode == Mode::Parked || !c.in_rapier {
                continue;
            }
            let mut hit: Option<(Surface, f32)> = None;
            for pair in self.world.narrow_phase.contact_pairs_with(c.collider) {
                if !pair.has_any_active_contact() {
                    continue;
                }
                let other = if pair.collider1 == c.collider {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let Some(oc) = self.world.colliders.get(other) else {
                    continue;
                };
                let surface = Surface::from_user_data(oc.user_data);
                let other_vel = match surface {
                    Surface::Copter(j) => self.copters[j as usize].prev_linvel,
                    _ => Vector::ZERO,
                };
                let rel = c.prev_linvel - other_vel;
                for m in pair.manifolds() {
                    let speed = rel.dot(m.data.normal).abs();
                    let limit = if surface == Surface::Floor {
                        FLOOR_CRASH_SPEED
                    } else {
                        crash_speed
                    };
                    if speed > limit && hit.is_none_or(|(_, v)| speed > v) {
                        hit = Some((surface, speed));
                    }
                }
            }
            if let Some((cause, speed)) = hit {
                self.mark_crashed(
                    i,
                    Crash {
                        time_s,
                        cause,
                        speed,
                    },
                );
                briefs[i] = Brief::of(&self.copters[i]);
            }
        }
    }

    fn sample_stats(&mut self) {
        let arena_ref = &self.resolved.arena;
        let positions: Vec<Vector> = self
            .copters
            .iter()
            .map(|c| c.state.pose.translation)
            .collect();
        let nearest = nearest_distances(&positions);
        for (i, c) in self.copters.iter_mut().enumerate() {
            let p = positions[i];
            if !p.is_finite() {
                continue; // a copter taken out for a non-finite state adds no statistics
            }
            c.stats.add(p.x, p.y);
            c.stats.min_wall_distance = c
                .stats
                .min_wall_distance
                .min(arena_ref.wall_distance(p.x, p.y));
            c.stats.min_copter_distance = c.stats.min_copter_distance.min(nearest[i]);
        }
    }

    /// A hash of the bits of every copter's pose and velocity and of the order of events
    /// (FNV-1a, 64 bit; -0.0 counts as 0.0).
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv::new();
        for c in &self.copters {
            let b = &c.state;
            let p = b.pose;
            for v in [
                p.translation.to_array(),
                b.linvel.to_array(),
                b.angvel.to_array(),
            ] {
                v.iter().for_each(|x| h.f32(*x));
            }
            [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w]
                .iter()
                .for_each(|x| h.f32(*x));
        }
        for e in &self.events {
            h.u64(e.step);
            h.u64(e.copter as u64);
            match e.kind {
                EventKind::Crashed(c) => {
                    h.u64(1);
                    h.u64(c.cause.to_user_data() as u64);
                }
                EventKind::Fault { index, started, .. } => {
                    h.u64(2);
                    h.u64(index as u64);
                    h.u64(started as u64);
                }
            }
        }
        h.0
    }
}

/// What copter `c` puts into FINKEN_SENSOR_MODEL now.
fn sensor_model(c: &Copter) -> SensorModel {
    let raw = c.onboard.raw_readings();
    let cm = |m: f32| (m * 100.0).round().clamp(0.0, 65_535.0) as u16;
    // Wall-Avoid's inputs: back - front and right - left of the filtered values, capped
    let [dx, dy] = finken_core::sonar_filter::capped_differences(&c.onboard.filtered_readings());
    let diff = |d: f32| (d * 100.0).round().clamp(-32_768.0, 32_767.0) as i16;
    let [att, rates, accel] = c.imu_output();
    SensorModel {
        sonars_cm: [
            cm(raw[Sonar::Front]),
            cm(raw[Sonar::Right]),
            cm(raw[Sonar::Left]),
            cm(raw[Sonar::Back]),
        ],
        diff_cm: [diff(dx), diff(dy)],
        position: [0.0, 0.0, c.onboard.height_estimate()],
        attitude: [att[1], att[0], att[2]],
        velocity: [0.0; 3],
        rates,
        accel,
    }
}

/// For each position, the horizontal distance to the nearest other one (infinite alone).
/// A uniform grid of 2 m cells, searched in discs that double until one holds a neighbour
/// within its radius (then no nearer one can be outside it).
pub fn nearest_distances(p: &[Vector]) -> Vec<f32> {
    const CELL: f32 = 2.0;
    let grid = Grid::build(CELL, p.iter().map(|v| v.to_array()));
    let dist = |a: &Vector, b: &Vector| ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt();
    let (lo, hi) = p.iter().filter(|v| v.is_finite()).fold(
        (
            Vector::splat(f32::INFINITY),
            Vector::splat(f32::NEG_INFINITY),
        ),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    let extent = dist(&lo, &hi);
    (0..p.len())
        .map(|i| {
            if !p[i].is_finite() {
                return f32::INFINITY; // nothing is at a finite distance from it
            }
            let mut radius = CELL;
            loop {
                let mut best = f32::INFINITY;
                grid.for_each_near(p[i].to_array(), radius, |j| {
                    if j as usize != i {
                        best = best.min(dist(&p[i], &p[j as usize]));
                    }
                });
                // past the finite points' extent the disc holds them all (non-finite
                // ones are never nearest)
                if best <= radius || radius > extent {
                    return best;
                }
                radius *= 2.0;
            }
        })
        .collect()
}

/// How the per-copter stages split over threads: the pool, and the fewest items a thread
/// must get before it is worth waking (below that, one thread does all).
#[derive(Debug, Clone, Copy)]
struct Split<'a> {
    pool: &'a Pool,
    per_thread: usize,
}

impl Split<'_> {
    /// Tasks per thread: more than one evens out copters that cost more (near walls, in
    /// crowds) or less (wrecks).
    const TASKS_PER_THREAD: usize = 4;

    /// The chunk size for `n` items, or None to stay on this thread.
    fn chunk(&self, n: usize) -> Option<usize> {
        let threads = self.pool.threads();
        (threads > 1 && n >= self.per_thread * threads)
            .then(|| n.div_ceil(threads * Self::TASKS_PER_THREAD).max(1))
    }

    /// Calls `f(i, item)` for every item, in chunks over the pool's threads, and collects
    /// what the calls return, in item order. Each call may write only its own item, so the
    /// result is the same on any number of threads.
    fn map_mut<T: Send, R: Send>(
        &self,
        items: &mut [T],
        f: impl Fn(usize, &mut T) -> R + Sync,
    ) -> Vec<R> {
        let n = items.len();
        let Some(chunk) = self.chunk(n) else {
            return items.iter_mut().enumerate().map(|(i, c)| f(i, c)).collect();
        };
        let parts: Vec<std::sync::Mutex<(&mut [T], Vec<R>)>> = items
            .chunks_mut(chunk)
            .map(|p| std::sync::Mutex::new((p, Vec::new())))
            .collect();
        self.pool.run(parts.len(), &|k| {
            // each task locks only its own chunk: never contended
            let mut part = parts[k]
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let (items, out) = &mut *part;
            *out = items
                .iter_mut()
                .enumerate()
                .map(|(j, c)| f(k * chunk + j, c))
                .collect();
        });
        parts
            .into_iter()
            .flat_map(|m| {
                m.into_inner()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .1
            })
            .collect()
    }

    /// `(0..n).map(f).collect()` over the pool's threads; the results in index order.
    fn map<R: Send>(&self, n: usize, f: impl Fn(usize) -> R + Sync) -> Vec<R> {
        // items of no size: the vector allocates nothing
        self.map_mut(&mut vec![(); n], |i, _| f(i))
    }
}

/// FNV-1a, 64 bit.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn u64(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f32(&mut self, v: f32) {
        let v = if v == 0.0 { 0.0f32 } else { v };
        self.u64(v.to_bits() as u64);
    }
}
