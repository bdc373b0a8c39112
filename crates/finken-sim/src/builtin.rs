//! The built-in arenas and scenarios: the files under `arenas/`, compiled in so that
//! `finken run NAME` works from anywhere.

use std::path::{Path, PathBuf};

use crate::arena::Arena;
use crate::error::{Error, InputError};
use crate::scenario::{Resolved, Scenario, Source, load_arena, read};

/// Built-in arenas: (name, TOML).
pub const ARENAS: &[(&str, &str)] = &[
    (
        "finken-lab",
        include_str!("../../../arenas/finken-lab.toml"),
    ),
    (
        "finken-lab-boxes",
        include_str!("../../../arenas/finken-lab-boxes.toml"),
    ),
    ("hall", include_str!("../../../arenas/hall.toml")),
];

/// Built-in scenarios: (name, TOML).
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "sim-1",
        include_str!("../../../arenas/scenarios/sim-1.toml"),
    ),
    (
        "sim-1-mitigated",
        include_str!("../../../arenas/scenarios/sim-1-mitigated.toml"),
    ),
    (
        "sim-2",
        include_str!("../../../arenas/scenarios/sim-2.toml"),
    ),
    (
        "sim-2-mitigated",
        include_str!("../../../arenas/scenarios/sim-2-mitigated.toml"),
    ),
    (
        "real-1",
        include_str!("../../../arenas/scenarios/real-1.toml"),
    ),
    (
        "real-2",
        include_str!("../../../arenas/scenarios/real-2.toml"),
    ),
    (
        "real-2-mitigated",
        include_str!("../../../arenas/scenarios/real-2-mitigated.toml"),
    ),
    (
        "real-3",
        include_str!("../../../arenas/scenarios/real-3.toml"),
    ),
    (
        "real-4",
        include_str!("../../../arenas/scenarios/real-4.toml"),
    ),
    (
        "real-4-mitigated",
        include_str!("../../../arenas/scenarios/real-4-mitigated.toml"),
    ),
    (
        "fig7-alone",
        include_str!("../../../arenas/scenarios/fig7-alone.toml"),
    ),
    (
        "fig7-pair",
        include_str!("../../../arenas/scenarios/fig7-pair.toml"),
    ),
    (
        "fig7-pair-mitigated",
        include_str!("../../../arenas/scenarios/fig7-pair-mitigated.toml"),
    ),
    (
        "lab-takeoff",
        include_str!("../../../arenas/scenarios/lab-takeoff.toml"),
    ),
    (
        "lab-boxes",
        include_str!("../../../arenas/scenarios/lab-boxes.toml"),
    ),
    (
        "peer-hover",
        include_str!("../../../arenas/scenarios/peer-hover.toml"),
    ),
];

/// The scenario `finken run` uses when none is named: the paper's real experiment 2, the
/// one that crosstalk decides.
pub const DEFAULT_SCENARIO: &str = "real-2";

/// The names of the built-in scenarios.
pub fn scenario_names() -> Vec<&'static str> {
    SCENARIOS.iter().map(|(n, _)| *n).collect()
}

fn builtin_arena(name: &str) -> Option<Result<Arena, InputError>> {
    ARENAS.iter().find(|(n, _)| *n == name).map(|(n, text)| {
        load_arena(&Source {
            text,
            origin: PathBuf::from(format!("<built-in arena {n}>")),
        })
    })
}

/// Resolves an arena named in a scenario: a built-in name, or a file relative to `base`.
fn resolve_arena(name: &str, base: Option<&Path>) -> Result<Arena, InputError> {
    if let Some(a) = builtin_arena(name) {
        return a;
    }
    let path = base.map_or_else(|| PathBuf::from(name), |b| b.join(name));
    let text = std::fs::read_to_string(&path).map_err(|e| InputError {
        location: crate::error::Location {
            file: path.clone(),
            line: 1,
            column: 1,
        },
        field: "arena".into(),
        message: format!(
            "cannot read the arena file ({e}); built-in arenas: {}",
            ARENAS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })?;
    load_arena(&Source {
        text: &text,
        origin: path,
    })
}

/// Loads a scenario from its TOML text; `origin` names it in errors and locates relative
/// arena files.
pub fn load_text(text: &str, origin: &Path) -> Result<Resolved, InputError> {
    let base = origin.parent();
    Scenario::load(
        &Source {
            text,
            origin: origin.to_path_buf(),
        },
        &|n| resolve_arena(n, base),
    )
}

/// Loads a built-in scenario by name, or a scenario file by path.
pub fn load(name_or_path: &str) -> crate::Result<Resolved> {
    if let Some((n, text)) = SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
        return Ok(load_text(text, Path::new(&format!("<built-in {n}>")))?);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        return Err(Error::UnknownScenario {
            name: name_or_path.into(),
            known: scenario_names().join(", "),
        });
    }
    let text = read(path)?;
    Ok(load_text(&text, path)?)
}

