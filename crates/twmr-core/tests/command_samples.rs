//! A command given by samples drives the closed loop like the analytic one,
//! and following it allocates nothing per tick (the PFC samples its command
//! at every coincidence point of every tick); the same samples in static
//! storage (no heap, what firmware and the C ABI use) drive every controller
//! to the same torques, bit for bit.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::alloc::{count_allocations, Counting};
use common::samples::paper_samples;
use core::f64::consts::FRAC_PI_2;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::{fit_knots, Interpolation, Knot, Trajectory};
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::External;
use twmr_core::sim::{simulate, Scenario};
use twmr_core::{Integrator, Plant, RobotParams, State};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Tick `c` (reset at `x0`) 3 s at 1 kHz along `plant` (RK4 at four
/// substeps per tick): the final state and the allocations inside `tick`.
fn tick_counting(c: &mut dyn Controller, plant: &Plant, x0: State) -> (State, u64) {
    let (mut x, mut allocations) = (x0, 0);
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        let (tau, n) = count_allocations(|| c.tick(t, &x));
        allocations += n;
        for _ in 0..4 {
            x = plant.step(&x, &tau, &External::default(), 2.5e-4, Integrator::Rk4);
        }
    }
    (x, allocations)
}

#[test]
fn sampled_trapezoid_tracks_like_the_analytic_one_without_allocating() {
    let truth = RobotParams::default();
    let plant = Plant::new(truth).unwrap();
    let belief = common::without_load(truth);
    // The paper's trapezoid (50) after a 1 s hold, sampled every 0.1 s.
    let analytic = Trajectory::paper(1.0);
    let (t, d, _) = trapezoid_samples();
    let sampled = Trajectory::samples(&t, &d, Interpolation::Pchip).unwrap();
    assert_eq!(sampled.start(), Some(1.0));

    let scenario = |command| Scenario::balanced(truth, command, 21.0).unwrap();
    let x0 = scenario(Trajectory::Hold).initial_state;
    // Command shaping off: PCHIP through these samples bends at the
    // trapezoid's corners to 3.4 m/s^2 (`Sampled::peaks`), above the default
    // shaping limit (a tenth of (37), about 2.6 m/s^2 here), so shaping would
    // slow the whole command by sqrt(3.4 / 2.6) and it would end metres
    // behind the analytic one (4.2 m RMS); the subject here is the
    // interpolation, not shaping.
    let mut opts = PfcOptions::default();
    opts.shared.shaping.enabled = false;
    let rms = |command| {
        let mut c = PfcController::new(belief, opts).unwrap();
        let log = simulate(&scenario(command), &mut c).unwrap();
        assert!(log.fall_time.is_none());
        let n = log.t.len();
        let sq: f64 = (0..n)
            .map(|i| (log.state[i][0] - analytic.sample(log.t[i]).d).powi(2))
            .sum();
        (sq / n as f64).sqrt()
    };
    let (a, s) = (rms(analytic.clone()), rms(sampled.clone()));
    assert!((a - s).abs() < 0.01, "analytic {a} m vs sampled {s} m");

    // Step the controller by hand and count allocations inside `tick`.
    let mut c = PfcController::new(belief, PfcOptions::default()).unwrap();
    c.reset(&sampled, &x0);
    let (_, n) = tick_counting(&mut c, &plant, x0);
    assert_eq!(n, 0, "allocations in tick");
}

/// Samples of the paper's trapezoid (50) after a 1 s hold, every 0.1 s to
/// 21 s, and a slow yaw profile.
fn trapezoid_samples() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    paper_samples(210, 0.1, (0.3, 0.4))
}

/// Every controller with default options, believing `model`.
fn controllers(model: RobotParams) -> Vec<(&'static str, Box<dyn Controller>)> {
    vec![
        (
            "pfc",
            Box::new(PfcController::new(model, PfcOptions::default()).unwrap()),
        ),
        (
            "cascade",
            Box::new(CascadeController::new(model, CascadeOptions::default()).unwrap()),
        ),
        (
            "lqr",
            Box::new(LqrController::new(model, LqrOptions::default()).unwrap()),
        ),
        (
            "mpc",
            Box::new(MpcController::new(model, MpcOptions::default()).unwrap()),
        ),
    ]
}

