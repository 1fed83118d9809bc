//! Disturbance observers: SPADO (15)-(17), the reaction torque observers
//! RTOB (41)-(44) with their parameter estimates, and the one-axis DOB + PD
//! used for the arm and the yaw (section IV-A, (47)-(48), Table II).
//!
//! # Sign convention
//!
//! Every estimate here is the generalized force on the *left-hand side* of
//! the axis' nominal model, `m w' + est = u`, i.e. `est = u - m w'`, where
//! `w` is a measured rate, `m` an inertia and `u` the generalized force the
//! motors applied. This is the paper's convention for SPADO (16) and for the
//! RTOB (whose estimates are the gravity terms `G3`, `G4` of (8), so that
//! (43)-(44) return `a1`, `b1`); for the DOB it means that on an axis
//! `m x'' = u + d` the estimate converges to `-d`, and the compensated command
//! is `m_n a_ref + d_hat`.
//!
//! # Common discretization (all observers)
//!
//! Each observer is the continuous DOB `est = LPF(u + g m w) - g m w` with
//! `LPF = g / (s + g)`, which is `LPF(u - d/dt (m w))`. It runs at the
//! sampling period `Ts` with `u` held over each step (zero-order hold, as the
//! controller applies it and as [`crate::plant::Plant::step`] integrates it).
//! At tick `k`, with the momentum `p = m w` (for the RTOB `p = m_i(q) . q'`):
//!
//! ```text
//! r[k]   = u[k-1] - (p[k] - p[k-1]) / Ts          (disturbance over step k-1 -> k)
//! est[k] = a est[k-1] + (1 - a) r[k],   a = exp(-g Ts)
//! ```
//!
//! i.e. the exact ZOH discretization of the LPF, `y[k+1] = a y[k] + (1-a) u[k]`
//! ([`LowPass`]), applied to the measured disturbance `r`. Written in the
//! paper's DOB form it is `est[k] = y[k] - K m w[k]`, `y[k] = a y[k-1] + (1-a)
//! (u[k-1] + K m w[k-1])` with `K = (1 - a) / Ts`. Two choices, made once here:
//!
//! - **Output timing.** `est[k]` contains the step that ends at tick `k`
//!   (`u[k-1]` and `w[k]`). In the DOB form this is `y[k]` *before* its update
//!   with `u[k]`: `u[k]` is computed *from* `est[k]` and has not acted yet, so
//!   using it ("output after the update") would be an algebraic loop. The
//!   one-step delay is causal, not a discretization artefact: the disturbance
//!   acting over a step shows only in the velocity at its end.
//! - **Gain `K = (1 - e^{-g Ts}) / Ts` instead of `g` on the rate.** With it
//!   the observer is exact: for a rigid axis `m w' = u - d`, `(p[k] - p[k-1])
//!   / Ts = u[k-1] - mean(d)` over the step, so `r[k]` *is* the step-mean
//!   disturbance, whatever the motion, and a constant disturbance is recovered
//!   with error exactly `a^k (est[0] - d)`, also while accelerating. With the
//!   literal `g` (`K / g = 0.953` at `g = 2 pi 15`, `Ts = 1 ms`) the estimate
//!   would carry a bias of about `-(g Ts / 2) m w'` (4.8 % of the inertial
//!   force for the RTOB, 1.3 % for SPADO). `K -> g` as `Ts -> 0`.
//!
//! The literal `g` can be selected ([`ObserverGain::Printed`], option
//! `observer_gain` of [`crate::shared::SharedOptions`]); it scales the rate
//! term of `r[k]` by `g Ts / (1 - e^{-g Ts})`, which is the DOB form with
//! `K = g`.
//!
//! Consequences: in steady state (constant disturbance) the estimate is the
//! disturbance exactly. The first sample after construction or reset only
//! records `p` (there is no rate difference yet); the estimate keeps its
//! initial value. A sample with a non-finite input is skipped: the state is
//! left untouched and the sample is counted (`rejected()`).
//!
//! Everything here is fixed-size: no heap, no panics.

use crate::error::CoreError;
use crate::math;
use crate::plant::Plant;
use core::f64::consts::TAU;
use nalgebra::Vector4;

fn check_positive(name: &'static str, value: f64, expected: &'static str) -> Result<(), CoreError> {
    crate::error::ensure(name, value, value > 0.0, expected)
}

fn check_finite(name: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(CoreError::InvalidArgument {
            name,
            value,
            expected: "a finite number",
        })
    }
}

