//! A small, deterministic workload for instruction counting
//! (`scripts/callgrind.sh`): `tick_count WHAT N` runs `N` repetitions of one
//! operation after the same setup, so the difference of the instruction
//! counts of two `N` divided by their difference is the count per operation,
//! free of the setup and of timing noise.
//!
//! `WHAT` is `tick` (default PFC along the recorded paper run),
//! `tick_robot` (the offset-free PFC with the traction bound, slip
//! detection and the fused speed, as for a robot with encoders),
//! `tick_update` (model and gains updated every tick), `mpc` (the MPC
//! baseline, active-set QP, along the same run), `rk4` (one plant RK4
//! step) or `sim_tick` (one simulator tick: controller plus four RK4
//! substeps with the pose, through `sim::simulate` of N ticks).
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::hint::black_box;
use twmr_benches::{
    default_options, mpc, paper_scenario, pfc, record, update_every_tick, warmed_up,
};
use twmr_core::control::Controller;
use twmr_core::{External, Integrator, Plant, RobotParams, State, Torque};

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "tick".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut acc = 0.0;
    match what.as_str() {
        "tick" | "tick_update" | "tick_robot" => {
            let opts = match what.as_str() {
                "tick" => default_options(),
                "tick_robot" => {
                    let mut o = twmr_core::pfc::PfcOptions::offset_free();
                    o.shared.traction_limit = 1.0;
                    o.shared.monitor.slip_speed = 0.3;
                    o.shared.monitor.speed_estimate = twmr_core::monitor::SpeedEstimate::Fused;
                    o
                }
                _ => update_every_tick(false),
            };
            let rec = record();
            let (from, to) = (2000, 4000);
            let mut c = warmed_up(pfc(opts), &rec, from);
            for i in 0..n {
                let k = from + i % (to - from);
                acc += c.tick(black_box(rec.t[k]), black_box(&rec.x[k]))[0];
            }
        }
        "mpc" => {
            let rec = record();
            let (from, to) = (2000, 4000);
            let mut c = warmed_up(mpc(twmr_core::mpc::MpcOptions::default()), &rec, from);
            for i in 0..n {
                let k = from + i % (to - from);
                acc += c.tick(black_box(rec.t[k]), black_box(&rec.x[k]))[0];
            }
        }
        "rk4" => {
            let p = Plant::new(RobotParams::default()).expect("valid");
            let mut x = State::from([0.1, 0.0, -0.3, 1.8, 0.5, 0.1, 0.2, -0.1]);
            let tau = Torque::new(0.0, 0.0, 0.0);
            for _ in 0..n {
                x = p.step(
                    black_box(&x),
                    &tau,
                    &External::NONE,
                    2.5e-4,
                    Integrator::Rk4,
                );
            }
            acc = x[0];
        }
        "sim_tick" => {
            let mut sc = paper_scenario(0.5);
            sc.duration = n as f64 * 1e-3;
            let mut c = pfc(default_options());
            let log = twmr_core::sim::simulate(&sc, &mut c).expect("runs");
            acc = log.state.last().map_or(0.0, |x| x[0]);
        }
        other => panic!("unknown workload {other}: tick, tick_update, mpc, rk4, sim_tick"),
    }
    println!("{what} {n} {acc}");
}
