//! Real-time factor and copter-steps per second for 1, 10, 100 and 1,000 hovering copters
//! with Wall-Avoid in the hall (one copter per 4 square metres) at 400 Hz physics.
//!
//! `cargo bench -p finken-sim --bench hover` (add `-- --quick` for a short run). Each
//! iteration simulates the same second, the second after a second of settling, from a
//! fresh simulation (its setup is not timed): the hall's swarm loses copters to crashes as
//! it flies, and rapier's work grows with the wrecks, so an iteration that went on from the
//! last one's state would time a later, costlier second each time. The real-time factor is
//! 1 / (time per iteration).

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use finken_sim::Simulation;
use finken_sim::builtin::hall_scenario;

fn hover(c: &mut Criterion) {
    let mut group = c.benchmark_group("hover_400hz_one_second");
    group.sample_size(10);
    for n in [1usize, 10, 100, 1000] {
        // a simulation one second into the flight
        let settled = || {
            let mut sim = match Simulation::new(hall_scenario(n, 1.0e6, 1)) {
                Ok(s) => s,
                Err(e) => panic!("{e}"),
            };
            for _ in 0..400 {
                sim.step();
            }
            sim
        };
        group.throughput(Throughput::Elements(n as u64 * 400));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter_batched_ref(
                settled,
                |sim| {
                    for _ in 0..400 {
                        sim.step();
                    }
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, hover);
criterion_main!(benches);
