//! The pitch from an IMU's raw channels, inside the controller: an attitude
//! estimator compensated for the robot's own acceleration, with gyro-bias
//! estimation. Not in the paper (its robot measured the pitch; it does not
//! say how).
//!
//! An accelerometer on the body reads the specific force `f = a - g` in body
//! axes. At rest its tilt `atan2(-f_x, f_z)` is the pitch; while the robot
//! accelerates by `a_x` it is off by about `-a_x / g` (0.1 rad at 1 m/s^2).
//! Robot firmware therefore subtracts what it knows of its own acceleration
//! before it trusts the accelerometer; [`AttitudeEstimator`] does that:
//!
//! 1. **The robot's acceleration at the IMU**, in world axes, from the
//!    controller's own estimates: the axle's `d''` is the filtered rate of
//!    change of the speed the controller acted on last tick (the encoders'
//!    odometry, or the fused speed of [`crate::monitor::SpeedEstimate`] when
//!    it is on: odometry and the model), and the body's swing at the
//!    mounting height `h` adds `h (cos theta theta'' - sin theta theta'^2)`
//!    and `-h (sin theta theta'' + cos theta theta'^2)`. Both rates of change
//!    are dirty derivatives, `s / (1 + T_a s)` with `T_a` =
//!    [`AttitudeOptions::accel_time_constant`], and the accelerometer goes
//!    through the same low-pass `1 / (1 + T_a s)`: the accelerometer's tilt
//!    only counts below the filter's crossover `1 / T`, far slower than
//!    `1 / T_a`, so the lag costs little, the differenced encoders'
//!    quantization is averaged out, and so is the noise of the robot's own
//!    tick-to-tick accelerations, which the arc tangents below would turn
//!    into a bias (a noisy gyro makes a balancing robot's acceleration
//!    noisy by m/s^2: unfiltered, 0.02 rad of pitch error after 5 s).
//! 2. **The compensated tilt.** With the world-frame acceleration `(a_x,
//!    a_z)` the specific force in body axes is
//!    `f_x = a_x cos theta - (a_z + g) sin theta`,
//!    `f_z = a_x sin theta + (a_z + g) cos theta`, i.e. the body sees the
//!    world vector `(a_x, a_z + g)` rotated by `-theta`; so
//!    `theta_acc = atan2(a_x, a_z + g) - atan2(f_x, f_z)`, which is the
//!    uncompensated tilt when `a = 0`.
//! 3. **A complementary filter with a bias state** (the one-axis form of
//!    Mahony's filter): with `e = theta_acc - theta_hat`,
//!    `theta_hat' = (gyro - b_hat) + e / T` and `b_hat' = -e / (T T_b)`.
//!    Its error dynamics `s^2 + s / T + 1 / (T T_b)` are stable for any `T`,
//!    `T_b > 0`; a constant gyro bias is removed (no steady error, where a
//!    plain complementary filter keeps `b T`), and an acceleration the
//!    compensation misses leaks in only through the low-pass `1 / T`.
//!    `T_b = inf` is the plain complementary filter with its `b T` error.
//!
//! The estimator is discretized at the controller's period `ts` by forward
//! Euler (`ts / T` is 0.0005 at the defaults), and starts at the first
//! uncompensated tilt (a robot is switched on at rest) with a zero bias.
//!
//! It runs in the common tick ([`crate::balancer::Balancer`]) when the tick
//! is given an [`ImuSample`] ([`crate::control::Controller::tick_imu`]); a
//! tick given a measured pitch ([`crate::control::Controller::tick`]) does
//! not use it. Allocation-free, `no_std`.

use crate::error::{ensure, CoreError};
use crate::math;

/// One tick's raw readings of a pitch-rate gyro and a two-axis accelerometer
/// on the body, as a robot's IMU gives them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuSample {
    /// Pitch rate about the wheel axle (rad/s), positive leaning forward;
    /// bias and noise included.
    pub gyro: f64,
    /// Specific force (acceleration minus gravity) along the body's forward
    /// axis, perpendicular to the body axis (m/s^2); `-g sin theta_p` at rest.
    pub accel_x: f64,
    /// Specific force along the body axis, up from the axle (m/s^2);
    /// `g cos theta_p` at rest.
    pub accel_z: f64,
}

impl ImuSample {
    /// Every channel finite.
    pub fn is_finite(&self) -> bool {
        self.gyro.is_finite() && self.accel_x.is_finite() && self.accel_z.is_finite()
    }

    /// The channels `[gyro, accel_x, accel_z]`.
    pub fn channels(&self) -> [f64; 3] {
        [self.gyro, self.accel_x, self.accel_z]
    }
}

