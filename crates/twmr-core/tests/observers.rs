//! Observers against the physics they estimate; each test derives its check.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{q_of, qd_of, reference};

use core::f64::consts::{FRAC_PI_2, TAU};
use nalgebra::Vector4;
use twmr_core::observers::{
    load_mass_from_b1, Dob, DobPdConfig, LowPass, Rtob, RtobConfig, RtobStatus, Spado, SpadoConfig,
};
use twmr_core::{CoreError, External, Integrator, Plant, RobotParams, State, Torque};

const TS: f64 = 1e-3;
/// Plant substeps per observer tick (RK4 at 0.25 ms, observer at 1 ms).
const SUB: usize = 4;

/// Nominal inertias at theta_p = 0, theta_a = 90 deg (docs/model.md section 4).
const MN11: f64 = 18.0;
const MN31: f64 = 5.0;
const MN33: f64 = 2.765;
const MN44: f64 = 0.59;

fn is_invalid_argument(r: Result<impl core::fmt::Debug, CoreError>, field: &str) -> bool {
    matches!(r, Err(CoreError::InvalidArgument { name, .. }) if name == field)
}

// --------------------------------------------------------------------------
// LowPass
// --------------------------------------------------------------------------

/// For a unit step from rest, y[k+1] = a y[k] + (1 - a) gives
/// 1 - y[k+1] = a (1 - y[k]), so y[k] = 1 - a^k, the continuous step response
/// 1 - exp(-g t) sampled at t = k Ts (ZOH is exact for a step).
#[test]
fn lowpass_step_response_is_one_minus_a_to_the_k() {
    let g = TAU * 10.0;
    let mut lp = LowPass::new(g, TS).unwrap();
    let a = lp.pole();
    assert!((a - (-g * TS).exp()).abs() < 1e-16);
    for k in 1..=3000 {
        let y = lp.update(1.0);
        let exact = 1.0 - (-g * TS * k as f64).exp();
        assert!((y - exact).abs() < 1e-14, "k = {k}: {y} vs {exact}");
        assert!((y - (1.0 - a.powi(k))).abs() < 1e-14);
    }
}

/// y = u is a fixed point of y += (1 - a)(u - y): a constant input is
/// reproduced exactly once reached, and approached to rounding from anywhere.
#[test]
fn lowpass_steady_state_is_exact() {
    let mut lp = LowPass::new(TAU * 4.0, TS).unwrap();
    lp.reset(-3.7);
    for _ in 0..100 {
        assert_eq!(lp.update(-3.7), -3.7);
    }
    lp.reset(0.0);
    for _ in 0..20_000 {
        lp.update(0.7);
    }
    // Rounding floor: the increment (1 - a) delta is lost once below half an
    // ulp, i.e. for |delta| < ulp / (2 (1 - a)) ~ 20 ulp here.
    let floor = f64::EPSILON / (2.0 * (1.0 - lp.pole()));
    assert!((lp.value() - 0.7).abs() <= floor, "{}", lp.value() - 0.7);
    // A non-finite input is ignored.
    let before = lp.value();
    assert_eq!(lp.update(f64::NAN), before);
    assert_eq!(lp.update(f64::INFINITY), before);
}

#[test]
fn lowpass_rejects_bad_cutoff_and_period() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            is_invalid_argument(LowPass::new(bad, TS), "cutoff"),
            "{bad}"
        );
        assert!(is_invalid_argument(LowPass::new(10.0, bad), "ts"), "{bad}");
    }
}

// --------------------------------------------------------------------------
// The discretization choice
// --------------------------------------------------------------------------

/// The observer equals the paper's DOB form est = LPF(u + K m w) - K m w with
/// the ZOH LowPass, the input pair (u[k-1], w[k-1]) entering y and the output
/// taken with w[k], K = (1 - a)/Ts: algebraically
/// est[k] = a est[k-1] + (1-a) u[k-1] - K m (w[k] - w[k-1]).
#[test]
fn spado_is_the_dob_form_with_gain_k() {
    let cfg = SpadoConfig::table2(MN11, MN31, MN33);
    let mut spado = Spado::new(cfg, TS).unwrap();
    let mut lp = LowPass::new(cfg.cutoff, TS).unwrap();
    let k_gain = (1.0 - lp.pole()) / TS;
    let (mut u_prev, mut w_prev) = (0.0, 0.3);
    spado.update(u_prev, w_prev); // primes with w[0]
    lp.reset(k_gain * MN33 * w_prev);
    for k in 1..500 {
        let t = k as f64 * TS;
        let w = 0.3 + 0.5 * (7.0 * t).sin() + 0.1 * (31.0 * t).cos();
        let est = spado.update(u_prev, w);
        let y = lp.update(-(MN31 / MN11) * u_prev + k_gain * MN33 * w_prev);
        let lit = y - k_gain * MN33 * w;
        assert!((est - lit).abs() < 1e-12 * (1.0 + est.abs()), "k = {k}");
        u_prev = 40.0 * (3.0 * t).sin();
        w_prev = w;
    }
}

