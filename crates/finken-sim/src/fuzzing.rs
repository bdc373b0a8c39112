//! The checks behind the fuzz targets (`fuzz/`, run by hand with `cargo +nightly fuzz run
//! TARGET`) and the replay of their committed corpus (`tests/fuzz_corpus.rs`, part of the
//! normal tests): any input is either accepted or refused with a located error, never a
//! panic; finken-core's public functions give finite, bounded outputs for any numbers.

use std::path::Path;

use finken_core::attitude::{AttitudeGains, AttitudeLoop, Quat, mix};
use finken_core::flight_plan::{FlightPlan, FlightPlanParams};
use finken_core::height::{HeightController, HeightGains, PERIOD_30HZ};
use finken_core::repulsion::{PaperParams, PaperRepulsion, VrepParams, VrepRepulsion};
use finken_core::schedule::{FiringSchedule, SonarScheduler};
use finken_core::sonar_filter::{
    ConsistencyCheck, FirmwareSonarFilter, KalmanParams, SonarKalman, capped_differences,
};
use finken_core::wall_avoid::{WallAvoid, WallAvoidParams};
use finken_core::{Attitude, Sonar, SonarArray, battery, ir, mixed_manual};

use crate::scenario::{Source, load_arena};

/// Steps a scenario that loads is simulated for (a short run catches panics in set-up and
/// the first sensor cycle without making each input slow).
const STEPS: u64 = 40;

/// A scenario file's bytes: refused with a message naming `fuzz.toml`, or loaded, built and
/// stepped. Panics (the fuzzer's finding) if anything else happens.
pub fn scenario(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return; // a file that is not UTF-8 is refused by reading, before parsing
    };
    match crate::builtin::load_text(text, Path::new("fuzz.toml")) {
        Err(e) => {
            assert_eq!(e.location.file, Path::new("fuzz.toml"));
            assert!(e.location.line >= 1 && !e.message.is_empty(), "{e}");
        }
        Ok(mut r) => {
            // keep a fuzzed run short and small
            if r.scenario.copters.len() > 64 {
                return;
            }
            r.scenario.duration_s = r.scenario.duration_s.min(1.0);
            if let Ok(mut sim) = crate::Simulation::new(r) {
                for _ in 0..STEPS.min(sim.total_steps()) {
                    sim.step();
                }
                let s = crate::run::summarize(&sim, std::time::Duration::from_millis(1));
                assert!(serde_json::to_string(&s).is_ok());
            }
        }
    }
}

/// An arena file's bytes: refused with a located error or loaded.
pub fn arena(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let src = Source {
        text,
        origin: Path::new("fuzz-arena.toml").to_path_buf(),
    };
    if let Err(e) = load_arena(&src) {
        assert_eq!(e.location.file, Path::new("fuzz-arena.toml"));
        assert!(!e.message.is_empty());
    }
}

