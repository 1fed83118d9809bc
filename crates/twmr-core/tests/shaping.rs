//! Command shaping (`twmr_core::shaping`), as properties:
//!
//! - a command within the limits passes through bit for bit (the shaped
//!   command is the raw one at every time);
//! - a shaped command keeps `|d''| <= a_lim` and `|d'| <= v_lim` everywhere,
//!   its velocity and acceleration are the derivatives of its position
//!   (checked by central differences), it ends where the raw command ends,
//!   and the delay it reports is the difference of the two arrival times;
//! - the limits follow the believed robot: a heavier load (more lean to hold
//!   it, by (49)) or a slippery floor lowers them.
//!
//! On the reference robot and on a 25 kg robot with a long arm.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use twmr_core::command::{CommandSample, Interpolation, Trajectory};
use twmr_core::shaping::{Limits, ShapeReason, ShapedCommand, ShapingOptions};
use twmr_core::shared::{Shared, SharedOptions};
use twmr_core::{RobotParams, State};

fn robots() -> [RobotParams; 2] {
    [
        RobotParams {
            load_mass: 0.0,
            ..RobotParams::default()
        },
        RobotParams {
            body_mass: 25.0,
            body_inertia: [0.75, 0.75, 0.12],
            load_distance: 0.55,
            load_mass: 0.0,
            ..RobotParams::default()
        },
    ]
}

/// The limits a controller that believes `p` and starts upright at rest
/// would shape with.
fn limits(p: RobotParams, opts: ShapingOptions) -> Limits {
    let mut s = Shared::new(
        p,
        SharedOptions {
            shaping: opts,
            ..SharedOptions::default()
        },
    )
    .unwrap();
    s.reset(&State::zeros(), None);
    opts.limits(&s)
}

/// The time at which `c` comes to rest at its final position for good (s),
/// searched on a 1 ms grid up to `horizon`.
fn arrival(c: impl Fn(f64) -> CommandSample, end: f64, horizon: f64) -> f64 {
    let mut last_moving = 0.0;
    let mut t = 0.0;
    while t <= horizon {
        let CommandSample { d, d_dot: v, .. } = c(t);
        if (d - end).abs() > 1e-9 * end.abs().max(1.0) || v.abs() > 1e-12 {
            last_moving = t;
        }
        t += 1e-3;
    }
    last_moving
}

/// The checks of a shaped command against its limits and its raw command.
fn check_shaped(raw: &Trajectory, lim: Limits, min_phase: f64, horizon: f64) {
    let s = ShapedCommand::new(raw, lim, min_phase, true);
    let r = s.report();
    assert!(r.applied, "{raw:?} should be shaped for {lim:?}: {r:?}");
    let end = raw.sample(1e9).d;
    let h = 1e-5;
    let mut t = 0.0;
    while t <= horizon {
        let c = s.sample(t);
        assert!(
            c.d_ddot.abs() <= lim.accel * (1.0 + 1e-9),
            "{raw:?} t = {t}: d'' = {} > {}",
            c.d_ddot,
            lim.accel
        );
        assert!(
            c.d_dot.abs() <= lim.speed * (1.0 + 1e-9),
            "t = {t}: d' = {}",
            c.d_dot
        );
        // Derivatives: central differences of d and d' (away from the
        // jumps of d'', where the difference of d' is not its derivative).
        let (m, p) = (s.sample(t - h), s.sample(t + h));
        assert!(
            ((p.d - m.d) / (2.0 * h) - c.d_dot).abs() <= 1e-5 * lim.accel.max(1.0),
            "t = {t}: d' = {} vs {}",
            c.d_dot,
            (p.d - m.d) / (2.0 * h)
        );
        if (m.d_ddot - p.d_ddot).abs() <= 1e-3 * lim.accel {
            assert!(
                ((p.d_dot - m.d_dot) / (2.0 * h) - c.d_ddot).abs() <= 2e-3 * lim.accel,
                "t = {t}: d'' = {} vs {}",
                c.d_ddot,
                (p.d_dot - m.d_dot) / (2.0 * h)
            );
        }
        t += 0.01;
    }
    let last = s.sample(horizon);
    assert!(
        (last.d - end).abs() <= 1e-9 * end.abs().max(1.0),
        "{raw:?}: ends at {} instead of {end}",
        last.d
    );
    let shaped = arrival(|t| s.sample(t), end, horizon);
    let given = arrival(|t| raw.sample(t), end, horizon);
    assert!(
        (shaped - given - r.delay).abs() <= 2.5e-3,
        "{raw:?}: arrives {shaped} vs {given}, reported delay {}",
        r.delay
    );
}

