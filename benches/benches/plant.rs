//! Plant timings: one evaluation of the dynamics and one RK4 step (with and
//! without the planar pose, which the simulator integrates alongside), and
//! the same for the slip contact model (`twmr_core::slip`), at a state
//! where both wheels slip.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use twmr_benches::Clock;
use twmr_core::plant::Pose;
use twmr_core::slip::{SlipContact, SlipPlant};
use twmr_core::{External, Integrator, Plant, RobotParams, State, Torque};

fn plant(c: &mut Criterion<Clock>) {
    let p = Plant::new(RobotParams::default()).expect("reference robot is valid");
    let x = State::from([0.1, 0.0, -0.3, 1.8, 0.5, 0.1, 0.2, -0.1]);
    let tau = Torque::new(0.4, 0.3, 0.8);
    c.bench_function("plant/dynamics", |b| {
        b.iter(|| p.dynamics(black_box(&x), black_box(&tau), &External::NONE))
    });
    c.bench_function("plant/rk4_step", |b| {
        b.iter(|| {
            p.step(
                black_box(&x),
                black_box(&tau),
                &External::NONE,
                2.5e-4,
                Integrator::Rk4,
            )
        })
    });
    let sp = SlipPlant::new(RobotParams::default(), SlipContact::new(1.0))
        .expect("reference robot is valid");
    let mut xs = sp.from_rolling(&x);
    xs[10] += 3.0; // the right wheel spins 0.3 m/s past rolling
    xs[11] -= 0.2;
    c.bench_function("plant/slip_dynamics", |b| {
        b.iter(|| sp.dynamics(black_box(&xs), black_box(&tau), &External::NONE))
    });
    c.bench_function("plant/slip_rk4_step", |b| {
        b.iter(|| {
            sp.step(
                black_box(&xs),
                black_box(&tau),
                &External::NONE,
                2.5e-4,
                Integrator::Rk4,
            )
        })
    });
    let pose = Pose::new(1.0, 0.5);
    c.bench_function("plant/rk4_step_with_pose", |b| {
        b.iter(|| {
            p.step_with_pose(
                black_box(&x),
                black_box(&pose),
                black_box(&tau),
                &External::NONE,
                2.5e-4,
                Integrator::Rk4,
            )
        })
    });
}

criterion_group! {
    name = benches;
    config = twmr_benches::criterion();
    targets = plant
}
criterion_main!(benches);