/// `n` copters hovering with Wall-Avoid in a hall sized for one copter per 4 square metres
/// (a 2 m grid), for scaling studies: `finken run hall --copters N`.
pub fn hall_scenario(n: usize, duration_s: f64, seed: u64) -> Resolved {
    hall_scenario_sized(n, None, duration_s, seed)
}

/// The smallest hall side [`hall_scenario_sized`] accepts for `n` copters, m: 0.6 m between
/// neighbours on the grid (a copter spans 0.41 m rotor tip to rotor tip).
pub fn min_hall_side(n: usize) -> f32 {
    0.6 * (n as f64).sqrt().ceil().max(1.0) as f32
}

/// [`hall_scenario`] in a square hall of `side` metres (None: 2 m per copter along each
/// side, one copter per 4 m^2), the copters on a grid spread evenly over it. `side` must
/// be at least [`min_hall_side`].
pub fn hall_scenario_sized(n: usize, side: Option<f32>, duration_s: f64, seed: u64) -> Resolved {
    let per_side = (n as f64).sqrt().ceil().max(1.0) as usize;
    let side = side.unwrap_or(2.0 * per_side as f32);
    let spacing = side / per_side as f32;
    let copters = (0..n)
        .map(|i| crate::scenario::CopterSpec {
            id: format!("c{i}"),
            position: vec![
                spacing / 2.0 + spacing * (i % per_side) as f32,
                spacing / 2.0 + spacing * (i / per_side) as f32,
            ],
            yaw_deg: 0.0,
            airframe: crate::copter::Airframe::default(),
            mass_kg: None,
            mode: crate::scenario::Mode::Autonomous,
            start: crate::scenario::Start::Hover,
            behaviour: crate::scenario::BehaviourSpec::default(),
            sonar: crate::scenario::SonarSpec::default(),
            schedule: crate::scenario::ScheduleSpec::default(),
            filter: crate::scenario::FilterSpec::default(),
            control_hz: 5.0,
            height_gains: crate::scenario::HeightPreset::default(),
            flight_plan: finken_core::flight_plan::FlightPlanParams::default(),
            pilot: None,
            turn_deg_s: 0.0,
            clock_ppm: None,
            boot_phase_ms: None,
            ir: crate::ir::IrParams::default(),
        })
        .collect();
    let arena = Arena::hall(side, side);
    let scenario = Scenario {
        name: format!("hall-{n}"),
        description: format!("{n} copters hovering with Wall-Avoid in a {side} x {side} m hall"),
        arena: crate::scenario::ArenaRef::Name("hall".into()),
        duration_s,
        seed,
        physics_hz: 400.0,
        crash_speed: 0.5,
        log: crate::scenario::LogSpec::default(),
        channel: crate::channel::ChannelParams::default(),
        downwash: crate::downwash::DownwashParams::default(),
        // one ground station cannot hear thousands of copters: the hall studies the swarm
        telemetry: crate::telemetry::TelemetryParams {
            enabled: false,
            ..Default::default()
        },
        faults: Vec::new(),
        copters,
    };
    Resolved { scenario, arena }
}

/// Validates a scenario or an arena file (told apart by its `copters`), for `finken check`.
pub fn check(path: &Path) -> crate::Result<String> {
    let text = read(path)?;
    let is_scenario = toml::from_str::<toml::Table>(&text)
        .map(|t| t.contains_key("copters"))
        .unwrap_or(true);
    if is_scenario {
        let r = load_text(&text, path)?;
        Ok(format!(
            "{}: scenario `{}` is valid: {} copter(s) in `{}`, {} s",
            path.display(),
            r.scenario.name,
            r.scenario.copters.len(),
            r.arena.name,
            r.scenario.duration_s
        ))
    } else {
        let a = load_arena(&Source {
            text: &text,
            origin: path.to_path_buf(),
        })?;
        Ok(format!(
            "{}: arena `{}` is valid: {} x {} x {} m",
            path.display(),
            a.name,
            a.size[0],
            a.size[1],
            a.size[2]
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_loads() {
        for (n, _) in ARENAS {
            builtin_arena(n).unwrap().unwrap();
        }
        for n in scenario_names() {
            load(n).unwrap_or_else(|e| panic!("{n}: {e}"));
        }
        assert!(scenario_names().contains(&DEFAULT_SCENARIO));
    }
}
