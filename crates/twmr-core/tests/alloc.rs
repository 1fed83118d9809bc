//! Zero heap allocations in the controller tick and in the simulator's
//! inner loop, counted by a global allocator (`common::alloc`).
//!
//! The counter is per thread (the test harness runs tests in parallel and
//! allocates on its own threads), so each measurement counts exactly the
//! allocations of the code it wraps.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::alloc::{count_allocations, Counting};
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions, LqrReference};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shared::LoadEstimation;
use twmr_core::sim::{simulate, Event, EventKind, Scenario};
use twmr_core::{RobotParams, State};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn paper_scenario(hold: f64, duration: f64) -> Scenario {
    common::balanced(RobotParams::default(), Trajectory::paper(hold), duration)
}

fn belief() -> RobotParams {
    common::without_load(RobotParams::default())
}

fn pfc_variants() -> Vec<(&'static str, PfcOptions)> {
    let d = PfcOptions::default();
    let every_tick = |update_inertias| PfcOptions {
        shared: twmr_core::shared::SharedOptions {
            load_estimation: LoadEstimation::Continuous {
                period: 1,
                update_inertias,
            },
            ..d.shared
        },
        ..d
    };
    vec![
        ("default", d),
        ("paper (model update every tick)", PfcOptions::paper()),
        ("update a1, b1 every tick", every_tick(false)),
        ("update a1, b1, inertias every tick", every_tick(true)),
        (
            "independent model",
            PfcOptions {
                realign: false,
                ..d
            },
        ),
        (
            "paper_40",
            PfcOptions {
                constraint: ConstraintMode::Paper40,
                ..d
            },
        ),
        (
            "relay_51",
            PfcOptions {
                constraint: ConstraintMode::Relay51,
                ..d
            },
        ),
    ]
}

/// Tick `c` along a recorded closed-loop run (the hold, the latch at the
/// motion start, the motion), then with a bad measurement; every tick and
/// the reset must not allocate.
fn assert_ticks_do_not_allocate(name: &str, c: &mut dyn Controller, t: &[f64], x: &[State]) {
    let command = Trajectory::paper(1.0);
    let ((), n) = count_allocations(|| c.reset(&command, &x[0]));
    assert_eq!(n, 0, "{name}: reset allocated {n} times");
    let ((), n) = count_allocations(|| {
        for (ti, xi) in t.iter().zip(x) {
            std::hint::black_box(c.tick(*ti, xi));
        }
        let mut bad = x[x.len() - 1];
        bad[2] = f64::NAN;
        std::hint::black_box(c.tick(t[t.len() - 1] + 1e-3, &bad));
    });
    assert_eq!(n, 0, "{name}: {} ticks allocated {n} times", t.len());
}

#[test]
fn the_counter_counts() {
    let (v, n) = count_allocations(|| Vec::<f64>::with_capacity(8));
    assert_eq!((n, v.capacity()), (1, 8));
    let (_, n) = count_allocations(|| Vec::<f64>::with_capacity(0));
    assert_eq!(n, 0);
}

