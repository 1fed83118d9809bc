//! What the fuzz targets share: an allocation counter (the controller tick
//! must not allocate) and robots drawn from a plausible range.
#![allow(dead_code)]

use arbitrary::Arbitrary;
use twmr_core::RobotParams;

/// The allocation counter of twmr-core's tests (the controller tick must not
/// allocate): [`Counting`], installed by each target as its global
/// allocator, and [`count_allocations`].
#[path = "../../crates/twmr-core/tests/common/alloc.rs"]
mod alloc;
#[allow(unused_imports)] // scenario_sim counts nothing
pub use alloc::{count_allocations, Counting};

/// A factor in `[0.5, 2]` from a byte (`128` is about 1).
pub fn factor(b: u8) -> f64 {
    0.5 + 1.5 * f64::from(b) / 255.0
}

/// A robot in a plausible range: the reference robot with its main
/// dimensions, masses and motor limits each scaled by a factor in
/// `[0.5, 2]`, and a load of 0 to 10 kg.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub struct RobotSpec {
    pub scale: [u8; 10],
    pub load: u8,
}

impl RobotSpec {
    /// The robot (not validated: a combination may still be refused by the
    /// constructors, which is then the expected outcome).
    pub fn params(&self) -> RobotParams {
        let d = RobotParams::default();
        let s = self.scale.map(factor);
        RobotParams {
            wheel_radius: d.wheel_radius * s[0],
            tread: d.tread * s[1],
            body_mass: d.body_mass * s[2],
            body_com_height: d.body_com_height * s[3],
            arm_joint_height: d.arm_joint_height * s[4],
            arm_mass: d.arm_mass * s[5],
            load_distance: d.load_distance * s[6],
            wheel_gear_ratio: d.wheel_gear_ratio * s[7],
            wheel_torque_limit: d.wheel_torque_limit * s[8],
            arm_torque_limit: d.arm_torque_limit * s[9],
            load_mass: 10.0 * f64::from(self.load) / 255.0,
            ..d
        }
    }
}
