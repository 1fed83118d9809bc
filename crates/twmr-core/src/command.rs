//! Command trajectories for the translational position `d` (and yaw).
//!
//! The paper's command (50) is the position of a trapezoidal velocity profile:
//! accelerate at 1.5 m/s^2 for 5 s, cruise at 7.5 m/s for 5 s, decelerate for
//! 5 s, and stand at 75 m. Here a trajectory may start after a hold phase
//! (`start`, s), during which the command stays at its initial value; the
//! paper scenario uses it to let the observers settle (documented there).
//!
//! With the `std` feature a command can also be given by samples `(t_i, d_i)`
//! (waypoints, or a recorded trajectory): [`Trajectory::samples`] fits a
//! piecewise cubic once, and sampling it is a binary search and a Horner
//! evaluation, with no allocation (the PFC samples its command at every
//! coincidence point of every tick). Samples may carry a yaw profile
//! `phi_v(t_i)` too ([`Trajectory::samples_with_yaw`]): a turning command.

use crate::error::{ensure, CoreError};
#[cfg(feature = "std")]
use std::sync::Arc;
#[cfg(feature = "std")]
use std::vec::Vec;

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
    /// `phi_v'^cmd` (rad/s), the derivative command of the yaw PD (48);
    /// zero in the paper. Nonzero only for samples with a yaw profile
    /// ([`Trajectory::samples_with_yaw`]).
    pub phi_dot: f64,
}

/// A command for `d` (the yaw command is zero, eq. 48, except for samples
/// with a yaw profile).
///
/// `Clone` but not `Copy`: a [`Trajectory::Samples`] command shares its
/// samples (an `Arc`), so cloning it is cheap and allocation-free.
#[derive(Clone, Debug, PartialEq)]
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
    /// Interpolated samples `(t_i, d_i)`; build it with
    /// [`Trajectory::samples`].
    #[cfg(feature = "std")]
    Samples(Sampled),
}

/// How [`Trajectory::samples`] interpolates between samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight lines: `d'` is piecewise constant and `d''` is zero, so the
    /// pitch command (49) gets no acceleration feedforward.
    Linear,
    /// Monotone piecewise cubic Hermite (Fritsch-Carlson, as in PCHIP): `d`
    /// and `d'` continuous, no overshoot between samples (a repeated value is
    /// a standstill), `d''` piecewise linear with jumps at the samples.
    Pchip,
    /// Cubic spline: `d`, `d'` and `d''` continuous; it may overshoot
    /// between sparse waypoints.
    Spline,
}

impl Interpolation {
    /// The accepted names, for messages.
    pub const NAMES: &'static str = "linear, pchip, spline";

    /// The mode named `name` (`"linear"`, `"pchip"`, `"spline"`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "linear" => Some(Self::Linear),
            "pchip" => Some(Self::Pchip),
            "spline" => Some(Self::Spline),
            _ => None,
        }
    }

    /// The name of the mode.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Pchip => "pchip",
            Self::Spline => "spline",
        }
    }
}

/// A piecewise cubic through samples `(t_i, d_i)`: on `[t_i, t_{i+1}]`,
/// `d = c0 + c1 s + c2 s^2 + c3 s^3` with `s = t - t_i`. Before the first
/// sample the command is `d_0`, after the last `d_n`, both at rest. With
/// [`Interpolation::Pchip`] and [`Interpolation::Spline`] the slopes at the
/// first and last sample are zero: the command starts and ends at rest.
///
/// An optional yaw profile `phi_v(t_i)` (rad) at the same times is
/// interpolated the same way (turning, [`Trajectory::samples_with_yaw`]).
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq)]
pub struct Sampled {
    t: Arc<[f64]>,
    coef: Arc<[[f64; 4]]>,
    phi: Option<Arc<[[f64; 4]]>>,
    interpolation: Interpolation,
}