#[test]
fn static_samples_drive_every_controller_to_the_heap_samples_torques_bit_for_bit() {
    // The heap command (an Arc, what Python uses) and the static one (knots
    // in caller storage, what firmware and the C ABI use) share the fit and
    // the evaluation, so every command sample is the same float; the
    // controllers are deterministic, so the closed loops must then be the
    // same run: equal torque bits at every tick, for every controller,
    // every interpolation and with a yaw profile. On the reference robot and
    // on a heavier one with a lighter load, whose model lacks the load.
    let (t, d, phi) = trapezoid_samples();
    let reference = RobotParams::default();
    let other = RobotParams {
        body_mass: 1.3 * reference.body_mass,
        load_mass: 2.0,
        ..reference
    };
    // Each interpolation once, with and without yaw (bounded for CI: the
    // MPC is slow in a debug build).
    let cases = [
        (reference, Interpolation::Pchip, false),
        (reference, Interpolation::Spline, true),
        (reference, Interpolation::Linear, true),
        (other, Interpolation::Pchip, true),
    ];
    for (truth, mode, yaw) in cases {
        let model = common::without_load(truth);
        let heap = if yaw {
            Trajectory::samples_with_yaw(&t, &d, &phi, mode).unwrap()
        } else {
            Trajectory::samples(&t, &d, mode).unwrap()
        };
        let storage: &'static mut [Knot] = vec![Knot::ZERO; t.len()].leak();
        fit_knots(&t, &d, yaw.then_some(phi.as_slice()), mode, storage).unwrap();
        let fixed = Trajectory::from_knots(storage).unwrap();
        assert!(matches!(fixed, Trajectory::StaticSamples(_)));
        for ((name, mut a), (_, mut b)) in controllers(model).into_iter().zip(controllers(model)) {
            // 4 s: the hold, the load latch and 3 s of acceleration.
            let scenario = |command| Scenario::balanced(truth, command, 4.0).unwrap();
            let la = simulate(&scenario(heap.clone()), a.as_mut()).unwrap();
            let lb = simulate(&scenario(fixed.clone()), b.as_mut()).unwrap();
            assert_eq!(la.tau.len(), 4000);
            assert!(la.fall_time.is_none(), "{name} falls");
            // The command moved the robot (not a run at rest).
            assert!(la.state[3999][0] > 1.0, "{name}: {}", la.state[3999][0]);
            for (k, (ta, tb)) in la.tau.iter().zip(&lb.tau).enumerate() {
                assert!(
                    ta.iter()
                        .zip(tb.iter())
                        .all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{name}, {mode:?}, yaw {yaw}: torques differ at tick {k}: {ta:?} vs {tb:?}"
                );
            }
        }
    }
}

#[test]
fn following_static_samples_allocates_nothing() {
    // The static command holds a reference: resetting a controller with it
    // and ticking allocate nothing (the heap command's reset clones an Arc,
    // which does not allocate either, but its fit does).
    let (t, d, phi) = trapezoid_samples();
    let storage: &'static mut [Knot] = vec![Knot::ZERO; t.len()].leak();
    let truth = RobotParams::default();
    let plant = Plant::new(truth).unwrap();
    let (x0, _) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let mut c = PfcController::new(common::without_load(truth), PfcOptions::default()).unwrap();
    let ((), set_up) = count_allocations(|| {
        fit_knots(&t, &d, Some(&phi), Interpolation::Pchip, storage).unwrap();
        let fixed = Trajectory::from_knots(storage).unwrap();
        c.reset(&fixed, &x0);
    });
    let (x, ticks) = tick_counting(&mut c, &plant, x0);
    assert_eq!(set_up + ticks, 0, "allocations in fit, reset or tick");
    assert!(
        x[0] > 1.0 && x[2].abs() < 0.5,
        "followed the command: {x:?}"
    );
}