fn check_ts(ts: f64) -> Result<(), CoreError> {
    check_positive("ts", ts, "a finite sampling period > 0 s")
}

// ---------------------------------------------------------------------------
// LowPass
// ---------------------------------------------------------------------------

/// First-order low-pass filter `g / (s + g)`, discretized exactly for an
/// input held over each sampling period (zero-order hold):
/// `y[k+1] = a y[k] + (1 - a) u[k]`, `a = exp(-g Ts)`.
///
/// This is the LPF of SPADO (17), the RTOB (41)-(42) and the DOBs of section
/// IV-A. Implemented as `y += (1 - a) (u - y)`, so that `y = u` is an exact
/// fixed point (a constant input is reproduced bit for bit in steady state).
#[derive(Clone, Debug, PartialEq)]
pub struct LowPass {
    a: f64,
    y: f64,
}

impl LowPass {
    /// A filter with cut-off `cutoff` (rad/s) sampled every `ts` (s), output 0.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] (`cutoff` or `ts`) unless both are
    /// finite and > 0.
    pub fn new(cutoff: f64, ts: f64) -> Result<Self, CoreError> {
        check_positive("cutoff", cutoff, "a finite cut-off > 0 rad/s")?;
        check_ts(ts)?;
        Ok(Self {
            a: math::exp(-cutoff * ts),
            y: 0.0,
        })
    }

    /// The pole `a = exp(-g Ts)` (-), in `[0, 1)`.
    pub fn pole(&self) -> f64 {
        self.a
    }

    /// The current output `y[k]` (unit of the input).
    pub fn value(&self) -> f64 {
        self.y
    }

    /// Set the output to `value` (a non-finite `value` sets 0).
    pub fn reset(&mut self, value: f64) {
        self.y = if value.is_finite() { value } else { 0.0 };
    }

    /// Advance one period with input `u` held over it and return the new
    /// output `y[k+1]`, the exact filter output at the end of the period.
    /// A non-finite `u` is ignored (the output is held and returned).
    pub fn update(&mut self, u: f64) -> f64 {
        if u.is_finite() {
            self.y += (1.0 - self.a) * (u - self.y);
        }
        self.y
    }
}

// ---------------------------------------------------------------------------
// The shared observer core
// ---------------------------------------------------------------------------

/// The gain `K` on the rate in the DOB form of every observer (SPADO (17),
/// the RTOB (41)-(42), the DOBs of (47)-(48)), see the module docs. A named
/// option (the paper prints the continuous-time observers only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObserverGain {
    /// (Default.) `K = (1 - e^{-g Ts}) / Ts`: the observer recovers the
    /// step-mean disturbance exactly, also while accelerating.
    #[default]
    Exact,
    /// `K = g`, the cut-off as printed in (17), (41)-(42): the estimate
    /// carries a bias of about `-(g Ts / 2) m w'` while the axis accelerates.
    Printed,
}

impl ObserverGain {
    /// The factor on the rate term of `r[k]`: 1 for [`ObserverGain::Exact`],
    /// `g Ts / (1 - e^{-g Ts})` for [`ObserverGain::Printed`] (-).
    pub fn rate_scale(self, cutoff: f64, ts: f64) -> f64 {
        match self {
            Self::Exact => 1.0,
            Self::Printed => {
                let one_minus_a = 1.0 - math::exp(-cutoff * ts);
                if one_minus_a > 0.0 {
                    cutoff * ts / one_minus_a
                } else {
                    1.0
                }
            }
        }
    }
}

/// `est[k] = LPF(u[k-1] - (p[k] - p[k-1]) / Ts)`, see the module docs.
#[derive(Clone, Debug, PartialEq)]
struct Core {
    lpf: LowPass,
    inv_ts: f64,
    p_prev: f64,
    primed: bool,
    /// [`ObserverGain::rate_scale`]: 1 unless the printed gain is selected.
    rate_scale: f64,
    cutoff: f64,
}

impl Core {
    fn new(cutoff: f64, cutoff_name: &'static str, ts: f64) -> Result<Self, CoreError> {
        check_positive(cutoff_name, cutoff, "a finite cut-off > 0 rad/s")?;
        check_ts(ts)?;
        Ok(Self {
            lpf: LowPass::new(cutoff, ts)?,
            inv_ts: 1.0 / ts,
            p_prev: 0.0,
            primed: false,
            rate_scale: 1.0,
            cutoff,
        })
    }

