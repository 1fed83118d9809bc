//! # twmr-core
//!
//! Dynamics, observers and predictive functional control for a two-wheeled
//! mobile robot with an arm (a wheeled double inverted pendulum), after the
//! paper "Underactuated Control for Two-Wheeled Mobile Robot with an Arm Using
//! Torque Constraint Conditions and Disturbance Observer". Equation numbers
//! `(n)` in the docs refer to that paper.
//!
//! - [`params`]: the robot's physical parameters, validated.
//! - [`plant`]: the full nonlinear model (5)-(10) and its integrators.
//! - [`pfc`]: predictive functional control (18)-(36), gains precomputed in
//!   closed form per model update.
//! - [`constraints`]: the torque constraint conditions (37)-(40), (51).
//! - [`math`]: the one gate to `sin`, `cos`, `sqrt`, ... (for a later `no_std`
//!   build with `libm`).
//!
//! Pure Rust on fixed-size `nalgebra` types; no Python here (the bindings live
//! in `twmr-py`).
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod cascade;
pub mod command;
pub mod constraints;
pub mod control;
pub mod error;
pub mod math;
pub mod observers;
pub mod params;
pub mod pfc;
pub mod plant;
pub mod shared;
#[cfg(feature = "std")]
pub mod sim;

pub use error::CoreError;
pub use params::RobotParams;
pub use plant::{External, Integrator, Plant, State, Torque};