/// Why K and not g: on m w' = u - d with a constant u != d (constant
/// acceleration), the literal form with g has the fixed point
/// est = d + (u - d)(1 - g Ts/(1 - a)) ~ d - (g Ts/2) m w', while the K form
/// is exact. Checked by running both on the same exact double integrator.
#[test]
fn gain_g_would_bias_the_estimate_while_accelerating() {
    let g = TAU * 15.0;
    let (m, d, u) = (2.0, 1.5, 11.5); // m w' = 10
    let mut lp_k = LowPass::new(g, TS).unwrap();
    let mut lp_g = LowPass::new(g, TS).unwrap();
    let a = lp_k.pole();
    let k_gain = (1.0 - a) / TS;
    let mut w = 0.0;
    let (mut est_k, mut est_g) = (0.0, 0.0);
    for _ in 0..2000 {
        let w_next = w + (u - d) / m * TS;
        est_k = lp_k.update(u + k_gain * m * w) - k_gain * m * w_next;
        est_g = lp_g.update(u + g * m * w) - g * m * w_next;
        w = w_next;
    }
    assert!((est_k - d).abs() < 1e-9 * w.max(1.0), "{est_k}");
    let predicted = d + (u - d) * (1.0 - g * TS / (1.0 - a));
    assert!((est_g - predicted).abs() < 1e-9 * w.max(1.0));
    // -0.478 N m: 4.8 % of the inertial force m w' = 10.
    assert!((est_g - d + 0.478).abs() < 1e-3, "{}", est_g - d);
}

// --------------------------------------------------------------------------
// SPADO
// --------------------------------------------------------------------------

/// Nominal model (16): m_n33 theta_p'' = -(m_n31/m_n11) f_d - tau_dis, f_d
/// held over each tick (as the controller applies it) and an arbitrary
/// sine, tau_dis constant. Over a tick the acceleration is constant, so the
/// exact update is w += theta_p'' Ts; the observer's measured disturbance is
/// then exactly tau_dis and the error after the priming sample is exactly
/// a^k times the initial error: after 1 s, a^1000 = exp(-25.1) = 1.2e-11.
#[test]
fn spado_recovers_a_constant_disturbance_exactly_under_zoh() {
    let cfg = SpadoConfig::table2(MN11, MN31, MN33);
    let mut spado = Spado::new(cfg, TS).unwrap();
    let a = (-cfg.cutoff * TS).exp();
    let tau_dis = 1.7;
    let mut w = 0.2;
    let mut f_prev = 0.0;
    spado.update(f_prev, w);
    for k in 1..=1000 {
        let f = 20.0 + 50.0 * (TAU * 1.3 * k as f64 * TS).sin();
        // The step k-1 -> k with f_prev held.
        w += (-(MN31 / MN11) * f_prev - tau_dis) / MN33 * TS;
        let est = spado.update(f_prev, w);
        let bound = a.powi(k) * tau_dis * (1.0 + 1e-9) + 1e-12;
        assert!((est - tau_dis).abs() <= bound, "k = {k}: {est}");
        f_prev = f;
    }
    assert!((spado.estimate() - tau_dis).abs() < 1e-10);
    assert_eq!(spado.rejected(), 0);
}

