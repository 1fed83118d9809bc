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

/// The benches `{prefix}dynamics` (one evaluation) and `{prefix}rk4_step`
/// (one RK4 step of 0.25 ms) of `model` (a `Plant` or a `SlipPlant`) at
/// the state `x` with the torques `tau`.
macro_rules! dynamics_and_step {
    ($c:expr, $prefix:literal, $model:expr, $x:expr, $tau:expr) => {
        $c.bench_function(concat!($prefix, "dynamics"), |b| {
            b.iter(|| $model.dynamics(black_box($x), black_box($tau), &External::NONE))
        });
        $c.bench_function(concat!($prefix, "rk4_step"), |b| {
            b.iter(|| {
                let (x, tau) = (black_box($x), black_box($tau));
                $model.step(x, tau, &External::NONE, 2.5e-4, Integrator::Rk4)
            })
        });
    };
}

fn plant(c: &mut Criterion<Clock>) {
    let p = Plant::new(RobotParams::default()).expect("reference robot is valid");
    let x = State::from([0.1, 0.0, -0.3, 1.8, 0.5, 0.1, 0.2, -0.1]);
    let tau = Torque::new(0.4, 0.3, 0.8);
    dynamics_and_step!(c, "plant/", p, &x, &tau);
    let sp = SlipPlant::new(RobotParams::default(), SlipContact::new(1.0))
        .expect("reference robot is valid");
    let mut xs = sp.from_rolling(&x);
    xs[10] += 3.0; // the right wheel spins 0.3 m/s past rolling
    xs[11] -= 0.2;
    dynamics_and_step!(c, "plant/slip_", sp, &xs, &tau);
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
