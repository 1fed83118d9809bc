//! What several integration tests build the same way.
#![allow(dead_code)]

pub mod alloc;
pub mod samples;

use nalgebra::Vector4;
use twmr_core::command::Trajectory;
use twmr_core::sim::Scenario;
use twmr_core::{Plant, RobotParams, State};

/// `truth` balanced at rest with its arm horizontal (its equilibrium), then
/// following `command` for `duration` s, no events, the default simulation.
pub fn balanced(truth: RobotParams, command: Trajectory, duration: f64) -> Scenario {
    Scenario::balanced(truth, command, duration).unwrap()
}

/// What a controller believes of `p`: the robot without its load.
pub fn without_load(p: RobotParams) -> RobotParams {
    RobotParams {
        load_mass: 0.0,
        ..p
    }
}

/// A robot other than the reference one: heavier body, shorter arm, lighter
/// load.
pub fn other_robot() -> RobotParams {
    RobotParams {
        body_mass: 14.0,
        body_com_height: 0.3,
        arm_mass: 1.5,
        arm_com_length: 0.15,
        load_mass: 2.0,
        load_distance: 0.3,
        ..RobotParams::default()
    }
}

/// The plant of the reference robot (the default parameters).
pub fn reference() -> Plant {
    Plant::new(RobotParams::default()).unwrap()
}

/// The positions `q = [d, phi_v, theta_p, theta_a]` of a state.
pub fn q_of(x: &State) -> Vector4<f64> {
    Vector4::new(x[0], x[1], x[2], x[3])
}

/// The rates `q'` of a state.
pub fn qd_of(x: &State) -> Vector4<f64> {
    Vector4::new(x[4], x[5], x[6], x[7])
}
