//! What several integration tests build the same way.
#![allow(dead_code)]

use core::f64::consts::FRAC_PI_2;
use twmr_core::command::Trajectory;
use twmr_core::sim::{Scenario, SimConfig};
use twmr_core::{Plant, RobotParams};

/// `truth` balanced at rest with its arm horizontal (its equilibrium), then
/// following `command` for `duration` s, no events, the default simulation.
pub fn balanced(truth: RobotParams, command: Trajectory, duration: f64) -> Scenario {
    let (x0, _) = Plant::new(truth)
        .unwrap()
        .equilibrium(None, FRAC_PI_2)
        .unwrap();
    Scenario {
        params: truth,
        initial_state: x0,
        command,
        duration,
        events: vec![],
        config: SimConfig::default(),
    }
}

/// What a controller believes of `p`: the robot without its load.
pub fn without_load(p: RobotParams) -> RobotParams {
    RobotParams {
        load_mass: 0.0,
        ..p
    }
}