    fn set_gain(&mut self, gain: ObserverGain) {
        self.rate_scale = gain.rate_scale(self.cutoff, 1.0 / self.inv_ts);
    }

    fn estimate(&self) -> f64 {
        self.lpf.value()
    }

    /// Back to "no sample yet", with estimate `est0`.
    fn reset(&mut self, est0: f64) {
        self.lpf.reset(est0);
        self.p_prev = 0.0;
        self.primed = false;
    }

    /// Forget the previous sample but keep the estimate: the next sample
    /// primes again (after a gap of rejected or skipped samples, a rate from
    /// the stale sample would be a spike).
    fn resync(&mut self) {
        self.primed = false;
    }

    /// First sample: record the momentum, set the estimate.
    fn prime(&mut self, p: f64, est0: f64) {
        self.lpf.reset(est0);
        self.p_prev = p;
        self.primed = true;
    }

    /// The measured disturbance `r[k]` of the step that just ended.
    fn raw(&self, u_step: f64, p: f64) -> f64 {
        u_step - self.rate_scale * (p - self.p_prev) * self.inv_ts
    }

    /// Filter `r` (finite, from [`Core::raw`]) and record `p`.
    fn commit(&mut self, r: f64, p: f64) -> f64 {
        self.p_prev = p;
        self.lpf.update(r)
    }

    /// Prime or update with one sample; `false` (and nothing changed) if the
    /// sample is not finite.
    fn step(&mut self, u_step: f64, p: f64) -> bool {
        if !(u_step.is_finite() && p.is_finite()) {
            return false;
        }
        if !self.primed {
            let est = self.estimate();
            self.prime(p, est);
            return true;
        }
        let r = self.raw(u_step, p);
        if !r.is_finite() {
            return false;
        }
        self.commit(r, p);
        true
    }
}

// ---------------------------------------------------------------------------
// SPADO
// ---------------------------------------------------------------------------

/// The part of the API that SPADO and the DOB share, both one [`Core`] and a
/// count of rejected samples: the rate gain, resync, reset, the count.
macro_rules! single_core_api {
    ($t:ident) => {
        impl $t {
            /// The same observer with the rate gain `gain` ([`ObserverGain`]).
            pub fn with_gain(mut self, gain: ObserverGain) -> Self {
                self.core.set_gain(gain);
                self
            }

            /// Keep the estimate but forget the previous sample (see the
            /// module docs): call after a gap in the measurements.
            pub fn resync(&mut self) {
                self.core.resync();
            }

            /// Estimate 0, no sample recorded, rejection count 0.
            pub fn reset(&mut self) {
                self.core.reset(0.0);
                self.rejected = 0;
            }

            /// Samples skipped because an input was not finite, since the
            /// last reset.
            pub fn rejected(&self) -> u64 {
                self.rejected
            }
        }
    };
}

single_core_api!(Spado);
single_core_api!(Dob);

/// Configuration of [`Spado`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpadoConfig {
    /// `g_sp`: cut-off of the LPF (rad/s); Table II: `2 pi 4`.
    pub cutoff: f64,
    /// `m_n11`: nominal translational inertia (kg), (12).
    pub m_n11: f64,
    /// `m_n31`: nominal pitch-translation coupling (kg m), (12).
    pub m_n31: f64,
    /// `m_n33`: nominal pitch inertia (kg m^2), (12).
    pub m_n33: f64,
}

impl SpadoConfig {
    /// Table II cut-off `g_sp = 2 pi 4` (rad/s).
    pub const TABLE2_CUTOFF: f64 = TAU * 4.0;

    /// The Table II cut-off with the given nominal inertias (kg, kg m,
    /// kg m^2).
    pub fn table2(m_n11: f64, m_n31: f64, m_n33: f64) -> Self {
        Self {
            cutoff: Self::TABLE2_CUTOFF,
            m_n11,
            m_n31,
            m_n33,
        }
    }

    /// Check the configuration.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the field: `cutoff`, `m_n11`,
    /// `m_n33` must be finite and > 0, `m_n31` finite.
    pub fn validate(&self) -> Result<(), CoreError> {
        check_positive("cutoff", self.cutoff, "a finite cut-off > 0 rad/s")?;
        check_positive("m_n11", self.m_n11, "a finite inertia > 0 kg")?;
        check_finite("m_n31", self.m_n31)?;
        check_positive("m_n33", self.m_n33, "a finite inertia > 0 kg m^2")
    }
}