/// A time-varying disturbance tau(t) = 1.7 + 0.3 sin(2 pi 0.5 t), continuous
/// in time, with ZOH f_d and a fine RK4 integrator (20 substeps). The
/// observer's measured disturbance is the step mean of tau (exact), so the
/// estimate is the ZOH LPF of that mean: compared with a LowPass fed the
/// analytic step mean it agrees to integrator accuracy. Against tau(t)
/// itself it lags by the LPF's bandwidth: amplitude error ~ 0.3 w/g_sp.
#[test]
fn spado_tracks_a_varying_disturbance_with_the_lpf_bandwidth() {
    let cfg = SpadoConfig::table2(MN11, MN31, MN33);
    let mut spado = Spado::new(cfg, TS).unwrap();
    let mut reference = LowPass::new(cfg.cutoff, TS).unwrap();
    let om = TAU * 0.5;
    let tau = |t: f64| 1.7 + 0.3 * (om * t).sin();
    let tau_mean =
        |t0: f64, t1: f64| 1.7 - 0.3 * ((om * t1).cos() - (om * t0).cos()) / (om * (t1 - t0));
    let n = 20;
    let h = TS / n as f64;
    let mut w = 0.0;
    let mut f_prev = 0.0;
    spado.update(f_prev, w);
    reference.reset(0.0);
    let (mut worst_ref, mut worst_raw) = (0.0_f64, 0.0_f64);
    for k in 1..=5000 {
        let t0 = (k - 1) as f64 * TS;
        let acc = |t: f64| (-(MN31 / MN11) * f_prev - tau(t)) / MN33;
        for i in 0..n {
            // w' = acc(t): RK4 on a quadrature is Simpson's rule.
            let ts = t0 + i as f64 * h;
            w += h / 6.0 * (acc(ts) + 4.0 * acc(ts + 0.5 * h) + acc(ts + h));
        }
        let est = spado.update(f_prev, w);
        let r = reference.update(tau_mean(t0, t0 + TS));
        if k > 1000 {
            worst_ref = worst_ref.max((est - r).abs());
            worst_raw = worst_raw.max((est - tau(k as f64 * TS)).abs());
        }
        f_prev = 30.0 * (TAU * 2.0 * k as f64 * TS).sin();
    }
    eprintln!("SPADO varying tau: |est - LPF(mean tau)| <= {worst_ref:.2e}, |est - tau(t)| <= {worst_raw:.2e}");
    assert!(worst_ref < 1e-9, "{worst_ref}");
    // First-order lag at om << g: |1 - g/(j om + g)| ~ om/g = 0.125 -> 0.037 N m.
    assert!(
        worst_raw < 0.3 * om / cfg.cutoff * 1.1 + 1e-3,
        "{worst_raw}"
    );
}

#[test]
fn spado_rejects_bad_config_and_skips_non_finite_input() {
    let good = SpadoConfig::table2(MN11, MN31, MN33);
    assert!(is_invalid_argument(
        Spado::new(
            SpadoConfig {
                cutoff: 0.0,
                ..good
            },
            TS
        ),
        "cutoff"
    ));
    assert!(is_invalid_argument(
        Spado::new(
            SpadoConfig {
                m_n11: -1.0,
                ..good
            },
            TS
        ),
        "m_n11"
    ));
    assert!(is_invalid_argument(
        Spado::new(
            SpadoConfig {
                m_n31: f64::NAN,
                ..good
            },
            TS
        ),
        "m_n31"
    ));
    assert!(is_invalid_argument(
        Spado::new(SpadoConfig { m_n33: 0.0, ..good }, TS),
        "m_n33"
    ));
    assert!(is_invalid_argument(Spado::new(good, -TS), "ts"));
    let mut s = Spado::new(good, TS).unwrap();
    s.update(0.0, 0.0);
    for k in 0..50 {
        s.update(10.0, -0.001 * k as f64);
    }
    let before = s.clone();
    assert_eq!(s.update(f64::NAN, 0.1), before.estimate());
    assert_eq!(s.update(1.0, f64::INFINITY), before.estimate());
    assert_eq!(s.rejected(), 2);
    // The state is untouched: the next good sample gives what it would have.
    let mut reference = before.clone();
    assert_eq!(s.update(10.0, -0.05), reference.update(10.0, -0.05));
    s.reset();
    assert_eq!((s.estimate(), s.rejected()), (0.0, 0));
}

// --------------------------------------------------------------------------
// RTOB
// --------------------------------------------------------------------------

/// Run the true plant under constant torques `tau` for `ticks` observer ticks,
/// feeding the RTOB (model `model`) each tick with the measured state and the
/// inputs applied over the last step. `each` sees the RTOB and the state.
fn run_rtob(
    plant: &Plant,
    model: &Plant,
    rtob: &mut Rtob,
    x0: State,
    tau: Torque,
    ticks: usize,
    mut each: impl FnMut(&Rtob, &State, RtobStatus),
) -> State {
    let n_w = plant.params().wheel_gear_ratio;
    let r_w = plant.params().wheel_radius;
    let f_d = n_w / r_w * (tau[0] + tau[1]);
    let mut x = x0;
    let s = rtob.update(model, &q_of(&x), &qd_of(&x), f_d, tau[2]);
    assert_eq!(s, RtobStatus::Primed);
    for _ in 0..ticks {
        for _ in 0..SUB {
            x = plant.step(&x, &tau, &External::NONE, TS / SUB as f64, Integrator::Rk4);
        }
        let s = rtob.update(model, &q_of(&x), &qd_of(&x), f_d, tau[2]);
        each(rtob, &x, s);
    }
    x
}

