//! Property tests: every public function returns finite outputs within its clamp for any
//! input, NaN and infinities included, also over long sequences of such inputs.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use finken_core::flight_plan::{FlightPlan, FlightPlanParams, ThrustCommand};
use finken_core::height::{HeightController, HeightGains, PERIOD_30HZ, THRUST_MAX, THRUST_MIN};
use finken_core::repulsion::{
    PaperParams, PaperRepulsion, VrepParams, VrepRepulsion, paper_axis, paper_displacement,
};
use finken_core::sonar_filter::{
    ConsistencyCheck, FirmwareSonarFilter, KalmanParams, SonarKalman, capped_differences,
};
use finken_core::wall_avoid::{MAX_SETPOINT_DEG, WallAvoid, WallAvoidParams};
use finken_core::{Attitude, Sonar, SonarArray, battery, ir, mixed_manual, rng};
use proptest::prelude::*;

/// Any f32: normal, subnormal, zero, infinities and NaN, as proptest's ANY gives, mixed
/// with values of the scale the code works at.
fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        proptest::num::f32::ANY,
        -10.0f32..10.0,
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(-0.0f32),
    ]
}

fn readings() -> impl Strategy<Value = SonarArray<f32>> {
    proptest::array::uniform4(any_f32()).prop_map(|values| SonarArray { values })
}

fn within_deg(a: Attitude, limit_deg: f32) -> bool {
    let ok = |x: f32| x.is_finite() && x.to_degrees().abs() <= limit_deg + 1e-3;
    ok(a.roll) && ok(a.pitch)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn paper_axis_is_finite(a in any_f32(), b in any_f32(), c in any_f32(), m in any_f32(),
                            p in any_f32(), n in any_f32()) {
        prop_assert!(paper_axis(a, b, c, m, p, n).is_finite());
    }

    #[test]
    fn paper_behaviour_is_bounded(seq in proptest::collection::vec(readings(), 1..40)) {
        let mut b = PaperRepulsion::new(PaperParams::default()).unwrap();
        for r in &seq {
            let d = paper_displacement(&PaperParams::default(), r);
            prop_assert!(d[0].is_finite() && d[1].is_finite());
            prop_assert!(within_deg(b.step(r), 10.0));
        }
    }

    #[test]
    fn vrep_behaviour_is_bounded(seq in proptest::collection::vec(readings(), 1..40), seed: u64) {
        let mut b = VrepRepulsion::new(VrepParams::default(), seed, 1).unwrap();
        for r in &seq {
            prop_assert!(within_deg(b.step(r), 10.0));
        }
    }

    #[test]
    fn wall_avoid_is_bounded(seq in proptest::collection::vec(
        (readings(), any_f32(), any_f32(), any::<bool>(), any::<bool>()), 1..40)) {
        let mut fixed = WallAvoid::new(WallAvoidParams { faithful_bug: false, ..Default::default() }).unwrap();
        let mut faithful = WallAvoid::new(WallAvoidParams::default()).unwrap();
        for (r, roll, pitch, bypass, _) in &seq {
            let pilot = Attitude { roll: *roll, pitch: *pitch };
            prop_assert!(within_deg(fixed.step(r, pilot, *bypass), MAX_SETPOINT_DEG));
            let out = faithful.step(r, Attitude::LEVEL, false);
            // with no pilot input the correction alone is clamped to 15 degrees
            prop_assert!(within_deg(out, 15.0));
        }
    }

    #[test]
    fn height_thrust_is_clamped(seq in proptest::collection::vec((any_f32(), any_f32()), 1..200),
                                finken2: bool) {
        let g = if finken2 { HeightGains::FINKEN2 } else { HeightGains::FINKEN3 };
        let mut c = HeightController::new(g, PERIOD_30HZ).unwrap();
        for (sp, z) in &seq {
            let t = c.step(*sp, *z);
            prop_assert!(t.is_finite() && (THRUST_MIN..=THRUST_MAX).contains(&t), "{}", t);
        }
    }

    #[test]
    fn filters_are_bounded(seq in proptest::collection::vec((0usize..4, any_f32(), any_f32()), 1..100)) {
        let mut f = FirmwareSonarFilter::new();
        let mut c = ConsistencyCheck::new(0.05, 3.0).unwrap();
        let mut k = SonarKalman::new(KalmanParams::default()).unwrap();
        for (s, x, dt) in &seq {
            let v = f.push(Sonar::from_index(*s), *x);
            prop_assert!((0.20..=3.00).contains(&v));
            let [dx, dy] = f.differences();
            prop_assert!(dx.abs() <= 1.0 && dy.abs() <= 1.0, "{} {}", dx, dy); // 120 - 20 cm
            let [cx, cy] = capped_differences(&SonarArray::splat(*x));
            prop_assert!(cx.abs() <= 1.2 && cy.abs() <= 1.2);
            prop_assert!(c.push(*x).is_finite());
            let (est, _) = k.push(*x, *dt);
            prop_assert!((0.20..=7.65).contains(&est));
            prop_assert!(k.variance().is_finite());
        }
    }

    #[test]
    fn ir_battery_sticks_and_plan_are_bounded(x in any_f32(), y in any_f32(), z in any_f32()) {
        let h = ir::adc_to_metres(x);
        prop_assert!((0.20..=1.30).contains(&h));
        let c = ir::metres_to_adc(x);
        prop_assert!((800.0..=2700.0).contains(&c));
        let mut s = ir::IrHeight::new(y);
        prop_assert!(s.push(x).is_finite());
        let t = battery::compensate(x, y);
        prop_assert!((THRUST_MIN..=THRUST_MAX).contains(&t));
        prop_assert!(battery::compensation_factor(y).is_finite());
        prop_assert!(within_deg(mixed_manual::pilot_attitude(x, y), 10.0));
        let yaw = mixed_manual::pilot_yaw(z);
        prop_assert!(yaw.is_finite() && yaw.to_degrees().abs() <= 20.0 + 1e-3);
        let mut p = FlightPlan::new(FlightPlanParams::default()).unwrap();
        for _ in 0..3 {
            match p.step(x, y, z) {
                ThrustCommand::Off => {}
                ThrustCommand::Throttle(t) | ThrustCommand::Height(t) => prop_assert!(t.is_finite()),
            }
        }
    }

    #[test]
    fn random_streams_are_in_range(seed: u64, copter: u32, k: u64, n in 0u64..1_000_000) {
        let s = rng::Stream::new(seed, copter, 0, rng::Purpose::PING_JITTER);
        prop_assert!(s.up_to(k, n) <= n);
        let u = s.unit_f32(k);
        prop_assert!((0.0..1.0).contains(&u));
        prop_assert!(s.normal_f32(k).is_finite());
    }
}
