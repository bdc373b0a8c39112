//! # finken-core
//!
//! The behaviour and signal code that the finken simulator and the FINken copter firmware
//! share: sonar firing schedules, sonar filters, repulsion and Wall-Avoid behaviours, height
//! control, Mixed-Manual, the IR conversion and the flight plan.
//!
//! The crate is `#![no_std]`, allocates nothing and computes in `f32` with [`libm`], so the
//! same code compiles for the host and for the Lisa/MX autopilot's STM32F4
//! (`thumbv7em-none-eabihf`). With the `ffi` feature it offers a C ABI (see [`ffi`] and the
//! generated header `include/finken.h`) for Paparazzi, which is C.
//!
//! ## Conventions
//!
//! * Body frame: Paparazzi's, x forward, y right, z down. A positive roll lowers the right
//!   side and accelerates the copter to its right (+y); a positive pitch raises the nose and
//!   accelerates it backwards (-x).
//! * Distances in metres, angles in radians, times in seconds, except where a name says
//!   otherwise (`_cm`, `_deg`, `_us`), which is how the firmware counts them.
//! * Every number taken from the real system names its source in a comment:
//!   `firmware-facts` is `shared/reference/finken-firmware-facts.md`, `paper` is the FINken
//!   paper, `model` is `shared/reference/sensor-and-channel-model.md`; `[A]` marks a
//!   modelling assumption, which is always a parameter with a default.
//! * Numeric robustness: every public function returns finite, bounded outputs for any
//!   input, NaN and infinities included. Non-finite inputs are treated as missing data.
//!
//! Randomness is counter-based ([`rng`]): a draw is a pure function of
//! (seed, copter, sonar, purpose, k), so a copter's sequence does not depend on how many
//! other copters exist or in which order they are evaluated.
#![no_std]
#![warn(missing_docs)]
#![warn(clippy::std_instead_of_core, clippy::alloc_instead_of_core)]

#[cfg(any(feature = "std", test))]
extern crate std;

pub mod attitude;
pub mod battery;
pub mod discrete;
pub mod flight_plan;
pub mod height;
pub mod ir;
pub mod mixed_manual;
pub mod num;
pub mod param;
pub mod repulsion;
pub mod rng;
pub mod schedule;
pub mod sonar;
pub mod sonar_filter;
pub mod wall_avoid;

#[cfg(feature = "ffi")]
pub mod ffi;

pub use param::ParamError;
pub use sonar::{Sonar, SonarArray};

/// A roll/pitch attitude set-point, in radians, body frame (see the crate conventions).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Attitude {
    /// Roll in radians; positive lowers the right side (moves the copter to its right).
    pub roll: f32,
    /// Pitch in radians; positive raises the nose (moves the copter backwards).
    pub pitch: f32,
}

impl Attitude {
    /// Level attitude.
    pub const LEVEL: Attitude = Attitude {
        roll: 0.0,
        pitch: 0.0,
    };

    /// An attitude from degrees.
    pub fn from_deg(roll_deg: f32, pitch_deg: f32) -> Self {
        Attitude {
            roll: roll_deg.to_radians(),
            pitch: pitch_deg.to_radians(),
        }
    }
}

#[cfg(all(feature = "panic-handler", target_os = "none", not(test)))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    // Nothing in finken-core panics on any input (property-tested); this exists only so a
    // bare-metal static library links. Park the core; the autopilot's watchdog resets it.
    loop {
        core::hint::spin_loop();
    }
}
