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
//! - [`observers`]: SPADO (15)-(17), RTOB (41)-(44), DOB + PD (47)-(48).
//! - [`pfc`]: predictive functional control (18)-(36): gains in closed form
//!   per model update, and [`pfc::PfcController`], the proposed method.
//! - [`constraints`]: the torque constraint conditions (37)-(40), (51).
//! - [`cascade`]: the conventional cascade PI/PD of Fig. 6.
//! - [`lqr`], [`mpc`]: stronger baselines than the paper's (not in it):
//!   discrete LQR with integral action, and constrained linear MPC solved by
//!   a dense active-set QP ([`mpc::qp`], fixed-size, no heap; Clarabel as an
//!   option with `std`), both on the PFC's model with its SPADO.
//! - [`shared`]: what both methods share (observers, load estimation, arm
//!   and yaw loops); [`control`]: the [`control::Controller`] interface;
//!   [`balancer`]: the one tick every controller runs, around its
//!   [`balancer::PitchLaw`].
//! - [`attitude`]: the pitch from an IMU's raw gyro and accelerometer
//!   channels, compensated for the robot's own acceleration (not in the
//!   paper).
//! - [`options`]: the controllers' options by name (one table per
//!   controller, as [`params`] has for the parameters), and the names of
//!   every enumerated option ([`options::Named`]).
//! - [`command`]: command trajectories, (50); [`shaping`]: any command
//!   made feasible for the robot the controller believes (not in the paper).
//! - [`wire`]: the wire form of a scenario, a command and an event (their
//!   field names, once), read through a binding's [`wire::Record`].
//! - [`sim`]: the closed-loop simulator (needs the heap; `std` feature).
//! - [`math`]: the one gate to `sin`, `cos`, `sqrt`, ... (the platform's with
//!   `std`, the `libm` crate's without).
//!
//! Pure Rust on fixed-size `nalgebra` types; no Python here (the bindings live
//! in `twmr-py`, the C ABI in `twmr-ffi`).
//!
//! ## Features
//! - `std` (default): the simulator, TOML configuration, sampled commands on
//!   the heap ([`command::Trajectory::samples`], an `Arc`) and the MPC's
//!   Clarabel solver option (it needs the heap).
//! - Without it (`default-features = false`) the crate is `#![no_std]` and
//!   does not use `alloc`: params, plant, observers, PFC gains and
//!   controller, constraints, cascade, LQR, the MPC with its active-set QP,
//!   and sampled commands in caller storage ([`command::fit_knots`],
//!   [`command::Trajectory::from_knots`]) build for a microcontroller
//!   (checked in CI by `crates/twmr-nostd-check`, a `#![no_std]` binary with
//!   `panic = "abort"` and its own panic handler).
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod attitude;
pub mod balancer;
pub mod cascade;
pub mod command;
pub mod constraints;
pub mod control;
pub mod error;
pub mod lqr;
pub mod math;
pub mod monitor;
pub mod mpc;
pub mod observers;
pub mod options;
pub mod params;
pub mod pfc;
pub mod plant;
pub mod shaping;
pub mod shared;
#[cfg(feature = "std")]
pub mod sim;
pub mod slip;
#[cfg(feature = "std")]
pub mod wire;

pub use error::CoreError;
pub use params::RobotParams;
pub use plant::{External, Integrator, Plant, State, Torque};
