//! The copter's flight software as it runs on the autopilot, built from finken-core: the
//! sonar schedule and filters, the behaviour, the flight plan, the height loop, the attitude
//! loop and mixing. The simulator feeds it sensor values and takes motor commands; nothing
//! here is a copy of finken-core's logic.
//!
//! Rates (firmware-facts): sonar filter and behaviour at 5 Hz, height loop and IR at 30 Hz,
//! attitude loop at the physics rate (the autopilot's PWM runs at 400 Hz).

use finken_core::attitude::{AttitudeGains, AttitudeLoop, Quat, mix};
use finken_core::battery;
use finken_core::flight_plan::{FlightPhase, FlightPlan, ThrustCommand};
use finken_core::height::{HeightController, HeightGains, PERIOD_30HZ};
use finken_core::ir::IrHeight;
use finken_core::mixed_manual;
use finken_core::repulsion::{PaperRepulsion, VrepRepulsion};
use finken_core::rng::{NO_SONAR, Purpose, Stream};
use finken_core::schedule::{Ping, SonarScheduler};
use finken_core::sonar_filter::{ConsistencyCheck, FirmwareSonarFilter, KalmanParams, SonarKalman};
use finken_core::wall_avoid::WallAvoid;
use finken_core::{Attitude, ParamError, Sonar, SonarArray};

use crate::copter::AirframeParams;
use crate::scenario::{
    BehaviourSpec, CopterSpec, FilterSpec, HeightPreset, Mode, PilotSpec, ScheduleSpec, Start,
};

/// The firmware's THRUST_DEFAULT for FINken3 (the middle of 0.32-0.35), against which its
/// open-loop take-off and landing throttles are set.
const FIRMWARE_THRUST_DEFAULT: f32 = 0.335;
/// Battery voltage while no battery model runs: a full 3S LiPo. \[A\]
pub const BATTERY_V: f32 = 12.1;
/// Where the sonar pings come from.
#[derive(Debug, Clone, Copy)]
enum Scheduler {
    /// Sonars off.
    Off,
    /// A finken-core firing schedule.
    Firing(SonarScheduler),
    /// V-REP: all four at once every period; `queued` counts the pings of the current
    /// round still to hand out.
    Vrep {
        period_us: u64,
        next: u64,
        queued: u8,
    },
}

/// A reading between its ping and the moment the filters see it.
#[derive(Debug, Clone, Copy)]
struct Pending {
    available_us: u64,
    sonar: Sonar,
    metres: f32,
}

/// The gate in front of the firmware filter, per sonar.
#[derive(Debug, Clone, Copy)]
enum Gate {
    None,
    Consistency([ConsistencyCheck; 4]),
    Kalman([SonarKalman; 4], [u64; 4]),
}

/// The behaviour state.
#[derive(Debug, Clone, Copy)]
enum Behaviour {
    None,
    Paper(PaperRepulsion),
    Vrep(VrepRepulsion),
    Firmware(WallAvoid),
}

/// What the onboard software needs from the sensors at each step.
#[derive(Debug, Clone, Copy)]
pub struct SensorInput {
    /// Attitude, NED to FRD body.
    pub attitude: Quat,
    /// Body rates, FRD, rad/s.
    pub rates: [f32; 3],
    /// The IR sensor's ADC counts.
    pub ir_counts: f32,
}

/// One copter's flight software.
#[derive(Debug, Clone)]
pub struct Onboard {
    mode: Mode,
    plan: FlightPlan,
    height: HeightController,
    ir: IrHeight,
    scheduler: Scheduler,
    use_firmware_filter: bool,
    control_period_us: f64,
    control_k: u64,
    pending: Vec<Pending>,
    /// The earliest `available_us` in `pending` (`u64::MAX` if none): checked every step
    /// without touching the vector (a cache miss per copter per step in large swarms).
    next_pending_us: u64,
    raw: SonarArray<f32>,
    gated: SonarArray<f32>,
    gate: Gate,
    firmware_filter: FirmwareSonarFilter,
    behaviour: Behaviour,
    attitude: AttitudeLoop,
    pilot: Option<PilotSpec>,
    pilot_stream: Stream,
    setpoint: Attitude,
    yaw_setpoint: f32,
    collective: f32,
    throttle_scale: f32,
    next_height_k: u64,
    motors_on: bool,
    heading: f32,
    pilot_override: Option<[f32; 3]>,
    pilot_external: bool,
    battery_v: f32,
}

