//! Controller tick timings (targets in `BENCHMARKS.md`).
//!
//! - `tick/*`: one tick along a recorded closed-loop run of the paper
//!   scenario (ticks 2000..4000, the motion under way, the load latched),
//!   cycling; `no_update` is the default PFC (`no_update_offset_free` the
//!   offset-free one, `PfcOptions::offset_free`; `robot` that one with the
//!   traction bound, slip detection and the fused speed), `update_*` recompute the model
//!   and the gains every tick.
//! - `tick/mpc*`: the MPC baseline (active-set QP; `mpc_clarabel` with
//!   Clarabel) along the same run, and along its own (`mpc_own_run`);
//!   `tick_tail` times single ticks for the MPC's 99th percentile.
//! - `operating_range/*`: the default PFC ticked at fixed states chosen to
//!   exercise every branch: saturated or not, the RTOB's `a1` guard active or
//!   not, each constraint mode. The spread of these medians is the
//!   "constant work per tick" figure.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use twmr_benches::{
    cascade, default_options, mpc, percentile, pfc, record, record_with, tick_times,
    update_every_tick, warmed_up,
};
use twmr_benches::{Clock, Recording};
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::Controller;
use twmr_core::monitor::SpeedEstimate;
use twmr_core::mpc::{MpcOptions, MpcSolver};
use twmr_core::pfc::PfcOptions;
use twmr_core::State;

const FROM: usize = 2000;
const TO: usize = 4000;

fn along<C: Controller>(c: &mut Criterion<Clock>, name: &str, ctrl: C) {
    along_run(c, name, ctrl, &record());
}

fn along_run<C: Controller>(c: &mut Criterion<Clock>, name: &str, ctrl: C, rec: &Recording) {
    let mut ctrl = warmed_up(ctrl, rec, FROM);
    let mut k = FROM;
    c.bench_function(name, |b| {
        b.iter(|| {
            let tau = ctrl.tick(black_box(rec.t[k]), black_box(&rec.x[k]));
            k = if k + 1 == TO { FROM } else { k + 1 };
            tau
        })
    });
}

fn tick(c: &mut Criterion<Clock>) {
    along(c, "tick/no_update", pfc(default_options()));
    // The offset-free PFC, beside the default for a before/after.
    along(
        c,
        "tick/no_update_offset_free",
        pfc(PfcOptions::offset_free()),
    );
    // The offset-free PFC as for a robot with encoders: the
    // traction bound, slip detection and traction control, the fused speed.
    let mut robot = PfcOptions::offset_free();
    robot.shared.traction_limit = 1.0;
    robot.shared.monitor.slip_speed = 0.3;
    robot.shared.monitor.speed_estimate = SpeedEstimate::Fused;
    along(c, "tick/robot", pfc(robot));
    along(c, "tick/update_a1_b1", pfc(update_every_tick(false)));
    along(
        c,
        "tick/update_a1_b1_inertias",
        pfc(update_every_tick(true)),
    );
    along(c, "tick/cascade", cascade());
    along(c, "tick/mpc", mpc(MpcOptions::default()));
    let clarabel = MpcOptions {
        solver: MpcSolver::Clarabel,
        ..MpcOptions::default()
    };
    along(c, "tick/mpc_clarabel", mpc(clarabel));
    // Along the MPC's own paper run (the PFC's run reaches states where the
    // MPC's bounds are active and the active-set iterations run).
    let own = record_with(&mut mpc(MpcOptions::default()));
    along_run(c, "tick/mpc_own_run", mpc(MpcOptions::default()), &own);
}