/// Balanced at rest with the 3 kg load (the equilibrium: G3 = 0, the arm
/// motor holding n_a tau_a = b1) and the true plant as model, the inputs
/// (41)-(42) are exactly G3 = 0 and G4 = b1 plus m q'' = 0, so the estimates
/// converge from wrong initial values as a^k: after 0.3 s, exp(-28) ~ 1e-12.
/// Then b1 = tau_a and a1 = -(0 - b1)/sin theta_p = a1 since
/// sin theta_p = b1/a1 at balance.
#[test]
fn rtob_converges_to_a1_b1_at_the_equilibrium_with_the_true_model() {
    let plant = reference();
    let (x0, tau0) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let mut rtob = Rtob::new(RtobConfig::default(), TS, 40.0, 0.0).unwrap();
    let mut at_01 = (0.0, 0.0);
    let mut tick = 0;
    let x = run_rtob(&plant, &plant, &mut rtob, x0, tau0, 300, |r, _, s| {
        assert_eq!(s, RtobStatus::Updated);
        tick += 1;
        if tick == 100 {
            at_01 = (r.a1(), r.b1());
        }
    });
    let (a1, b1) = (plant.a1(), plant.b1(x[2], x[3]));
    eprintln!(
        "RTOB equilibrium, true model: after 0.1 s a1 err {:.2e}, b1 err {:.2e}; after 0.3 s a1 err {:.2e}, b1 err {:.2e}",
        at_01.0 - a1,
        at_01.1 - b1,
        rtob.a1() - a1,
        rtob.b1() - b1
    );
    assert!((rtob.b1() - b1).abs() < 1e-9 * b1.abs());
    assert!((rtob.a1() - a1).abs() < 1e-9 * a1);
    assert!((b1 + 15.696).abs() < 1e-3);
    // Within 0.1 s already to a^100 = 8e-5 of the initial errors.
    assert!((at_01.1 - b1).abs() < 1e-4 * b1.abs());
    assert!((at_01.0 - a1).abs() < 1e-3 * a1);
    let m_l = rtob.load_mass(&plant, x[2] + x[3]).unwrap();
    assert!((m_l - 3.0).abs() < 1e-9, "{m_l}");
}

/// At standstill the velocities are zero, so m_i(q) . q' = 0 and the
/// Coriolis terms vanish whatever the model's inertias: the estimates are
/// LPF(n_a tau_a) = b1 and LPF(-R_w f_d) = 0 = G3, independent of the
/// model's load. A model without the load therefore still reads the true b1
/// (and a1 = -(0 - b1)/sin theta_p = the true a1), and with the model's bare
/// arm and l_l, (26) gives back the true 3 kg.
#[test]
fn rtob_reads_b1_at_standstill_with_a_model_lacking_the_load() {
    let plant = reference();
    let model = Plant::new(RobotParams {
        load_mass: 0.0,
        ..Default::default()
    })
    .unwrap();
    let (x0, tau0) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let psi = x0[2] + x0[3];
    let mut rtob = Rtob::new(RtobConfig::default(), TS, model.a1(), model.b1(0.0, psi)).unwrap();
    let x = run_rtob(&plant, &model, &mut rtob, x0, tau0, 300, |_, _, _| {});
    let b1 = plant.b1(x[2], x[3]);
    eprintln!(
        "RTOB standstill, model without load: b1 err {:.2e} (model's own b1 {:.3}), a1 err {:.2e} (model's a1 {:.3})",
        rtob.b1() - b1,
        model.b1(0.0, psi),
        rtob.a1() - plant.a1(),
        model.a1()
    );
    assert!((rtob.b1() - b1).abs() < 1e-9 * b1.abs());
    assert!((rtob.a1() - plant.a1()).abs() < 1e-9 * plant.a1());
    let m_l = load_mass_from_b1(&model, rtob.b1(), psi).unwrap();
    assert!((m_l - 3.0).abs() < 1e-9, "{m_l}");
}

/// Errors of one RTOB run under motion (see the test below).
struct MotionErrors {
    /// max |tau_p - LPF(step mean of G3)|, |tau_a - LPF(step mean of G4)| (N m).
    filtered: [f64; 2],
    /// max |b1 - b1(theta_p, theta_a)|, |a1 - a1| against the instantaneous truth (N m).
    instantaneous: [f64; 2],
    /// theta_p range (rad), max |v| (m/s), max |theta_a'| (rad/s).
    tp_range: [f64; 2],
    v_max: f64,
    wa_max: f64,
}

