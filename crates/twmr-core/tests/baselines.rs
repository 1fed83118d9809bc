//! The baselines' option sets: the cascade's presets and the
//! LQR's inversion reference. docs/shaping.md, "The cascade", and
//! docs/faults.md, "The LQR's reference", have the measurements; the
//! matrices of commands, loads and robots run in Python
//! (`tests/test_baselines_presets.py`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use core::f64::consts::FRAC_PI_2;
use nalgebra::{Matrix6, RowVector6, Vector4};
use twmr_core::cascade::{CascadeController, CascadeOptions, CascadePreset};
use twmr_core::command::Trajectory;
use twmr_core::lqr::{LqrController, LqrOptions, LqrReference};
use twmr_core::options::{OptionValue, Options};
use twmr_core::sim::simulate;
use twmr_core::{Plant, RobotParams};

fn robots() -> [RobotParams; 2] {
    [
        RobotParams::default(),
        RobotParams {
            body_mass: 25.0,
            body_inertia: [0.75, 0.75, 0.12],
            ..RobotParams::default()
        },
    ]
}

#[test]
fn the_paper_preset_is_table_ii_and_the_default() {
    let d = CascadeOptions::default();
    assert_eq!(d, CascadeOptions::paper());
    assert_eq!(
        (d.kpp, d.kdp, d.kpt, d.kit, d.lead_alpha, d.lead_t1),
        (100.0, 20.0, 0.5, 0.065, 2.04, 1.75)
    );
    assert!(!d.limit_reference && !d.feedforward);
    assert_eq!(d.get("preset").unwrap(), OptionValue::Name("paper"));
    let mut o = CascadeOptions::default();
    o.set("preset", OptionValue::Name("tuned")).unwrap();
    assert_eq!(o, CascadeOptions::tuned());
    assert_eq!(CascadePreset::of(&o), Some(CascadePreset::Tuned));
    // A preset is applied first, so options given with it override it.
    o.set("feedforward", OptionValue::Flag(false)).unwrap();
    assert_eq!(CascadePreset::of(&o), None);
    assert!(o.limit_reference);
}

