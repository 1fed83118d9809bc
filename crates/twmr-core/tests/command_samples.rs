//! A command given by samples drives the closed loop like the analytic one,
//! and following it allocates nothing per tick (the PFC samples its command
//! at every coincidence point of every tick); the same samples in static
//! storage (no heap, what firmware and the C ABI use) drive every controller
//! to the same torques, bit for bit.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use core::f64::consts::FRAC_PI_2;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::{fit_knots, Interpolation, Knot, Trajectory};
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::External;
use twmr_core::sim::{simulate, Scenario, SimConfig};
use twmr_core::{Integrator, Plant, RobotParams, State};

/// Counts the allocations of the thread that set `COUNTING` (the tests of
/// this binary run in parallel threads).
struct Counting;
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // `try_with`: the thread-locals may be gone while a thread exits.
        if COUNTING.try_with(Cell::get).unwrap_or(false) {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn sampled_trapezoid_tracks_like_the_analytic_one_without_allocating() {
    let truth = RobotParams::default();
    let plant = Plant::new(truth).unwrap();
    let (x0, _) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let belief = RobotParams {
        load_mass: 0.0,
        ..RobotParams::default()
    };
    // The paper's trapezoid (50) after a 1 s hold, sampled every 0.1 s.
    let analytic = Trajectory::paper(1.0);
    let t: Vec<f64> = (0..=210).map(|i| f64::from(i) * 0.1).collect();
    let d: Vec<f64> = t.iter().map(|&ti| analytic.sample(ti).d).collect();
    let sampled = Trajectory::samples(&t, &d, Interpolation::Pchip).unwrap();
    assert_eq!(sampled.start(), Some(1.0));

    let scenario = |command| Scenario {
        params: truth,
        initial_state: x0,
        command,
        duration: 21.0,
        events: vec![],
        config: SimConfig::default(),
    };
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
    let mut x = x0;
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        COUNTING.set(true);
        let tau = c.tick(t, &x);
        COUNTING.set(false);
        for _ in 0..4 {
            x = plant.step(&x, &tau, &External::default(), 2.5e-4, Integrator::Rk4);
        }
    }
    assert_eq!(ALLOCATIONS.get(), 0, "allocations in tick");
}

/// Samples of the paper's trapezoid (50) after a 1 s hold, every 0.1 s to
/// 21 s, and a slow yaw profile.
fn trapezoid_samples() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let analytic = Trajectory::paper(1.0);
    let t: Vec<f64> = (0..=210).map(|i| f64::from(i) * 0.1).collect();
    let d = t.iter().map(|&ti| analytic.sample(ti).d).collect();
    let phi = t.iter().map(|&ti| 0.3 * (0.4 * ti).sin()).collect();
    (t, d, phi)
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
        let plant = Plant::new(truth).unwrap();
        let (x0, _) = plant.equilibrium(None, FRAC_PI_2).unwrap();
        let model = RobotParams {
            load_mass: 0.0,
            ..truth
        };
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
            let scenario = |command| Scenario {
                params: truth,
                initial_state: x0,
                command,
                duration: 4.0,
                events: vec![],
                config: SimConfig::default(),
            };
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
    let model = RobotParams {
        load_mass: 0.0,
        ..truth
    };
    let mut c = PfcController::new(model, PfcOptions::default()).unwrap();
    COUNTING.set(true);
    fit_knots(&t, &d, Some(&phi), Interpolation::Pchip, storage).unwrap();
    let fixed = Trajectory::from_knots(storage).unwrap();
    c.reset(&fixed, &x0);
    COUNTING.set(false);
    let mut x: State = x0;
    for k in 0..3000 {
        let time = f64::from(k) * 1e-3;
        COUNTING.set(true);
        let tau = c.tick(time, &x);
        COUNTING.set(false);
        for _ in 0..4 {
            x = plant.step(&x, &tau, &External::default(), 2.5e-4, Integrator::Rk4);
        }
    }
    assert_eq!(ALLOCATIONS.get(), 0, "allocations in fit, reset or tick");
    assert!(
        x[0] > 1.0 && x[2].abs() < 0.5,
        "followed the command: {x:?}"
    );
}
