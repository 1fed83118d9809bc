//! The output contract of every controller, as properties over arbitrary
//! inputs: finite torques within the limits for any measurement (including
//! NaN and infinities), faults flagged and latched, no panic, and `Send`.
//!
//! `PROPTEST_CASES` sets the number of cases (default 256 per property; the
//! README documents a long run).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shared::{LoadEstimation, SharedOptions};
use twmr_core::{CoreError, Plant, RobotParams, State, Torque};

fn belief() -> RobotParams {
    RobotParams {
        load_mass: 0.0,
        ..RobotParams::default()
    }
}

/// `c`, built, as a trait object.
fn boxed<C: Controller + 'static>(c: Result<C, CoreError>) -> Box<dyn Controller> {
    Box::new(c.unwrap())
}

/// Every controller configuration the contract must hold for.
fn controllers() -> Vec<(String, Box<dyn Controller>)> {
    let pfc = |o: PfcOptions| boxed(PfcController::new(belief(), o));
    let mut out: Vec<(String, Box<dyn Controller>)> = ConstraintMode::ALL
        .into_iter()
        .map(|mode| {
            let o = PfcOptions {
                constraint: mode,
                ..PfcOptions::default()
            };
            (mode.name().into(), pfc(o))
        })
        .collect();
    let continuous = PfcOptions {
        shared: SharedOptions {
            load_estimation: LoadEstimation::Continuous {
                period: 1,
                update_inertias: true,
            },
            ..SharedOptions::default()
        },
        ..PfcOptions::default()
    };
    // The MPC (active-set QP): as configured by default, and with a torque
    // limit low enough that its bounds are active on most hostile inputs.
    // (A model update every tick is covered by tests/alloc.rs; with its two
    // Riccati solutions per tick it would double this test's time in a
    // debug build.)
    let weak = RobotParams {
        wheel_torque_limit: 0.1,
        ..belief()
    };
    let others = [
        ("continuous", pfc(continuous)),
        ("paper", pfc(PfcOptions::paper())),
        (
            "cascade",
            boxed(CascadeController::new(belief(), CascadeOptions::default())),
        ),
        (
            "lqr",
            boxed(LqrController::new(belief(), LqrOptions::default())),
        ),
        (
            "mpc",
            boxed(MpcController::new(belief(), MpcOptions::default())),
        ),
        (
            "mpc 0.1 N m",
            boxed(MpcController::new(weak, MpcOptions::default())),
        ),
    ];
    out.extend(others.map(|(name, c)| (name.into(), c)));
    out
}

fn within_limits(tau: &Torque) -> bool {
    let p = RobotParams::default();
    tau.iter().all(|v| v.is_finite())
        && tau[0].abs() <= p.wheel_torque_limit
        && tau[1].abs() <= p.wheel_torque_limit
        && tau[2].abs() <= p.arm_torque_limit
}

/// Any f64 at all, NaN and infinities included.
fn any_state() -> impl Strategy<Value = State> {
    proptest::array::uniform8(proptest::num::f64::ANY).prop_map(State::from)
}

/// Finite, but far outside anything physical.
fn wild_finite_state() -> impl Strategy<Value = State> {
    proptest::array::uniform8(-1e12f64..1e12).prop_map(State::from)
}

