//! Command trajectories for the translational position `d` (and yaw).
//!
//! The paper's command (50) is the position of a trapezoidal velocity profile:
//! accelerate at 1.5 m/s^2 for 5 s, cruise at 7.5 m/s for 5 s, decelerate for
//! 5 s, and stand at 75 m. Here a trajectory may start after a hold phase
//! (`start`, s), during which the command stays at its initial value; the
//! paper scenario uses it to let the observers settle (documented there).

use crate::error::{ensure, CoreError};

/// Position, velocity and acceleration of the command at one instant
/// (m, m/s, m/s^2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CommandSample {
    /// `d^cmd` (m).
    pub d: f64,
    /// `d'^cmd` (m/s).
    pub d_dot: f64,
    /// `d''^cmd` (m/s^2).
    pub d_ddot: f64,
    /// `phi_v^cmd` (rad); zero in the paper, eq. (48).
    pub phi: f64,
}

/// A command for `d` (the yaw command is zero, eq. 48).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trajectory {
    /// Stand still at `d = 0`.
    Hold,
    /// A step to `distance` (m) at `start` (s).
    Step {
        /// Step time (s).
        start: f64,
        /// Target (m).
        distance: f64,
    },
    /// A trapezoidal velocity profile, eq. (50) with the defaults of
    /// [`Trajectory::paper`]: accelerate at `accel` (m/s^2) for `t_accel`,
    /// cruise for `t_cruise`, decelerate at `accel` for `t_accel`, then stand.
    Trapezoid {
        /// Start of the motion (s); the command is 0 before it.
        start: f64,
        /// Acceleration (m/s^2).
        accel: f64,
        /// Duration of the acceleration and deceleration phases (s).
        t_accel: f64,
        /// Duration of the cruise (s).
        t_cruise: f64,
    },
}

impl Trajectory {
    /// The paper's command (50), starting at `start` (s).
    pub const fn paper(start: f64) -> Self {
        Self::Trapezoid {
            start,
            accel: 1.5,
            t_accel: 5.0,
            t_cruise: 5.0,
        }
    }

    /// Check the parameters.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for a non-finite value, a negative
    /// duration or start.
    pub fn validate(&self) -> Result<(), CoreError> {
        match *self {
            Self::Hold => Ok(()),
            Self::Step { start, distance } => {
                ensure("start", start, start >= 0.0, "a finite time >= 0 s")?;
                ensure("distance", distance, true, "a finite distance")
            }
            Self::Trapezoid {
                start,
                accel,
                t_accel,
                t_cruise,
            } => {
                ensure("start", start, start >= 0.0, "a finite time >= 0 s")?;
                ensure("accel", accel, true, "a finite acceleration")?;
                ensure(
                    "t_accel",
                    t_accel,
                    t_accel >= 0.0,
                    "a finite duration >= 0 s",
                )?;
                ensure(
                    "t_cruise",
                    t_cruise,
                    t_cruise >= 0.0,
                    "a finite duration >= 0 s",
                )
            }
        }
    }

    /// When the motion starts (s); `None` for [`Trajectory::Hold`].
    pub fn start(&self) -> Option<f64> {
        match *self {
            Self::Hold => None,
            Self::Step { start, .. } | Self::Trapezoid { start, .. } => Some(start),
        }
    }

    /// The command at time `t` (s).
    pub fn sample(&self, t: f64) -> CommandSample {
        match *self {
            Self::Hold => CommandSample::default(),
            Self::Step { start, distance } => CommandSample {
                d: if t >= start { distance } else { 0.0 },
                ..CommandSample::default()
            },
            Self::Trapezoid {
                start,
                accel: a,
                t_accel: ta,
                t_cruise: tc,
            } => {
                let tau = t - start;
                let v_max = a * ta;
                let d_acc = 0.5 * a * ta * ta;
                let (d, d_dot, d_ddot) = if tau <= 0.0 {
                    (0.0, 0.0, 0.0)
                } else if tau <= ta {
                    (0.5 * a * tau * tau, a * tau, a)
                } else if tau <= ta + tc {
                    (d_acc + v_max * (tau - ta), v_max, 0.0)
                } else if tau <= 2.0 * ta + tc {
                    let s = tau - ta - tc;
                    (
                        d_acc + v_max * tc + v_max * s - 0.5 * a * s * s,
                        v_max - a * s,
                        -a,
                    )
                } else {
                    (2.0 * d_acc + v_max * tc, 0.0, 0.0)
                };
                CommandSample {
                    d,
                    d_dot,
                    d_ddot,
                    phi: 0.0,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_is_equation_50() {
        // (50): 0.75 t^2, 7.5 t - 18.75, -0.75 t^2 + 22.5 t - 93.75, 75.
        let c = Trajectory::paper(0.0);
        for i in 0..=2000 {
            let t = f64::from(i) * 0.01;
            let d50 = if t <= 5.0 {
                0.75 * t * t
            } else if t <= 10.0 {
                7.5 * t - 18.75
            } else if t <= 15.0 {
                -0.75 * t * t + 22.5 * t - 93.75
            } else {
                75.0
            };
            let s = c.sample(t);
            assert!((s.d - d50).abs() < 1e-12, "t = {t}: {} vs {d50}", s.d);
        }
        // Velocity and acceleration are the derivatives of the position.
        let h = 1e-6;
        for t in [1.0, 4.0, 7.0, 12.0, 14.0, 17.0] {
            let s = c.sample(t);
            let v = (c.sample(t + h).d - c.sample(t - h).d) / (2.0 * h);
            let a = (c.sample(t + h).d_dot - c.sample(t - h).d_dot) / (2.0 * h);
            assert!((s.d_dot - v).abs() < 1e-6 && (s.d_ddot - a).abs() < 1e-6);
        }
    }

    #[test]
    fn hold_phase_delays_the_motion() {
        let c = Trajectory::paper(1.0);
        assert_eq!(c.sample(0.99).d, 0.0);
        assert_eq!(c.sample(21.0).d, 75.0);
        assert!((c.sample(2.0).d - 0.75).abs() < 1e-12);
        assert!(Trajectory::paper(-1.0).validate().is_err());
    }
}
