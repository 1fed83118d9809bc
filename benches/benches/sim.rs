//! The whole closed loop in Rust: the paper scenario (21 s, physics at
//! 0.25 ms, logging every tick) and its first second (the oracle's work).
use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use twmr_benches::Clock;
use twmr_benches::{default_options, paper_scenario, pfc};
use twmr_core::sim::simulate;

fn sim(c: &mut Criterion<Clock>) {
    let mut g = c.benchmark_group("simulate");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    let full = paper_scenario(1.0);
    let ctrl = pfc(default_options());
    g.bench_function("paper_21s", |b| {
        b.iter(|| simulate(&full, &mut ctrl.clone()).expect("runs"))
    });
    let mut short = paper_scenario(0.5);
    short.duration = 1.0;
    g.bench_function("paper_1s", |b| {
        b.iter(|| simulate(&short, &mut ctrl.clone()).expect("runs"))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = twmr_benches::criterion();
    targets = sim
}
criterion_main!(benches);
