//! Predictive functional control, paper section III-B, eq. (18)-(36).
//!
//! - [`gains`]: the internal model (18)-(24) and the gains precomputed in
//!   closed form per model update (A_M^h, G_p, G_F^+).
//! - [`controller`]: [`PfcController`], the whole proposed method of Fig. 2:
//!   SPADO, PFC, the torque constraint conditions, the RTOB and the arm and
//!   yaw DOB + PD.

pub mod controller;
pub mod gains;

pub use controller::*;
pub use gains::*;
