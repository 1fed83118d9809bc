//! What every controller shares: the [`Controller`] interface, the per-tick
//! record of internal signals, the fault status, and the split of the
//! translational force and the yaw torque into wheel torques (eq. 11).

use crate::attitude::ImuSample;
use crate::command::Trajectory;
use crate::plant::{State, Torque};
use crate::shaping::ShapingReport;

/// `[(name, value)]` of the fields `$f` of `$s`, in the order given.
macro_rules! named_fields {
    ($s:expr; $($f:ident),+ $(,)?) => {
        [$((stringify!($f), $s.$f)),+]
    };
}

/// Internal signals of one tick, for logging (`NaN` where a controller has no
/// such signal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickInfo {
    /// `d^cmd` (m).
    pub d_cmd: f64,
    /// `theta_p^cmd`, eq. (49) (rad).
    pub theta_p_cmd: f64,
    /// `f_d` applied, eq. (11) (N).
    pub f_d: f64,
    /// `u_pfc` before the constraint conditions (rad/s^2).
    pub u_pfc: f64,
    /// `u~_pfc` after them (rad/s^2).
    pub u_limited: f64,
    /// SPADO's estimate `tau_s^dis`, eq. (17) (N m).
    pub tau_s: f64,
    /// `a1` used by the model this tick (N m).
    pub a1: f64,
    /// `b1` used by the model this tick (N m).
    pub b1: f64,
    /// The load mass the controller believes (kg).
    pub load_mass: f64,
    /// The position `d` the tick acted on (m): measured, or corrected by
    /// slip detection and dead reckoning ([`crate::monitor`]).
    pub d: f64,
    /// The pitch `theta_p` the tick acted on (rad): measured, or the
    /// attitude estimate of a tick given raw IMU channels
    /// ([`crate::attitude`]).
    pub theta_p: f64,
    /// The attitude estimator's gyro-bias estimate (rad/s); 0 for a tick
    /// given a measured pitch (nothing estimated).
    pub gyro_bias: f64,
}

impl Default for TickInfo {
    fn default() -> Self {
        Self {
            d_cmd: f64::NAN,
            theta_p_cmd: f64::NAN,
            f_d: f64::NAN,
            u_pfc: f64::NAN,
            u_limited: f64::NAN,
            tau_s: f64::NAN,
            a1: f64::NAN,
            b1: f64::NAN,
            load_mass: f64::NAN,
            d: f64::NAN,
            theta_p: f64::NAN,
            gyro_bias: f64::NAN,
        }
    }
}

impl TickInfo {
    /// Every signal with its field's name, in the fields' order (for the
    /// bindings' dicts and logs).
    pub fn signals(&self) -> [(&'static str, f64); 12] {
        named_fields!(self; d_cmd, theta_p_cmd, f_d, u_pfc, u_limited, tau_s, a1, b1, load_mass,
            d, theta_p, gyro_bias)
    }
}

/// Fault flags, latched until [`Controller::reset`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Status {
    /// A measurement (or the tick time) had a non-finite entry; the tick
    /// output the fallback torque (the last good torque for a bounded number
    /// of ticks, then zero).
    pub bad_measurement: bool,
    /// An internal computation became non-finite; the tick output the
    /// fallback torque.
    pub numerical_fault: bool,
    /// A model update (new gains) failed; the previous gains were kept.
    pub model_update_failed: bool,
    /// [`Controller::tick`] was called before [`Controller::reset`]: there is
    /// no command and no observer state to act on, so the tick output zero
    /// torque.
    pub not_reset: bool,
    /// Every channel repeated for [`crate::monitor::MonitorOptions::stale_ticks`]
    /// ticks ([`crate::monitor`]).
    pub frozen: bool,
    /// The pitch and its rate repeated while the encoders changed.
    pub imu_stale: bool,
    /// The encoders repeated with zero rates while the body rotated.
    pub encoders_stale: bool,
    /// A wheel slipped ([`crate::monitor::MonitorOptions::slip_speed`]).
    pub wheel_slip: bool,
}

impl Status {
    /// `true` if any fault is latched.
    pub fn any(&self) -> bool {
        self.flags().iter().any(|&(_, on)| on)
    }