/// The tail of the tick time, which criterion's means of many iterations do
/// not show: every tick of the MPC's and the PFC's own paper runs (21,000
/// ticks, the latch and the whole motion), timed one by one with the
/// benches' clock, five rounds; median, 99th percentile and maximum are
/// printed on stdout (`tick_tail/*`; not in criterion's reports, so
/// `scripts/bench_report.py` does not show them: `BENCHMARKS.md`'s MPC
/// section quotes them) and the 5 us target on the MPC's 99th percentile is
/// asserted. Each time includes two reads of the clock.
fn tick_tail(_: &mut Criterion<Clock>) {
    let clock = Clock::from_env();
    let mut m = mpc(MpcOptions::default());
    let rec_m = record_with(&mut m);
    let mut p = pfc(default_options());
    let rec_p = record_with(&mut p);
    let (mut tm, mut tp) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        tm.extend(tick_times(&mut m, &rec_m, 1, &clock));
        tp.extend(tick_times(&mut p, &rec_p, 1, &clock));
    }
    for (name, v) in [("mpc", &mut tm), ("pfc", &mut tp)] {
        let (med, p99) = (percentile(v, 50.0), percentile(v, 99.0));
        let max = percentile(v, 100.0);
        println!(
            "tick_tail/{name}: median {med:.1} ns, p99 {p99:.1} ns, max {max:.1} ns over {} ticks",
            v.len()
        );
    }
    let p99 = percentile(&mut tm, 99.0);
    assert!(p99 <= 5000.0, "MPC tick p99 {p99} ns > 5 us");
}

/// One operating point: name, options, the recorded tick to warm up to, the
/// tick time and state, and whether `f_d` is at its limit there.
type Case = (&'static str, PfcOptions, usize, f64, State, bool);

fn operating_range(c: &mut Criterion<Clock>) {
    let rec = record();
    // t = 3 s: accelerating at 1.5 m/s^2, leaning back, within the force limit.
    let k = 3000;
    let (t, free) = (rec.t[k], rec.x[k]);
    // 2 m behind the command: u_pfc far beyond the bounds.
    let mut far = free;
    far[0] -= 2.0;
    // The most upright state of the run, made upright enough that
    // |sin theta_p| < a1_guard = 0.05 and (43) is held. The default PFC's run
    // never comes that close (its most upright pitch is about -3.8 deg since
    // the load latch averages over the hold), so the pitch is set to 0.02 rad.
    let ku = (1000..rec.x.len())
        .max_by(|&i, &j| rec.x[i][2].total_cmp(&rec.x[j][2]))
        .expect("ticks");
    let (tu, mut upright) = (rec.t[ku], rec.x[ku]);
    upright[2] = 0.02;
    assert!(upright[2].sin().abs() < 0.05, "guard state");
    let with = |mode: ConstraintMode| PfcOptions {
        constraint: mode,
        ..default_options()
    };
    let sat = with(ConstraintMode::Saturate);
    let cases: [Case; 6] = [
        ("saturate/free", sat, k, t, free, false),
        ("saturate/saturated", sat, k, t, far, true),
        // 4 deg from the lean the run holds there: f_d saturates as well.
        ("saturate/a1_guard", sat, ku, tu, upright, true),
        ("paper_40", with(ConstraintMode::Paper40), k, t, free, true),
        ("relay_51", with(ConstraintMode::Relay51), k, t, free, true),
        (
            "relay_51/far",
            with(ConstraintMode::Relay51),
            k,
            t,
            far,
            true,
        ),
    ];
    let mut g = c.benchmark_group("operating_range");
    for (name, opts, k, t, x, saturated) in cases {
        let mut ctrl = warmed_up(pfc(opts), &rec, k);
        for _ in 0..100 {
            ctrl.tick(t, &x);
        }
        let at_limit = ctrl.info().f_d.abs() >= 500.0 * (1.0 - 1e-9);
        assert_eq!(at_limit, saturated, "{name}: f_d = {}", ctrl.info().f_d);
        g.bench_function(name, |b| b.iter(|| ctrl.tick(black_box(t), black_box(&x))));
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = twmr_benches::criterion();
    targets = tick, tick_tail, operating_range
}
criterion_main!(benches);