/// The value of the piecewise cubic `coef` at the end of its last segment.
#[cfg(feature = "std")]
fn last_value(t: &[f64], coef: &[[f64; 4]]) -> f64 {
    let n = t.len();
    let c = coef[n - 2];
    let h = t[n - 1] - t[n - 2];
    ((c[3] * h + c[2]) * h + c[1]) * h + c[0]
}

#[cfg(feature = "std")]
impl Sampled {
    /// The sample times (s).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// The sampled positions `d_i` (m).
    pub fn positions(&self) -> impl Iterator<Item = f64> + '_ {
        self.coef
            .iter()
            .map(|c| c[0])
            .chain(core::iter::once(last_value(&self.t, &self.coef)))
    }

    /// The interpolation in use.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// The sampled yaw `phi_v(t_i)` (rad), if the samples have a yaw profile.
    pub fn yaw(&self) -> Option<impl Iterator<Item = f64> + '_> {
        self.phi.as_ref().map(|p| {
            p.iter()
                .map(|c| c[0])
                .chain(core::iter::once(last_value(&self.t, p)))
        })
    }

    fn start(&self) -> Option<f64> {
        let moving = |coef: &[[f64; 4]]| -> Option<f64> {
            if coef[0][0] != 0.0 {
                return Some(0.0);
            }
            coef.iter()
                .zip(self.t.iter())
                .find(|(c, _)| c[1] != 0.0 || c[2] != 0.0 || c[3] != 0.0)
                .map(|(_, &t)| t)
        };
        let d = moving(&self.coef);
        match self.phi.as_deref().and_then(moving) {
            Some(p) => Some(d.map_or(p, |d| d.min(p))),
            None => d,
        }
    }

    fn sample(&self, t: f64) -> CommandSample {
        let (d, d_dot, d_ddot) = eval(&self.t, &self.coef, t);
        let (phi, phi_dot) = match &self.phi {
            Some(p) => {
                let (phi, phi_dot, _) = eval(&self.t, p, t);
                (phi, phi_dot)
            }
            None => (0.0, 0.0),
        };
        CommandSample {
            d,
            d_dot,
            d_ddot,
            phi,
            phi_dot,
        }
    }
}

/// Value, first and second derivative of the piecewise cubic `coef` on the
/// knots `t` at time `x`; constant (at rest) outside the knots.
#[cfg(feature = "std")]
fn eval(t: &[f64], coef: &[[f64; 4]], x: f64) -> (f64, f64, f64) {
    let n = t.len();
    if x.is_nan() {
        return (f64::NAN, 0.0, 0.0);
    }
    if x <= t[0] {
        return (coef[0][0], 0.0, 0.0);
    }
    if x >= t[n - 1] {
        return (last_value(t, coef), 0.0, 0.0);
    }
    // First index with t_i > x, minus one: the segment holding x.
    let i = t.partition_point(|&ti| ti <= x) - 1;
    let [c0, c1, c2, c3] = coef[i];
    let s = x - t[i];
    (
        ((c3 * s + c2) * s + c1) * s + c0,
        (3.0 * c3 * s + 2.0 * c2) * s + c1,
        6.0 * c3 * s + 2.0 * c2,
    )
}