/// SPADO, the synthesized pitch angle disturbance observer, (15)-(17).
///
/// Model (16): `m_n33 theta_p'' + tau_s^dis = -(m_n31 / m_n11) f_d`, the
/// pitch dynamics (14) with the translational disturbance of (13) folded in
/// through (15). (14) as printed reads `m_n31 theta_p'' + m_n33 theta_p'`; the
/// second term must be `m_n33 theta_p''` (docs/model.md section 2 item 2) and
/// the first belongs to `d''` — (16) is the consistent form, and is what is
/// implemented. Estimate (17):
/// `tau_s^dis = LPF(-(m_n31/m_n11) f_d + g_sp m_n33 theta_p') - g_sp m_n33
/// theta_p'` (N m), discretized as described in the module docs.
///
/// Per tick `k`: measure `theta_p'[k]`, call [`Spado::update`] with the
/// `f_d` applied over the step that just ended (after any saturation), then
/// use [`Spado::estimate`] to compute the next `f_d`.
#[derive(Clone, Debug, PartialEq)]
pub struct Spado {
    config: SpadoConfig,
    ratio: f64,
    core: Core,
    rejected: u64,
}

impl Spado {
    /// A SPADO sampled every `ts` (s), estimate 0.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for an invalid configuration (see
    /// [`SpadoConfig::validate`]) or `ts` not finite and > 0.
    pub fn new(config: SpadoConfig, ts: f64) -> Result<Self, CoreError> {
        config.validate()?;
        Ok(Self {
            ratio: config.m_n31 / config.m_n11,
            core: Core::new(config.cutoff, "cutoff", ts)?,
            config,
            rejected: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SpadoConfig {
        &self.config
    }

    /// The right-hand side of (16), `-(m_n31 / m_n11) f_d` (N m), for a
    /// translational force `f_d` (N).
    pub fn pseudo_input(&self, f_d: f64) -> f64 {
        -self.ratio * f_d
    }

    /// The current estimate `tau_s^dis` (N m), (17).
    pub fn estimate(&self) -> f64 {
        self.core.estimate()
    }

    /// One tick: `f_d` (N) is the translational force (11) applied over the
    /// step that just ended, `theta_p_dot` (rad/s) the pitch rate measured
    /// now. Returns the updated estimate (N m). The first call after
    /// construction or [`Spado::reset`] only records `theta_p_dot`. A
    /// non-finite input is skipped (estimate held, counted in
    /// [`Spado::rejected`]).
    pub fn update(&mut self, f_d: f64, theta_p_dot: f64) -> f64 {
        let u = self.pseudo_input(f_d);
        let p = self.config.m_n33 * theta_p_dot;
        if !(f_d.is_finite() && theta_p_dot.is_finite() && self.core.step(u, p)) {
            self.rejected += 1;
        }
        self.core.estimate()
    }
}

// ---------------------------------------------------------------------------
// RTOB
// ---------------------------------------------------------------------------

/// Configuration of [`Rtob`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RtobConfig {
    /// `g_rp`: cut-off of the pitch RTOB (41) (rad/s); Table II: `2 pi 15`.
    pub cutoff_pitch: f64,
    /// `g_ra`: cut-off of the arm RTOB (42) (rad/s); Table II: `2 pi 15`.
    pub cutoff_arm: f64,
    /// Option `coriolis` (41)-(42): subtract the model's Coriolis,
    /// centrifugal and nonholonomic terms `tau_c3`, `tau_c4` (rows 3 and 4 of
    /// `C(q, q')`, (7)) from the observer input. Default `true`; the
    /// prototype of docs/model.md (section 3) left them out.
    pub coriolis: bool,
    /// Option `friction` (41)-(42): remove the model's friction torques
    /// `tau_p^fric`, `tau_a^fric` (rows 3 and 4 of
    /// [`Plant::friction`]) from the observer input. Default `true`.
    pub friction: bool,
    /// Option `inertia_rate` (not in the paper; default `true`, set `false`
    /// for (41)-(42) as printed): add
    /// `(M'(q) q')_i`, rows 3 and 4, to the observer input. The DOB form of
    /// (41)-(42) filters the rate of the momentum `m_i(q) . q'`, which is
    /// `m_i . q'' + m_i' . q'`; the paper models only the first term, so with
    /// the configuration-dependent rows of `M(q)` its estimates carry a bias
    /// `-LPF((M' q')_i)` whenever the robot moves. With `coriolis` and
    /// `inertia_rate` both on, the input is `-R_w f_d + dT/d theta_p` (and
    /// `n_a tau_a + dT/d theta_a`), the generalized-momentum observer, which
    /// is exact for any motion when the model is right. `M'(q) q'` is in
    /// closed form ([`Plant::pitch_arm_rows`]).
    pub inertia_rate: bool,
    /// `a1` is updated by (43) only when `|sin theta_p| > a1_guard`, and held
    /// otherwise: (43) divides by `sin theta_p` (docs/model.md section 2 item
    /// 7). Default 0.05 (-), must lie in `[0, 1)`.
    pub a1_guard: f64,
}

impl Default for RtobConfig {
    /// Table II cut-offs, `coriolis`, `friction` and `inertia_rate` on,
    /// `a1_guard = 0.05`.
    fn default() -> Self {
        Self {
            cutoff_pitch: TAU * 15.0,
            cutoff_arm: TAU * 15.0,
            coriolis: true,
            friction: true,
            inertia_rate: true,
            a1_guard: 0.05,
        }
    }
}

impl RtobConfig {
    /// Check the configuration.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the field: the cut-offs must be
    /// finite and > 0, `a1_guard` finite in `[0, 1)`.
    pub fn validate(&self) -> Result<(), CoreError> {
        check_positive(
            "cutoff_pitch",
            self.cutoff_pitch,
            "a finite cut-off > 0 rad/s",
        )?;
        check_positive("cutoff_arm", self.cutoff_arm, "a finite cut-off > 0 rad/s")?;
        if self.a1_guard.is_finite() && self.a1_guard >= 0.0 && self.a1_guard < 1.0 {
            Ok(())
        } else {
            Err(CoreError::InvalidArgument {
                name: "a1_guard",
                value: self.a1_guard,
                expected: "a finite number in [0, 1)",
            })
        }
    }
}

/// What one [`Rtob::update`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RtobStatus {
    /// First sample after construction or reset: recorded; the estimates
    /// are the initial ones (`tau_a = b1`, `tau_p = -a1 sin theta_p + b1`).
    Primed,
    /// Both torque estimates, `a1` (43) and `b1` (44) updated.
    Updated,
    /// Torque estimates and `b1` updated; `a1` held because
    /// `|sin theta_p| <= a1_guard`.
    A1Held,
    /// An input (or a model output) was not finite: nothing changed.
    Rejected,
}

/// `|sin psi|` below which [`load_mass_from_b1`] gives no estimate (-).
pub const LOAD_MASS_SIN_GUARD: f64 = 0.05;

/// The reaction torque observers (41)-(42) and the parameter estimates
/// (43)-(44).
///
/// Row `i` (3: pitch, 4: arm) of `M(q) q'' + C + G = E tau + friction`
/// (5)-(10) gives, with the model's rows `m_i` of `M(q)` at the measured `q`:
///
/// ```text
/// tau_p^rtob = LPF(-R_w f_d + g_rp m_3 . q' - tau_c3 - tau_p^fric) - g_rp m_3 . q'    (41)
/// tau_a^rtob = LPF( n_a tau_a + g_ra m_4 . q' - tau_c4 - tau_a^fric) - g_ra m_4 . q'   (42)
/// a1 = -(tau_p^rtob - tau_a^rtob) / sin theta_p                                        (43)
/// b1 = tau_a^rtob                                                                       (44)
/// ```
///
/// (N m). The friction torques of the paper are on the left-hand side; the
/// model's [`Plant::friction`] returns generalized friction *forces* (right
/// side), so `-tau^fric` is `+friction[i]`. By default
/// ([`RtobConfig::inertia_rate`]) the input also carries `(M'(q) q')_i`,
/// which (41)-(42) as printed lack; with it, and the model right, the
/// estimates converge to the gravity terms `G3 = -a1 sin theta_p + b1` and
/// `G4 = b1` of (8) in any motion, which is why (43)-(44) hold (without it,
/// only at rest). The state-dependent model
/// terms are averaged over the step (trapezoid of the two samples); `f_d`
/// and `tau_a` are held over it. Discretization: module docs.
///
/// The model plant (the controller's belief, with its own parameters) is
/// passed to every [`Rtob::update`]; `R_w` and `n_a` come from its
/// parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Rtob {
    config: RtobConfig,
    pitch: Core,
    arm: Core,
    /// State-dependent input terms of rows 3 and 4 at the previous sample.
    h_prev: [f64; 2],
    a1: f64,
    b1: f64,
    a1_init: f64,
    b1_init: f64,
    rejected: u64,
}