fn rtob_motion(params: RobotParams, cfg: RtobConfig) -> MotionErrors {
    let plant = Plant::new(params).unwrap();
    let (x0, tau0) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let n_w = plant.params().wheel_gear_ratio;
    let r_w = plant.params().wheel_radius;
    let torque = |x: &State, t: f64| {
        let w = 3.0 * (x[2] - x0[2]) + 0.3 * x[6] + 0.6 * (TAU * 1.5 * t).sin();
        let psi = x[2] + x[3];
        let a = tau0[2] - (psi - FRAC_PI_2) - 0.1 * (x[6] + x[7]) + 0.6 * (TAU * 2.0 * t).sin();
        Torque::new(w, w, a)
    };
    let g_true = |x: &State| plant.gravity(&q_of(x));
    let mut rtob = Rtob::new(cfg, TS, plant.a1(), plant.b1(x0[2], x0[3])).unwrap();
    let mut ref_p = LowPass::new(cfg.cutoff_pitch, TS).unwrap();
    let mut ref_a = LowPass::new(cfg.cutoff_arm, TS).unwrap();
    let g0 = g_true(&x0);
    ref_p.reset(g0[2]);
    ref_a.reset(g0[3]);
    let mut x = x0;
    let first = rtob.update(&plant, &q_of(&x), &qd_of(&x), 0.0, tau0[2]);
    assert_eq!(first, RtobStatus::Primed);
    let mut e = MotionErrors {
        filtered: [0.0; 2],
        instantaneous: [0.0; 2],
        tp_range: [f64::MAX, f64::MIN],
        v_max: 0.0,
        wa_max: 0.0,
    };
    for k in 0..500 {
        let tau = torque(&x, k as f64 * TS);
        // Step mean of the true G by composite Simpson on the substeps.
        let mut gs = [Vector4::zeros(); SUB + 1];
        gs[0] = g_true(&x);
        for gi in gs.iter_mut().skip(1) {
            x = plant.step(&x, &tau, &External::NONE, TS / SUB as f64, Integrator::Rk4);
            *gi = g_true(&x);
        }
        let mean = (gs[0] + gs[1] * 4.0 + gs[2] * 2.0 + gs[3] * 4.0 + gs[4]) / 12.0;
        let rp = ref_p.update(mean[2]);
        let ra = ref_a.update(mean[3]);
        let f_d = n_w / r_w * (tau[0] + tau[1]);
        let s = rtob.update(&plant, &q_of(&x), &qd_of(&x), f_d, tau[2]);
        assert_eq!(s, RtobStatus::Updated);
        let upd = |m: &mut f64, v: f64| *m = m.max(v.abs());
        upd(&mut e.filtered[0], rtob.tau_pitch() - rp);
        upd(&mut e.filtered[1], rtob.tau_arm() - ra);
        upd(&mut e.instantaneous[0], rtob.b1() - plant.b1(x[2], x[3]));
        upd(&mut e.instantaneous[1], rtob.a1() - plant.a1());
        e.tp_range = [e.tp_range[0].min(x[2]), e.tp_range[1].max(x[2])];
        upd(&mut e.v_max, x[4]);
        upd(&mut e.wa_max, x[7]);
    }
    eprintln!(
        "RTOB motion (coriolis {}, friction {}, inertia_rate {}, c_w {}): theta_p in [{:.1}, {:.1}] deg, \
         |v| <= {:.2} m/s, |theta_a'| <= {:.2} rad/s; |tau_p - LPF(G3)| <= {:.2e}, \
         |tau_a - LPF(G4)| <= {:.2e}, |b1 - b1(q)| <= {:.3}, |a1 - a1| <= {:.3} N m",
        cfg.coriolis,
        cfg.friction,
        cfg.inertia_rate,
        params.wheel_coulomb_friction,
        e.tp_range[0].to_degrees(),
        e.tp_range[1].to_degrees(),
        e.v_max,
        e.wa_max,
        e.filtered[0],
        e.filtered[1],
        e.instantaneous[0],
        e.instantaneous[1],
    );
    // The motion is real.
    assert!(e.tp_range[1] - e.tp_range[0] > 0.2 && e.v_max > 0.5 && e.wa_max > 2.0);
    e
}

