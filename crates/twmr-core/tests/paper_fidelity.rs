//! The "as printed" preset and the printed forms that can be selected: the
//! preset's every option against a list written from the
//! paper, and each printed form's defining property.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use twmr_core::command::Trajectory;
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::Controller;
use twmr_core::observers::{ObserverGain, RtobConfig, Spado, SpadoConfig};
use twmr_core::pfc::{
    CoincidenceRounding, EmSign, OffsetFree, PfcController, PfcDesign, PfcOptions,
};
use twmr_core::plant::{External, Integrator};
use twmr_core::shared::{
    B3Source, LatchSource, LoadEstimation, PdDobGains, PitchCommand, SharedOptions,
};
use twmr_core::{Plant, RobotParams, State};

use common::other_robot;
use core::f64::consts::{FRAC_PI_2, TAU};

/// The preset is destructured field by field without `..`: a new option
/// fails to compile here until it is given its printed value.
#[test]
fn paper_preset_is_the_printed_method() {
    let PfcOptions {
        design,
        constraint,
        b3,
        b3_scale,
        realign,
        e_m_sign,
        offset_free,
        offset_time_constant,
        shared,
    } = PfcOptions::paper();
    let PfcDesign {
        ts,
        t_clrt,
        n_h,
        n_b,
        rounding,
        preview,
        affine,
        output_weights,
    } = design;
    // Section III-B and Table II: Ts = 1 ms, T_CLRT = 0.2 s, n_h = 3 (30),
    // n_B = 3 (27), unit weights in (31).
    assert_eq!((ts, t_clrt, n_h, n_b), (1e-3, 0.2, 3, 3));
    assert_eq!(output_weights, [1.0, 1.0]);
    // (30) gives 66.7 ticks; the paper has no rule, rounding is twmr's reading.
    assert_eq!(rounding, CoincidenceRounding::Round);
    // (32): s[k] in place of s[k + h_j], no E_M in the prediction.
    assert!(!preview && !affine);
    // (24): E3 = +Ts b1 / den as printed.
    assert_eq!(e_m_sign, EmSign::Paper24);
    // (45): B3 = -Ts m_n33 / den, no margin.
    assert_eq!((b3, b3_scale), (B3Source::Paper45, 1.0));
    // (40) as printed.
    assert_eq!(constraint, ConstraintMode::Paper40);
    // The paper is silent (docs/model.md section 2 item 8): realigned.
    assert!(realign);
    // (18)-(36) have no integral action and no disturbance state; the
    // filter's time constant is then unused (kept at the default's).
    assert_eq!(offset_free, OffsetFree::Off);
    assert_eq!(
        offset_time_constant,
        PfcOptions::default().offset_time_constant
    );

    let SharedOptions {
        ts,
        spado_cutoff,
        rtob,
        arm,
        yaw,
        load_estimation,
        latch_source,
        posture_average_time,
        load_from_initial_posture,
        nominal_posture,
        hold_tracking_period,
        fault_hold_ticks,
        spado_nominal,
        observer_gain,
        pitch_command,
        shaping,
        monitor,
        traction_limit,
        pitch_rate_time_constant,
        attitude,
    } = shared;
    assert_eq!(ts, 1e-3);
    // Table II: g_sp = 2 pi 4 (17).
    assert_eq!(spado_cutoff, TAU * 4.0);
    let RtobConfig {
        cutoff_pitch,
        cutoff_arm,
        coriolis,
        friction,
        inertia_rate,
        a1_guard,
    } = rtob;
    // Table II: g_rp = g_ra = 2 pi 15 (41)-(42).
    assert_eq!((cutoff_pitch, cutoff_arm), (TAU * 15.0, TAU * 15.0));
    // (41)-(42) print tau_c3, tau_c4 and the friction torques, and no
    // (M' q')_i term.
    assert!(coriolis && friction && !inertia_rate);
    // (43) divides by sin theta_p with no guard.
    assert_eq!(a1_guard, 0.0);
    // (47), (48), Table II.
    let table2 = |cutoff: f64| PdDobGains {
        kp: 100.0,
        kd: 20.0,
        cutoff,
    };
    assert_eq!(arm, table2(TAU * 5.0));
    assert_eq!(yaw, table2(TAU * 4.0));
    // "The internal model of PFC is updated by utilizing (43), (44)": every
    // tick, a1 and b1 only (the RTOB estimates no inertia).
    assert_eq!(
        load_estimation,
        LoadEstimation::Continuous {
            period: 1,
            update_inertias: false
        }
    );
    // Not in the paper: no load read from the posture at reset, no hold
    // tracking (the latch options then act on nothing).
    assert!(!load_from_initial_posture);
    assert_eq!(hold_tracking_period, 0);
    assert_eq!(latch_source, LatchSource::RtobAverage); // unused with Continuous
    assert_eq!(posture_average_time, 0.25); // unused with Continuous
                                            // Section III-E: nominal inertias (12) at theta_p = 0, theta_a = pi/2,
                                            // SPADO's from the a priori model.
    assert_eq!(nominal_posture, (0.0, FRAC_PI_2));
    assert_eq!(spado_nominal, [None; 3]);
    // Acts only on non-finite measurements, which the paper does not treat.
    assert_eq!(fault_hold_ticks, 20);
    // (17), (41)-(42): the rate gain is the cut-off g.
    assert_eq!(observer_gain, ObserverGain::Printed);
    // (49): -b1 / a1 as printed.
    assert_eq!(pitch_command, PitchCommand::Paper49);
    // Not in the paper: commands are followed as given.
    assert!(!shaping.enabled);
    // Not in the paper, and it acts on nothing: it only names stale channels.
    assert_eq!(monitor, twmr_core::monitor::MonitorOptions::default());
    // (37) alone.
    assert!(traction_limit.is_infinite());
    // The gyro as measured (the paper has no filter on theta_p').
    assert_eq!(pitch_rate_time_constant, 0.0);
    // Not in the paper (its robot measured the pitch): used only by ticks
    // given raw IMU channels.
    assert_eq!(attitude, twmr_core::attitude::AttitudeOptions::default());
}