impl Rtob {
    /// RTOBs sampled every `ts` (s), with initial estimates `a1_init`,
    /// `b1_init` (N m; normally the model's values, [`Plant::a1`] and
    /// [`Plant::b1`] at the expected posture).
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for an invalid configuration (see
    /// [`RtobConfig::validate`]), `ts` not finite and > 0, or a non-finite
    /// initial estimate.
    pub fn new(config: RtobConfig, ts: f64, a1_init: f64, b1_init: f64) -> Result<Self, CoreError> {
        config.validate()?;
        check_finite("a1_init", a1_init)?;
        check_finite("b1_init", b1_init)?;
        let mut pitch = Core::new(config.cutoff_pitch, "cutoff_pitch", ts)?;
        let mut arm = Core::new(config.cutoff_arm, "cutoff_arm", ts)?;
        pitch.reset(0.0);
        arm.reset(b1_init);
        Ok(Self {
            config,
            pitch,
            arm,
            h_prev: [0.0; 2],
            a1: a1_init,
            b1: b1_init,
            a1_init,
            b1_init,
            rejected: 0,
        })
    }

    /// The same observers with the rate gain `gain` ([`ObserverGain`]).
    pub fn with_gain(mut self, gain: ObserverGain) -> Self {
        self.pitch.set_gain(gain);
        self.arm.set_gain(gain);
        self
    }

    /// The configuration.
    pub fn config(&self) -> &RtobConfig {
        &self.config
    }

    /// `tau_p^rtob` (N m), (41).
    pub fn tau_pitch(&self) -> f64 {
        self.pitch.estimate()
    }

    /// `tau_a^rtob` (N m), (42).
    pub fn tau_arm(&self) -> f64 {
        self.arm.estimate()
    }

    /// The estimate of `a1` (N m), (43).
    pub fn a1(&self) -> f64 {
        self.a1
    }

    /// The estimate of `b1` (N m), (44).
    pub fn b1(&self) -> f64 {
        self.b1
    }

    /// Samples rejected since the last reset.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Keep the estimates but forget the previous sample: the next update
    /// primes again from the current `a1`, `b1`. Call after a gap in the
    /// measurements.
    pub fn resync(&mut self) {
        self.pitch.resync();
        self.arm.resync();
    }

    /// Back to the construction values; no sample recorded.
    pub fn reset(&mut self) {
        self.a1 = self.a1_init;
        self.b1 = self.b1_init;
        self.pitch.reset(0.0);
        self.arm.reset(self.b1_init);
        self.h_prev = [0.0; 2];
        self.rejected = 0;
    }

    /// [`Rtob::reset`] with new initial estimates (N m), which also become
    /// the values of later resets.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for a non-finite value (nothing is
    /// changed then).
    pub fn reset_to(&mut self, a1_init: f64, b1_init: f64) -> Result<(), CoreError> {
        check_finite("a1_init", a1_init)?;
        check_finite("b1_init", b1_init)?;
        self.a1_init = a1_init;
        self.b1_init = b1_init;
        self.reset();
        Ok(())
    }

    /// The load mass (kg) implied by the current `b1` estimate at absolute
    /// arm angle `psi` (rad), see [`load_mass_from_b1`].
    pub fn load_mass(&self, model: &Plant, psi: f64) -> Option<f64> {
        load_mass_from_b1(model, self.b1, psi)
    }

    /// One tick. `q`, `qd` are the measured configuration and rates now
    /// (m, rad; m/s, rad/s); `f_d` (N, (11)) and `tau_a` (N m, motor side)
    /// the inputs applied over the step that just ended (after saturation);
    /// `model` the controller's plant model. Updates (41)-(42), then `b1`
    /// (44) and, when `|sin theta_p| > a1_guard`, `a1` (43).
    ///
    /// If any input, or the model's terms at them, is not finite, nothing
    /// changes and [`RtobStatus::Rejected`] is returned.
    pub fn update(
        &mut self,
        model: &Plant,
        q: &Vector4<f64>,
        qd: &Vector4<f64>,
        f_d: f64,
        tau_a: f64,
    ) -> RtobStatus {
        let finite_in = q.iter().chain(qd.iter()).all(|x| x.is_finite())
            && f_d.is_finite()
            && tau_a.is_finite();
        if !finite_in {
            return self.reject();
        }
        // Every model term of rows 3 and 4 from one evaluation of the
        // configuration; the options only choose which terms enter, so the
        // work per tick does not depend on them or on the state.
        let rows = model.pitch_arm_rows(q, qd);
        let [p3, p4] = rows.momentum;
        let (mut h3, mut h4) = (0.0, 0.0);
        if self.config.coriolis {
            h3 -= rows.coriolis[0];
            h4 -= rows.coriolis[1];
        }
        if self.config.friction {
            h3 += rows.friction[0];
            h4 += rows.friction[1];
        }
        if self.config.inertia_rate {
            h3 += rows.inertia_rate[0];
            h4 += rows.inertia_rate[1];
        }
        if !(p3.is_finite() && p4.is_finite() && h3.is_finite() && h4.is_finite()) {
            return self.reject();
        }
        let s = rows.sin_theta_p;
        if !self.pitch.primed {
            let est_p = -self.a1 * s + self.b1;
            if !est_p.is_finite() {
                return self.reject();
            }
            self.pitch.prime(p3, est_p);
            self.arm.prime(p4, self.b1);
            self.h_prev = [h3, h4];
            return RtobStatus::Primed;
        }
        let params = model.params();
        let u3 = -params.wheel_radius * f_d + 0.5 * (self.h_prev[0] + h3);
        let u4 = params.arm_gear_ratio * tau_a + 0.5 * (self.h_prev[1] + h4);
        let (r3, r4) = (self.pitch.raw(u3, p3), self.arm.raw(u4, p4));
        if !(r3.is_finite() && r4.is_finite()) {
            return self.reject();
        }
        let tau_p = self.pitch.commit(r3, p3);
        let tau_a_est = self.arm.commit(r4, p4);
        self.h_prev = [h3, h4];
        self.b1 = tau_a_est;
        let guard = self.config.a1_guard;
        if s > guard || s < -guard {
            self.a1 = -(tau_p - tau_a_est) / s;
            RtobStatus::Updated
        } else {
            RtobStatus::A1Held
        }
    }

    fn reject(&mut self) -> RtobStatus {
        self.rejected += 1;
        RtobStatus::Rejected
    }
}

/// The load mass (kg) implied by `b1` (N m) at absolute arm angle `psi`
/// (rad), with the model's arm mass `m_a`, arm CoG distance `l_a`, load
/// distance `l_l` and gravity `g`: from (26),
/// `b1 = -(m_a l_a + m_l l_l) g sin psi`, so
/// `m_l = (-b1 / (g sin psi) - m_a l_a) / l_l`.
///
/// `None` where this is ill-conditioned or undefined: `|sin psi| <=`
/// [`LOAD_MASS_SIN_GUARD`], `l_l = 0`, or a non-finite result. The value is
/// not clamped: a negative mass means the arm carries less than the model's
/// bare arm.
pub fn load_mass_from_b1(model: &Plant, b1: f64, psi: f64) -> Option<f64> {
    let p = model.params();
    let s = math::sin(psi);
    if (-LOAD_MASS_SIN_GUARD..=LOAD_MASS_SIN_GUARD).contains(&s) || p.load_distance <= 0.0 {
        return None;
    }
    let m = (-b1 / (p.gravity * s) - p.arm_mass * p.arm_com_length) / p.load_distance;
    m.is_finite().then_some(m)
}

// ---------------------------------------------------------------------------
// DOB + PD
// ---------------------------------------------------------------------------

/// Configuration of [`Dob`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DobPdConfig {
    /// P gain `K_p` (1/s^2).
    pub kp: f64,
    /// D gain `K_d` (1/s).
    pub kd: f64,
    /// Cut-off of the DOB's LPF (rad/s).
    pub cutoff: f64,
    /// Nominal inertia `m_n` of the axis (kg m^2).
    pub m_n: f64,
}

