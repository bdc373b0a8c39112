//! Firing schedules: slots of one copter never overlap, jitter bounds hold, and a copter's
//! sequence depends only on (seed, copter), never on the other copters.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use finken_core::schedule::{FiringSchedule, Ping, SonarScheduler};
use finken_core::sonar::maxbotix::LISTEN_WINDOW_US;
use proptest::prelude::*;

fn pings(s: FiringSchedule, seed: u64, copter: u32, phase: u64, n: usize) -> Vec<Ping> {
    let mut sch = SonarScheduler::new(s, seed, copter, phase).unwrap();
    (0..n).map(|_| sch.next_ping()).collect()
}

fn schedules() -> impl Strategy<Value = FiringSchedule> {
    let l = LISTEN_WINDOW_US;
    prop_oneof![
        Just(FiringSchedule::FIRMWARE_20HZ),
        (l..200_000u32, 0u32..100_000).prop_map(move |(extra, j)| FiringSchedule::Lattice {
            slot_us: l + j + (extra - l),
            jitter_us: j
        }),
        (l..200_000u32, 0u32..100_000)
            .prop_map(|(gap_us, jitter_us)| FiringSchedule::Cumulative { gap_us, jitter_us }),
        (l..200_000u32, 0u32..100_000)
            .prop_map(|(gap_us, jitter_us)| FiringSchedule::Eeruf { gap_us, jitter_us }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn slots_of_one_copter_never_overlap(s in schedules(), seed: u64, copter: u32,
                                         phase in 0u64..1_000_000) {
        let p = pings(s, seed, copter, phase, 400);
        for w in p.windows(2) {
            prop_assert!(w[1].fire_us >= w[0].slot_end_us, "{:?} then {:?}", w[0], w[1]);
            prop_assert!(w[0].slot_end_us - w[0].fire_us >= LISTEN_WINDOW_US as u64
                || matches!(s, FiringSchedule::RoundRobin { .. }), "slot shorter than the window");
            prop_assert!(w[0].latch_us >= w[0].fire_us + LISTEN_WINDOW_US as u64);
            prop_assert!(w[0].available_us >= w[0].latch_us);
        }
        // the four sonars take turns
        for (i, q) in p.iter().enumerate() {
            prop_assert_eq!(q.sonar, p[i % 4].sonar);
            prop_assert_eq!(q.index, i as u64);
        }
    }

    #[test]
    fn jitter_bounds_hold(seed: u64, copter: u32, j in 0u32..60_000) {
        let slot = LISTEN_WINDOW_US + j;
        for (n, q) in pings(FiringSchedule::Lattice { slot_us: slot, jitter_us: j }, seed, copter, 7, 300).iter().enumerate() {
            let offset = q.fire_us - 7 - n as u64 * slot as u64;
            prop_assert!(offset <= j as u64);
        }
        let c = pings(FiringSchedule::Cumulative { gap_us: 50_000, jitter_us: j }, seed, copter, 0, 300);
        for w in c.windows(2) {
            let gap = w[1].fire_us - w[0].fire_us;
            prop_assert!((50_000..=50_000 + j as u64).contains(&gap));
        }
    }
}

#[test]
fn jitter_fills_its_range() {
    // Over 10 000 pings the cumulative jitter U[0, 50 ms] has mean 25 ms and reaches both ends.
    let c = pings(
        FiringSchedule::Cumulative {
            gap_us: 50_000,
            jitter_us: 50_000,
        },
        1,
        2,
        0,
        10_001,
    );
    let gaps: Vec<u64> = c
        .windows(2)
        .map(|w| w[1].fire_us - w[0].fire_us - 50_000)
        .collect();
    let mean = gaps.iter().sum::<u64>() as f64 / gaps.len() as f64;
    assert!((mean - 25_000.0).abs() < 600.0, "mean {mean}"); // 3.5 standard errors
    assert!(*gaps.iter().min().unwrap() < 500 && *gaps.iter().max().unwrap() > 49_500);
}

#[test]
fn a_copters_sequence_does_not_depend_on_the_others() {
    let s = FiringSchedule::Cumulative {
        gap_us: 50_000,
        jitter_us: 30_000,
    };
    let alone = pings(s, 99, 5, 1234, 200);
    // 100 copters, stepped interleaved in reverse order, one ping each round
    let mut all: Vec<SonarScheduler> = (0..100)
        .map(|c| SonarScheduler::new(s, 99, c, 1234).unwrap())
        .collect();
    let mut crowd = Vec::new();
    for _ in 0..200 {
        for (c, sch) in all.iter_mut().enumerate().rev() {
            let p = sch.next_ping();
            if c == 5 {
                crowd.push(p);
            }
        }
    }
    assert_eq!(alone, crowd);
    // and different copters do differ
    assert_ne!(alone, pings(s, 99, 6, 1234, 200));
    assert_ne!(alone, pings(s, 98, 5, 1234, 200));
}
