//! Helpers shared by the simulator's tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use finken_sim::{Resolved, Simulation, builtin};

/// Loads a scenario from inline TOML.
pub fn scenario(text: &str) -> Resolved {
    builtin::load_text(text, Path::new("<test>")).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a simulation for `seconds`, calling `each` after every step.
pub fn run_for(r: Resolved, seconds: f64, mut each: impl FnMut(&Simulation)) -> Simulation {
    let mut sim = Simulation::new(r).unwrap();
    let steps = (seconds * sim.resolved.scenario.physics_hz).round() as u64;
    for _ in 0..steps {
        sim.step();
        each(&sim);
    }
    sim
}

/// One hovering copter in the lab at (x, y), flown by a scripted Mixed-Manual pilot whose
/// sticks are `steps` ([t, roll, pitch, yaw]), no behaviour.
pub fn piloted(x: f32, y: f32, steps: &str) -> String {
    format!(
        r#"
name = "piloted"
arena = "finken-lab"
duration_s = 20.0
[[copters]]
id = "p"
position = [{x}, {y}]
start = "hover"
mode = "mixed_manual"
behaviour = {{ kind = "none" }}
sonar = {{ enabled = false }}
pilot = {{ kind = "script", steps = {steps} }}
"#
    )
}