/// The defaults stay those of before the options existed.
#[test]
fn new_options_default_to_the_consistent_forms() {
    let d = PfcOptions::default();
    assert_eq!(d.e_m_sign, EmSign::Consistent);
    assert_eq!(d.shared.pitch_command, PitchCommand::Balanced);
    assert_eq!(d.shared.observer_gain, ObserverGain::Exact);
    assert!(d.shared.rtob.inertia_rate);
}

fn controller(model: RobotParams, opts: PfcOptions) -> PfcController {
    let mut c = PfcController::new(model, opts).unwrap();
    let (x0, _) = Plant::new(model)
        .unwrap()
        .equilibrium(None, FRAC_PI_2)
        .unwrap();
    c.reset(&Trajectory::Hold, &x0);
    c
}

/// (21), (24): at rest with `u = 0` the model's `d'` changes by
/// `Ts a1 / den theta_p + E3` per tick, so its balanced lean is
/// `theta_p* = -E3 den / (Ts a1)`. With the consistent sign this is `b1/a1`
/// (the linearized balance `a1 sin theta_p = b1` of `G3 = 0`), with the
/// printed sign of (24) it is the mirror image `-b1/a1`.
#[test]
fn e_m_sign_sets_the_models_balanced_lean() {
    let model = RobotParams {
        load_mass: 2.0,
        ..other_robot()
    };
    for (sign, expected_sign) in [(EmSign::Consistent, 1.0), (EmSign::Paper24, -1.0)] {
        let opts = PfcOptions {
            e_m_sign: sign,
            ..PfcOptions::default()
        };
        let c = controller(model, opts);
        let m = c.internal_model();
        let (a1, b1) = c.shared().a1_b1();
        assert!(b1 < 0.0, "a load held forward gives b1 < 0 (26)");
        let lean = -m.e3 * m.den / (m.b4 * a1);
        assert!((lean - expected_sign * b1 / a1).abs() < 1e-12, "{sign:?}");
    }
}