#[test]
fn feasible_commands_pass_through_bit_for_bit() {
    for p in robots() {
        let lim = limits(p, ShapingOptions::default());
        // The paper's command (50): 1.5 m/s^2 within the limit of both robots.
        assert!(lim.accel > 1.5, "{lim:?}");
        let t: Vec<f64> = (0..8).map(|i| 1.0 + 2.0 * f64::from(i)).collect();
        let d: Vec<f64> = [0.0, 0.3, 0.9, 1.2, 1.2, 0.8, 0.2, 0.0].to_vec();
        for raw in [
            Trajectory::paper(1.0),
            Trajectory::Hold,
            Trajectory::Step {
                start: 1.0,
                distance: 0.0,
            },
            Trajectory::samples(&t, &d, Interpolation::Pchip).unwrap(),
        ] {
            let s = ShapedCommand::new(&raw, lim, 1.0, true);
            assert_eq!(s.report().reason, ShapeReason::Feasible, "{raw:?}");
            assert!(!s.report().applied);
            assert_eq!(s.start(), raw.start());
            for i in 0..30_000 {
                let t = f64::from(i) * 1e-3;
                assert_eq!(s.sample(t), raw.sample(t), "{raw:?} at {t}");
            }
        }
    }
}

#[test]
fn shaping_off_reports_but_follows_the_command_as_given() {
    let lim = limits(robots()[0], ShapingOptions::default());
    let raw = Trajectory::Step {
        start: 1.0,
        distance: 2.0,
    };
    let s = ShapedCommand::new(&raw, lim, 1.0, false);
    assert_eq!(s.report().reason, ShapeReason::Step);
    assert!(!s.report().applied && s.report().delay == 0.0);
    assert_eq!(s.sample(1.5), raw.sample(1.5));
}

#[test]
fn limits_follow_the_believed_load_and_the_floor() {
    for p in robots() {
        let d = limits(p, ShapingOptions::default());
        // A 5 kg load held forward needs a lean of b1/a1 (49) before any
        // acceleration: less of the lean limit is left. (The force bound
        // drops too: m_n11 grows.)
        let loaded = limits(
            RobotParams {
                load_mass: 5.0,
                ..p
            },
            ShapingOptions::default(),
        );
        assert!(loaded.accel < d.accel, "{loaded:?} vs {d:?}");
        // On ice (mu_hat = 0.05) traction bounds it at mu_hat g.
        let ice = limits(
            p,
            ShapingOptions {
                friction: 0.05,
                ..ShapingOptions::default()
            },
        );
        assert!((ice.accel - 0.05 * p.gravity).abs() < 1e-12, "{ice:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Steps of either sign from 1 mm to 50 m, any start.
    #[test]
    fn steps_become_rest_to_rest_profiles_within_the_limits(
        distance in prop_oneof![-50.0..-1e-3f64, 1e-3..50.0f64],
        start in 0.0..3.0f64,
        robot in 0usize..2,
        speed in prop_oneof![Just(f64::INFINITY), 0.2..3.0f64],
        min_phase in 0.2..2.0f64,
    ) {
        let opts = ShapingOptions { max_speed: speed, min_phase_time: min_phase, ..ShapingOptions::default() };
        let lim = limits(robots()[robot], opts);
        let raw = Trajectory::Step { start, distance };
        let s = ShapedCommand::new(&raw, lim, min_phase, true);
        prop_assert_eq!(s.report().reason, ShapeReason::Step);
        prop_assert_eq!(s.start(), Some(start));
        // At most: the acceleration phases, a cruise of |D| / v, and a
        // phase floor's worth of slack.
        let horizon = start + 4.0 * min_phase + 2.0 * distance.abs() / speed.min(lim.accel * min_phase) + 2.0 * (distance.abs() / lim.accel).sqrt() + 1.0;
        check_shaped(&raw, lim, min_phase, horizon);
    }

    /// Trapezoids beyond the acceleration or speed limit.
    #[test]
    fn trapezoids_are_clipped_to_the_limits(
        accel in prop_oneof![-200.0..-3.0f64, 3.0..200.0f64],
        t_accel in 0.05..2.0f64,
        t_cruise in 0.0..2.0f64,
        robot in 0usize..2,
    ) {
        let lim = limits(robots()[robot], ShapingOptions::default());
        prop_assume!(accel.abs() > lim.accel * 1.01);
        let raw = Trajectory::Trapezoid { start: 1.0, accel, t_accel, t_cruise };
        let distance = (accel * t_accel * (t_accel + t_cruise)).abs();
        let peak = (accel * t_accel).abs();
        let horizon = 4.0 + 2.0 * (distance / lim.accel).sqrt() + distance / peak + 4.0 + 2.0 * t_accel + t_cruise;
        check_shaped(&raw, lim, 1.0, horizon);
    }

    /// Random waypoints, interpolated, slowed down by one factor.
    #[test]
    fn samples_are_slowed_down_within_the_limits(
        steps in prop::collection::vec(-3.0..3.0f64, 2..8),
        dt in 0.1..1.0f64,
        pchip in any::<bool>(),
        robot in 0usize..2,
    ) {
        let lim = limits(robots()[robot], ShapingOptions::default());
        let mut d = vec![0.0];
        for s in &steps {
            d.push(d.last().unwrap() + s);
        }
        let t: Vec<f64> = (0..d.len()).map(|i| 1.0 + dt * i as f64).collect();
        let interp = if pchip { Interpolation::Pchip } else { Interpolation::Spline };
        let raw = Trajectory::samples(&t, &d, interp).unwrap();
        let s = ShapedCommand::new(&raw, lim, 1.0, true);
        prop_assume!(s.report().applied);
        let horizon = 1.0 + (t.last().unwrap() - 1.0) + s.report().delay + 1.0;
        check_shaped(&raw, lim, 1.0, horizon);
    }
}
