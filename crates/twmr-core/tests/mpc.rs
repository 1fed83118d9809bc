//! The MPC's QP solver (`mpc::qp`, a dense active-set method) against
//! Clarabel (interior point) and against the optimality conditions, on random
//! box-constrained QPs and on the QPs of closed-loop runs; and the MPC's
//! fallback when the solver gives up.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use core::f64::consts::FRAC_PI_2;
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::mpc::qp::{ActiveSetSolver, BoxQp, QpMatrix, QpStatus, QpVector, MAX_VARS};
use twmr_core::mpc::{clarabel_box_qp, MpcController, MpcOptions, MpcSolver};
use twmr_core::shaping::ShapingOptions;
use twmr_core::shared::SharedOptions;
use twmr_core::sim::{simulate, Scenario};
use twmr_core::{Plant, RobotParams};

/// A small deterministic generator (SplitMix64), uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The KKT conditions of `min 1/2 x'Hx + q'x, lo <= x <= hi` at `x`: in the
/// box exactly, and the gradient `g = Hx + q` zero on the free variables,
/// `>= 0` where `x` is at its lower bound, `<= 0` at its upper bound (the
/// bound's multiplier is `|g_i|`). Rounding in `g` is bounded by about `n`
/// machine epsilons of `sum |H_ij x_j| + |q_i|`; the check allows 1e-9 of it.
fn assert_kkt(qp: &BoxQp, q: &QpVector, lo: &QpVector, hi: &QpVector, x: &QpVector, what: &str) {
    let n = qp.n();
    let h = qp.hessian();
    for i in 0..n {
        assert!(
            x[i] >= lo[i] && x[i] <= hi[i],
            "{what}: x[{i}] out of the box"
        );
        let mut g = q[i];
        let mut scale = q[i].abs();
        for j in 0..n {
            g += h[(i, j)] * x[j];
            scale += (h[(i, j)] * x[j]).abs();
        }
        let tol = 1e-9 * scale.max(1e-300);
        if x[i] == lo[i] && lo[i] < hi[i] {
            assert!(g >= -tol, "{what}: multiplier of lower bound {i}: {g}");
        } else if x[i] == hi[i] && lo[i] < hi[i] {
            assert!(g <= tol, "{what}: multiplier of upper bound {i}: {g}");
        } else if lo[i] < hi[i] {
            assert!(
                g.abs() <= tol,
                "{what}: gradient of free {i}: {g} ({scale})"
            );
        }
    }
}

/// `|a - b|_inf / max(1, |b|_inf)`, asserted `<= tol`.
fn assert_agree(a: &QpVector, b: &[f64], tol: f64, what: &str) -> f64 {
    let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let diff = b
        .iter()
        .enumerate()
        .fold(0.0f64, |m, (i, v)| m.max((a[i] - v).abs()));
    assert!(
        diff <= tol * scale,
        "{what}: differs from Clarabel by {diff:e} (scale {scale})"
    );
    diff / scale
}

/// The condition number of the QP's Hessian (its `n x n` block).
fn condition(qp: &BoxQp) -> f64 {
    let n = qp.n();
    let h = nalgebra::DMatrix::from_fn(n, n, |i, j| qp.hessian()[(i, j)]);
    let e = h.symmetric_eigenvalues();
    e.max() / e.min()
}

/// A random positive definite `H = V diag(l) V'` of size `n`: `V` a random
/// orthonormal basis (Gram-Schmidt on random vectors), the eigenvalues
/// `l` log-uniform over `[1, kappa]` times a random scale, `kappa` up to
/// 1e5 (the MPC's Hessians have condition numbers up to about 1e4, see
/// `paper_run_qps_agree_with_clarabel`).
fn random_hessian(rng: &mut Rng, n: usize) -> QpMatrix {
    let mut v = QpMatrix::zeros();
    for k in 0..n {
        loop {
            let mut c = QpVector::zeros();
            for i in 0..n {
                c[i] = rng.next();
            }
            for _ in 0..2 {
                for j in 0..k {
                    let p = v.column(j).dot(&c);
                    c -= v.column(j) * p;
                }
            }
            let norm = c.norm();
            if norm > 1e-3 {
                v.set_column(k, &(c / norm));
                break;
            }
        }
    }
    let log_kappa = 5.0 * (0.5 + 0.5 * rng.next());
    let scale = 10f64.powf(3.0 * rng.next());
    let mut d = QpMatrix::zeros();
    for i in 0..n {
        d[(i, i)] = scale * 10f64.powf(log_kappa * (0.5 + 0.5 * rng.next()));
    }
    v * d * v.transpose()
}