/// Options of the [`AttitudeEstimator`] (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeOptions {
    /// `T` (s): the crossover of the complementary filter; faster than it
    /// the integrated gyro counts, slower the accelerometer's tilt
    /// (default 2, chosen by the study of `docs/defaults.md`: with the
    /// acceleration compensated, a slow crossover costs little, and it keeps
    /// out the swing of an IMU mounted above the axle when `height` is not
    /// told, which at 0.5 s made the closed loop oscillate).
    pub time_constant: f64,
    /// `T_b` (s) of the gyro-bias state (default 5; `inf`: no bias
    /// estimation, the plain complementary filter, whose pitch is then off
    /// by the bias times `T`).
    pub bias_time_constant: f64,
    /// Subtract the robot's own acceleration from the accelerometer
    /// (default on); off: the uncompensated tilt, about `-d'' / g` wrong
    /// while the robot accelerates.
    pub compensation: bool,
    /// `T_a` (s) of the dirty derivatives of the speed and the pitch rate
    /// that make the acceleration estimate (default 0.02).
    pub accel_time_constant: f64,
    /// Mounting height of the accelerometer along the body axis, up from the
    /// axle (m; default 0): it also feels the body's swing there.
    pub height: f64,
}

impl Default for AttitudeOptions {
    fn default() -> Self {
        Self {
            time_constant: 2.0,
            bias_time_constant: 5.0,
            compensation: true,
            accel_time_constant: 0.02,
            height: 0.0,
        }
    }
}

impl AttitudeOptions {
    /// Check the options.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the option.
    pub fn validate(&self) -> Result<(), CoreError> {
        ensure(
            "attitude_time_constant",
            self.time_constant,
            self.time_constant > 0.0,
            "a finite time > 0 s",
        )?;
        if self.bias_time_constant.is_nan() || self.bias_time_constant <= 0.0 {
            return Err(CoreError::InvalidArgument {
                name: "gyro_bias_time_constant",
                value: self.bias_time_constant,
                expected: "a time > 0 s (inf for no bias estimation)",
            });
        }
        ensure(
            "accel_time_constant",
            self.accel_time_constant,
            self.accel_time_constant > 0.0,
            "a finite time > 0 s",
        )?;
        ensure("imu_height", self.height, true, "a finite height (m)")
    }
}

/// The attitude estimator (module docs). Allocation-free.
#[derive(Clone, Debug, PartialEq)]
pub struct AttitudeEstimator {
    /// [`AttitudeOptions::height`] (m) and [`AttitudeOptions::compensation`]
    /// (the rest of the options are in the gains below).
    height: f64,
    compensation: bool,
    ts: f64,
    g: f64,
    /// `ts / T`, `ts / (T T_b)` and `ts / T_a` (each at most 1).
    k_p: f64,
    k_i: f64,
    k_a: f64,
    /// The estimates: pitch (rad), gyro bias (rad/s); `None` before the
    /// first sample.
    state: Option<(f64, f64)>,
    /// Low-passed speed (m/s) and pitch rate (rad/s) of the dirty
    /// derivatives, and the speed of the last tick (m/s).
    speed_lp: f64,
    rate_lp: f64,
    speed: f64,
    /// The accelerometer low-passed with the same `T_a` (m/s^2).
    accel_lp: [f64; 2],
}

impl AttitudeEstimator {
    /// An estimator for gravity `g` (m/s^2), sampled every `ts` (s).
    pub fn new(opts: AttitudeOptions, ts: f64, g: f64) -> Self {
        let inv_bias = if opts.bias_time_constant.is_finite() {
            1.0 / opts.bias_time_constant
        } else {
            0.0
        };
        Self {
            height: opts.height,
            compensation: opts.compensation,
            ts,
            g,
            k_p: (ts / opts.time_constant).min(1.0),
            k_i: (ts / opts.time_constant * inv_bias).min(1.0),
            k_a: (ts / opts.accel_time_constant).min(1.0),
            state: None,
            speed_lp: 0.0,
            rate_lp: 0.0,
            speed: 0.0,
            accel_lp: [0.0, 0.0],
        }
    }

    /// The estimated gyro bias (rad/s), 0 before the first sample.
    pub fn bias(&self) -> f64 {
        self.state.map_or(0.0, |(_, b)| b)
    }

    /// Tell the estimator the axle speed `d'` (m/s) the controller acted on
    /// this tick: the next tick's acceleration estimate differentiates it.
    pub fn acted_on(&mut self, speed: f64) {
        if speed.is_finite() {
            self.speed = speed;
        }
    }