/// Under motion the RTOB with the true model, `coriolis` and `inertia_rate`
/// on is the generalized-momentum observer: the rate of m_i(q) . q' is
/// m_i . q'' + (M' q')_i, and row i of (5) gives m_i . q'' = u_i - c_i +
/// friction_i - G_i, so with both terms in the input its measured disturbance
/// over a step is the step mean of G_i (the torques held exactly, the
/// state-dependent terms to the trapezoid rule). Its estimates therefore
/// equal a LowPass of the step mean of the true G3, G4, to O(Ts^2).
///
/// The paper's form (inertia_rate off) carries -LPF((M' q')_i) instead, and
/// the prototype's (no Coriolis either) carries LPF(c_i - (M' q')_i) =
/// -LPF(dT/d theta_i); both are printed for the report.
///
/// Against the instantaneous G3, G4 (so b1(theta_p, theta_a) and a1) every
/// form lags by the 15 Hz bandwidth, and a1 by (43) amplifies that by
/// 1/|sin theta_p| (about 2.3 to 4.5 here).
///
/// The motion: from the loaded equilibrium, a weak pitch feedback on the
/// wheels plus a 1.5 Hz torque sine, and an arm feedback plus a 2 Hz sine,
/// recomputed every tick and held over it (ZOH), for 0.5 s: the body rocks
/// between about -29 and -12 degrees, v reaches 1 m/s, the arm 4 rad/s.
#[test]
fn rtob_under_motion_matches_the_filtered_truth() {
    let viscous = RobotParams {
        wheel_viscous_friction: 0.05,
        arm_viscous_friction: 0.05,
        ..Default::default()
    };
    let coulomb = RobotParams {
        wheel_coulomb_friction: 0.02,
        arm_coulomb_friction: 0.05,
        ..viscous
    };
    let exact = RtobConfig::default();
    assert!(exact.coriolis && exact.friction && exact.inertia_rate);
    let e = rtob_motion(viscous, exact);
    assert!(
        e.filtered[0] < 2e-4 && e.filtered[1] < 2e-4,
        "{:?}",
        e.filtered
    );
    // The lag alone: b1 within 1 % of its 15.7 N m, a1 within 10 % of 49 N m.
    assert!(e.instantaneous[0] < 0.15 && e.instantaneous[1] < 5.0);
    // Coulomb friction smoothed over omega_c = 0.01 rad/s switches within a
    // fraction of a tick when a wheel or the arm reverses: two samples per
    // step cannot resolve its mean, which leaves errors of order the
    // friction torque (2 c_w = 0.04, c_a = 0.05 N m) times the fraction of
    // the step spent switching.
    let e = rtob_motion(coulomb, exact);
    assert!(
        e.filtered[0] < 5e-3 && e.filtered[1] < 5e-3,
        "{:?}",
        e.filtered
    );
    // Friction left out of the model: errors of the size of the friction
    // (the wheels' viscous term 2 b_w (v/R_w - theta_p') reaches 1 N m).
    let e = rtob_motion(
        coulomb,
        RtobConfig {
            friction: false,
            ..exact
        },
    );
    assert!(
        e.filtered[0] > 0.1 && e.filtered[0] < 2.0,
        "{:?}",
        e.filtered
    );
    // The paper's (41)-(42) as printed: biased by (M' q')_i, of the size of
    // the centrifugal terms themselves (B L_p sin theta_a theta_a'^2 ~ 14 N m
    // at 4.3 rad/s).
    let paper = rtob_motion(
        viscous,
        RtobConfig {
            inertia_rate: false,
            ..exact
        },
    );
    assert!(paper.filtered[0] > 1.0, "{:?}", paper.filtered);
    // The prototype's (no Coriolis, no inertia rate): biased by dT/d theta_i.
    let proto = rtob_motion(
        viscous,
        RtobConfig {
            coriolis: false,
            inertia_rate: false,
            ..exact
        },
    );
    assert!(proto.filtered[0] > 1e-2, "{:?}", proto.filtered);
}

/// With theta_p = 0 exactly, sin theta_p = 0 and (43) would divide by zero:
/// the guard holds a1 at its initial value (bit for bit) while b1 (44) is
/// still updated.
#[test]
fn rtob_guard_holds_a1_upright() {
    let plant = reference();
    let q = Vector4::new(0.0, 0.0, 0.0, FRAC_PI_2);
    let qd = Vector4::zeros();
    let b1 = plant.b1(0.0, FRAC_PI_2);
    let tau_a = b1 / plant.params().arm_gear_ratio;
    let a1_init = 45.0;
    let mut rtob = Rtob::new(RtobConfig::default(), TS, a1_init, 0.0).unwrap();
    assert_eq!(rtob.update(&plant, &q, &qd, 0.0, tau_a), RtobStatus::Primed);
    for _ in 0..500 {
        assert_eq!(rtob.update(&plant, &q, &qd, 0.0, tau_a), RtobStatus::A1Held);
        assert_eq!(rtob.a1(), a1_init);
    }
    assert!(rtob.a1().is_finite() && rtob.tau_pitch().is_finite());
    assert!((rtob.b1() - b1).abs() < 1e-9 * b1.abs());
    // Even with the guard off (0), sin 0 = 0 is not > 0: still held.
    let cfg = RtobConfig {
        a1_guard: 0.0,
        ..Default::default()
    };
    let mut rtob = Rtob::new(cfg, TS, a1_init, 0.0).unwrap();
    for _ in 0..10 {
        rtob.update(&plant, &q, &qd, 0.0, tau_a);
    }
    assert_eq!(rtob.a1(), a1_init);
}

