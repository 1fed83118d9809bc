//! The MPC's QPs, timed in Rust and written out for other solvers
//! (`scripts/qp_side_by_side.py` runs this, then OSQP on the same QPs).
//!
//! `mpc_qps OUT.json`: replays the MPC's own closed-loop runs (the paper
//! scenario, and the same with a 0.1 N m wheel torque limit, where bounds
//! become active) tick by tick, collects the QPs of the motion (every 10th
//! tick, and every tick with a bound active), and times on each, with the
//! benches' clock (thread CPU time): the unconstrained step alone, the
//! active set warm-started along the sequence, the active set cold, and
//! Clarabel as the controller's option runs it. Writes the QPs (Hessian per
//! run, `q`, bounds, the active set's solution) and the per-QP times.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::fmt::Write as _;
use twmr_benches::{belief, paper_scenario, percentile, Clock};
use twmr_core::control::Controller;
use twmr_core::mpc::qp::{ActiveSetSolver, BoxQp, QpVector};
use twmr_core::mpc::{clarabel_box_qp, MpcController, MpcOptions};
use twmr_core::sim::simulate;

struct Qp {
    q: QpVector,
    lo: f64,
    hi: f64,
    x: QpVector,
    active: bool,
}

/// The QPs of one run (its final Hessian: the motion is after the latch).
fn collect(limit: Option<f64>) -> (BoxQp, Vec<Qp>) {
    let mut sc = paper_scenario(1.0);
    let mut model = belief();
    if let Some(l) = limit {
        sc.params.wheel_torque_limit = l;
        model.wheel_torque_limit = l;
    }
    let mut c = MpcController::new(model, MpcOptions::default()).unwrap();
    let log = simulate(&sc, &mut c).unwrap();
    assert!(log.fall_time.is_none());
    let mut c = MpcController::new(model, MpcOptions::default()).unwrap();
    c.reset(&sc.command, &log.state[0]);
    let mut out = Vec::new();
    let mut hessian = None;
    for (k, (t, x)) in log.t.iter().zip(&log.state).enumerate() {
        c.tick(*t, x);
        if *t < 1.05 {
            continue; // the hold and the latch: another Hessian
        }
        let (qp, q, (lo, hi), sol) = c.last_qp();
        let active = c.last_iterations() > 0;
        if k % 10 == 0 || active {
            out.push(Qp {
                q: *q,
                lo,
                hi,
                x: *sol,
                active,
            });
            hessian.get_or_insert_with(|| qp.clone());
            assert_eq!(hessian.as_ref(), Some(qp), "one Hessian after the latch");
        }
    }
    (hessian.unwrap(), out)
}

fn median(v: &mut [f64]) -> f64 {
    percentile(v, 50.0)
}

fn main() {
    let path = std::env::args().nth(1).expect("usage: mpc_qps OUT.json");
    let clock = Clock::from_env();
    let mut json = String::from("{\"runs\": [");
    for (r, (name, limit)) in [("paper", None), ("paper, 0.1 N m", Some(0.1))]
        .into_iter()
        .enumerate()
    {
        let (qp, qps) = collect(limit);
        let n = qp.n();
        let reps = 20;
        let mut t_unc = Vec::new();
        let mut t_warm = Vec::new();
        let mut t_cold = Vec::new();
        let mut t_cla = Vec::new();
        let mut warm = ActiveSetSolver::new(50);
        let mut x = QpVector::zeros();
        for p in &qps {
            let (lo, hi) = (QpVector::repeat(p.lo), QpVector::repeat(p.hi));
            let s = clock.now();
            for _ in 0..reps {
                qp.unconstrained(std::hint::black_box(&p.q), &mut x);
            }
            t_unc.push((clock.now() - s).as_nanos() as f64 / reps as f64);
            // Warm: the solver carries the set from the previous QP of the
            // sequence, as in the controller (timed once, then repeated from
            // the same warm set; the time of restoring the set, measured
            // alone, is subtracted).
            let mut w = warm.clone();
            let s = clock.now();
            for _ in 0..reps {
                w.clone_from(std::hint::black_box(&warm));
                std::hint::black_box(w.solve(&qp, &p.q, &lo, &hi, &mut x));
            }
            let both = (clock.now() - s).as_nanos() as f64;
            let s = clock.now();
            for _ in 0..reps {
                w.clone_from(std::hint::black_box(&warm));
                std::hint::black_box(&mut w);
            }
            let copy = (clock.now() - s).as_nanos() as f64;
            t_warm.push(((both - copy) / reps as f64).max(0.0));
            warm.solve(&qp, &p.q, &lo, &hi, &mut x);
            let err = (0..n).fold(0.0f64, |m, i| m.max((x[i] - p.x[i]).abs()));
            assert!(err <= 1e-12 * (1.0 + p.x.amax()), "replay differs: {err}");
            let mut cold = ActiveSetSolver::new(50);
            let s = clock.now();
            for _ in 0..reps {
                cold.reset();
                std::hint::black_box(cold.solve(&qp, &p.q, &lo, &hi, &mut x));
            }
            t_cold.push((clock.now() - s).as_nanos() as f64 / reps as f64);
            let s = clock.now();
            let sol = clarabel_box_qp(&qp, &p.q, &lo, &hi, 50, false).expect("Clarabel solves");
            t_cla.push((clock.now() - s).as_nanos() as f64);
            std::hint::black_box(sol);
        }
        let active = qps.iter().filter(|p| p.active).count();
        eprintln!(
            "{name}: {} QPs ({active} with a bound active); median ns: unconstrained {:.0}, \
             active set warm {:.0}, cold {:.0}, Clarabel {:.0}",
            qps.len(),
            median(&mut t_unc.clone()),
            median(&mut t_warm.clone()),
            median(&mut t_cold.clone()),
            median(&mut t_cla.clone()),
        );
        if r > 0 {
            json.push(',');
        }
        let h = qp.hessian();
        let rows: Vec<String> = (0..n)
            .map(|i| {
                let row: Vec<String> = (0..n).map(|j| format!("{:e}", h[(i, j)])).collect();
                format!("[{}]", row.join(","))
            })
            .collect();
        write!(
            json,
            "{{\"name\": \"{name}\", \"clock\": \"{}\", \"H\": [{}], \"qps\": [",
            clock.name(),
            rows.join(",")
        )
        .unwrap();
        for (k, p) in qps.iter().enumerate() {
            let v = |a: &QpVector| {
                (0..n)
                    .map(|i| format!("{:e}", a[i]))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            write!(
                json,
                "{}{{\"q\": [{}], \"lo\": {:e}, \"hi\": {:e}, \"x\": [{}], \"active\": {}, \
                 \"ns_unconstrained\": {}, \"ns_active_set_warm\": {}, \"ns_active_set_cold\": {}, \
                 \"ns_clarabel\": {}}}",
                if k > 0 { "," } else { "" },
                v(&p.q),
                p.lo,
                p.hi,
                v(&p.x),
                p.active,
                t_unc[k],
                t_warm[k],
                t_cold[k],
                t_cla[k]
            )
            .unwrap();
        }
        json.push_str("]}");
    }
    json.push_str("]}\n");
    std::fs::write(&path, json).expect("write the QPs");
}