#[test]
fn controller_ticks_do_not_allocate() {
    // Record 3 s of the paper scenario (1 s hold, then the trapezoid).
    let sc = paper_scenario(1.0, 3.0);
    let mut rec = PfcController::new(belief(), PfcOptions::default()).unwrap();
    let log = simulate(&sc, &mut rec).unwrap();
    assert!(log.fall_time.is_none());
    for (name, opts) in pfc_variants() {
        // Construction may allocate nothing either, but only ticks count.
        let mut c = PfcController::new(belief(), opts).unwrap();
        assert_ticks_do_not_allocate(name, &mut c, &log.t, &log.state);
    }
    let mut c = CascadeController::new(belief(), CascadeOptions::default()).unwrap();
    assert_ticks_do_not_allocate("cascade", &mut c, &log.t, &log.state);
    let mut c = CascadeController::new(belief(), CascadeOptions::tuned()).unwrap();
    assert_ticks_do_not_allocate("cascade tuned", &mut c, &log.t, &log.state);
    // The LQR, and with the inversion reference (its preview samples the
    // command at 12 later times each tick, from fixed-size storage).
    for (name, reference) in [
        ("lqr", LqrReference::Balanced),
        ("lqr inversion", LqrReference::Inversion),
    ] {
        let opts = LqrOptions {
            reference,
            ..LqrOptions::default()
        };
        let mut c = LqrController::new(belief(), opts).unwrap();
        assert_ticks_do_not_allocate(name, &mut c, &log.t, &log.state);
    }
    // The MPC with its active-set QP: the default (no bound active along
    // this run; the model, Hessian and factor rebuilt at reset and at the
    // latch), a torque limit of 0.1 N m (bounds active, the iterations run),
    // and a model update every tick.
    let weak = RobotParams {
        wheel_torque_limit: 0.1,
        ..belief()
    };
    let continuous = MpcOptions {
        shared: twmr_core::shared::SharedOptions {
            load_estimation: LoadEstimation::Continuous {
                period: 1,
                update_inertias: true,
            },
            ..Default::default()
        },
        ..MpcOptions::default()
    };
    for (name, model, opts) in [
        ("mpc", belief(), MpcOptions::default()),
        ("mpc 0.1 N m", weak, MpcOptions::default()),
        ("mpc continuous", belief(), continuous),
    ] {
        let mut c = MpcController::new(model, opts).unwrap();
        assert_ticks_do_not_allocate(name, &mut c, &log.t, &log.state);
        if name == "mpc 0.1 N m" {
            // The active-set path did run: some solve ended with bounds
            // active (the last solve's point is at a bound or a failure was
            // counted, each a path past the unconstrained step).
            assert!(active_ticks(&mut c, &log.t, &log.state) > 0, "{name}");
        }
    }
}

/// Ticks along the run at which the MPC's QP had a bound active.
fn active_ticks(c: &mut MpcController, t: &[f64], x: &[State]) -> usize {
    c.reset(&Trajectory::paper(1.0), &x[0]);
    let mut n = 0;
    for (ti, xi) in t.iter().zip(x) {
        c.tick(*ti, xi);
        n += usize::from(c.last_iterations() > 0);
    }
    n
}

#[test]
fn simulator_allocates_only_its_buffers_before_the_loop() {
    // A run allocates its seven log buffers (t, state, measured, pose,
    // applied and commanded tau, info) and,
    // with events, the four event lists (loads, pushes, sensor faults,
    // actuator limits), all before the loop: the count does not depend on the
    // duration, so the loop allocates nothing.
    let push_and_load = vec![
        Event {
            time: 0.3,
            kind: EventKind::Push {
                force: 20.0,
                duration: 0.1,
                height: 0.25,
            },
        },
        Event {
            time: 0.6,
            kind: EventKind::LoadChange { mass: 2.5 },
        },
    ];
    for (events, expected) in [(vec![], 7), (push_and_load, 11)] {
        for duration in [0.5, 2.5] {
            let sc = Scenario {
                events: events.clone(),
                ..paper_scenario(0.5, duration)
            };
            for (name, opts) in pfc_variants().into_iter().take(4) {
                let mut c = PfcController::new(belief(), opts).unwrap();
                let (log, n) = count_allocations(|| simulate(&sc, &mut c).unwrap());
                assert_eq!(
                    n,
                    expected,
                    "{name}, {duration} s, {} events: {} ticks",
                    sc.events.len(),
                    log.t.len()
                );
            }
            let mut c = CascadeController::new(belief(), CascadeOptions::default()).unwrap();
            let (_, n) = count_allocations(|| simulate(&sc, &mut c).unwrap());
            assert_eq!(n, expected, "cascade, {duration} s");
        }
    }
}
