//! Command shaping: any command turned, at reset, into one the robot can
//! follow. Not in the paper, whose command (50) is feasible by design.
//!
//! A step in `d^cmd` asks for an infinite acceleration, and a trapezoid of
//! 100 m/s^2 for a lean and a force no robot has: a controller with preview
//! (the PFC's coincidence points (28), the MPC's horizon) reacts before the
//! step and falls before it starts. Every controller runs its command through
//! [`ShapedCommand`] (in the common tick, [`crate::balancer::Balancer`]):
//!
//! - the **limits** ([`ShapingOptions::limits`]) come from the model the
//!   controller believes at reset (with the load read from the initial
//!   posture): an acceleration `a_lim`, the least of
//!   - the force limit (37): `force_fraction f_d^limit / m_n11`, with the
//!     motors' `f_d^limit`;
//!   - traction: `mu_hat g` (a wheel force beyond `mu N` slips), `mu_hat`
//!     the lesser of `friction` and the traction bound's `traction_limit`;
//!   - the lean: by (49), `theta_p^cmd = (den d'' + b1) / a1`, so
//!     `|theta_p^cmd| <= pitch_limit` for both signs of `d''` needs
//!     `|d''| <= (a1 pitch_limit - |b1|) / den`;
//!   - `max_accel`;
//!
//!   and a speed `v_lim = max_speed`;
//! - a command within them passes through **unchanged** (bit for bit);
//! - a **step** of `D` becomes the fastest rest-to-rest trapezoid (50) within
//!   the limits, starting at the step's time: `a_lim` for
//!   `t_a = v / a_lim`, cruise at `v = min(v_lim, sqrt(|D| a_lim))` for
//!   `|D| / v - t_a`; the same distance, so the same final position;
//! - a **trapezoid** beyond them becomes the trapezoid of the same start and
//!   distance with the acceleration and peak speed clipped;
//! - **samples** are slowed down by one factor `k >= 1` about their first time
//!   (`d(t) -> d(t0 + (t - t0) / k)`, so `d'` scales by `1/k` and `d''` by
//!   `1/k^2`), the least `k` that brings their peak acceleration, speed and
//!   velocity jumps within the limits; the same path, later.
//!
//! Each is reported ([`ShapingReport`]): why the command was infeasible, the
//! limits, its peaks, and how much later the shaped command arrives. The
//! property, tested in `tests/shaping.rs`: the shaped command's `|d''|` and
//! `|d'|` stay within the limits and it ends where the raw command ends.

use crate::command::{peaks, CommandSample, Knot, Trajectory};
use crate::constraints::force_limit;
use crate::error::{ensure, CoreError};
use crate::math;
use crate::shared::Shared;

/// How much acceleration a velocity jump of a sampled command counts as: a
/// jump `dv` (m/s) as `dv / JUMP_TIME` (m/s^2). Linear interpolation
/// ([`crate::command::Interpolation::Linear`]) jumps at every sample.
pub const JUMP_TIME: f64 = 0.5;

/// The least acceleration limit (m/s^2): where the lean limit leaves no
/// acceleration at all (a load that alone needs more lean than
/// `pitch_limit`), commands are slowed to this, and the report says why.
pub const MIN_ACCEL: f64 = 0.01;