fn floats(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

fn finite_within(v: f32, lo: f32, hi: f32, what: &str) {
    assert!(v.is_finite() && v >= lo && v <= hi, "{what}: {v}");
}

fn attitude_within(a: Attitude, limit_deg: f32, what: &str) {
    for v in [a.roll, a.pitch] {
        finite_within(v.to_degrees(), -limit_deg - 1e-3, limit_deg + 1e-3, what);
    }
}

/// finken-core's public functions fed the bytes as a stream of f32 (any bit pattern: NaN,
/// infinities, subnormals): every output finite and within its documented clamp, over the
/// whole sequence.
pub fn core(bytes: &[u8]) {
    let v: Vec<f32> = floats(bytes).collect();
    if v.is_empty() {
        return;
    }
    let at = |i: usize| v[i % v.len()];
    let mut filter = FirmwareSonarFilter::new();
    let mut check = ConsistencyCheck::new(0.05, 7.65).ok();
    let mut kalman = SonarKalman::new(KalmanParams::default()).ok();
    let mut wall = WallAvoid::new(WallAvoidParams::default()).ok();
    let mut paper = PaperRepulsion::new(PaperParams::default()).ok();
    let mut vrep = VrepRepulsion::new(VrepParams::default(), 1, 0).ok();
    let mut height = HeightController::new(HeightGains::FINKEN3, PERIOD_30HZ).ok();
    let mut plan = FlightPlan::new(FlightPlanParams::default()).ok();
    let mut att = AttitudeLoop::new(AttitudeGains::default(), Quat::IDENTITY).ok();
    let mut irh = ir::IrHeight::new(0.0);
    for k in 0..v.len() {
        let r = SonarArray {
            values: [at(k), at(k + 1), at(k + 2), at(k + 3)],
        };
        for s in Sonar::ALL {
            finite_within(filter.push(s, r[s]), 0.2, 3.0, "firmware filter");
        }
        let [dx, dy] = capped_differences(&r);
        finite_within(dx, -1.2, 1.2, "capped x");
        finite_within(dy, -1.2, 1.2, "capped y");
        if let Some(c) = check.as_mut() {
            assert!(c.push(at(k)).is_finite(), "consistency check");
        }
        if let Some(kf) = kalman.as_mut() {
            finite_within(kf.push(at(k), at(k + 1)).0, 0.2, 7.65, "kalman");
        }
        if let Some(w) = wall.as_mut() {
            let pilot = Attitude {
                roll: at(k + 4),
                pitch: at(k + 5),
            };
            attitude_within(w.step(&r, pilot, at(k + 6) > 0.0), 45.0, "wall avoid");
        }
        if let Some(p) = paper.as_mut() {
            attitude_within(p.step(&r), 10.0, "paper repulsion");
        }
        if let Some(p) = vrep.as_mut() {
            let a = p.step(&r);
            assert!(a.roll.is_finite() && a.pitch.is_finite(), "vrep repulsion");
        }
        if let Some(h) = height.as_mut() {
            finite_within(h.step(at(k), at(k + 1)), 0.25, 1.0, "height");
        }
        if let Some(p) = plan.as_mut() {
            let cmd = p.step(at(k).abs().min(1.0), at(k + 1), at(k + 2));
            if let finken_core::flight_plan::ThrustCommand::Throttle(t) = cmd {
                finite_within(t, 0.0, 1.0, "flight plan throttle");
            }
        }
        finite_within(battery::compensate(at(k), at(k + 1)), 0.25, 1.0, "battery");
        finite_within(ir::adc_to_metres(at(k)), 0.2, 1.3, "ir table");
        finite_within(ir::metres_to_adc(at(k)), 800.0, 2700.0, "ir inverse");
        finite_within(irh.push(at(k)), 0.0, 3.0, "ir height");
        attitude_within(
            mixed_manual::pilot_attitude(at(k), at(k + 1)),
            10.0,
            "pilot",
        );
        finite_within(
            mixed_manual::pilot_yaw(at(k)).to_degrees(),
            -20.001,
            20.001,
            "yaw",
        );
        let q = Quat {
            w: at(k),
            x: at(k + 1),
            y: at(k + 2),
            z: at(k + 3),
        };
        if let Some(a) = att.as_mut() {
            let cmd = a.step(
                [at(k + 4), at(k + 5), at(k + 6)],
                q,
                [at(k + 7), at(k + 8), at(k + 9)],
                at(k + 10),
            );
            for c in cmd {
                finite_within(c, -9600.0, 9600.0, "attitude loop");
            }
            for u in mix(at(k + 11), cmd) {
                finite_within(u, 0.0, 1.0, "mix");
            }
        }
    }
    // a schedule from fuzzed parameters: refused or yielding increasing times
    let bits = |i: usize| at(i).to_bits();
    let schedule = match bits(0) % 4 {
        0 => FiringSchedule::RoundRobin {
            tick_us: bits(1) % 200_000,
        },
        1 => FiringSchedule::Lattice {
            slot_us: bits(1) % 500_000,
            jitter_us: bits(2) % 500_000,
        },
        2 => FiringSchedule::Cumulative {
            gap_us: bits(1) % 500_000,
            jitter_us: bits(2) % 500_000,
        },
        _ => FiringSchedule::Eeruf {
            gap_us: bits(1) % 500_000,
            jitter_us: bits(2) % 500_000,
        },
    };
    if let Ok(mut s) = SonarScheduler::new(
        schedule,
        bits(3) as u64,
        bits(4),
        bits(5) as u64 % 1_000_000,
    ) {
        let mut last = s.next_ping();
        for _ in 0..16 {
            let p = s.next_ping();
            assert!(
                p.fire_us >= last.fire_us && p.available_us >= p.fire_us,
                "{p:?}"
            );
            last = p;
        }
    }
}