impl DobPdConfig {
    /// Arm axis, Table II: `K_pf = 100`, `K_df = 20`, `g_ad = 2 pi 5`, with
    /// the nominal inertia `m_n44` (kg m^2). Command (47):
    /// `theta_a^cmd = pi/2 - theta_p`.
    pub fn arm_table2(m_n44: f64) -> Self {
        Self {
            kp: 100.0,
            kd: 20.0,
            cutoff: TAU * 5.0,
            m_n: m_n44,
        }
    }

    /// Yaw axis, Table II: `K_pr = 100`, `K_dr = 20`, `g_rd = 2 pi 4`, with
    /// the nominal inertia `m_n22` (kg m^2). Command (48): `phi_v^cmd = 0`.
    pub fn yaw_table2(m_n22: f64) -> Self {
        Self {
            kp: 100.0,
            kd: 20.0,
            cutoff: TAU * 4.0,
            m_n: m_n22,
        }
    }

    /// Check the configuration.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the field: `kp`, `kd` finite,
    /// `cutoff` and `m_n` finite and > 0.
    pub fn validate(&self) -> Result<(), CoreError> {
        check_finite("kp", self.kp)?;
        check_finite("kd", self.kd)?;
        check_positive("cutoff", self.cutoff, "a finite cut-off > 0 rad/s")?;
        check_positive("m_n", self.m_n, "a finite inertia > 0 kg m^2")
    }
}

