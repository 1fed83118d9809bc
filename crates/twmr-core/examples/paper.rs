//! Run the paper scenario (IV-B) with the default PFC and the cascade PI/PD and
//! print the headline metrics: `cargo run --release --example paper`.

use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::sim::{simulate, Scenario, SimLog};
use twmr_core::{CoreError, RobotParams};

fn report(name: &str, log: &SimLog) {
    let n = log.t.len();
    let (mut se, mut max_e, mut pmin, mut pmax, mut tmax) =
        (0.0f64, 0.0f64, f64::MAX, f64::MIN, 0.0f64);
    for i in 0..n {
        let e = log.state[i][0] - log.info[i].d_cmd;
        se += e * e;
        max_e = max_e.max(e.abs());
        pmin = pmin.min(log.state[i][2].to_degrees());
        pmax = pmax.max(log.state[i][2].to_degrees());
        tmax = tmax.max(log.tau[i][0].abs()).max(log.tau[i][1].abs());
    }
    let fin = (log.state[n - 1][0] - log.info[n - 1].d_cmd).abs();
    println!(
        "{name:<28} rms {:.4} m  max {:.4} m  final {:.4} m  pitch {:.1}..{:.1} deg  |tau| {:.3}  fell {:?}  load {:.3}",
        (se / n as f64).sqrt(), max_e, fin, pmin, pmax, tmax, log.fall_time, log.info[n - 1].load_mass
    );
}

fn main() -> Result<(), CoreError> {
    let truth = RobotParams::default();
    let belief = RobotParams {
        load_mass: 0.0,
        ..truth
    };
    let hold = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.0);
    let sc = Scenario::balanced(truth, Trajectory::paper(hold), 20.0 + hold)?;
    let t0 = std::time::Instant::now();
    let mut pfc = PfcController::new(belief, PfcOptions::default())?;
    let log = simulate(&sc, &mut pfc)?;
    println!("({:?} wall)", t0.elapsed());
    report("pfc default", &log);
    let mut known = PfcController::new(truth, PfcOptions::default())?;
    report("pfc, load known", &simulate(&sc, &mut known)?);
    let mut paper = PfcController::new(belief, PfcOptions::paper())?;
    report("pfc as printed", &simulate(&sc, &mut paper)?);
    let mut casc = CascadeController::new(belief, CascadeOptions::default())?;
    report("cascade", &simulate(&sc, &mut casc)?);
    let _ = pfc.status();
    Ok(())
}
