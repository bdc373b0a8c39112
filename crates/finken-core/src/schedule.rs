//! Sonar firing schedules: when each of a copter's four sonars pings.
//!
//! A copter fires its sonars one at a time in round-robin order; ping `n` fires sonar
//! `(n + 3) mod 4`, as the firmware's 20 Hz task does (each tick it reads sonar k, starts the
//! fetch of sonar k+1 and fires sonar k+3; firmware-facts, sonar_array_i2c.c).
//!
//! Times are integer microseconds on the copter's own clock (`u64`, so a run of any length
//! keeps full resolution). The simulator maps them to world time with the copter's clock
//! error. Each ping has a *slot* `[fire_us, slot_end_us)` that no other ping of the same
//! copter enters.
//!
//! Schedules:
//! * [`FiringSchedule::RoundRobin`]: the firmware's fixed ticks (20 Hz, or the older 40 Hz);
//!   the slot is one tick.
//! * [`FiringSchedule::Lattice`]: ping `n` at `n slot + U[0, J]` (model section 4).
//! * [`FiringSchedule::Cumulative`]: each ping waits `gap + U[0, J]` after the previous one,
//!   so the phase random-walks (model section 4).
//! * [`FiringSchedule::Eeruf`]: rounds of four pings `gap` apart; the pause between rounds
//!   alternates between two per-copter random delays, so each sonar's period alternates
//!   between two values (Borenstein & Koren's EERUF, with per-copter randomness as model
//!   section 4 requires).
//!
//! For the jittered schedules the slot is the sonar's listening window
//! ([`maxbotix::LISTEN_WINDOW_US`]); the value is latched [`JITTERED_LATCH_US`] after the
//! ping (as in the firmware) and is available at once.

use crate::param::ParamError;
use crate::rng::{NO_SONAR, Purpose, Stream};
use crate::sonar::{Sonar, maxbotix};

/// The firmware's tick at 20 Hz, after the commit "Wall Avoid slowdown for multi copter".
pub const TICK_20HZ_US: u32 = 50_000;
/// The firmware's older 40 Hz tick.
pub const TICK_40HZ_US: u32 = 25_000;
/// Delay from ping to latch for the jittered schedules: the firmware's 100 ms
/// (firmware-facts: the read happens 100 ms after the command).
pub const JITTERED_LATCH_US: u32 = 100_000;

/// How a copter times its sonar pings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, u8)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum FiringSchedule {
    /// Fixed ticks: ping `n` at `n tick`; latched two ticks after the ping, available three
    /// ticks after it (firmware-facts).
    RoundRobin {
        /// Tick period in microseconds (50 000 at 20 Hz, 25 000 at 40 Hz).
        tick_us: u32,
    },
    /// Ping `n` at `n slot + U[0, J]`.
    Lattice {
        /// Nominal time between consecutive pings of the copter.
        slot_us: u32,
        /// Jitter bound J; `J + listening window <= slot` so slots never overlap.
        jitter_us: u32,
    },
    /// Ping `n + 1` at `t_n + gap + U[0, J]`.
    Cumulative {
        /// Fixed part of the wait, at least the listening window.
        gap_us: u32,
        /// Jitter bound J.
        jitter_us: u32,
    },
    /// Rounds of four pings `gap` apart, pauses alternating between two per-copter delays
    /// drawn once from `U[0, J]`.
    Eeruf {
        /// Time between pings inside a round, at least the listening window.
        gap_us: u32,
        /// Bound of the two alternating delays.
        jitter_us: u32,
    },
}