/// Options of command shaping, shared by every controller (not in the
/// paper; the defaults leave its command (50) unchanged).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapingOptions {
    /// Shape infeasible commands (default). Off: every command passes
    /// through, and the report still says which would have been shaped.
    pub enabled: bool,
    /// The fraction of the force-limited acceleration `f_d^limit / m_n11`
    /// (37) a command may ask for (> 0, default 0.1). A balancing robot must
    /// first lean, by a transient force against the motion, so the usable
    /// steady acceleration is well below the limit: on the reference robot
    /// (`f_d^limit / m_n11 = 26-31 m/s^2` for 0-5 kg) the PFC and the LQR
    /// survive trapezoids of 4 m/s^2 and fall at 6 m/s^2 (docs/shaping.md).
    pub force_fraction: f64,
    /// The friction coefficient `mu_hat` of the ground the controller
    /// assumes (> 0, default 1.0, a dry floor; `inf` for none): traction
    /// bounds the acceleration by `mu_hat g`.
    pub friction: f64,
    /// The largest steady lean `|theta_p^cmd|` a command may ask for by (49)
    /// (rad, in `(0, pi/2]`, default 1.0).
    pub pitch_limit: f64,
    /// An acceleration limit of the user's (m/s^2, > 0, default `inf`).
    pub max_accel: f64,
    /// A speed limit (m/s, > 0, default `inf`: the motors' speed is not in
    /// the model).
    pub max_speed: f64,
    /// The shortest acceleration phase of a profile shaping builds (s, > 0,
    /// default 1.0): a short step becomes a triangle whose acceleration
    /// reverses after `t_a`, and the lean (49) must follow it. On the
    /// reference robot a 0.2 m step shaped with `t_a = 0.25 s` makes the PFC
    /// and the LQR fall; with `t_a >= 1 s` none falls (docs/shaping.md).
    pub min_phase_time: f64,
}

impl Default for ShapingOptions {
    fn default() -> Self {
        Self {
            enabled: true,
            force_fraction: 0.1,
            friction: 1.0,
            pitch_limit: 1.0,
            max_accel: f64::INFINITY,
            max_speed: f64::INFINITY,
            min_phase_time: 1.0,
        }
    }
}

/// The limits a shaped command keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// `|d''| <= accel` (m/s^2).
    pub accel: f64,
    /// `|d'| <= speed` (m/s).
    pub speed: f64,
}

impl ShapingOptions {
    /// Check the options.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the option.
    pub fn validate(&self) -> Result<(), CoreError> {
        let pos = |x: f64| x > 0.0 && !x.is_nan();
        ensure(
            "shaping.force_fraction",
            self.force_fraction,
            self.force_fraction > 0.0,
            "a finite fraction > 0",
        )?;
        ensure(
            "shaping.min_phase_time",
            self.min_phase_time,
            self.min_phase_time > 0.0,
            "a finite time > 0 s",
        )?;
        for (name, v) in [
            ("shaping.friction", self.friction),
            ("shaping.max_accel", self.max_accel),
            ("shaping.max_speed", self.max_speed),
        ] {
            if !pos(v) {
                return Err(CoreError::InvalidArgument {
                    name,
                    value: v,
                    expected: "a value > 0 (inf for no limit)",
                });
            }
        }
        ensure(
            "shaping.pitch_limit",
            self.pitch_limit,
            self.pitch_limit > 0.0 && self.pitch_limit <= core::f64::consts::FRAC_PI_2,
            "an angle in (0, pi/2] rad",
        )
    }

    /// The limits for the model `shared` believes now (see the module docs).
    pub fn limits(&self, shared: &Shared) -> Limits {
        let n = shared.model_nominal();
        let p = shared.prior();
        let (a1, b1) = shared.a1_b1();
        // The fraction is of the motors' limit (37): a traction bound
        // (`traction_limit`) is a friction coefficient, and enters as one.
        let motors = force_limit(p.wheel_gear_ratio, p.wheel_torque_limit, p.wheel_radius);
        let force = self.force_fraction * motors / n.m11;
        let traction = self.friction.min(shared.options().traction_limit) * p.gravity;
        let lean = (a1 * self.pitch_limit - b1.abs()) / n.den(p.wheel_radius);
        let accel = force.min(traction).min(lean).min(self.max_accel);
        Limits {
            // NaN (a model that cannot be) counts as the floor too.
            accel: if accel >= MIN_ACCEL { accel } else { MIN_ACCEL },
            speed: self.max_speed,
        }
    }
}

/// Why a command was (or would have been) shaped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShapeReason {
    /// Within the limits: passed through unchanged.
    #[default]
    Feasible,
    /// A step: an infinite acceleration.
    Step,
    /// An acceleration beyond the limit.
    Acceleration,
    /// A speed beyond the limit.
    Speed,
    /// Sampled, with a velocity jump beyond `accel limit x JUMP_TIME`.
    SpeedJump,
}