proptest! {
    // For ANY sequence of measurements (NaN, infinities, huge values), every
    // controller returns finite torques within the limits and never panics.
    #[test]
    fn torques_finite_and_within_limits_for_any_input(
        xs in proptest::collection::vec(any_state(), 1..12),
        t in proptest::num::f64::ANY,
    ) {
        for (name, mut c) in controllers() {
            c.reset(&Trajectory::paper(0.5), &State::zeros());
            for (k, x) in xs.iter().enumerate() {
                let tau = c.tick(if k == 0 { t } else { k as f64 * 1e-3 }, x);
                prop_assert!(within_limits(&tau), "{name}: {tau}");
            }
        }
    }

    // A non-finite measurement is flagged, and the flag stays until reset;
    // after more than `fault_hold_ticks` bad ticks the output is zero.
    #[test]
    fn bad_measurements_are_flagged_latched_and_safe(
        good in wild_finite_state(),
        bad_index in 0usize..8,
        bad_value in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        for (name, mut c) in controllers() {
            c.reset(&Trajectory::Hold, &State::zeros());
            let _ = c.tick(0.0, &good);
            let mut bad = good;
            bad[bad_index] = bad_value;
            for k in 1..=25 {
                let tau = c.tick(k as f64 * 1e-3, &bad);
                prop_assert!(within_limits(&tau));
                if k > 20 {
                    prop_assert_eq!(tau, Torque::zeros(), "{}: not zero after the hold", name);
                }
            }
            prop_assert!(c.status().bad_measurement, "{name}: not flagged");
            let _ = c.tick(0.03, &State::zeros());
            prop_assert!(c.status().bad_measurement, "{name}: not latched");
            c.reset(&Trajectory::Hold, &State::zeros());
            prop_assert!(!c.status().any(), "{name}: reset did not clear");
        }
    }

    // Near the robot's own operating range, from the balanced posture, the
    // observers' internal state stays finite (no estimate ever stores a
    // non-finite value): a run of ticks keeps every signal finite.
    #[test]
    fn internal_signals_stay_finite_in_range(
        offsets in proptest::collection::vec(proptest::array::uniform8(-0.5f64..0.5), 50),
    ) {
        let (x0, _) = Plant::new(RobotParams::default()).unwrap()
            .equilibrium(None, core::f64::consts::FRAC_PI_2).unwrap();
        for (name, mut c) in controllers() {
            c.reset(&Trajectory::paper(0.0), &x0);
            for (k, o) in offsets.iter().enumerate() {
                let x = x0 + State::from(*o);
                let tau = c.tick(k as f64 * 1e-3, &x);
                prop_assert!(within_limits(&tau));
                let i = c.info();
                for v in [i.f_d, i.tau_s, i.a1, i.b1, i.theta_p_cmd, i.u_limited] {
                    prop_assert!(v.is_finite(), "{name}: {i:?}");
                }
            }
            // A model update may fail here (the continuous configuration can
            // estimate a model whose gains do not exist): that is flagged and
            // the old gains are kept. Measurements and numbers stay sound.
            let s = c.status();
            prop_assert!(!s.bad_measurement && !s.numerical_fault, "{name}: {s:?}");
        }
    }
}

/// Controllers can move to another thread (`Send`).
#[test]
fn controllers_are_send() {
    fn assert_send<T: Send>() {}
    assert_send::<PfcController>();
    assert_send::<CascadeController>();
    assert_send::<LqrController>();
    assert_send::<MpcController>();
    assert_send::<Plant>();
}

/// The MPC with a shorter horizon (the properties above run the default) on
/// a fixed set of hostile inputs: finite torques within the limits, faults
/// flagged and latched, zero torque after the hold.
#[test]
fn mpc_contract_on_hostile_inputs() {
    let opts = MpcOptions {
        horizon: 8,
        ..MpcOptions::default()
    };
    let mut c = MpcController::new(belief(), opts).unwrap();
    let (x0, _) = Plant::new(RobotParams::default())
        .unwrap()
        .equilibrium(None, core::f64::consts::FRAC_PI_2)
        .unwrap();
    c.reset(&Trajectory::paper(0.0), &x0);
    let mut inputs = vec![x0; 5];
    for v in [1e12, -1e12, 1e300, f64::MIN_POSITIVE, 0.5] {
        inputs.push(State::from([v; 8]));
    }
    for (k, x) in inputs.iter().enumerate() {
        let tau = c.tick(k as f64 * 1e-3, x);
        assert!(within_limits(&tau), "{tau}");
    }
    assert!(!c.status().bad_measurement);
    let mut bad = x0;
    bad[2] = f64::NAN;
    for k in 1..=25 {
        let tau = c.tick(0.1 + k as f64 * 1e-3, &bad);
        assert!(within_limits(&tau));
        if k > 20 {
            assert_eq!(tau, Torque::zeros());
        }
    }
    assert!(c.status().bad_measurement);
    c.reset(&Trajectory::Hold, &x0);
    assert!(!c.status().any());
}