/// The largest eigenvalue magnitude (per 1 ms tick) of the cascade on the
/// linearized robot `p` (its load known), the law of cascade.rs written out
/// on the state `[d, theta_p, d', theta_p', lead, integral]` with `d^cmd = 0`:
/// the plant is the PFC's pitch-translation model with the pitch
/// acceleration as input (SPADO taken as exact, the internal model of
/// `twmr.analysis`): `(R m11 + m31) d'' = a1 theta_p - (m33 + R m13) u`,
/// discretized by forward Euler as there; `lead+ = a lead + (1 - a) e`,
/// `e_L = alpha e - (alpha - 1) lead+`, `I+ = I + Ts e_L`,
/// `d''^ref = K_pt (e_L + K_it I+)`, `theta_p^cmd = den d''^ref / a1` (49),
/// `u = K_pp (theta_p^cmd - theta_p) - K_dp theta_p'`.
fn cascade_radius(p: &RobotParams, o: &CascadeOptions) -> f64 {
    let ts = o.shared.ts;
    let plant = Plant::new(*p).unwrap();
    let m = plant.mass_matrix(&Vector4::new(0.0, 0.0, 0.0, FRAC_PI_2));
    let r = p.wheel_radius;
    let den = r * m[(0, 0)] + m[(2, 0)];
    let c = m[(2, 2)] + r * m[(0, 2)];
    let a1 = plant.a1();
    let unit = |i: usize| {
        let mut v = RowVector6::zeros();
        v[i] = 1.0;
        v
    };
    let la = (-ts / o.lead_t1).exp();
    let e = -unit(0);
    let lead = unit(4) * la + e * (1.0 - la);
    let e_lead = e * o.lead_alpha - lead * (o.lead_alpha - 1.0);
    let integral = unit(5) + e_lead * ts;
    let d_ddot_ref = (e_lead + integral * o.kit) * o.kpt;
    let u = (d_ddot_ref * (den / a1) - unit(1)) * o.kpp - unit(3) * o.kdp;
    let mut a = Matrix6::identity();
    a[(0, 2)] = ts;
    a[(1, 3)] = ts;
    a[(2, 1)] = ts * a1 / den;
    let b = [0.0, 0.0, -ts * c / den, ts];
    for (i, bi) in b.iter().enumerate() {
        let row = a.row(i) + u * *bi;
        a.set_row(i, &row);
    }
    a.set_row(4, &lead);
    a.set_row(5, &integral);
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

#[test]
fn table_ii_gains_leave_the_linearized_cascade_unstable_the_tuned_ones_do_not() {
    // Table II's position loop has no phase margin on this model (docs/
    // shaping.md: -0.7 deg at 0.98 rad/s), so a pair of poles sits just
    // outside the unit circle, |z| = exp(0.007 Ts) per tick: the limit
    // cycle of the nonlinear runs. The tuned gains put every pole left of
    // -0.17 1/s, |z| <= exp(-0.17 Ts); checked with margin at -0.15 1/s. For
    // each robot of docs/shaping.md and loads 0, 2.5, 5 kg (known here: the
    // loop does not depend on the model's a1, b1 except through omega_0).
    for base in robots() {
        for load in [0.0, 2.5, 5.0] {
            let p = RobotParams {
                load_mass: load,
                ..base
            };
            let ts: f64 = 1e-3;
            let paper = cascade_radius(&p, &CascadeOptions::paper());
            assert!(paper > (0.005 * ts).exp(), "{load} kg: {paper}");
            let tuned = cascade_radius(&p, &CascadeOptions::tuned());
            assert!(tuned < (-0.15 * ts).exp(), "{load} kg: {tuned}");
        }
    }
}

/// True-position RMS and final error (m) of an LQR with `reference` on the
/// paper scenario (3 kg the controller does not know, 1 s hold, 21 s).
fn lqr_paper(reference: LqrReference) -> (f64, f64) {
    let truth = RobotParams {
        load_mass: 3.0,
        ..RobotParams::default()
    };
    let cmd = Trajectory::paper(1.0);
    let sc = common::balanced(truth, cmd.clone(), 21.0);
    let opts = LqrOptions {
        reference,
        ..LqrOptions::default()
    };
    let mut c = LqrController::new(common::without_load(truth), opts).unwrap();
    let log = simulate(&sc, &mut c).unwrap();
    assert!(log.fall_time.is_none(), "{reference:?} fell");
    let mut sum = 0.0;
    let mut last = 0.0;
    for (t, x) in log.t.iter().zip(&log.state) {
        last = x[0] - cmd.sample(*t).d;
        sum += last * last;
    }
    ((sum / log.t.len() as f64).sqrt(), last.abs())
}

#[test]
fn the_inversion_reference_tracks_the_paper_command_within_its_targets() {
    // The inversion's targets, RMS <= 0.03 m and final <= 0.03 m, here with
    // ideal sensors (the odometry cases run in Python). The balanced lean
    // alone lags at each of the four jumps of d''^cmd (0.12-0.14 m peaks;
    // RMS 0.043 m, docs/comparison.md); the inversion leans before them
    // (measured: RMS 0.006 m, final 0.001 m).
    let (rms, fin) = lqr_paper(LqrReference::Inversion);
    assert!(rms <= 0.03 && fin <= 0.03, "inversion: {rms} {fin}");
    let (rms_b, _) = lqr_paper(LqrReference::Balanced);
    assert!(rms_b > 0.03, "balanced: {rms_b}");
    assert!(rms < 0.5 * rms_b, "{rms} vs {rms_b}");
}

#[test]
fn the_tuned_cascade_holds_its_command_the_paper_one_cycles() {
    // A held 1 m step (shaped, 1 s phases) on the reference robot with
    // 2.5 kg unknown, 30 s: Table II's limit cycle (about 2 m, 10 s) leaves
    // it far from 1 m whatever the time, the tuned cascade within 0.02 m
    // (the tuned preset's bound) and still (|d'| < 0.01 m/s).
    let truth = RobotParams {
        load_mass: 2.5,
        ..RobotParams::default()
    };
    let cmd = Trajectory::Step {
        start: 1.0,
        distance: 1.0,
    };
    let sc = common::balanced(truth, cmd, 30.0);
    let run = |o: CascadeOptions| {
        let mut c = CascadeController::new(common::without_load(truth), o).unwrap();
        let log = simulate(&sc, &mut c).unwrap();
        assert!(log.fall_time.is_none());
        let x = log.state.last().copied().unwrap();
        let swing = log.state[log.state.len() - 10_000..]
            .iter()
            .map(|x| (x[0] - 1.0).abs())
            .fold(0.0, f64::max);
        ((x[0] - 1.0).abs(), x[4].abs(), swing)
    };
    let (err, speed, swing) = run(CascadeOptions::tuned());
    assert!(
        err <= 0.02 && speed < 0.01 && swing <= 0.02,
        "tuned: {err} {speed} {swing}"
    );
    let (_, _, swing) = run(CascadeOptions {
        limit_reference: true,
        ..CascadeOptions::paper()
    });
    assert!(swing > 0.1, "paper: {swing}");
}