/// A non-finite measurement or input must leave every estimate bit for bit
/// as it was and be reported; the next good sample continues as if the bad
/// one had not happened.
#[test]
fn rtob_non_finite_inputs_do_not_corrupt_the_state() {
    let plant = reference();
    let (x0, tau0) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let mut rtob = Rtob::new(RtobConfig::default(), TS, 40.0, 0.0).unwrap();
    run_rtob(&plant, &plant, &mut rtob, x0, tau0, 20, |_, _, _| {});
    let before = rtob.clone();
    let (q, qd) = (q_of(&x0), qd_of(&x0));
    let mut nan_q = q;
    nan_q[2] = f64::NAN;
    let mut inf_qd = qd;
    inf_qd[0] = f64::INFINITY;
    let bad = [
        rtob.update(&plant, &nan_q, &qd, 0.0, tau0[2]),
        rtob.update(&plant, &q, &inf_qd, 0.0, tau0[2]),
        rtob.update(&plant, &q, &qd, f64::NAN, tau0[2]),
        rtob.update(&plant, &q, &qd, 0.0, f64::NEG_INFINITY),
        // Finite but overflowing in the model terms.
        rtob.update(
            &plant,
            &q,
            &Vector4::new(1e200, 0.0, 1e200, 0.0),
            0.0,
            tau0[2],
        ),
    ];
    assert!(bad.iter().all(|s| *s == RtobStatus::Rejected), "{bad:?}");
    assert_eq!(rtob.rejected(), 5);
    assert_eq!(rtob.a1(), before.a1());
    assert_eq!(rtob.b1(), before.b1());
    assert_eq!(rtob.tau_pitch(), before.tau_pitch());
    assert_eq!(rtob.tau_arm(), before.tau_arm());
    let mut reference_rtob = before.clone();
    let s1 = rtob.update(&plant, &q, &qd, 0.0, tau0[2]);
    let s2 = reference_rtob.update(&plant, &q, &qd, 0.0, tau0[2]);
    assert_eq!(
        (s1, rtob.a1(), rtob.b1()),
        (s2, reference_rtob.a1(), reference_rtob.b1())
    );
    rtob.reset();
    assert_eq!((rtob.a1(), rtob.b1(), rtob.rejected()), (40.0, 0.0, 0));
}

