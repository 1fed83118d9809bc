//! The traction bound of the force limit (`SharedOptions::traction_limit`):
//! with `mu_hat` set, every controller keeps `|f_d| <= mu_hat N_hat`, with
//! `N_hat` the weight of the robot it believes (its load estimate
//! included), on every tick of a closed loop that would ask for more.
//!
//! A 2 m step, not shaped (shaping would lower its acceleration to within
//! the bound too), on a robot with a 14 kg body and 2 kg unknown: unbounded,
//! the controllers ask for well over `0.2 N_hat`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use core::f64::consts::FRAC_PI_2;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shaping::ShapingOptions;
use twmr_core::shared::SharedOptions;
use twmr_core::sim::{simulate, Scenario, SimConfig};
use twmr_core::{Plant, RobotParams};

fn truth() -> RobotParams {
    RobotParams {
        body_mass: 14.0,
        body_inertia: [0.42, 0.42, 0.07],
        load_mass: 2.0,
        ..RobotParams::default()
    }
}

fn controllers(shared: SharedOptions) -> Vec<(&'static str, Box<dyn Controller>)> {
    let belief = RobotParams {
        load_mass: 0.0,
        ..truth()
    };
    vec![
        (
            "pfc",
            Box::new(
                PfcController::new(
                    belief,
                    PfcOptions {
                        shared,
                        ..PfcOptions::default()
                    },
                )
                .unwrap(),
            ),
        ),
        (
            "lqr",
            Box::new(
                LqrController::new(
                    belief,
                    LqrOptions {
                        shared,
                        ..LqrOptions::default()
                    },
                )
                .unwrap(),
            ),
        ),
        (
            "mpc",
            Box::new(
                MpcController::new(
                    belief,
                    MpcOptions {
                        shared,
                        ..MpcOptions::default()
                    },
                )
                .unwrap(),
            ),
        ),
        (
            "cascade",
            Box::new(
                CascadeController::new(
                    belief,
                    CascadeOptions {
                        shared,
                        ..CascadeOptions::default()
                    },
                )
                .unwrap(),
            ),
        ),
    ]
}

#[test]
fn the_wheel_force_stays_within_the_traction_bound() {
    let p = truth();
    let (x0, _) = Plant::new(p).unwrap().equilibrium(None, FRAC_PI_2).unwrap();
    let sc = Scenario {
        params: p,
        initial_state: x0,
        command: Trajectory::Step {
            start: 0.5,
            distance: 2.0,
        },
        duration: 3.0,
        events: vec![],
        config: SimConfig::default(),
    };
    let mu = 0.2;
    let raw = SharedOptions {
        shaping: ShapingOptions {
            enabled: false,
            ..ShapingOptions::default()
        },
        ..SharedOptions::default()
    };
    let bounded = SharedOptions {
        traction_limit: mu,
        ..raw
    };
    for ((name, mut free), (_, mut held)) in controllers(raw).into_iter().zip(controllers(bounded))
    {
        let free_log = simulate(&sc, free.as_mut()).unwrap();
        let log = simulate(&sc, held.as_mut()).unwrap();
        let mut peak_free: f64 = 0.0;
        for i in &free_log.info {
            peak_free = peak_free.max(i.f_d.abs());
        }
        let mut peak: f64 = 0.0;
        for i in &log.info {
            // N_hat: the believed robot's weight, its load estimate included.
            let n_hat = (p.body_mass + p.arm_mass + i.load_mass + 2.0 * p.wheel_mass) * p.gravity;
            assert!(
                i.f_d.abs() <= mu * n_hat * (1.0 + 1e-12),
                "{name}: {} > {}",
                i.f_d,
                mu * n_hat
            );
            peak = peak.max(i.f_d.abs() / (mu * n_hat));
        }
        let n0 = (p.body_mass + p.arm_mass + 2.0 * p.wheel_mass) * p.gravity;
        assert!(
            peak_free > 1.2 * mu * n0,
            "{name}: the unbounded run must ask for more: {peak_free}"
        );
        assert!(peak > 0.99, "{name}: the bound must be reached: {peak}");
    }
}