/// On random strictly convex QPs (1 to 32 variables, boxes from loose to
/// tight, so from no bound to most bounds active), the active set returns a
/// point that meets the KKT conditions (so it is the unique minimizer) and
/// that Clarabel, with tight tolerances, finds within 1e-9.
#[test]
fn active_set_agrees_with_clarabel_on_random_qps() {
    let mut rng = Rng(16);
    let mut solver = ActiveSetSolver::new(200);
    let (mut worst, mut with_active, mut count, mut above) = (0.0f64, 0, 0, 0);
    for trial in 0..300 {
        let n = match trial % 6 {
            0 => 1 + (trial % 4),
            5 => MAX_VARS,
            _ => 4 + trial % 17,
        };
        let h = random_hessian(&mut rng, n);
        let qp = BoxQp::new(n, &h).unwrap();
        let mut q = QpVector::zeros();
        let (mut lo, mut hi) = (QpVector::zeros(), QpVector::zeros());
        // The unconstrained minimizer scaled to a size of 1 to 100 (the
        // MPC's pitch accelerations are of 1 to 30 rad/s^2): Clarabel's
        // tolerances are partly absolute (1e-12), so on problems scaled far
        // below 1 its own error exceeds 1e-9 of the solution. The box: width
        // from a hundredth to ten times that size.
        for i in 0..n {
            q[i] = rng.next();
        }
        let mut xu = QpVector::zeros();
        qp.unconstrained(&q, &mut xu);
        let size = 10f64.powf(1.0 + rng.next());
        q *= size / xu.rows(0, n).amax();
        let width = size * 10f64.powf(1.0 + 1.5 * (rng.next() - 1.0));
        for i in 0..n {
            let c = 0.5 * width * rng.next();
            lo[i] = c - width * (0.5 + 0.5 * rng.next().abs());
            hi[i] = c + width * (0.5 + 0.5 * rng.next().abs());
        }
        let mut x = QpVector::zeros();
        let out = solver.solve(&qp, &q, &lo, &hi, &mut x);
        let what = format!("trial {trial} (n = {n})");
        assert!(out.status.solved(), "{what}: {out:?}");
        assert_kkt(&qp, &q, &lo, &hi, &x, &what);
        let (xc, _) = clarabel_box_qp(&qp, &q, &lo, &hi, 200, true).expect("Clarabel solves");
        // The active set's point is no worse than Clarabel's (put in the
        // box; an interior point stays a tolerance away from its bounds).
        let mut xcv = QpVector::zeros();
        for i in 0..n {
            xcv[i] = xc[i].clamp(lo[i], hi[i]);
        }
        let (fa, fc) = (qp.objective(&q, &x), qp.objective(&q, &xcv));
        assert!(fa <= fc + 1e-12 * fc.abs(), "{what}: {fa} > {fc}");
        // 1e-8, not the 1e-9 of the paper run's QPs below: on a few of these
        // (tight boxes, every bound active, |x| < 1) Clarabel's point is up
        // to about 5e-9 off, and the objective check above shows the error
        // is Clarabel's (its point, put in the box, costs more).
        let rel = assert_agree(&x, &xc, 1e-8, &what);
        above += usize::from(rel > 1e-9);
        worst = worst.max(rel);
        with_active += usize::from(out.active > 0);
        count += 1;
    }
    // The set covers both paths: no bound active, and bounds active.
    assert!(
        with_active > count / 3 && with_active < count,
        "{with_active} of {count}"
    );
    eprintln!(
        "random QPs: {count}, {with_active} with a bound active; largest relative difference \
         from Clarabel {worst:e}, {above} above 1e-9"
    );
}

/// Solving a QP again from its own optimal active set (the warm start) takes
/// exactly one iteration: the equality-constrained minimizer of that set is
/// the solution and its multipliers are already `>= 0`. And a cap of one
/// iteration on a cold start that needs more is reported, with a point in
/// the box.
#[test]
fn warm_start_and_iteration_cap() {
    let mut rng = Rng(7);
    let n = 12;
    let mut seen_cap = false;
    for _ in 0..50 {
        let qp = BoxQp::new(n, &random_hessian(&mut rng, n)).unwrap();
        let mut q = QpVector::zeros();
        for i in 0..n {
            q[i] = rng.next();
        }
        let mut xu = QpVector::zeros();
        qp.unconstrained(&q, &mut xu);
        let w = 0.3 * xu.rows(0, n).amax();
        let (lo, hi) = (QpVector::repeat(-w), QpVector::repeat(w));
        let mut s = ActiveSetSolver::new(100);
        let mut x = QpVector::zeros();
        let cold = s.solve(&qp, &q, &lo, &hi, &mut x);
        assert_eq!(cold.status, QpStatus::Optimal);
        let first = x;
        let warm = s.solve(&qp, &q, &lo, &hi, &mut x);
        assert_eq!((warm.status, warm.iterations), (QpStatus::Optimal, 1));
        assert!((x - first).amax() <= 1e-12 * first.amax());
        if cold.iterations > 1 {
            let mut capped = ActiveSetSolver::new(1);
            let out = capped.solve(&qp, &q, &lo, &hi, &mut x);
            assert_eq!(out.status, QpStatus::IterationLimit);
            assert!((0..n).all(|i| x[i] >= lo[i] && x[i] <= hi[i]));
            seen_cap = true;
        }
    }
    assert!(seen_cap);
}

