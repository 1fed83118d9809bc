//! The closed loop on the paper scenario (IV-B): what the controllers must do,
//! and what the paper's printed design does instead.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::Controller;
use twmr_core::pfc::{spectral_radius, OffsetFree, PfcController, PfcOptions};
use twmr_core::shared::LoadEstimation;
use twmr_core::sim::{simulate, Scenario, SimLog};
use twmr_core::RobotParams;

/// The robot holds the 3 kg load, balanced at rest (leaning back 18.7 deg),
/// when the trapezoid (50) starts after a 1 s hold; the controller's model has
/// no load.
fn paper_scenario() -> Scenario {
    common::balanced(RobotParams::default(), Trajectory::paper(1.0), 21.0)
}

fn belief() -> RobotParams {
    common::without_load(RobotParams::default())
}

struct Metrics {
    rms: f64,
    max: f64,
    last: f64,
    pitch: (f64, f64),
}

fn metrics(log: &SimLog) -> Metrics {
    let n = log.t.len();
    let e: Vec<f64> = (0..n)
        .map(|i| log.state[i][0] - log.info[i].d_cmd)
        .collect();
    let pitch = log.state.iter().map(|x| x[2].to_degrees());
    Metrics {
        rms: (e.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt(),
        max: e.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        last: e[n - 1].abs(),
        pitch: pitch.fold((f64::MAX, f64::MIN), |(lo, hi), p| (lo.min(p), hi.max(p))),
    }
}

/// Every tick's torques are finite and within the motor limits (eq. 37 for
/// the wheels), whatever the controller and its constraint mode.
fn assert_torques_within_limits(log: &SimLog, what: &str) {
    let p = RobotParams::default();
    for (i, tau) in log.tau.iter().enumerate() {
        assert!(
            tau.iter().all(|v| v.is_finite()),
            "{what}: non-finite at tick {i}"
        );
        assert!(
            tau[0].abs() <= p.wheel_torque_limit && tau[1].abs() <= p.wheel_torque_limit,
            "{what}: wheel torque {tau} at tick {i}"
        );
        assert!(
            tau[2].abs() <= p.arm_torque_limit,
            "{what}: arm torque at tick {i}"
        );
    }
}

/// `c` runs the paper scenario without falling, within the limits, and
/// tracks the command (the paper's targets: RMS error <= 0.10 m, final <= 0.02 m).
fn assert_tracks_the_paper_command(c: &mut dyn Controller, what: &str) -> SimLog {
    let log = simulate(&paper_scenario(), c).unwrap();
    let m = metrics(&log);
    assert_eq!(log.fall_time, None, "{what}");
    assert!(m.rms <= 0.10, "{what}: rms {}", m.rms);
    assert!(m.last <= 0.02, "{what}: final {}", m.last);
    assert_torques_within_limits(&log, what);
    log
}

/// The default PFC finds the load and tracks the whole trapezoid (the targets:
/// RMS error <= 0.10 m, final <= 0.02 m, never falls).
#[test]
fn default_pfc_tracks_the_paper_command_with_the_load_unknown() {
    let mut c = PfcController::new(belief(), PfcOptions::default()).unwrap();
    let log = assert_tracks_the_paper_command(&mut c, "default");
    assert_eq!(log.t.len(), 21_000);
    // The load it believes at the end came from the RTOB, not from us.
    let believed = log.info.last().unwrap().load_mass;
    assert!((believed - 3.0).abs() < 0.3, "believed load {believed} kg");
    assert!(!log.status.any());
}

/// Under every constraint mode, and for the cascade, the applied torques stay
/// within the limits at every tick.
#[test]
fn torques_within_limits_under_every_mode() {
    let sc = paper_scenario();
    for mode in ConstraintMode::ALL {
        let opts = PfcOptions {
            constraint: mode,
            ..PfcOptions::default()
        };
        let log = simulate(&sc, &mut PfcController::new(belief(), opts).unwrap()).unwrap();
        assert_torques_within_limits(&log, mode.name());
    }
    let log = simulate(
        &sc,
        &mut PfcController::new(belief(), PfcOptions::paper()).unwrap(),
    )
    .unwrap();
    assert_torques_within_limits(&log, "paper preset");
    let mut c = CascadeController::new(belief(), CascadeOptions::default()).unwrap();
    assert_torques_within_limits(&simulate(&sc, &mut c).unwrap(), "cascade");
}

/// The design as printed (n_h = 3, T_CLRT = 0.2 s, B3 of (45), no preview)
/// is linearly unstable: the internal model under the PFC law has a pole
/// outside the unit circle (1.0017 per tick in docs/model.md), and in the
/// nonlinear simulation the robot falls. This test documents a defect of the
/// paper, not of the implementation: it fails if the printed design ever
/// balances.
#[test]
fn the_printed_design_is_unstable_and_falls() {
    let mut c = PfcController::new(RobotParams::default(), PfcOptions::paper()).unwrap();
    c.reset(&Trajectory::Hold, &paper_scenario().initial_state);
    let g = c.gains_in_use();
    let model = twmr_core::pfc::InternalModel {
        a1: c.shared().a1_b1().0,
        den: c.shared().model_nominal().den(0.1),
        b3: twmr_core::shared::B3Source::Linearized.b3(c.shared().model_nominal(), 0.1, 1e-3),
        b4: 1e-3,
        e3: 0.0,
    };
    let d = model.discretize(1e-3).unwrap();
    let rho = spectral_radius(&g.closed_loop_matrix(&d.a(), &d.b())).unwrap();
    assert!(rho > 1.0, "spectral radius {rho}");
    let log = simulate(
        &paper_scenario(),
        &mut PfcController::new(belief(), PfcOptions::paper()).unwrap(),
    )
    .unwrap();
    assert!(log.fall_time.is_some(), "the printed design balanced");
}

/// The cascade PI/PD with the Table II gains stays up but oscillates with a
/// large position error (the paper: "significant translational position error
/// and oscillatory responses", pitch -50 to 40 deg); the PFC's error is an
/// order of magnitude smaller.
#[test]
fn cascade_oscillates_with_large_error() {
    let sc = paper_scenario();
    let casc = metrics(
        &simulate(
            &sc,
            &mut CascadeController::new(belief(), CascadeOptions::default()).unwrap(),
        )
        .unwrap(),
    );
    let pfc = metrics(
        &simulate(
            &sc,
            &mut PfcController::new(belief(), PfcOptions::default()).unwrap(),
        )
        .unwrap(),
    );
    println!(
        "cascade: rms {:.3} m, max {:.3} m, pitch {:.1}..{:.1} deg; pfc: rms {:.4} m, pitch {:.1}..{:.1} deg",
        casc.rms, casc.max, casc.pitch.0, casc.pitch.1, pfc.rms, pfc.pitch.0, pfc.pitch.1
    );
    assert!(casc.max > 1.0, "cascade max error {}", casc.max);
    assert!(casc.rms > 10.0 * pfc.rms);
    assert!(casc.pitch.1 - casc.pitch.0 > pfc.pitch.1 - pfc.pitch.0);
}

/// Estimating the load matters (docs/model.md, section 3): with the load
/// unknown and no estimation, the design without the `B3` margin falls
/// during the hold, and the design without integral action (with the
/// margin, [`PfcOptions::ideal`]) stays up but misses the final position
/// target (its `b1` is wrong, so it trades position for pitch). The
/// offset-free PFC's disturbance state
/// ([`PfcOptions::offset_free`]) absorbs the wrong `b1` as an unmodelled
/// `E3` (24), so it ends on the target even without load estimation.
#[test]
fn without_load_estimation_it_falls_or_misses_the_target() {
    let no_estimation = |b3_scale: f64, offset_free: OffsetFree| PfcOptions {
        b3_scale,
        shared: twmr_core::shared::SharedOptions {
            load_estimation: LoadEstimation::Off,
            ..twmr_core::shared::SharedOptions::ideal()
        },
        ..if offset_free == OffsetFree::Off {
            PfcOptions::ideal()
        } else {
            PfcOptions::offset_free()
        }
    };
    let run = |b3_scale, offset_free| {
        let opts = no_estimation(b3_scale, offset_free);
        simulate(
            &paper_scenario(),
            &mut PfcController::new(belief(), opts).unwrap(),
        )
        .unwrap()
    };
    let log = run(1.0, OffsetFree::Off);
    assert!(log.fall_time.is_some_and(|t| t < 1.0));
    let log = run(1.15, OffsetFree::Off);
    assert_eq!(log.fall_time, None);
    let last = metrics(&log).last;
    assert!(last > 0.05, "final error {last}");
    let log = run(1.15, OffsetFree::Disturbance);
    assert_eq!(log.fall_time, None);
    let last = metrics(&log).last;
    assert!(last < 0.02, "offset-free, final error {last}");
}

/// The simulator is deterministic: the same scenario twice gives the same log
/// to the bit; and a physics step that does not divide the period is refused.
#[test]
fn simulation_is_deterministic_and_validated() {
    let mut sc = paper_scenario();
    sc.duration = 2.0;
    let run = || {
        simulate(
            &sc,
            &mut PfcController::new(belief(), PfcOptions::default()).unwrap(),
        )
        .unwrap()
    };
    assert_eq!(run(), run());
    sc.config.physics_dt = 3e-4;
    assert!(simulate(
        &sc,
        &mut PfcController::new(belief(), PfcOptions::default()).unwrap()
    )
    .is_err());
}

/// The LQR baseline (same model, SPADO and load estimation as the PFC) tracks
/// the paper command too, within the limits, with its integral action
/// bringing the final error down.
#[test]
fn lqr_baseline_tracks_the_paper_command() {
    use twmr_core::lqr::{LqrController, LqrOptions};
    let mut c = LqrController::new(belief(), LqrOptions::default()).unwrap();
    let log = assert_tracks_the_paper_command(&mut c, "lqr");
    assert!(!log.status.any());
}

/// The interrupt check comes within the substeps of a tick, not only
/// between ticks: at 10^4 substeps a tick (the most allowed) it is called
/// once per `INTERRUPT_INTERVAL` ticks and substeps, and a stop asked at the
/// first call ends the run there. (It used to be polled every 4096 ticks:
/// 4 x 10^7 RK4 steps, 10-18 s, between two checks at this substep count.)
#[test]
fn interrupt_is_checked_within_the_substeps_of_a_tick() {
    use twmr_core::sim::{simulate_with, INTERRUPT_INTERVAL, MAX_SUBSTEPS};
    let mut sc = paper_scenario();
    let mut c = PfcController::new(belief(), PfcOptions::default()).unwrap();
    sc.config.physics_dt = c.ts() / MAX_SUBSTEPS as f64;
    sc.duration = 3.0 * c.ts();
    let mut calls = 0usize;
    simulate_with(&sc, &mut c, &mut || {
        calls += 1;
        false
    })
    .unwrap();
    // 3 ticks and 3 x 10^4 substeps of work.
    assert_eq!(calls, 3 * (MAX_SUBSTEPS + 1) / INTERRUPT_INTERVAL);
    let mut calls = 0usize;
    let r = simulate_with(&sc, &mut c, &mut || {
        calls += 1;
        true
    });
    assert_eq!(r, Err(twmr_core::CoreError::Interrupted));
    assert_eq!(calls, 1);
}