    /// Take the finite sample `imu`; returns the pitch (rad) and the pitch
    /// rate with the bias removed (rad/s).
    pub fn update(&mut self, imu: &ImuSample) -> (f64, f64) {
        let Some((theta, bias)) = self.state else {
            // Switched on at rest: the tilt is the pitch.
            let tilt = math::atan2(-imu.accel_x, imu.accel_z);
            self.state = Some((tilt, 0.0));
            self.speed_lp = self.speed;
            self.rate_lp = imu.gyro;
            self.accel_lp = [imu.accel_x, imu.accel_z];
            return (tilt, imu.gyro);
        };
        let rate = imu.gyro - bias;
        // Dirty derivatives s / (1 + T_a s) of the speed and the pitch rate,
        // and the accelerometer through the same low-pass 1 / (1 + T_a s):
        // the two sides of the compensation see the same band (but for the
        // swing's centripetal term, from the rate of this tick), and the
        // noise of a robot's own tick-to-tick accelerations (m/s^2 at 1 kHz
        // with a noisy gyro) is averaged before the arc tangents, whose
        // curvature would turn it into a bias.
        let ka = self.k_a;
        let ts_a = self.ts / ka;
        let d_ddot = (self.speed - self.speed_lp) / ts_a;
        let theta_ddot = (rate - self.rate_lp) / ts_a;
        let speed_lp = self.speed_lp + ka * (self.speed - self.speed_lp);
        let rate_lp = self.rate_lp + ka * (rate - self.rate_lp);
        let [fx, fz] = self.accel_lp;
        let (fx, fz) = (fx + ka * (imu.accel_x - fx), fz + ka * (imu.accel_z - fz));
        let tilt = if self.compensation {
            let h = self.height;
            let (s, c) = math::sin_cos(theta);
            let w2 = rate * rate;
            let ax = d_ddot + h * (c * theta_ddot - s * w2);
            let az = -h * (s * theta_ddot + c * w2);
            math::atan2(ax, az + self.g) - math::atan2(fx, fz)
        } else {
            math::atan2(-fx, fz)
        };
        let e = wrap(tilt - theta);
        let next = wrap(theta + self.ts * rate + self.k_p * e);
        let next_bias = bias - self.k_i * e;
        if !(next.is_finite() && next_bias.is_finite()) {
            // A finite sample too large to compute with (|gyro| near 1e154
            // squares to inf): the estimates stay as they were, and this
            // tick's pitch is NaN, which the common tick refuses.
            return (f64::NAN, f64::NAN);
        }
        self.speed_lp = speed_lp;
        self.rate_lp = rate_lp;
        self.accel_lp = [fx, fz];
        self.state = Some((next, next_bias));
        (next, imu.gyro - next_bias)
    }
}

