//! The offset-free PFC ([`OffsetFree`]): integral action removes the steady
//! position error that an unmodelled constant force leaves, on a robot other
//! than the reference one.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::other_robot;

use twmr_core::command::Trajectory;
use twmr_core::pfc::{OffsetFree, PfcController, PfcOptions};
use twmr_core::sim::{simulate, Event, EventKind, Scenario};
use twmr_core::RobotParams;

/// The robot balanced at rest, holding `d = 0`, pushed from t = 0.5 s to the
/// end by a constant horizontal force of `force` N at the body's height.
fn pushed(force: f64) -> Scenario {
    let truth = other_robot();
    Scenario {
        events: vec![Event {
            time: 0.5,
            kind: EventKind::Push {
                force,
                duration: 100.0,
                height: truth.body_com_height,
            },
        }],
        ..common::balanced(truth, Trajectory::Hold, 20.0)
    }
}

/// Mean and spread of `d` (m) over the last 2 s of a run of `opts`.
fn final_position(force: f64, opts: PfcOptions) -> (f64, f64) {
    let sc = pushed(force);
    // The model is the robot itself (load included): the push is the only
    // thing it does not know.
    let mut c = PfcController::new(other_robot(), opts).unwrap();
    let log = simulate(&sc, &mut c).unwrap();
    assert!(log.fall_time.is_none(), "{:?} fell", opts.offset_free);
    let tail: Vec<f64> = log
        .t
        .iter()
        .zip(&log.state)
        .filter(|(t, _)| **t >= sc.duration - 2.0)
        .map(|(_, x)| x[0])
        .collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let spread = tail.iter().fold(0.0f64, |m, d| m.max((d - mean).abs()));
    (mean, spread)
}

/// A constant force `F` on the body moves the robot's balance: at rest the
/// wheel force must cancel `F`, so the body leans against it, a pitch the
/// PFC's pitch command (49) does not know. Without integral action the law's
/// fixed point trades the pitch error for a position error, the static
/// offset of `docs/design.md` (a fixed fraction of `F`, so the two pushes
/// give offsets of opposite signs and in the ratio of the forces). With the
/// disturbance state, `w` converges to the model's acceleration error and the
/// fixed point of the loop is on the command: the offset vanishes (within the
/// decay `exp(-t / T)` of the filter, `T = offset_time_constant`, over the
/// 19.5 s of the push: below 2 mm here), whatever the sign of `F`.
#[test]
fn a_constant_push_leaves_an_offset_only_without_integral_action() {
    // The design without integral action (PfcOptions::ideal), and the same
    // with the disturbance state: only the integral action differs.
    let off = PfcOptions::ideal();
    let on = PfcOptions {
        offset_free: OffsetFree::Disturbance,
        ..PfcOptions::ideal()
    };
    for force in [8.0, -8.0] {
        let (d_off, spread_off) = final_position(force, off);
        let (d_on, spread_on) = final_position(force, on);
        eprintln!("{force} N: offset {d_off:.5} m without, {d_on:.6} m with");
        // Both have settled: the tail is flat.
        assert!(
            spread_off < 1e-3 && spread_on < 1e-3,
            "{spread_off} {spread_on}"
        );
        assert!(
            d_off.abs() > 0.02,
            "without: offset {d_off} m for {force} N"
        );
        assert!(d_on.abs() < 2e-3, "with: offset {d_on} m for {force} N");
        assert!(d_on.abs() < 0.1 * d_off.abs());
    }
    // Linear in F without integral action: opposite signs, equal sizes.
    let (a, _) = final_position(8.0, off);
    let (b, _) = final_position(-8.0, off);
    assert!(a * b < 0.0 && ((a + b) / a).abs() < 0.1, "{a} {b}");
}

/// A belief 30 % off in the body mass (and no push): the balance pitch the
/// model predicts is wrong, so the plain PFC ends off the 1 m step; with the
/// disturbance state it ends on it.
#[test]
fn a_30_percent_mass_error_leaves_an_offset_only_without_integral_action() {
    let truth = other_robot();
    let sc = common::balanced(truth, Trajectory::paper(1.0), 30.0);
    let belief = RobotParams {
        body_mass: truth.body_mass * 1.3,
        load_mass: 0.0,
        ..truth
    };
    let final_error = |offset_free| {
        let opts = PfcOptions {
            offset_free,
            ..PfcOptions::default()
        };
        let mut c = PfcController::new(belief, opts).unwrap();
        let log = simulate(&sc, &mut c).unwrap();
        assert!(log.fall_time.is_none(), "{offset_free:?} fell");
        let n = log.t.len();
        (log.state[n - 1][0] - log.info[n - 1].d_cmd).abs()
    };
    let off = final_error(OffsetFree::Off);
    let on = final_error(OffsetFree::Disturbance);
    eprintln!("30 % body mass: final error {off:.5} m without, {on:.6} m with");
    assert!(off > 0.01, "without: {off} m");
    assert!(on < 2e-3 && on < 0.1 * off, "with: {on} m, without {off} m");
}