/// A one-axis DOB + PD, as used for the arm (47) and the yaw (48) in
/// section IV-A (Fig. 5).
///
/// - Reference acceleration: `a_ref = K_p (x_cmd - x) + K_d (x'_cmd - x')`.
/// - Disturbance estimate: `d_hat = LPF(u + g m_n x') - g m_n x'`, with `u`
///   the generalized force actually applied on the axis (arm: `n_a tau_a`;
///   yaw: `(L_t n_w / (2 R_w)) (tau_r - tau_l)`, row 2 of `E` (9)),
///   discretized as in the module docs. On an axis `m x'' = u + d` it
///   converges to `-d`.
/// - Command (generalized force, before saturation): `m_n a_ref + d_hat`.
///
/// Order per tick `k`: measure `x[k]`, `x'[k]`;
/// [`Dob::observe`]`(u_applied[k-1], x'[k])`; `u = `[`Dob::command`]`(...)`;
/// saturate and apply `u`, keep the applied value for the next
/// `observe`. [`Dob::step`] does the first two in one call.
#[derive(Clone, Debug, PartialEq)]
pub struct Dob {
    config: DobPdConfig,
    core: Core,
    rejected: u64,
}

impl Dob {
    /// A DOB + PD sampled every `ts` (s), estimate 0.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for an invalid configuration (see
    /// [`DobPdConfig::validate`]) or `ts` not finite and > 0.
    pub fn new(config: DobPdConfig, ts: f64) -> Result<Self, CoreError> {
        config.validate()?;
        Ok(Self {
            core: Core::new(config.cutoff, "cutoff", ts)?,
            config,
            rejected: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DobPdConfig {
        &self.config
    }

    /// The disturbance estimate `d_hat` (N m, or N for a linear axis).
    pub fn estimate(&self) -> f64 {
        self.core.estimate()
    }

    /// Update the estimate: `u_applied` is the generalized force applied
    /// over the step that just ended (after saturation), `xdot` the rate
    /// measured now. Returns `d_hat`. The first call after construction or
    /// reset only records `xdot`; a non-finite input is skipped (counted in
    /// [`Dob::rejected`]).
    pub fn observe(&mut self, u_applied: f64, xdot: f64) -> f64 {
        let p = self.config.m_n * xdot;
        if !(u_applied.is_finite() && xdot.is_finite() && self.core.step(u_applied, p)) {
            self.rejected += 1;
        }
        self.core.estimate()
    }

    /// `a_ref = K_p (x_cmd - x) + K_d (xdot_cmd - xdot)` (rad/s^2, or
    /// m/s^2).
    pub fn reference_acceleration(&self, x_cmd: f64, xdot_cmd: f64, x: f64, xdot: f64) -> f64 {
        self.config.kp * (x_cmd - x) + self.config.kd * (xdot_cmd - xdot)
    }

    /// The generalized force to apply, `m_n a_ref + d_hat`, before any
    /// saturation, with the current estimate (call [`Dob::observe`] first
    /// in the tick). Does not change the observer. Non-finite arguments give
    /// a non-finite command.
    pub fn command(&self, x_cmd: f64, xdot_cmd: f64, x: f64, xdot: f64) -> f64 {
        self.config.m_n * self.reference_acceleration(x_cmd, xdot_cmd, x, xdot) + self.estimate()
    }

    /// [`Dob::observe`]`(u_applied_prev, xdot)` then
    /// [`Dob::command`]`(x_cmd, xdot_cmd, x, xdot)`.
    pub fn step(
        &mut self,
        u_applied_prev: f64,
        x_cmd: f64,
        xdot_cmd: f64,
        x: f64,
        xdot: f64,
    ) -> f64 {
        self.observe(u_applied_prev, xdot);
        self.command(x_cmd, xdot_cmd, x, xdot)
    }
}