impl FiringSchedule {
    /// The firmware's schedule: 20 Hz round robin, each sonar every 200 ms.
    pub const FIRMWARE_20HZ: FiringSchedule = FiringSchedule::RoundRobin {
        tick_us: TICK_20HZ_US,
    };
    /// The firmware's older 40 Hz schedule, each sonar every 100 ms. Its 25 ms slot is shorter
    /// than the 44.6 ms listening window, so a copter hears its own previous ping.
    pub const FIRMWARE_40HZ: FiringSchedule = FiringSchedule::RoundRobin {
        tick_us: TICK_40HZ_US,
    };

    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let listen = maxbotix::LISTEN_WINDOW_US;
        match *self {
            FiringSchedule::RoundRobin { tick_us } => {
                if tick_us == 0 {
                    return Err(ParamError {
                        field: "tick_us",
                        reason: "must be greater than 0",
                    });
                }
            }
            FiringSchedule::Lattice { slot_us, jitter_us } => {
                if (slot_us as u64) < listen as u64 + jitter_us as u64 {
                    return Err(ParamError {
                        field: "jitter_us",
                        reason: "jitter plus the 44.6 ms listening window must fit in slot_us",
                    });
                }
            }
            FiringSchedule::Cumulative { gap_us, .. } | FiringSchedule::Eeruf { gap_us, .. } => {
                if gap_us < listen {
                    return Err(ParamError {
                        field: "gap_us",
                        reason: "must be at least the 44.6 ms listening window",
                    });
                }
            }
        }
        Ok(())
    }

    /// The mean time between consecutive pings of one copter, in microseconds.
    pub fn mean_slot_us(&self) -> f64 {
        match *self {
            FiringSchedule::RoundRobin { tick_us } => tick_us as f64,
            FiringSchedule::Lattice { slot_us, .. } => slot_us as f64,
            FiringSchedule::Cumulative { gap_us, jitter_us }
            | FiringSchedule::Eeruf { gap_us, jitter_us } => {
                // Eeruf: four gaps per round, one pause between rounds, mean J / 2.
                let extra = match self {
                    FiringSchedule::Eeruf { .. } => jitter_us as f64 / 8.0,
                    _ => jitter_us as f64 / 2.0,
                };
                gap_us as f64 + extra
            }
        }
    }
}

/// One ping of one sonar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C)]
pub struct Ping {
    /// The copter's ping counter, from 0.
    pub index: u64,
    /// The sonar that fires.
    pub sonar: Sonar,
    /// Firing time (copter clock, microseconds).
    pub fire_us: u64,
    /// End of this ping's slot; the copter's next ping fires no earlier.
    pub slot_end_us: u64,
    /// When the driver latches the sensor's value (the I2C fetch).
    pub latch_us: u64,
    /// When the value is available to the filters.
    pub available_us: u64,
}

/// The state of one copter's schedule: yields its pings in order.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct SonarScheduler {
    schedule: FiringSchedule,
    jitter: Stream,
    phase_us: u64,
    next_index: u64,
    next_fire_us: u64,
    eeruf_delays_us: [u32; 2],
}

impl SonarScheduler {
    /// A scheduler for `copter` with `seed`, starting at `phase_us` on the copter's clock
    /// (its boot phase).
    pub fn new(
        schedule: FiringSchedule,
        seed: u64,
        copter: u32,
        phase_us: u64,
    ) -> Result<Self, ParamError> {
        schedule.validate()?;
        let jitter = Stream::new(seed, copter, NO_SONAR, Purpose::PING_JITTER);
        let delays = Stream::new(seed, copter, NO_SONAR, Purpose::EERUF_DELAYS);
        let eeruf_delays_us = match schedule {
            FiringSchedule::Eeruf { jitter_us, .. } => [
                delays.up_to(0, jitter_us as u64) as u32,
                delays.up_to(1, jitter_us as u64) as u32,
            ],
            _ => [0, 0],
        };
        let mut s = SonarScheduler {
            schedule,
            jitter,
            phase_us,
            next_index: 0,
            next_fire_us: 0,
            eeruf_delays_us,
        };
        s.next_fire_us = s.fire_time(0, phase_us);
        Ok(s)
    }

    /// The schedule this scheduler follows.
    pub fn schedule(&self) -> FiringSchedule {
        self.schedule
    }

    /// The firing time of the next ping, without taking it.
    pub fn peek_fire_us(&self) -> u64 {
        self.next_fire_us
    }

    /// The two alternating EERUF delays of this copter (zero for other schedules).
    pub fn eeruf_delays_us(&self) -> [u32; 2] {
        self.eeruf_delays_us
    }

    /// Firing time of ping `n`, given the firing time of ping `n - 1` (or the phase for
    /// `n = 0`).
    fn fire_time(&self, n: u64, prev_fire_us: u64) -> u64 {
        let jitter = |j: u32| self.jitter.up_to(n, j as u64);
        match self.schedule {
            FiringSchedule::RoundRobin { tick_us } => self.phase_us + n * tick_us as u64,
            FiringSchedule::Lattice { slot_us, jitter_us } => {
                self.phase_us + n * slot_us as u64 + jitter(jitter_us)
            }
            FiringSchedule::Cumulative { gap_us, jitter_us } => {
                if n == 0 {
                    prev_fire_us + jitter(jitter_us)
                } else {
                    prev_fire_us + gap_us as u64 + jitter(jitter_us)
                }
            }
            FiringSchedule::Eeruf { gap_us, .. } => {
                if n == 0 {
                    prev_fire_us
                } else if n.is_multiple_of(4) {
                    let round = n / 4;
                    prev_fire_us
                        + gap_us as u64
                        + self.eeruf_delays_us[((round - 1) % 2) as usize] as u64
                } else {
                    prev_fire_us + gap_us as u64
                }
            }
        }
    }