/// (49) at `d''^cmd = 0` is the lean the load needs: `+b1/a1` by default,
/// the printed `-b1/a1` with `pitch_command = Paper49`; the first tick
/// reports it.
#[test]
fn pitch_command_sign_of_49() {
    let model = other_robot();
    for (pc, s) in [(PitchCommand::Balanced, 1.0), (PitchCommand::Paper49, -1.0)] {
        let mut opts = PfcOptions::default();
        opts.shared.pitch_command = pc;
        let mut c = controller(model, opts);
        let (x0, _) = Plant::new(model)
            .unwrap()
            .equilibrium(None, FRAC_PI_2)
            .unwrap();
        c.tick(0.0, &x0);
        let (a1, b1) = c.shared().a1_b1();
        let cmd = c.info().theta_p_cmd;
        assert!((cmd - s * b1 / a1).abs() < 1e-12, "{pc:?}: {cmd}");
        if pc == PitchCommand::Balanced {
            // The robot's balance is sin theta_p = b1 / a1 (G3 = 0); the
            // controller read the load from that posture, so (49) at rest
            // is its sine exactly.
            assert!((cmd - x0[2].sin()).abs() < 1e-9, "{cmd} vs {}", x0[2]);
        }
    }
}

/// SPADO on its own model (16), `m_n33 theta_p'' = u - tau`, with a
/// constant input `u` and disturbance `tau` (so a constant acceleration):
/// the measured rate change per tick is exactly `Ts (u - tau) / m_n33`.
/// With the exact gain the estimate converges to `tau` whatever the motion;
/// with the printed gain `K = g` the rate term is scaled by
/// `c = g Ts / (1 - e^{-g Ts})`, so the fixed point of
/// `est = a est + (1 - a) (u - c (u - tau))` is `tau - (c - 1)(u - tau)`,
/// a bias of `-(c - 1) m_n33 theta_p''` (about `-(g Ts / 2)` of the inertial
/// torque).
#[test]
fn observer_gain_exact_recovers_the_disturbance_printed_carries_the_bias() {
    let ts = 1e-3;
    let (m11, m31, m33) = (20.0, 1.5, 1.2);
    let cfg = SpadoConfig::table2(m11, m31, m33);
    let f_d = -40.0; // N
    let tau = 2.0; // N m
    let u = -(m31 / m11) * f_d; // (16) right-hand side
    for gain in [ObserverGain::Exact, ObserverGain::Printed] {
        let mut s = Spado::new(cfg, ts).unwrap().with_gain(gain);
        let mut w = 0.0;
        for _ in 0..20_000 {
            s.update(f_d, w);
            w += ts * (u - tau) / m33;
        }
        let g = cfg.cutoff;
        let c = gain.rate_scale(g, ts);
        let expected = tau - (c - 1.0) * (u - tau);
        assert!(
            (s.estimate() - expected).abs() < 1e-9,
            "{gain:?}: {} vs {expected}",
            s.estimate()
        );
        match gain {
            ObserverGain::Exact => assert_eq!(c, 1.0),
            ObserverGain::Printed => {
                assert!((c - g * ts / (1.0 - (-g * ts).exp())).abs() < 1e-15);
                // c - 1 ~ g Ts / 2: the bias the module docs quote.
                assert!(((c - 1.0) / (g * ts / 2.0) - 1.0).abs() < 0.02);
                assert!((s.estimate() - tau).abs() > 1e-3);
            }
        }
    }
}

/// The preset runs: it is a usable configuration, on a robot other than the
/// reference one, with finite torques within the limits for a second of hold
/// (where the printed design's fall starts; the paper scenario is in
/// `docs/reproduction.md`).
#[test]
fn paper_preset_ticks_finite_and_limited_on_another_robot() {
    let robot = other_robot();
    let belief = RobotParams {
        load_mass: 0.0,
        ..robot
    };
    let mut c = PfcController::new(belief, PfcOptions::paper()).unwrap();
    let plant = Plant::new(robot).unwrap();
    let (mut x, _): (State, _) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    c.reset(&Trajectory::Hold, &x);
    for k in 0..1000 {
        let tau = c.tick(k as f64 * 1e-3, &x);
        assert!(tau.iter().all(|v| v.is_finite()));
        assert!(tau[0].abs() <= robot.wheel_torque_limit + 1e-12);
        assert!(tau[2].abs() <= robot.arm_torque_limit + 1e-12);
        for _ in 0..4 {
            x = plant.step(&x, &tau, &External::NONE, 2.5e-4, Integrator::Rk4);
        }
        if x[2].abs() > 1.3 {
            break;
        }
    }
}