impl Onboard {
    /// The flight software of copter `index` of a scenario with `seed`. `yaw_frd` is the
    /// initial heading in NED.
    pub fn new(
        spec: &CopterSpec,
        index: u32,
        seed: u64,
        airframe: &AirframeParams,
        yaw_frd: f32,
    ) -> Result<Self, ParamError> {
        // The thrust table hovers at a different command than the real copter's
        // THRUST_DEFAULT; the simulated firmware uses the table's hover command (before the
        // battery compensation the firmware applies), and scales the flight plan's open-loop
        // throttles by the same ratio.
        let hover = airframe.hover_command() / battery::compensation_factor(BATTERY_V);
        let preset = match spec.height_gains {
            HeightPreset::Finken3 => HeightGains::FINKEN3,
            HeightPreset::Finken2 => HeightGains::FINKEN2,
        };
        let gains = HeightGains {
            thrust_default: hover,
            ..preset
        };
        let height = HeightController::new(gains, PERIOD_30HZ)?;
        let hovering = spec.start == Start::Hover && spec.mode != Mode::Parked;
        let plan = if hovering {
            FlightPlan::hovering(spec.flight_plan)
        } else {
            FlightPlan::new(spec.flight_plan)
        }?;
        let scheduler = match (spec.sonar.enabled, spec.schedule.to_core(), spec.schedule) {
            (false, _, _) => Scheduler::Off,
            (true, Some(s), _) => Scheduler::Firing(SonarScheduler::new(s, seed, index, 0)?),
            (true, None, ScheduleSpec::Vrep { period_ms }) => Scheduler::Vrep {
                period_us: (period_ms * 1000.0).round() as u64,
                next: 0,
                queued: 0,
            },
            (true, None, _) => Scheduler::Off,
        };
        let gate = match spec.filter {
            FilterSpec::None | FilterSpec::Firmware => Gate::None,
            FilterSpec::Consistency => Gate::Consistency(
                [ConsistencyCheck::new(ConsistencyCheck::DEFAULT_TOLERANCE, 3.0)?; 4],
            ),
            FilterSpec::Kalman => {
                Gate::Kalman([SonarKalman::new(KalmanParams::default())?; 4], [0; 4])
            }
        };
        let behaviour = match &spec.behaviour {
            BehaviourSpec::None => Behaviour::None,
            BehaviourSpec::Paper(p) => Behaviour::Paper(PaperRepulsion::new(*p)?),
            BehaviourSpec::Vrep(p) => Behaviour::Vrep(VrepRepulsion::new(*p, seed, index)?),
            BehaviourSpec::Firmware(p) => Behaviour::Firmware(WallAvoid::new(*p)?),
        };
        let start_height = if hovering {
            spec.flight_plan.hover_setpoint
        } else {
            0.0
        };
        let attitude = Quat::from_euler(0.0, 0.0, yaw_frd);
        Ok(Onboard {
            mode: spec.mode,
            plan,
            height,
            ir: IrHeight::new(start_height),
            scheduler,
            use_firmware_filter: spec.filter != FilterSpec::None,
            control_period_us: 1.0e6 / spec.control_hz,
            control_k: 1,
            pending: Vec::with_capacity(8),
            next_pending_us: u64::MAX,
            raw: SonarArray::splat(3.0),
            gated: SonarArray::splat(3.0),
            gate,
            firmware_filter: FirmwareSonarFilter::new(),
            behaviour,
            attitude: AttitudeLoop::new(AttitudeGains::default(), attitude)?,
            pilot: spec.pilot.clone(),
            pilot_stream: Stream::new(seed, index, NO_SONAR, Purpose::PILOT),
            setpoint: Attitude::LEVEL,
            yaw_setpoint: yaw_frd,
            collective: if hovering { hover } else { 0.0 },
            throttle_scale: hover / FIRMWARE_THRUST_DEFAULT,
            next_height_k: 0,
            motors_on: hovering,
            heading: yaw_frd,
            pilot_override: None,
            pilot_external: false,
            battery_v: BATTERY_V,
        })
    }