fn scenario(truth: RobotParams, duration: f64) -> Scenario {
    common::balanced(truth, Trajectory::paper(1.0), duration)
}

/// Replay a closed-loop run of the MPC tick by tick (it is deterministic, so
/// it solves the same QPs as in the run) and solve every `every`-th QP, and
/// every one with a bound active, with Clarabel as well. Returns the QPs
/// compared and how many had a bound active.
fn compare_along_run(truth: RobotParams, duration: f64, every: usize) -> (usize, usize, f64) {
    let sc = scenario(truth, duration);
    let model = RobotParams {
        load_mass: 0.0,
        ..truth
    };
    // The command as given: shaping would slow it down until no bound is
    // active (its acceleration limit follows the force limit, 37), and the
    // active bounds are what is compared.
    let opts = MpcOptions {
        shared: unshaped(),
        ..MpcOptions::default()
    };
    let mut c = MpcController::new(model, opts).unwrap();
    let log = simulate(&sc, &mut c).unwrap();
    assert!(log.fall_time.is_none());
    let mut c = MpcController::new(model, opts).unwrap();
    c.reset(&sc.command, &log.state[0]);
    let (mut compared, mut active, mut worst) = (0, 0, 0.0f64);
    let mut kappa = 0.0f64;
    for (k, (t, x)) in log.t.iter().zip(&log.state).enumerate() {
        c.tick(*t, x);
        let (qp, q, (lo, hi), sol) = c.last_qp();
        let bound = (0..qp.n()).any(|i| sol[i] == lo || sol[i] == hi);
        if k % every != 0 && !bound {
            continue;
        }
        assert!(c.last_status().unwrap().solved(), "tick {k}");
        if k % (10 * every) == 0 {
            kappa = kappa.max(condition(qp));
        }
        let (lo, hi) = (QpVector::repeat(lo), QpVector::repeat(hi));
        let what = format!("tick {k}");
        assert_kkt(qp, q, &lo, &hi, sol, &what);
        let (xc, _) = clarabel_box_qp(qp, q, &lo, &hi, 200, true).expect("Clarabel solves");
        worst = worst.max(assert_agree(sol, &xc, 1e-9, &what));
        compared += 1;
        active += usize::from(bound);
    }
    assert_eq!(c.solver_failures(), 0);
    eprintln!("largest condition number of the Hessians: {kappa:.3e}");
    (compared, active, worst)
}

/// Shared options with command shaping off (`twmr_core::shaping`), for
/// exact measurements ([`SharedOptions::ideal`]: the runs' QPs are those
/// these comparisons were written on; the solver does not see the sensing).
fn unshaped() -> SharedOptions {
    SharedOptions {
        shaping: ShapingOptions {
            enabled: false,
            ..ShapingOptions::default()
        },
        ..SharedOptions::ideal()
    }
}

/// The QPs of the paper run (the first 6 s: the hold, the latch, the
/// acceleration and the cruise) agree with Clarabel's to 1e-9; no bound is
/// active there.
#[test]
fn paper_run_qps_agree_with_clarabel() {
    let (n, active, worst) = compare_along_run(RobotParams::default(), 6.0, 20);
    assert!(n >= 300, "{n}");
    eprintln!("paper run: {n} QPs, {active} with a bound active, worst {worst:e}");
}

/// A heavier robot (not the reference one) with a torque limit of 0.1 N m
/// per wheel, where bounds are active on part of the ticks: every QP with an
/// active bound, and a sample of the others, agree with Clarabel's to 1e-9.
#[test]
fn torque_limited_run_qps_agree_with_clarabel() {
    let truth = RobotParams {
        body_mass: 1.3 * RobotParams::default().body_mass,
        wheel_torque_limit: 0.1,
        ..RobotParams::default()
    };
    let (n, active, worst) = compare_along_run(truth, 4.0, 50);
    assert!(active >= 5, "only {active} QPs with an active bound");
    eprintln!("torque-limited run: {n} QPs, {active} with a bound active, worst {worst:e}");
}