    /// Takes the next ping.
    pub fn next_ping(&mut self) -> Ping {
        let n = self.next_index;
        let fire_us = self.next_fire_us;
        let (slot_len, latch, available) = match self.schedule {
            FiringSchedule::RoundRobin { tick_us } => {
                let t = tick_us as u64;
                (t, 2 * t, 3 * t)
            }
            _ => (
                maxbotix::LISTEN_WINDOW_US as u64,
                JITTERED_LATCH_US as u64,
                JITTERED_LATCH_US as u64,
            ),
        };
        self.next_index = n + 1;
        self.next_fire_us = self.fire_time(n + 1, fire_us);
        Ping {
            index: n,
            sonar: Sonar::from_index((n + 3) as usize % 4),
            fire_us,
            slot_end_us: fire_us + slot_len,
            latch_us: fire_us + latch,
            available_us: fire_us + available,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn firmware_round_robin_matches_the_firmware() {
        let mut s = SonarScheduler::new(FiringSchedule::FIRMWARE_20HZ, 0, 0, 0).unwrap();
        let p: [Ping; 8] = core::array::from_fn(|_| s.next_ping());
        // tick 0 fires sonar 3 (left), tick 1 front, then right, back, left ...
        let order: [Sonar; 8] = core::array::from_fn(|i| p[i].sonar);
        use Sonar::*;
        assert_eq!(order, [Left, Front, Right, Back, Left, Front, Right, Back]);
        // each sonar every 200 ms, latched 100 ms and available 150 ms after its ping
        assert_eq!(p[4].fire_us - p[0].fire_us, 200_000);
        assert_eq!(p[1].fire_us, 50_000);
        assert_eq!(p[1].latch_us - p[1].fire_us, 100_000);
        assert_eq!(p[1].available_us - p[1].fire_us, 150_000);
        let mut s40 = SonarScheduler::new(FiringSchedule::FIRMWARE_40HZ, 0, 0, 0).unwrap();
        let a = s40.next_ping();
        for _ in 0..3 {
            s40.next_ping();
        }
        assert_eq!(s40.next_ping().fire_us - a.fire_us, 100_000);
    }

    #[test]
    fn invalid_schedules_are_refused_with_the_field() {
        let e = FiringSchedule::Lattice {
            slot_us: 50_000,
            jitter_us: 20_000,
        }
        .validate();
        assert_eq!(e.unwrap_err().field, "jitter_us");
        let e = FiringSchedule::Cumulative {
            gap_us: 10_000,
            jitter_us: 0,
        }
        .validate();
        assert_eq!(e.unwrap_err().field, "gap_us");
        let e = FiringSchedule::RoundRobin { tick_us: 0 }.validate();
        assert_eq!(e.unwrap_err().field, "tick_us");
        assert!(
            FiringSchedule::Lattice {
                slot_us: 65_000,
                jitter_us: 20_000
            }
            .validate()
            .is_ok()
        );
    }

    #[test]
    fn eeruf_alternates_each_sonars_period() {
        let sched = FiringSchedule::Eeruf {
            gap_us: 50_000,
            jitter_us: 40_000,
        };
        let mut s = SonarScheduler::new(sched, 11, 4, 0).unwrap();
        let [da, db] = s.eeruf_delays_us();
        let fires: [u64; 13] = core::array::from_fn(|_| s.next_ping().fire_us);
        // Same sonar every 4 pings; periods alternate 200 ms + d_a, 200 ms + d_b.
        let p1 = fires[4] - fires[0];
        let p2 = fires[8] - fires[4];
        let p3 = fires[12] - fires[8];
        assert_eq!(p1, 200_000 + da as u64);
        assert_eq!(p2, 200_000 + db as u64);
        assert_eq!(p3, p1);
        assert!(da <= 40_000 && db <= 40_000);
    }
}