    /// Takes the next ping that fires at or before `now_us` on the sonar schedule's clock
    /// (which counts from the copter's boot), if any.
    pub fn take_due_ping(&mut self, now_us: u64) -> Option<Ping> {
        match &mut self.scheduler {
            Scheduler::Off => None,
            Scheduler::Firing(s) => (s.peek_fire_us() <= now_us).then(|| s.next_ping()),
            Scheduler::Vrep {
                period_us,
                next,
                queued,
            } => {
                if *queued == 0 {
                    if *next > now_us {
                        return None;
                    }
                    *queued = 4;
                    *next += *period_us;
                }
                *queued -= 1;
                let t = *next - *period_us;
                let sonar = Sonar::from_index(3 - *queued as usize);
                Some(Ping {
                    index: t / *period_us,
                    sonar,
                    fire_us: t,
                    slot_end_us: t,
                    latch_us: t,
                    available_us: t,
                })
            }
        }
    }

    /// Hands over the reading of a ping (metres, as the sensor reports it), which the filters
    /// see from `available_us` on (the same clock as [`Onboard::step`]).
    pub fn deliver(&mut self, ping: &Ping, metres: f32, available_us: u64) {
        self.pending.push(Pending {
            available_us,
            sonar: ping.sonar,
            metres,
        });
        self.next_pending_us = self.next_pending_us.min(available_us);
    }

    /// The raw sonar values in force (metres).
    pub fn raw_readings(&self) -> SonarArray<f32> {
        self.raw
    }

    /// The values the behaviour sees (metres): the firmware filter's, or the gated raw
    /// readings with the filter off.
    pub fn filtered_readings(&self) -> SonarArray<f32> {
        if self.use_firmware_filter {
            self.firmware_filter.values()
        } else {
            self.gated
        }
    }

    /// The current attitude set-point.
    pub fn setpoint(&self) -> Attitude {
        self.setpoint
    }

    /// The IR height estimate, m.
    pub fn height_estimate(&self) -> f32 {
        self.ir.height()
    }

    /// The collective thrust command in [0, 1].
    pub fn collective(&self) -> f32 {
        self.collective
    }

    /// Whether the motors run.
    pub fn motors_on(&self) -> bool {
        self.motors_on
    }

    /// The flight phase.
    pub fn phase(&self) -> finken_core::flight_plan::FlightPhase {
        self.plan.phase()
    }

    /// Sets the pilot's sticks (roll, pitch, yaw in RC units) from outside, replacing the
    /// scenario's scripted pilot; `None` hands back to the script. Only Mixed-Manual
    /// copters fly on a pilot.
    pub fn set_pilot(&mut self, sticks: Option<[f32; 3]>) {
        self.pilot_override = sticks.map(|s| s.map(|v| if v.is_finite() { v } else { 0.0 }));
    }

    /// Sets the sticks from outside the simulation (a person, a learning agent); until
    /// handed back with `None`, this wins over the scenario's pilot, including a watching
    /// (`wander`) pilot.
    pub fn set_external_pilot(&mut self, sticks: Option<[f32; 3]>) {
        self.pilot_external = sticks.is_some();
        self.set_pilot(sticks);
    }

    /// Sets the battery voltage the firmware measures (its thrust compensation uses it).
    pub fn set_battery_v(&mut self, volts: f32) {
        self.battery_v = if volts.is_finite() { volts } else { BATTERY_V };
    }

    /// Whether an external pilot has the sticks.
    pub fn has_external_pilot(&self) -> bool {
        self.pilot_external
    }

    fn pilot_sticks(&self, now_us: u64) -> [f32; 3] {
        if let Some(s) = self.pilot_override {
            return s;
        }
        let t = now_us as f64 * 1e-6;
        match &self.pilot {
            None => [0.0; 3],
            Some(PilotSpec::Script { steps }) => steps
                .iter()
                .rev()
                .find(|s| s[0] <= t)
                .map_or([0.0; 3], |s| [s[1] as f32, s[2] as f32, s[3] as f32]),
            // the simulator sets a watching pilot's sticks each step (set_pilot)
            Some(PilotSpec::Wander { .. }) => [0.0; 3],
            Some(PilotSpec::Random { hold_s, max_stick }) => {
                let k = (t / hold_s).floor() as u64;
                let u = |i: u64| (self.pilot_stream.unit_f32(2 * k + i) * 2.0 - 1.0) * max_stick;
                [u(0), u(1), 0.0]
            }
        }
    }