#[test]
fn rtob_rejects_bad_config_and_load_mass_guards() {
    let good = RtobConfig::default();
    let mk = |c: RtobConfig| Rtob::new(c, TS, 49.0, -15.0);
    assert!(is_invalid_argument(
        mk(RtobConfig {
            cutoff_pitch: 0.0,
            ..good
        }),
        "cutoff_pitch"
    ));
    assert!(is_invalid_argument(
        mk(RtobConfig {
            cutoff_arm: f64::NAN,
            ..good
        }),
        "cutoff_arm"
    ));
    assert!(is_invalid_argument(
        mk(RtobConfig {
            a1_guard: 1.0,
            ..good
        }),
        "a1_guard"
    ));
    assert!(is_invalid_argument(
        mk(RtobConfig {
            a1_guard: -0.1,
            ..good
        }),
        "a1_guard"
    ));
    assert!(is_invalid_argument(
        Rtob::new(good, TS, f64::NAN, 0.0),
        "a1_init"
    ));
    assert!(is_invalid_argument(Rtob::new(good, 0.0, 49.0, 0.0), "ts"));
    let mut r = mk(good).unwrap();
    assert!(r.reset_to(f64::INFINITY, 0.0).is_err());
    assert_eq!(r.a1(), 49.0);
    r.reset_to(50.0, -10.0).unwrap();
    assert_eq!((r.a1(), r.b1()), (50.0, -10.0));

    let plant = reference();
    // Arm vertical: b1 carries no information about the load.
    assert_eq!(load_mass_from_b1(&plant, -1.0, 0.0), None);
    assert_eq!(load_mass_from_b1(&plant, -1.0, 0.04), None);
    let no_lever = Plant::new(RobotParams {
        load_distance: 0.0,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(load_mass_from_b1(&no_lever, -15.0, FRAC_PI_2), None);
    // Arm pointing back (psi = -pi/2): b1 > 0 for a load.
    let b1 = plant.b1(0.0, -FRAC_PI_2);
    assert!(b1 > 0.0);
    assert!((load_mass_from_b1(&plant, b1, -FRAC_PI_2).unwrap() - 3.0).abs() < 1e-12);
}

// --------------------------------------------------------------------------
// DOB + PD
// --------------------------------------------------------------------------

/// Double integrator m x'' = u + d, d constant, u held over each tick (exact
/// update: x += v Ts + a Ts^2/2, v += a Ts). The DOB's estimate converges to
/// -d (its convention m x'' + d_hat = u), so u = m_n a_ref + d_hat leaves
/// m x'' = m_n a_ref: at rest the PD term must vanish, i.e. x = x_cmd, and
/// the fixed point is exact even with m != m_n (at rest the inertia does not
/// matter). Saturation fed back through `observe` keeps the estimate right.
#[test]
fn dob_pd_rejects_a_constant_disturbance_with_zero_steady_error() {
    for (m_true, limit) in [
        (MN44, f64::INFINITY),
        (1.3 * MN44, f64::INFINITY),
        (MN44, 12.0),
    ] {
        let cfg = DobPdConfig::arm_table2(MN44);
        let mut dob = Dob::new(cfg, TS).unwrap();
        let d = -4.0;
        let x_cmd = 0.5;
        let (mut x, mut v) = (0.0, 0.0);
        let mut u_applied = 0.0;
        let mut saturated = 0;
        for _ in 0..5000 {
            let u = dob.step(u_applied, x_cmd, 0.0, x, v);
            u_applied = u.clamp(-limit, limit);
            if u_applied != u {
                saturated += 1;
            }
            let acc = (u_applied + d) / m_true;
            x += v * TS + 0.5 * acc * TS * TS;
            v += acc * TS;
        }
        eprintln!(
            "DOB+PD m/m_n = {:.1}, limit {limit}: x err {:.1e}, d_hat + d = {:.1e}, {saturated} saturated ticks",
            m_true / MN44,
            x - x_cmd,
            dob.estimate() + d
        );
        assert!((x - x_cmd).abs() < 1e-9, "{x}");
        assert!((dob.estimate() + d).abs() < 1e-9, "{}", dob.estimate());
        if limit.is_finite() {
            assert!(saturated > 0, "the limit should have been active");
        }
    }
}

/// The Table II constructors and the pure command: with d_hat = 0 the
/// command is m_n (K_p e + K_d e').
#[test]
fn dob_pd_table2_and_command_and_non_finite() {
    let arm = DobPdConfig::arm_table2(MN44);
    assert_eq!((arm.kp, arm.kd), (100.0, 20.0));
    assert!((arm.cutoff - TAU * 5.0).abs() < 1e-12);
    let yaw = DobPdConfig::yaw_table2(0.33);
    assert_eq!((yaw.kp, yaw.kd, yaw.m_n), (100.0, 20.0, 0.33));
    assert!((yaw.cutoff - TAU * 4.0).abs() < 1e-12);
    let mut dob = Dob::new(arm, TS).unwrap();
    let u = dob.command(1.0, 0.5, 0.8, 0.1);
    assert!((u - MN44 * (100.0 * 0.2 + 20.0 * 0.4)).abs() < 1e-12);
    dob.observe(0.0, 0.0);
    dob.observe(1.0, 0.001);
    let e = dob.estimate();
    assert_eq!(dob.observe(f64::NAN, 0.0), e);
    assert_eq!(dob.observe(0.0, f64::INFINITY), e);
    assert_eq!(dob.rejected(), 2);
    assert!(is_invalid_argument(
        Dob::new(DobPdConfig { m_n: 0.0, ..arm }, TS),
        "m_n"
    ));
    assert!(is_invalid_argument(
        Dob::new(
            DobPdConfig {
                kp: f64::NAN,
                ..arm
            },
            TS
        ),
        "kp"
    ));
    assert!(is_invalid_argument(
        Dob::new(
            DobPdConfig {
                cutoff: -1.0,
                ..arm
            },
            TS
        ),
        "cutoff"
    ));
    dob.reset();
    assert_eq!((dob.estimate(), dob.rejected()), (0.0, 0));
}

#[test]
fn observers_are_send_clone_debug() {
    fn check<T: Send + Sync + Clone + core::fmt::Debug>() {}
    check::<LowPass>();
    check::<Spado>();
    check::<Rtob>();
    check::<Dob>();
    check::<RtobStatus>();
}