    /// Every flag with its field's name, in the fields' order (for the
    /// bindings' dicts and logs).
    pub fn flags(&self) -> [(&'static str, bool); 8] {
        named_fields!(self; bad_measurement, numerical_fault, model_update_failed, not_reset,
            frozen, imu_stale, encoders_stale, wheel_slip)
    }
}

/// A controller stepped at a fixed sampling period.
pub trait Controller {
    /// Start a run: forget all internal state and follow `command` from the
    /// robot's `initial` state.
    fn reset(&mut self, command: &Trajectory, initial: &State);
    /// One tick at time `t` (s) from the measured state; returns motor torques
    /// within the limits (N m), finite in every case. Never panics and does not
    /// allocate (one exception: the MPC with its optional Clarabel solver,
    /// `std` only, allocates in the solver). Every controller of this crate
    /// runs the one tick of [`crate::balancer::Balancer`].
    fn tick(&mut self, t: f64, measured: &State) -> Torque;
    /// One tick at time `t` (s) from the encoders and an IMU's raw channels:
    /// the controller estimates the pitch and its rate itself
    /// ([`crate::attitude`]), compensated for its own acceleration.
    ///
    /// `encoders` holds the channels a robot's encoders give, in the state's
    /// places: `[R_w (alpha_r + alpha_l) / 2, phi_v, -, theta_a,` and their
    /// rates`]`, where `alpha_r`, `alpha_l` are the wheel angles relative to
    /// the body (rad), so the first entry is the wheels' travel relative to
    /// the body (m). The pitch entries (2 and 6) are not read: the
    /// controller adds `R_w theta_p` and `R_w theta_p'` of its estimate to
    /// make `d` and `d'` (eq. 1). Otherwise as [`Controller::tick`].
    fn tick_imu(&mut self, t: f64, encoders: &State, imu: &ImuSample) -> Torque;
    /// The internal signals of the last tick.
    fn info(&self) -> TickInfo;
    /// Latched faults.
    fn status(&self) -> Status;
    /// The sampling period (s).
    fn ts(&self) -> f64;
    /// What command shaping did to the command of the last reset
    /// ([`crate::shaping`]); a controller without shaping reports the
    /// default (feasible, not applied).
    fn shaping(&self) -> ShapingReport {
        ShapingReport::default()
    }
}

/// Split the translational force `f_d` (N, eq. 11) and the yaw generalized
/// torque (N m, the `phi_v` row of `E tau`, eq. 9) into wheel motor torques.
///
/// `f_d = (n_w / R_w)(tau_r + tau_l)` and
/// `tau_yaw = (L_t n_w / (2 R_w))(tau_r - tau_l)`. Balance comes first: `f_d`
/// is clamped to `+-2 n_w tau_limit / R_w` (eq. 37), and the yaw command gets
/// the torque that is left, so both wheel torques stay within
/// `+-tau_limit`. Non-finite inputs count as zero.
pub fn wheel_torques(
    f_d: f64,
    tau_yaw: f64,
    wheel_radius: f64,
    tread: f64,
    gear: f64,
    tau_limit: f64,
) -> (f64, f64) {
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    let sum_lim = 2.0 * tau_limit;
    let sum = clamp(finite(f_d) * wheel_radius / gear, sum_lim);
    let diff_lim = sum_lim - sum.abs();
    let diff = clamp(
        finite(tau_yaw) * 2.0 * wheel_radius / (tread * gear),
        diff_lim,
    );
    let r = clamp(0.5 * (sum + diff), tau_limit);
    let l = clamp(0.5 * (sum - diff), tau_limit);
    (r, l)
}

/// Clamp to `[-lim, lim]`, with `NaN` mapped to 0 (`f64::clamp` would pass it
/// through, and `min`/`max` would turn it into a bound).
#[inline]
pub fn clamp(x: f64, lim: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else if x > lim {
        lim
    } else if x < -lim {
        -lim
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_split_inverts_equation_11_and_keeps_limits() {
        let (r, l) = wheel_torques(100.0, 2.0, 0.1, 0.4, 20.0, 1.25);
        assert!((20.0 / 0.1 * (r + l) - 100.0).abs() < 1e-12);
        assert!((0.4 * 20.0 / 0.2 * (r - l) - 2.0).abs() < 1e-12);
        for f in [-1e4, -500.0, 0.0, 499.0, 1e4, f64::NAN, f64::INFINITY] {
            for y in [-1e3, -5.0, 0.0, 5.0, 1e3, f64::NAN] {
                let (r, l) = wheel_torques(f, y, 0.1, 0.4, 20.0, 1.25);
                assert!(r.abs() <= 1.25 && l.abs() <= 1.25, "{f} {y}: {r} {l}");
            }
        }
        // Balance has priority: at the force limit, no torque is left for yaw.
        let (r, l) = wheel_torques(500.0, 50.0, 0.1, 0.4, 20.0, 1.25);
        assert_eq!((r, l), (1.25, 1.25));
    }
}

/// Nominal inertias, eq. (12): the diagonal and `m_n31` of the inertia matrix
/// of a model robot at one posture (paper section III-E: `theta_p = 0`,
/// `theta_a = 90` degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalInertias {
    /// `m_n11` (kg).
    pub m11: f64,
    /// `m_n22` (kg m^2).
    pub m22: f64,
    /// `m_n31` (kg m).
    pub m31: f64,
    /// `m_n33` (kg m^2).
    pub m33: f64,
    /// `m_n44` (kg m^2).
    pub m44: f64,
}

impl NominalInertias {
    /// The entries of `M(q)` of `plant` at `theta_p`, `theta_a` (rad).
    pub fn from_plant(plant: &crate::plant::Plant, theta_p: f64, theta_a: f64) -> Self {
        let m = plant.mass_matrix(&nalgebra::Vector4::new(0.0, 0.0, theta_p, theta_a));
        Self {
            m11: m[(0, 0)],
            m22: m[(1, 1)],
            m31: m[(2, 0)],
            m33: m[(2, 2)],
            m44: m[(3, 3)],
        }
    }

    /// At the paper's posture, `theta_p = 0`, `theta_a = pi/2` (section III-E).
    pub fn paper_posture(plant: &crate::plant::Plant) -> Self {
        Self::from_plant(plant, 0.0, core::f64::consts::FRAC_PI_2)
    }

    /// `R_w m_n11 + m_n31` (kg m), the denominator of (21), (22), (24), (49).
    pub fn den(&self, wheel_radius: f64) -> f64 {
        wheel_radius * self.m11 + self.m31
    }
}