/// The Clarabel option solves the same QP (to its default tolerance, 1e-8),
/// so the closed loop follows the same path: position error and torques
/// agree closely over the first 3 s of the paper scenario.
#[test]
fn clarabel_option_gives_the_same_closed_loop() {
    let sc = scenario(RobotParams::default(), 3.0);
    let model = RobotParams {
        load_mass: 0.0,
        ..RobotParams::default()
    };
    let run = |solver| {
        let mut c = MpcController::new(
            model,
            MpcOptions {
                solver,
                ..MpcOptions::default()
            },
        )
        .unwrap();
        simulate(&sc, &mut c).unwrap()
    };
    let (a, b) = (run(MpcSolver::ActiveSet), run(MpcSolver::Clarabel));
    let dd = a
        .state
        .iter()
        .zip(&b.state)
        .fold(0.0f64, |m, (x, y)| m.max((x[0] - y[0]).abs()));
    assert!(dd < 1e-6, "position differs by {dd:e} m");
}

/// With one active-set iteration allowed and a binding torque limit, some
/// solves give up: the tick falls back to the LQR law (counted), and every
/// torque stays finite and within the limit.
#[test]
fn iteration_cap_falls_back_to_lqr() {
    let truth = RobotParams {
        wheel_torque_limit: 0.1,
        ..RobotParams::default()
    };
    let sc = scenario(truth, 2.5);
    // Unshaped, so that the torque limit binds (as above).
    let opts = MpcOptions {
        max_iter: 1,
        shared: unshaped(),
        ..MpcOptions::default()
    };
    let mut c = MpcController::new(
        RobotParams {
            load_mass: 0.0,
            ..truth
        },
        opts,
    )
    .unwrap();
    let log = simulate(&sc, &mut c).unwrap();
    assert!(c.solver_failures() > 0);
    for tau in &log.tau {
        assert!(tau.iter().all(|v| v.is_finite()));
        assert!(tau[0].abs() <= 0.1 && tau[1].abs() <= 0.1, "{tau}");
        assert!(tau[2].abs() <= truth.arm_torque_limit);
    }
}

/// The Hessian the MPC builds by the adjoint recursion is the condensed cost
/// `H = Gamma' Qbar Gamma + block r I` written out directly: `Gamma` with
/// block row `i`, column `j <= i` equal to `A^(i-j) B` (the state after
/// block `i + 1` from the input held on block `j`), `Qbar` the stage weight
/// `block Q` on every block but the last and the Riccati solution `P` of the
/// blocked model on the last. On a robot other than the reference one, with
/// a horizon of 7 blocks of 30 ticks.
#[test]
fn hessian_is_the_condensed_cost() {
    use nalgebra::DMatrix;
    use twmr_core::lqr::lqr_gain;
    let truth = RobotParams {
        body_mass: 0.8 * RobotParams::default().body_mass,
        wheel_radius: 1.2 * RobotParams::default().wheel_radius,
        ..RobotParams::default()
    };
    let opts = MpcOptions {
        horizon: 7,
        block: 30,
        ..MpcOptions::default()
    };
    let mut c = MpcController::new(truth, opts).unwrap();
    let (x0, _) = Plant::new(truth)
        .unwrap()
        .equilibrium(None, FRAC_PI_2)
        .unwrap();
    c.reset(&Trajectory::paper(1.0), &x0);
    let m = *c.model();
    let blk = opts.block as f64;
    let q = opts.weights.q() * blk;
    let r = opts.weights.r * blk;
    let (_, p) = lqr_gain(&m.a, &m.b, &q, r).unwrap();
    let n = opts.horizon;
    let mut gamma = DMatrix::<f64>::zeros(5 * n, n);
    for i in 0..n {
        for j in 0..=i {
            let mut v = m.b;
            for _ in 0..(i - j) {
                v = m.a * v;
            }
            gamma.view_mut((5 * i, j), (5, 1)).copy_from(&v);
        }
    }
    let mut qbar = DMatrix::<f64>::zeros(5 * n, 5 * n);
    for i in 0..n {
        let w = if i + 1 == n { p } else { q };
        qbar.view_mut((5 * i, 5 * i), (5, 5)).copy_from(&w);
    }
    let h = gamma.transpose() * qbar * &gamma + DMatrix::<f64>::identity(n, n) * r;
    let (qp, ..) = c.last_qp();
    assert_eq!(qp.n(), n);
    let scale = h.amax();
    for i in 0..n {
        for j in 0..n {
            let d = (qp.hessian()[(i, j)] - 0.5 * (h[(i, j)] + h[(j, i)])).abs();
            assert!(
                d <= 1e-12 * scale,
                "H[{i}, {j}] differs by {d:e} (scale {scale:e})"
            );
        }
    }
}