/// `x` wrapped into `[-pi, pi]`.
fn wrap(x: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if (-PI..=PI).contains(&x) {
        x
    } else {
        x - TAU * math::floor((x + PI) / TAU)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    const G: f64 = 9.81;
    const TS: f64 = 1e-3;

    /// The options the tests' figures are derived for: `T = 0.5 s`.
    fn opts() -> AttitudeOptions {
        AttitudeOptions {
            time_constant: 0.5,
            ..AttitudeOptions::default()
        }
    }

    /// What the accelerometer at height `h` reads for pitch `theta`, rates
    /// `w`, `w_dot` and axle acceleration `a` (module docs, step 2).
    fn reading(theta: f64, w: f64, w_dot: f64, a: f64, h: f64, bias: f64) -> ImuSample {
        let (s, c) = math::sin_cos(theta);
        let ax = a + h * (c * w_dot - s * w * w);
        let az = -h * (s * w_dot + c * w * w);
        ImuSample {
            gyro: w + bias,
            accel_x: ax * c - (az + G) * s,
            accel_z: ax * s + (az + G) * c,
        }
    }

    /// At rest the estimate starts at the pitch and stays there.
    #[test]
    fn at_rest_the_tilt_is_the_pitch() {
        let mut e = AttitudeEstimator::new(opts(), TS, G);
        for _ in 0..1000 {
            let (th, w) = e.update(&reading(-0.3, 0.0, 0.0, 0.0, 0.3, 0.0));
            assert!((th + 0.3).abs() < 1e-12 && w.abs() < 1e-12, "{th} {w}");
        }
    }

    /// A constant gyro bias `b`: the plain complementary filter
    /// (`bias_time_constant = inf`) settles `b T` off (0.01 rad/s x 0.5 s =
    /// 5 mrad, the steady state of `e = -b T`); with the bias state the
    /// error goes to zero and the bias estimate to `b`.
    #[test]
    fn a_gyro_bias_is_estimated_and_removed() {
        let b = 0.01;
        let run = |opts: AttitudeOptions| {
            let mut e = AttitudeEstimator::new(opts, TS, G);
            let mut th = 0.0;
            for _ in 0..60_000 {
                th = e.update(&reading(0.1, 0.0, 0.0, 0.0, 0.0, b)).0;
            }
            (th - 0.1, e.bias())
        };
        let plain = AttitudeOptions {
            bias_time_constant: f64::INFINITY,
            ..opts()
        };
        let (err, _) = run(plain);
        assert!((err - b * 0.5).abs() < 1e-4, "plain filter: {err}");
        let (err, bias) = run(opts());
        assert!(err.abs() < 1e-6 && (bias - b).abs() < 1e-6, "{err} {bias}");
    }

    /// A steady acceleration of 1 m/s^2 of the axle at pitch 0.1 rad, the
    /// robot told its speed every tick: the uncompensated tilt settles
    /// `atan(a / g)` = 0.102 rad off, the compensated estimate on the pitch
    /// (within 1 mrad once the start, at the uncompensated tilt, has decayed:
    /// after 3 s, 6 T, `0.102 e^-6 = 2.5e-4` rad).
    #[test]
    fn the_robots_acceleration_is_compensated() {
        let a = 1.0;
        let run = |compensation: bool| {
            let opts = AttitudeOptions {
                compensation,
                bias_time_constant: f64::INFINITY,
                ..opts()
            };
            let mut e = AttitudeEstimator::new(opts, TS, G);
            let mut worst: f64 = 0.0;
            let mut last = 0.0;
            for k in 0..5000 {
                let v = a * TS * f64::from(k);
                let th = e.update(&reading(0.1, 0.0, 0.0, a, 0.0, 0.0)).0;
                e.acted_on(v);
                if k > 3000 {
                    worst = worst.max((th - 0.1).abs());
                }
                last = th - 0.1;
            }
            (worst, last)
        };
        let (_, off) = run(false);
        assert!(
            (off + math::atan2(a, G)).abs() < 0.005,
            "uncompensated: {off}"
        );
        let (worst, _) = run(true);
        assert!(worst < 1e-3, "compensated: {worst}");
    }

    /// The swing of the body at the mounting height (a 1 Hz pitch
    /// oscillation of 0.1 rad, IMU 0.3 m up) is compensated too. Its
    /// tangential acceleration `h theta''` has amplitude `0.3 * 0.1 (2 pi)^2 =
    /// 1.18 m/s^2`, a tilt of 0.12 rad, which the filter's low-pass at 1 Hz
    /// (`|1 / (1 + j w T)| = 0.30`) lets through as 0.036 rad when the height
    /// is not told. Told, what is left is the dirty derivative's lag, `w T_a
    /// = 0.126` rad of phase: `0.126 * 0.12 * 0.30 = 4.5e-3` rad.
    #[test]
    fn the_swing_at_the_mounting_height_is_compensated() {
        let run = |height: f64| {
            let o = AttitudeOptions { height, ..opts() };
            let mut e = AttitudeEstimator::new(o, TS, G);
            let w0 = core::f64::consts::TAU;
            let mut worst: f64 = 0.0;
            for k in 0..10_000 {
                let t = TS * f64::from(k);
                let (s, c) = math::sin_cos(w0 * t);
                let (th, w, wd) = (0.1 * s, 0.1 * w0 * c, -0.1 * w0 * w0 * s);
                let est = e.update(&reading(th, w, wd, 0.0, 0.3, 0.0)).0;
                if k > 3000 {
                    worst = worst.max((est - th).abs());
                }
            }
            worst
        };
        let (told, untold) = (run(0.3), run(0.0));
        assert!(told < 6e-3, "{told}");
        assert!(untold > 0.03 && untold > 5.0 * told, "{untold} vs {told}");
    }

    #[test]
    fn options_are_checked() {
        let ok = AttitudeOptions::default();
        assert!(ok.validate().is_ok());
        for bad in [
            AttitudeOptions {
                time_constant: 0.0,
                ..ok
            },
            AttitudeOptions {
                bias_time_constant: f64::NAN,
                ..ok
            },
            AttitudeOptions {
                accel_time_constant: -1.0,
                ..ok
            },
            AttitudeOptions {
                height: f64::INFINITY,
                ..ok
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        let inf = AttitudeOptions {
            bias_time_constant: f64::INFINITY,
            ..ok
        };
        assert!(inf.validate().is_ok());
    }
}