impl ShapeReason {
    /// The name (`"feasible"`, `"step"`, `"acceleration"`, `"speed"`,
    /// `"speed_jump"`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Feasible => "feasible",
            Self::Step => "step",
            Self::Acceleration => "acceleration",
            Self::Speed => "speed",
            Self::SpeedJump => "speed_jump",
        }
    }
}

/// What shaping did to a run's command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapingReport {
    /// Why the command was beyond the limits ([`ShapeReason::Feasible`] if
    /// it was not).
    pub reason: ShapeReason,
    /// The shaped command is the one followed (`false` when the command was
    /// feasible or shaping is off).
    pub applied: bool,
    /// The acceleration limit (m/s^2).
    pub accel_limit: f64,
    /// The speed limit (m/s).
    pub speed_limit: f64,
    /// The raw command's peak `|d''|` (m/s^2; `inf` for a step).
    pub peak_accel: f64,
    /// The raw command's peak `|d'|` (m/s; `inf` for a step).
    pub peak_speed: f64,
    /// How much later the shaped command reaches its end than the raw one
    /// (s; 0 if not applied).
    pub delay: f64,
}

impl Default for ShapingReport {
    fn default() -> Self {
        Self {
            reason: ShapeReason::Feasible,
            applied: false,
            accel_limit: f64::INFINITY,
            speed_limit: f64::INFINITY,
            peak_accel: 0.0,
            peak_speed: 0.0,
            delay: 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Form {
    Raw,
    Replaced(Trajectory),
    TimeScaled { t0: f64, k: f64 },
}

/// A command as followed: the raw one, or its shaped form (module docs).
/// Sampling does not allocate.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapedCommand {
    raw: Trajectory,
    form: Form,
    report: ShapingReport,
}

impl Default for ShapedCommand {
    fn default() -> Self {
        Self {
            raw: Trajectory::Hold,
            form: Form::Raw,
            report: ShapingReport::default(),
        }
    }
}

/// The fastest rest-to-rest trapezoid (50) over `distance` (m) from `start`
/// (s) within `lim` whose acceleration phase lasts at least `min_phase` (s),
/// and its duration (s). A triangle (`t_cruise = 0`) of phase `t_a` covers
/// `a t_a^2`, so the phase floor caps `a` at `|distance| / min_phase^2`.
fn rest_to_rest(start: f64, distance: f64, lim: Limits, min_phase: f64) -> (Trajectory, f64) {
    let a = lim.accel.min(distance.abs() / (min_phase * min_phase));
    let v = lim.speed.min(math::sqrt(distance.abs() * a));
    let t_accel = v / a;
    let t_cruise = (distance.abs() / v - t_accel).max(0.0);
    let accel = if distance < 0.0 { -a } else { a };
    let tr = Trajectory::Trapezoid {
        start,
        accel,
        t_accel,
        t_cruise,
    };
    (tr, 2.0 * t_accel + t_cruise)
}

/// Sampled commands (on the heap or in static storage, the same knots): one
/// time scale `k` for the peaks within `lim`, and the delay it adds.
fn time_scaled(knots: &[Knot], lim: Limits, report: &mut ShapingReport) -> (Form, f64) {
    let p = peaks(knots);
    report.peak_accel = p.accel;
    report.peak_speed = p.speed;
    let k_accel = math::sqrt(p.accel / lim.accel);
    let k_speed = p.speed / lim.speed;
    let k_jump = p.speed_jump / (lim.accel * JUMP_TIME);
    let k = k_accel.max(k_speed).max(k_jump);
    report.reason = if within(k, 1.0) || !k.is_finite() {
        ShapeReason::Feasible
    } else if k == k_accel {
        ShapeReason::Acceleration
    } else if k == k_speed {
        ShapeReason::Speed
    } else {
        ShapeReason::SpeedJump
    };
    match (report.reason, knots.first(), knots.last()) {
        (ShapeReason::Feasible, ..) | (_, None, _) | (_, _, None) => (Form::Raw, 0.0),
        (_, Some(first), Some(last)) => {
            let (t0, t1) = (first.time(), last.time());
            (Form::TimeScaled { t0, k }, (k - 1.0) * (t1 - t0))
        }
    }
}

/// `x <= lim` up to rounding (a command exactly at the limit is feasible).
fn within(x: f64, lim: f64) -> bool {
    x <= lim * (1.0 + 1e-12)
}

impl ShapedCommand {
    /// Shape `raw` for `lim` (module docs), with acceleration phases of at
    /// least `min_phase` (s) in the profiles it builds; with `enabled` false
    /// only report. A command that fails [`Trajectory::validate`] passes
    /// through.
    pub fn new(raw: &Trajectory, lim: Limits, min_phase: f64, enabled: bool) -> Self {
        let mut report = ShapingReport {
            accel_limit: lim.accel,
            speed_limit: lim.speed,
            ..ShapingReport::default()
        };
        let (form, delay) = match *raw {
            Trajectory::Hold => (Form::Raw, 0.0),
            Trajectory::Step { start, distance } => {
                if distance == 0.0 || !distance.is_finite() {
                    (Form::Raw, 0.0)
                } else {
                    report.reason = ShapeReason::Step;
                    report.peak_accel = f64::INFINITY;
                    report.peak_speed = f64::INFINITY;
                    let (tr, duration) = rest_to_rest(start, distance, lim, min_phase);
                    (Form::Replaced(tr), duration)
                }
            }
            Trajectory::Trapezoid {
                start,
                accel,
                t_accel,
                t_cruise,
            } => {
                let peak = (accel * t_accel).abs();
                report.peak_accel = if t_accel > 0.0 { accel.abs() } else { 0.0 };
                report.peak_speed = peak;
                if !within(report.peak_accel, lim.accel) {
                    report.reason = ShapeReason::Acceleration;
                } else if !within(peak, lim.speed) {
                    report.reason = ShapeReason::Speed;
                }
                let distance = accel * t_accel * (t_accel + t_cruise);
                if report.reason == ShapeReason::Feasible || !distance.is_finite() {
                    (Form::Raw, 0.0)
                } else {
                    // The same distance with the speed and acceleration
                    // clipped: `rest_to_rest` with the raw peak as a
                    // further speed limit.
                    let clip = Limits {
                        accel: lim.accel.min(accel.abs()),
                        speed: lim.speed.min(peak),
                    };
                    let (tr, duration) = rest_to_rest(start, distance, clip, min_phase);
                    (Form::Replaced(tr), duration - (2.0 * t_accel + t_cruise))
                }
            }
            #[cfg(feature = "std")]
            Trajectory::Samples(ref s) => time_scaled(s.knots(), lim, &mut report),
            Trajectory::StaticSamples(s) => time_scaled(s.knots(), lim, &mut report),
        };
        report.applied = enabled && form != Form::Raw;
        report.delay = if report.applied { delay } else { 0.0 };
        Self {
            raw: raw.clone(),
            form: if report.applied { form } else { Form::Raw },
            report,
        }
    }

    /// The command followed at `t` (s).
    pub fn sample(&self, t: f64) -> CommandSample {
        match self.form {
            Form::Raw => self.raw.sample(t),
            Form::Replaced(ref tr) => tr.sample(t),
            Form::TimeScaled { t0, k } => {
                if t <= t0 {
                    return self.raw.sample(t);
                }
                let mut c = self.raw.sample(t0 + (t - t0) / k);
                c.d_dot /= k;
                c.d_ddot /= k * k;
                c.phi_dot /= k;
                c
            }
        }
    }

    /// When the command followed leaves 0 (s), as [`Trajectory::start`].
    pub fn start(&self) -> Option<f64> {
        match self.form {
            Form::Raw => self.raw.start(),
            Form::Replaced(ref tr) => tr.start(),
            Form::TimeScaled { t0, k } => {
                self.raw
                    .start()
                    .map(|s| if s > t0 { t0 + (s - t0) * k } else { s })
            }
        }
    }

    /// The command as given.
    pub fn raw(&self) -> &Trajectory {
        &self.raw
    }

    /// What shaping did.
    pub fn report(&self) -> ShapingReport {
        self.report
    }
}
