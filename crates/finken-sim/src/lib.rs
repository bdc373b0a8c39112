//! # finken-sim
//!
//! The FINken swarm simulator: copters as rapier3d rigid bodies flown by finken-core, the
//! same behaviour and signal code that flies on the copters, in arenas and scenarios read
//! from TOML files.
#![warn(missing_docs)]

pub mod arena;
pub mod builtin;
pub mod channel;
pub mod copter;
pub mod downwash;
pub mod error;
pub mod fault;
pub mod flight;
pub mod fuzzing;
pub mod grid;
pub mod imu;
pub mod ir;
pub mod log;
pub mod logread;
pub mod logwriter;
pub mod onboard;
pub mod pings;
pub mod pool;
pub mod run;
pub mod scenario;
pub mod scene;
pub mod sensing;
pub mod sonar;
pub mod telemetry;
pub mod toml_span;
pub mod world;

pub use error::{Error, InputError, Result};
pub use scenario::{Resolved, Scenario};
pub use world::Simulation;
