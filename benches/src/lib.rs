//! Fixtures shared by the criterion benches (`benches/benches`) and the
//! instruction-count binary (`src/bin/tick_count.rs`): the paper scenario,
//! the controllers as configured in the targets of `BENCHMARKS.md`, and a
//! recorded closed-loop trajectory to tick along.
//!
//! Everything here panics on error: these are measurement programs, not
//! library code.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use core::f64::consts::FRAC_PI_2;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shared::LoadEstimation;
use twmr_core::sim::{simulate, Scenario, SimConfig};
use twmr_core::{Plant, RobotParams, State};

/// The paper scenario (IV-B): the real robot holds the 3 kg load, balanced at
/// rest, the trapezoid (50) starts after `hold` seconds and runs 20 s.
pub fn paper_scenario(hold: f64) -> Scenario {
    let truth = RobotParams::default();
    let (x0, _) = Plant::new(truth)
        .expect("reference robot")
        .equilibrium(None, FRAC_PI_2)
        .expect("equilibrium");
    Scenario {
        params: truth,
        initial_state: x0,
        command: Trajectory::paper(hold),
        duration: 20.0 + hold,
        events: vec![],
        config: SimConfig::default(),
    }
}

/// What the controller believes a priori: the reference robot without load.
pub fn belief() -> RobotParams {
    RobotParams {
        load_mass: 0.0,
        ..RobotParams::default()
    }
}

/// The default PFC (no model update after the latch at the motion start).
pub fn pfc(opts: PfcOptions) -> PfcController {
    PfcController::new(belief(), opts).expect("valid PFC")
}

/// The default options.
pub fn default_options() -> PfcOptions {
    PfcOptions::default()
}

/// The default PFC with a model update every tick: the RTOB's `a1`, `b1`
/// (and, with `update_inertias`, the load's nominal inertias) go into the
/// model and the gains are recomputed in closed form each tick.
pub fn update_every_tick(update_inertias: bool) -> PfcOptions {
    let mut o = PfcOptions::default();
    o.shared.load_estimation = LoadEstimation::Continuous {
        period: 1,
        update_inertias,
    };
    o
}

/// The cascade PI/PD baseline.
pub fn cascade() -> CascadeController {
    CascadeController::new(belief(), CascadeOptions::default()).expect("valid cascade")
}

/// A recorded closed-loop run of the default PFC on the paper scenario:
/// times and true states, one per tick.
pub struct Recording {
    /// The command the run followed.
    pub command: Trajectory,
    /// Tick times (s).
    pub t: Vec<f64>,
    /// States at the tick times.
    pub x: Vec<State>,
}

/// Record the paper scenario (1 s hold) with the default PFC.
pub fn record() -> Recording {
    let sc = paper_scenario(1.0);
    let mut c = pfc(default_options());
    let log = simulate(&sc, &mut c).expect("paper scenario runs");
    assert!(log.fall_time.is_none(), "the default PFC does not fall");
    Recording {
        command: sc.command,
        t: log.t,
        x: log.state,
    }
}

/// A controller reset for `rec` and ticked along it up to tick `from`, so
/// that its observers are in the state of the run at that point (and the
/// load latched when `from` is past the hold).
pub fn warmed_up<C: Controller>(mut c: C, rec: &Recording, from: usize) -> C {
    c.reset(&rec.command, &rec.x[0]);
    for k in 0..from {
        c.tick(rec.t[k], &rec.x[k]);
    }
    c
}