/// Slopes of the monotone cubic at the samples (Fritsch-Carlson with the
/// weighted harmonic mean of PCHIP; zero at the ends).
#[cfg(feature = "std")]
fn pchip_slopes(h: &[f64], delta: &[f64]) -> Vec<f64> {
    let n = h.len() + 1;
    let mut m = vec![0.0; n];
    for i in 1..n - 1 {
        let (d0, d1) = (delta[i - 1], delta[i]);
        if d0 * d1 > 0.0 {
            let w1 = 2.0 * h[i] + h[i - 1];
            let w2 = h[i] + 2.0 * h[i - 1];
            m[i] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
    }
    m
}

/// Slopes of the cubic spline with zero end slopes (clamped at rest): the
/// tridiagonal system of `d''` continuity, solved by the Thomas algorithm.
#[cfg(feature = "std")]
fn spline_slopes(h: &[f64], delta: &[f64]) -> Vec<f64> {
    let n = h.len() + 1;
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Unknowns m_1 .. m_{n-2}; row i (1-based interior index):
    // h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1}
    //   = 3 (h_i delta_{i-1} + h_{i-1} delta_i), with m_0 = m_{n-1} = 0.
    let k = n - 2;
    let mut diag = Vec::with_capacity(k);
    let mut rhs = Vec::with_capacity(k);
    for i in 1..n - 1 {
        diag.push(2.0 * (h[i - 1] + h[i]));
        rhs.push(3.0 * (h[i] * delta[i - 1] + h[i - 1] * delta[i]));
    }
    // Row j has lower coefficient h_{j+1} (j >= 1) and upper h_j (j < k - 1).
    for j in 1..k {
        let w = h[j + 1] / diag[j - 1];
        diag[j] -= w * h[j - 1];
        rhs[j] -= w * rhs[j - 1];
    }
    m[k] = rhs[k - 1] / diag[k - 1];
    for j in (0..k - 1).rev() {
        m[j + 1] = (rhs[j] - h[j] * m[j + 2]) / diag[j];
    }
    m
}

/// The piecewise cubic through `(t_i, y_i)` (checked by the caller).
#[cfg(feature = "std")]
fn fit(t: &[f64], y: &[f64], interpolation: Interpolation) -> Vec<[f64; 4]> {
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let delta: Vec<f64> = y
        .windows(2)
        .zip(&h)
        .map(|(w, hi)| (w[1] - w[0]) / hi)
        .collect();
    match interpolation {
        Interpolation::Linear => y
            .iter()
            .zip(&delta)
            .map(|(&yi, &de)| [yi, de, 0.0, 0.0])
            .collect(),
        Interpolation::Pchip | Interpolation::Spline => {
            let m = if interpolation == Interpolation::Pchip {
                pchip_slopes(&h, &delta)
            } else {
                spline_slopes(&h, &delta)
            };
            (0..h.len())
                .map(|i| {
                    let (hi, de) = (h[i], delta[i]);
                    [
                        y[i],
                        m[i],
                        (3.0 * de - 2.0 * m[i] - m[i + 1]) / hi,
                        (m[i] + m[i + 1] - 2.0 * de) / (hi * hi),
                    ]
                })
                .collect()
        }
    }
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

    /// A command through the samples `(t[i], d[i])` (s, m), interpolated by
    /// `interpolation` (see [`Sampled`]). Fitting allocates; sampling the
    /// result does not.
    ///
    /// # Errors
    /// [`CoreError::Shape`] if `t` and `d` differ in length,
    /// [`CoreError::InvalidArgument`] for fewer than 2 samples, a non-finite
    /// value, a negative first time or times that do not increase strictly.
    #[cfg(feature = "std")]
    pub fn samples(t: &[f64], d: &[f64], interpolation: Interpolation) -> Result<Self, CoreError> {
        if t.len() != d.len() {
            return Err(CoreError::Shape {
                name: "d",
                expected: t.len(),
                got: d.len(),
            });
        }
        let bad = |name, value, expected| CoreError::InvalidArgument {
            name,
            value,
            expected,
        };
        if t.len() < 2 {
            return Err(bad("t", t.len() as f64, "at least 2 samples"));
        }
        if let Some(&v) = d.iter().find(|v| !v.is_finite()) {
            return Err(bad("d", v, "finite positions"));
        }
        if !(t[0].is_finite() && t[0] >= 0.0) {
            return Err(bad("t", t[0], "a finite first time >= 0 s"));
        }
        if let Some(w) = t.windows(2).find(|w| !(w[1].is_finite() && w[1] > w[0])) {
            return Err(bad("t", w[1], "finite, strictly increasing times"));
        }
        Ok(Self::Samples(Sampled {
            t: t.into(),
            coef: fit(t, d, interpolation).into(),
            phi: None,
            interpolation,
        }))
    }

    /// Like [`Trajectory::samples`], with a yaw profile: `phi_v^cmd` (rad) at
    /// the same times, interpolated the same way. The yaw PD (48) then gets
    /// `phi_v^cmd` and its derivative as commands (turning; the paper's yaw
    /// command is zero). Zero yaw samples give the same command as
    /// [`Trajectory::samples`].
    ///
    /// # Errors
    /// As [`Trajectory::samples`]; [`CoreError::Shape`] if `phi` differs in
    /// length from `t`, [`CoreError::InvalidArgument`] for a non-finite yaw.
    #[cfg(feature = "std")]
    pub fn samples_with_yaw(
        t: &[f64],
        d: &[f64],
        phi: &[f64],
        interpolation: Interpolation,
    ) -> Result<Self, CoreError> {
        if t.len() != phi.len() {
            return Err(CoreError::Shape {
                name: "phi",
                expected: t.len(),
                got: phi.len(),
            });
        }
        if let Some(&v) = phi.iter().find(|v| !v.is_finite()) {
            return Err(CoreError::InvalidArgument {
                name: "phi",
                value: v,
                expected: "finite yaw angles",
            });
        }
        let Self::Samples(mut s) = Self::samples(t, d, interpolation)? else {
            return Err(CoreError::InvalidArgument {
                name: "t",
                value: f64::NAN,
                expected: "samples",
            });
        };
        s.phi = Some(fit(t, phi, interpolation).into());
        Ok(Self::Samples(s))
    }

    /// Check the parameters.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for a non-finite value, a negative
    /// duration or start.
    pub fn validate(&self) -> Result<(), CoreError> {
        match *self {
            Self::Hold => Ok(()),
            // Checked when it was built.
            #[cfg(feature = "std")]
            Self::Samples(_) => Ok(()),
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
                )?;
                // Finite parts can still make an infinite profile: the peak
                // speed a t_a and the distance a t_a (t_a + t_c) must be finite.
                let distance = accel * t_accel * (t_accel + t_cruise);
                ensure(
                    "accel",
                    accel,
                    (accel * t_accel).is_finite() && distance.is_finite(),
                    "an acceleration whose peak speed and distance are finite",
                )
            }
        }
    }

    /// When the command leaves 0 (s); `None` if it never does
    /// ([`Trajectory::Hold`], samples that are all 0).
    pub fn start(&self) -> Option<f64> {
        match *self {
            Self::Hold => None,
            Self::Step { start, .. } | Self::Trapezoid { start, .. } => Some(start),
            #[cfg(feature = "std")]
            Self::Samples(ref s) => s.start(),
        }
    }

    /// The command at time `t` (s).
    pub fn sample(&self, t: f64) -> CommandSample {
        match *self {
            Self::Hold => CommandSample::default(),
            #[cfg(feature = "std")]
            Self::Samples(ref s) => s.sample(t),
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
                    ..CommandSample::default()
                }
            }
        }
    }
}