    /// Runs everything due at `now_us` (the copter's own clock) and the attitude loop for a step of
    /// `dt` seconds; returns the four motor commands in [0, 1] (NE, SE, SW, NW).
    pub fn step(&mut self, now_us: u64, dt: f32, input: &SensorInput) -> [f32; 4] {
        // Readings that have become available to the filters.
        if self.next_pending_us <= now_us {
            let mut i = 0;
            while i < self.pending.len() {
                if self.pending[i].available_us <= now_us {
                    let p = self.pending.swap_remove(i);
                    self.accept_reading(p);
                } else {
                    i += 1;
                }
            }
            self.next_pending_us = self
                .pending
                .iter()
                .map(|p| p.available_us)
                .min()
                .unwrap_or(u64::MAX);
        }
        if self.mode == Mode::Parked {
            return [0.0; 4];
        }
        // 30 Hz: IR and the height loop.
        while self.next_height_k * 1_000_000 / 30 <= now_us {
            self.next_height_k += 1;
            let z = self.ir.push(input.ir_counts);
            let cmd = self.plan.step(PERIOD_30HZ, z, self.battery_v);
            let (on, thrust) = match cmd {
                ThrustCommand::Off => (false, 0.0),
                ThrustCommand::Throttle(t) => (true, t * self.throttle_scale),
                ThrustCommand::Height(sp) => (true, self.height.step(sp, z)),
            };
            self.motors_on = on;
            self.collective = if on {
                battery::compensate(thrust, self.battery_v)
            } else {
                0.0
            };
        }
        // Sonar filter and behaviour (firmware: 5 Hz).
        while (self.control_k as f64 * self.control_period_us) as u64 <= now_us {
            self.control_k += 1;
            for s in Sonar::ALL {
                self.firmware_filter.push(s, self.gated[s]);
            }
            self.run_behaviour(now_us);
        }
        if !self.motors_on {
            return [0.0; 4];
        }
        let sp = [self.setpoint.roll, self.setpoint.pitch, self.yaw_setpoint];
        let cmd = self.attitude.step(sp, input.attitude, input.rates, dt);
        mix(self.collective, cmd)
    }

    fn accept_reading(&mut self, p: Pending) {
        self.raw[p.sonar] = p.metres;
        let s = p.sonar.index();
        self.gated[p.sonar] = match &mut self.gate {
            Gate::None => p.metres,
            Gate::Consistency(c) => c[s].push(p.metres),
            Gate::Kalman(k, last_us) => {
                let dt = (p.available_us.saturating_sub(last_us[s])) as f32 * 1e-6;
                last_us[s] = p.available_us;
                k[s].push(p.metres, dt).0
            }
        };
    }

    fn run_behaviour(&mut self, now_us: u64) {
        let filtered = if self.use_firmware_filter {
            self.firmware_filter.values()
        } else {
            let mut r = self.gated;
            for v in &mut r.values {
                *v = v.clamp(0.20, 3.00);
            }
            r
        };
        let pilot = if self.mode == Mode::MixedManual {
            let [r, p, y] = self.pilot_sticks(now_us);
            // heading held; the pilot's yaw stick offsets it (+-20 degrees, dead band)
            self.yaw_setpoint = self.heading + mixed_manual::pilot_yaw(y);
            mixed_manual::pilot_attitude(r, p)
        } else {
            Attitude::LEVEL
        };
        let behaviour = match &mut self.behaviour {
            Behaviour::None => pilot,
            Behaviour::Paper(b) => add(b.step(&filtered), pilot),
            Behaviour::Vrep(b) => add(b.step(&self.raw), pilot),
            Behaviour::Firmware(w) => w.step(&filtered, pilot, false),
        };
        // \[A\] The behaviour steers only while the height loop flies (the flight plan's
        // hover phase); on the ground, taking off and landing the copter holds level (plus
        // the pilot's input). The firmware's behaviour outside that phase is not in the facts.
        self.setpoint = if self.plan.phase() == FlightPhase::Hover {
            behaviour
        } else {
            pilot
        };
    }
}

fn add(a: Attitude, b: Attitude) -> Attitude {
    Attitude {
        roll: a.roll + b.roll,
        pitch: a.pitch + b.pitch,
    }
}
