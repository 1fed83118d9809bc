//! A command given by samples drives the closed loop like the analytic one,
//! and following it allocates nothing per tick (the PFC samples its command
//! at every coincidence point of every tick).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use core::f64::consts::FRAC_PI_2;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use twmr_core::command::{Interpolation, Trajectory};
use twmr_core::control::Controller;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::External;
use twmr_core::sim::{simulate, Scenario, SimConfig};
use twmr_core::{Integrator, Plant, RobotParams};

/// Counts allocations while `COUNTING` is set (one test in this binary, so
/// no other thread allocates meanwhile).
struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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
    let rms = |command| {
        let mut c = PfcController::new(belief, PfcOptions::default()).unwrap();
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
        COUNTING.store(true, Ordering::SeqCst);
        let tau = c.tick(t, &x);
        COUNTING.store(false, Ordering::SeqCst);
        for _ in 0..4 {
            x = plant.step(&x, &tau, &External::default(), 2.5e-4, Integrator::Rk4);
        }
    }
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 0, "allocations in tick");
}