/// The largest speed, acceleration and velocity jump of a sampled command
/// (for command shaping, [`crate::shaping`]).
#[cfg(feature = "std")]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Peaks {
    /// `max |d'|` (m/s).
    pub speed: f64,
    /// `max |d''|` within the segments (m/s^2).
    pub accel: f64,
    /// `max |d'(t_i+) - d'(t_i-)|` over the samples, the first and last
    /// included (the command is at rest outside them) (m/s).
    pub speed_jump: f64,
}

#[cfg(feature = "std")]
impl Sampled {
    /// The peaks of the position profile, from the cubics' coefficients:
    /// `d''` is linear in each segment (its extremes at the ends), `d'`
    /// quadratic (at the ends or the vertex `s = -c2 / (3 c3)`).
    pub fn peaks(&self) -> Peaks {
        let mut p = Peaks::default();
        let mut v_prev = 0.0;
        for (i, c) in self.coef.iter().enumerate() {
            let h = self.t[i + 1] - self.t[i];
            let [_, c1, c2, c3] = *c;
            let dv = |s: f64| (3.0 * c3 * s + 2.0 * c2) * s + c1;
            let mut speed = dv(0.0).abs().max(dv(h).abs());
            if c3 != 0.0 {
                let s = -c2 / (3.0 * c3);
                if s > 0.0 && s < h {
                    speed = speed.max(dv(s).abs());
                }
            }
            p.speed = p.speed.max(speed);
            p.accel = p
                .accel
                .max((2.0 * c2).abs())
                .max((2.0 * c2 + 6.0 * c3 * h).abs());
            p.speed_jump = p.speed_jump.max((c1 - v_prev).abs());
            v_prev = dv(h);
        }
        p.speed_jump = p.speed_jump.max(v_prev.abs());
        p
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

    #[cfg(feature = "std")]
    fn check_derivatives(c: &Trajectory, times: &[f64]) {
        let h = 1e-6;
        for &t in times {
            let s = c.sample(t);
            let v = (c.sample(t + h).d - c.sample(t - h).d) / (2.0 * h);
            let a = (c.sample(t + h).d_dot - c.sample(t - h).d_dot) / (2.0 * h);
            assert!((s.d_dot - v).abs() < 1e-5, "t = {t}: d' {} vs {v}", s.d_dot);
            assert!(
                (s.d_ddot - a).abs() < 1e-4,
                "t = {t}: d'' {} vs {a}",
                s.d_ddot
            );
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn samples_pass_through_their_points_at_rest_at_the_ends() {
        let t = [0.0, 1.0, 2.5, 4.0, 6.0];
        let d = [0.0, 0.5, 2.0, 2.0, -1.0];
        for mode in [
            Interpolation::Linear,
            Interpolation::Pchip,
            Interpolation::Spline,
        ] {
            let c = Trajectory::samples(&t, &d, mode).unwrap();
            for (ti, di) in t.iter().zip(d) {
                assert!((c.sample(*ti).d - di).abs() < 1e-12, "{mode:?} at {ti}");
            }
            assert_eq!(c.sample(-1.0), CommandSample::default());
            assert_eq!(c.sample(7.0).d, -1.0);
            assert_eq!(c.sample(7.0).d_dot, 0.0);
            assert_eq!(c.start(), Some(0.0));
            let Trajectory::Samples(s) = &c else {
                unreachable!()
            };
            let back: Vec<f64> = s.positions().collect();
            assert!(back.iter().zip(d).all(|(a, b)| (a - b).abs() < 1e-12));
            assert_eq!(s.interpolation().name(), mode.name());
            if mode != Interpolation::Linear {
                // At rest at both ends; derivatives consistent inside segments.
                assert!(c.sample(1e-12).d_dot.abs() < 1e-9);
                assert!(c.sample(6.0 - 1e-12).d_dot.abs() < 1e-9);
                check_derivatives(&c, &[0.3, 1.7, 3.1, 4.9, 5.5]);
            }
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn pchip_does_not_overshoot_and_spline_is_twice_differentiable() {
        let t = [0.0, 2.0, 3.0, 5.0, 9.0];
        let d = [0.0, 0.0, 1.0, 1.0, 4.0];
        let p = Trajectory::samples(&t, &d, Interpolation::Pchip).unwrap();
        // A repeated value is a standstill; the motion starts at t = 2.
        assert_eq!(p.start(), Some(2.0));
        for i in 0..=900 {
            let x = f64::from(i) * 0.01;
            let s = p.sample(x);
            assert!(s.d_dot >= -1e-12, "pchip goes backwards at {x}");
            if (3.0..=5.0).contains(&x) {
                assert!((s.d - 1.0).abs() < 1e-12);
            }
        }
        let s = Trajectory::samples(&t, &d, Interpolation::Spline).unwrap();
        let e = 1e-9;
        for &k in &t[1..4] {
            let (a, b) = (s.sample(k - e), s.sample(k + e));
            assert!((a.d_dot - b.d_dot).abs() < 1e-6 && (a.d_ddot - b.d_ddot).abs() < 1e-6);
        }
        check_derivatives(&s, &[0.5, 2.5, 4.0, 7.0]);
        // Linear through a straight line is exact.
        let l = Trajectory::samples(&[1.0, 3.0], &[0.0, 4.0], Interpolation::Linear).unwrap();
        let m = l.sample(2.0);
        assert_eq!((m.d, m.d_dot, m.d_ddot), (2.0, 2.0, 0.0));
        assert_eq!(l.start(), Some(1.0));
    }

    #[cfg(feature = "std")]
    #[test]
    fn yaw_samples_are_interpolated_like_the_position() {
        let t = [0.0, 1.0, 2.5, 4.0];
        let d = [0.0, 0.5, 2.0, 3.0];
        let phi = [0.0, 0.2, 1.0, 0.5];
        let mode = Interpolation::Spline;
        let plain = Trajectory::samples(&t, &d, mode).unwrap();
        let zero = Trajectory::samples_with_yaw(&t, &d, &[0.0; 4], mode).unwrap();
        let turn = Trajectory::samples_with_yaw(&t, &d, &phi, mode).unwrap();
        let yaw_as_d = Trajectory::samples(&t, &phi, mode).unwrap();
        assert_eq!(zero.start(), plain.start());
        let h = 1e-6;
        for i in 0..=50 {
            let x = f64::from(i) * 0.1;
            // Zero yaw samples: the same command as without, bit for bit.
            assert_eq!(zero.sample(x), plain.sample(x));
            let (s, y) = (turn.sample(x), yaw_as_d.sample(x));
            assert_eq!((s.d, s.d_dot, s.d_ddot), {
                let p = plain.sample(x);
                (p.d, p.d_dot, p.d_ddot)
            });
            assert_eq!((s.phi, s.phi_dot), (y.d, y.d_dot));
            if x > 0.0 && x < 4.0 {
                let fd = (turn.sample(x + h).phi - turn.sample(x - h).phi) / (2.0 * h);
                assert!((s.phi_dot - fd).abs() < 1e-5, "t = {x}");
            }
        }
        let Trajectory::Samples(s) = &turn else {
            unreachable!()
        };
        let back: Vec<f64> = s.yaw().unwrap().collect();
        assert!(back.iter().zip(phi).all(|(a, b)| (a - b).abs() < 1e-12));
        // Only the yaw moves: the command starts when the yaw does.
        let spin = Trajectory::samples_with_yaw(&t, &[0.0; 4], &phi, mode).unwrap();
        assert_eq!(spin.start(), Some(0.0));
        assert!(Trajectory::samples_with_yaw(&t, &d, &phi[..3], mode).is_err());
        assert!(Trajectory::samples_with_yaw(&t, &d, &[0.0, f64::NAN, 0.0, 0.0], mode).is_err());
    }

    #[cfg(feature = "std")]
    #[test]
    fn bad_samples_are_rejected() {
        let p = Interpolation::Pchip;
        assert!(Trajectory::samples(&[0.0], &[0.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, 1.0], &[0.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, 0.0], &[0.0, 1.0], p).is_err());
        assert!(Trajectory::samples(&[-1.0, 1.0], &[0.0, 1.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, f64::NAN], &[0.0, 1.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, 1.0], &[0.0, f64::INFINITY], p).is_err());
        let flat = Trajectory::samples(&[0.0, 1.0, 2.0], &[0.0, 0.0, 0.0], p).unwrap();
        assert_eq!(flat.start(), None);
        assert!(flat.validate().is_ok());
        assert_eq!(Interpolation::from_name("cubic"), None);
    }
}
