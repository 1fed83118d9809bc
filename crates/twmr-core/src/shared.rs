//! The parts both methods share (Fig. 2 and Fig. 5): SPADO, the RTOB and the
//! model it updates, the arm and yaw DOB + PD, and the split of `f_d` and the
//! yaw torque into wheel torques.
//!
//! Two sets of nominal inertias are kept apart, both named options of the
//! docs/model.md (section 2, item 9): SPADO's (17), fixed at the
//! a priori model, and the internal model's (21)-(22), which follow the load
//! the controller has estimated.

use crate::attitude::{AttitudeEstimator, AttitudeOptions, ImuSample};
use crate::constraints::{force_limit, InputBounds};
use crate::control::{clamp, wheel_torques, NominalInertias, Status, TickInfo};
use crate::error::{ensure, CoreError};
use crate::math;
use crate::monitor::{AccelerationModel, Monitor, MonitorOptions};
use crate::observers::{Dob, DobPdConfig, ObserverGain, Rtob, RtobConfig, Spado, SpadoConfig};
use crate::params::RobotParams;
use crate::pfc::{EmSign, InternalModel};
use crate::plant::{Plant, State, Torque};
use crate::shaping::ShapingOptions;
use core::f64::consts::{FRAC_PI_2, TAU};

/// How the controller learns the load it carries (the paper: the RTOB, eq.
/// (41)-(44), "updates the internal model"). A named option; see
/// docs/model.md, section 3, for why the literal reading is fragile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoadEstimation {
    /// Never: `a1`, `b1` and the nominal inertias stay those of the a priori
    /// model.
    Off,
    /// (Default.) The RTOB runs while the command holds; when the motion
    /// starts, the load mass implied by its `b1` (eq. 44, with the model's arm
    /// geometry and `l_l`) is latched into the model: `a1`, `b1` (eq. 25-26)
    /// and the internal model's nominal inertias follow it. No updates during
    /// the motion (SPADO absorbs what is left).
    LatchAtStart,
    /// The paper's (43)-(44) read literally: every `period` ticks `a1` and
    /// `b1` come from the RTOB; with `update_inertias`, the internal model's
    /// nominal inertias follow the load implied by `b1` too.
    ///
    /// Guard (not in the paper): an update is accepted only when the RTOB's
    /// `a1` is finite and `> 0` (and `b1` finite); otherwise the model keeps
    /// its last `a1`, `b1`. `a1 = {m_b l_p + (m_a + m_l) L_p} g` (25) is
    /// positive for every physical robot, and the internal model (21) and the
    /// pitch command (49) divide by it: a zero `a1` from (43) (e.g. the
    /// pitch and arm estimates equal for a moment) would make the command
    /// infinite, a negative one would flip the sign of the model's gravity
    /// term and so of the gains. (43) itself is guarded by
    /// [`RtobConfig::a1_guard`] near `sin theta_p = 0`. Tested by
    /// `continuous_estimation_rejects_a_non_positive_a1`.
    Continuous {
        /// Ticks between model updates (>= 1).
        period: u32,
        /// Also update the nominal inertias from the implied load.
        update_inertias: bool,
    },
}

/// Where the load latched at the motion start comes from (with
/// [`LoadEstimation::LatchAtStart`]). A named option; not in the paper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LatchSource {
    /// The RTOB's `b1`, eq. (44), at the start of the motion.
    Rtob,
    /// (Default.) The RTOB's `b1` averaged over the hold (time constant
    /// `posture_average_time`): while the robot still wobbles, the arm row's
    /// error is proportional to accelerations that swing about zero, and the
    /// average cancels much of it (`docs/reliability.md`).
    #[default]
    RtobAverage,
    /// The posture averaged over the hold, read as balanced
    /// (`a1 sin theta_p = b1`, `G3 = 0`); it needs no inertia, but a robot
    /// whose model is wrong does not average its balance pitch while held,
    /// and the robustness study finds it worse than [`LatchSource::Rtob`]
    /// (`docs/reliability.md`).
    AveragePosture,
}

/// Which `B3` the internal model uses (eq. 22, 45). A named option.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum B3Source {
    /// (Default.) The ratio of translational to pitch acceleration of the
    /// linearized robot: eliminating `f_d` from the `d` and `theta_p` rows,
    /// `(R_w m11 + m31) d'' = a1 theta_p - b1 - (m33 + R_w m13) theta_p''`, so
    /// `B3 = -Ts (m_n33 + R_w m_n31) / (R_w m_n11 + m_n31)`.
    #[default]
    Linearized,
    /// Eq. (22)/(45) as printed: `B3 = -Ts m_n33 / (R_w m_n11 + m_n31)`
    /// (unstable with the default design: docs/model.md, section 3).
    Paper45,
}

impl B3Source {
    /// `B3` for the nominal inertias `n`, wheel radius `r` (m) and period `ts` (s).
    pub fn b3(self, n: &NominalInertias, r: f64, ts: f64) -> f64 {
        let num = match self {
            Self::Linearized => n.m33 + r * n.m31,
            Self::Paper45 => n.m33,
        };
        -ts * num / n.den(r)
    }
}

/// Gains of a DOB + PD loop (Table II).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdDobGains {
    /// Proportional gain (1/s^2).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
    /// DOB cut-off (rad/s).
    pub cutoff: f64,
}

/// How `b1` enters the pitch command (49). A named option: (49) is garbled
/// in print (docs/model.md, section 2 item 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PitchCommand {
    /// (Default.) `theta_p^cmd = (R_w m_n11 + m_n31) / a1 * d''^cmd + b1 / a1`:
    /// with `G3 = -a1 sin theta_p + b1` (8), (25)-(26), the robot at rest is
    /// balanced at `sin theta_p = b1 / a1`, so `+b1/a1` is the lean that holds
    /// the load (negative: a load held forward makes the body lean back).
    #[default]
    Balanced,
    /// `theta_p^cmd = (R_w m_n11 + m_n31) / a1 * d''^cmd - b1 / a1`, the sign
    /// printed in (49): it commands the lean of the mirrored load, which is no
    /// equilibrium of the robot.
    Paper49,
}

/// Options shared by both methods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharedOptions {
    /// Controller sampling period `Ts` (s, Table II: 1 ms).
    pub ts: f64,
    /// SPADO cut-off `g_sp` (rad/s, Table II: 2 pi 4).
    pub spado_cutoff: f64,
    /// RTOB settings (Table II: `g_rp = g_ra = 2 pi 15`).
    pub rtob: RtobConfig,
    /// Arm DOB + PD (47): `K_pf = 100`, `K_df = 20`, `g_ad = 2 pi 5`.
    pub arm: PdDobGains,
    /// Yaw DOB + PD (48): `K_pr = 100`, `K_dr = 20`, `g_rd = 2 pi 4`.
    pub yaw: PdDobGains,
    /// How the load is learned.
    pub load_estimation: LoadEstimation,
    /// What the latch of [`LoadEstimation::LatchAtStart`] reads.
    pub latch_source: LatchSource,
    /// Time constant of the posture average of [`LatchSource::AveragePosture`] (s).
    pub posture_average_time: f64,
    /// At reset, take the load implied by the measured posture, assuming the
    /// robot stands balanced at rest (`G3 = 0`: `a1 sin theta_p = b1`). Not in
    /// the paper; docs/model.md (section 3) shows the RTOB alone is too late.
    pub load_from_initial_posture: bool,
    /// Posture `(theta_p, theta_a)` (rad) of the nominal inertias (section
    /// III-E: `(0, pi/2)`).
    pub nominal_posture: (f64, f64),
    /// With [`LoadEstimation::LatchAtStart`], also follow the RTOB's load
    /// estimate every this many ticks while the command holds (the robot is
    /// near standstill, where the RTOB's `b1` does not depend on the
    /// inertias); 0 (default): only latch at the start. Not in the paper:
    /// following the estimate during the hold closes an estimate-to-model
    /// loop that makes the robot fall in most cases of the robustness study
    /// (`docs/reliability.md`).
    pub hold_tracking_period: u32,
    /// While measurements are bad (a non-finite entry), hold the last good
    /// torque for up to this many ticks, then output zero torque (the safe
    /// value). Default 20 (20 ms at 1 kHz). Not in the paper.
    pub fault_hold_ticks: u32,
    /// SPADO's nominal inertias `(m_n11, m_n31, m_n33)` of (12), (16)-(17),
    /// each given explicitly or `None` (default) for the a priori model's at
    /// `nominal_posture`. The internal model's (21), (22), (45) always follow
    /// the believed load.
    pub spado_nominal: [Option<f64>; 3],
    /// The rate gain of every observer, SPADO (17), RTOB (41)-(42) and the
    /// DOBs of (47)-(48): [`ObserverGain::Exact`] (default) or the printed
    /// `g` ([`ObserverGain::Printed`]).
    pub observer_gain: ObserverGain,
    /// The sign of `b1` in the pitch command (49) ([`PitchCommand`]).
    pub pitch_command: PitchCommand,
    /// Command shaping: infeasible commands made feasible at reset
    /// ([`crate::shaping`]; not in the paper).
    pub shaping: ShapingOptions,
    /// Detection of stale and lost channels ([`crate::monitor`]; not in the
    /// paper).
    pub monitor: MonitorOptions,
    /// The friction coefficient `mu_hat` of a traction bound added to the
    /// force limit (37): `|f_d| <= min(f_d^limit, mu_hat N_hat)`, with
    /// `N_hat` the believed robot's weight (its load estimate included), so
    /// that the constraint conditions (38)-(40) keep the wheel force within
    /// what the ground transmits. `inf` (default): the paper's (37) alone.
    /// Not in the paper.
    pub traction_limit: f64,
    /// Time constant `T` (s, >= 0) of the fused pitch rate the law and the
    /// arm loop act on (the observers read the gyro as measured): a
    /// complementary filter of the gyro below `1 / T` and, above it, the
    /// last tick's limited pitch acceleration `u~` integrated (SPADO's model
    /// (16) makes `theta_p''` follow `u~`), so the gyro's noise is filtered
    /// without the lag of a low-pass. 0 (the default but the MPC's): the
    /// gyro as measured. The study of `docs/defaults.md` chose 10 ms for the
    /// MPC (its torque noise on what a robot measures about a seventh), and
    /// none for the PFC and the LQR, which it makes fall or miss on some of
    /// its cells. Not in the paper.
    pub pitch_rate_time_constant: f64,
    /// The attitude estimator that turns an IMU's raw channels into the
    /// pitch and its rate ([`crate::attitude`]; not in the paper), used by
    /// ticks given them ([`crate::control::Controller::tick_imu`]).
    pub attitude: AttitudeOptions,
}

impl SharedOptions {
    /// The options for exact measurements (the defaults before the
    /// robot-ready ones): no slip detection, the encoders' speed as given,
    /// the balance model in the monitor. The cascade's (its Fig. 6 baseline
    /// stays as it was), the paper preset's ([`crate::pfc::PfcOptions::paper`])
    /// and the `ideal` presets' shared options.
    pub fn ideal() -> Self {
        Self {
            ts: 1e-3,
            spado_cutoff: TAU * 4.0,
            rtob: RtobConfig::default(),
            arm: PdDobGains {
                kp: 100.0,
                kd: 20.0,
                cutoff: TAU * 5.0,
            },
            yaw: PdDobGains {
                kp: 100.0,
                kd: 20.0,
                cutoff: TAU * 4.0,
            },
            load_estimation: LoadEstimation::LatchAtStart,
            latch_source: LatchSource::RtobAverage,
            posture_average_time: 0.25,
            load_from_initial_posture: true,
            nominal_posture: (0.0, FRAC_PI_2),
            spado_nominal: [None; 3],
            fault_hold_ticks: 20,
            hold_tracking_period: 0,
            observer_gain: ObserverGain::Exact,
            pitch_command: PitchCommand::Balanced,
            shaping: ShapingOptions::default(),
            monitor: MonitorOptions::default(),
            traction_limit: f64::INFINITY,
            pitch_rate_time_constant: 0.0,
            attitude: AttitudeOptions::default(),
        }
    }
}

impl Default for SharedOptions {
    /// The robot-ready defaults of the LQR and the MPC (the PFC's differ in
    /// `slip_traction` only, [`SharedOptions::pfc`]):
    /// [`SharedOptions::ideal`] with the sensing a robot needs on its own
    /// measurements (encoder odometry, quantized encoders, a noisy biased
    /// gyro, a slipping floor), chosen by the study of `docs/defaults.md`:
    /// slip detection and traction control (`slip_speed` 0.3 m/s, the wheel
    /// force bounded by `slip_traction` 0.5 times the believed weight while a
    /// slip lasts), the fused speed
    /// ([`crate::monitor::SpeedEstimate::Fused`]: the differenced encoders'
    /// noise filtered) on the force model
    /// ([`crate::monitor::AccelerationModel::Force`]: an unknown load does
    /// not bias it) with an acceleration-bias state of 0.2 s (wheel friction
    /// the model does not know does not either) and a pull to the encoders
    /// of 0.1 s (`slip_time_constant`: with the bias state, 0.2 s let a 30 %
    /// model error raise a false slip).
    fn default() -> Self {
        let ideal = Self::ideal();
        Self {
            monitor: MonitorOptions {
                slip_speed: 0.3,
                slip_traction: 0.5,
                slip_time_constant: 0.1,
                speed_estimate: crate::monitor::SpeedEstimate::Fused,
                acceleration_model: AccelerationModel::Force,
                acceleration_bias_time_constant: 0.2,
                ..ideal.monitor
            },
            ..ideal
        }
    }
}

impl SharedOptions {
    /// The PFC's robot-ready shared options: [`SharedOptions::default`]
    /// with `slip_traction` 0.3 (chosen by the study of `docs/defaults.md`:
    /// every target met with the same torque noise as 0.5, the events
    /// closer, and the light robot's 10 m step on a floor of friction 1.0
    /// held where 0.5 fell). The LQR's and the MPC's best are 0.5.
    pub fn pfc() -> Self {
        let d = Self::default();
        Self {
            monitor: MonitorOptions {
                slip_traction: 0.3,
                ..d.monitor
            },
            ..d
        }
    }
}

/// The load mass (kg) implied by a balanced posture at rest: `G3 = 0` with
/// `a1(m) = (m_b l_p + (m_a + m) L_p) g` and
/// `b1(m) = -(m_a l_a + m l_l) g sin(psi)` gives
/// `m = -(m_a l_a sin psi + (m_b l_p + m_a L_p) sin theta_p) / (L_p sin theta_p + l_l sin psi)`.
/// `None` where the denominator vanishes or the result is not a mass.
pub fn load_from_posture(p: &RobotParams, theta_p: f64, theta_a: f64) -> Option<f64> {
    let (sp, spsi) = (math::sin(theta_p), math::sin(theta_p + theta_a));
    let den = p.arm_joint_height * sp + p.load_distance * spsi;
    let num = -(p.arm_mass * p.arm_com_length * spsi
        + (p.body_mass * p.body_com_height + p.arm_mass * p.arm_joint_height) * sp);
    let m = num / den;
    (den.abs() > 1e-6 && m.is_finite() && m >= -1e-9).then_some(m.max(0.0))
}

/// What [`Shared::accept_and_monitor`] makes of a tick's measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Refused (non-finite, or before reset): output the fallback torque.
    Refused,
    /// Act on it as measured.
    Accepted,
    /// Act on it with `d` (m) and `d'` (m/s) dead-reckoned in place of the
    /// stale encoders' ([`crate::monitor::MonitorOptions::dead_reckoning`]).
    Reckoned {
        /// `d` (m).
        d: f64,
        /// `d'` (m/s).
        d_dot: f64,
    },
}

/// The largest load mass (kg) the controller will believe; see
/// `Shared::set_load`.
pub const MAX_LOAD_BELIEF: f64 = 100.0;

/// The parts every controller shares; the state of the common tick of
/// [`crate::balancer::Balancer`]. Not used on its own.
#[derive(Clone, Debug)]
pub struct Shared {
    opts: SharedOptions,
    prior: RobotParams,
    model: Plant,
    spado_nominal: NominalInertias,
    model_nominal: NominalInertias,
    spado: Spado,
    rtob: Rtob,
    arm: Dob,
    yaw: Dob,
    a1: f64,
    b1: f64,
    f_limit: f64,
    last_f_d: f64,
    last_tau: Torque,
    motion_start: Option<f64>,
    latched: bool,
    ticks: u64,
    last_good_tau: Torque,
    bad_ticks: u32,
    resync_needed: bool,
    /// [`Shared::reset`] has run since construction.
    was_reset: bool,
    /// Exponential averages of `theta_p` and `psi` over the hold (rad).
    posture_avg: (f64, f64),
    /// Exponential average of the RTOB's `b1` over the hold (N m).
    b1_avg: Option<f64>,
    /// Stale and lost channels.
    monitor: Monitor,
    /// The pitch from an IMU's raw channels.
    attitude: AttitudeEstimator,
    /// The fused pitch rate of [`SharedOptions::pitch_rate_time_constant`] (rad/s),
    /// `None` before the first accepted tick.
    rate_lp: Option<f64>,
    /// Faults, latched until reset (written by the common tick,
    /// [`crate::balancer::Balancer`]; read through [`Shared::status`]).
    pub(crate) status: Status,
    /// The signals of the last tick ([`Shared::info`]).
    pub(crate) info: TickInfo,
}

impl Shared {
    /// Build from the a priori model `prior` (what the controller believes).
    ///
    /// # Errors
    /// [`CoreError`] for invalid parameters or options (named).
    pub fn new(prior: RobotParams, opts: SharedOptions) -> Result<Self, CoreError> {
        let model = Plant::new(prior)?;
        ensure("ts", opts.ts, opts.ts > 0.0, "a finite period > 0 s")?;
        for (name, g) in [
            ("arm.kp", opts.arm.kp),
            ("arm.kd", opts.arm.kd),
            ("yaw.kp", opts.yaw.kp),
            ("yaw.kd", opts.yaw.kd),
        ] {
            ensure(name, g, g >= 0.0, "a finite gain >= 0")?;
        }
        if let LoadEstimation::Continuous { period, .. } = opts.load_estimation {
            ensure(
                "load_estimation.period",
                f64::from(period),
                period >= 1,
                "at least 1 tick",
            )?;
        }
        // The hold averages with weight ts / posture_average_time.
        ensure(
            "posture_average_time",
            opts.posture_average_time,
            opts.posture_average_time > 0.0,
            "a finite time > 0 s",
        )?;
        let (tp, ta) = opts.nominal_posture;
        ensure("nominal_posture", tp + ta, true, "finite angles")?;
        opts.shaping.validate()?;
        opts.monitor.validate()?;
        opts.attitude.validate()?;
        ensure(
            "pitch_rate_time_constant",
            opts.pitch_rate_time_constant,
            opts.pitch_rate_time_constant >= 0.0,
            "a finite time constant >= 0 s",
        )?;
        if opts.traction_limit.is_nan() || opts.traction_limit <= 0.0 {
            return Err(CoreError::InvalidArgument {
                name: "traction_limit",
                value: opts.traction_limit,
                expected: "a friction coefficient > 0 (inf for none)",
            });
        }
        let nominal = NominalInertias::from_plant(&model, tp, ta);
        let [m11, m31, m33] = opts.spado_nominal;
        let spado_nominal = NominalInertias {
            m11: m11.unwrap_or(nominal.m11),
            m31: m31.unwrap_or(nominal.m31),
            m33: m33.unwrap_or(nominal.m33),
            ..nominal
        };
        for (name, v) in [
            ("spado_m_n11", spado_nominal.m11),
            ("spado_m_n31", spado_nominal.m31),
            ("spado_m_n33", spado_nominal.m33),
        ] {
            // (38)-(39) and the force (16) divide by m_n31, m_n11 and m_n33.
            ensure(name, v, v > 0.0, "a finite inertia > 0")?;
        }
        let spado = Spado::new(
            SpadoConfig {
                cutoff: opts.spado_cutoff,
                m_n11: spado_nominal.m11,
                m_n31: spado_nominal.m31,
                m_n33: spado_nominal.m33,
            },
            opts.ts,
        )?
        .with_gain(opts.observer_gain);
        let a1 = model.a1();
        let b1 = model.b1(0.0, FRAC_PI_2);
        let rtob = Rtob::new(opts.rtob, opts.ts, a1, b1)?.with_gain(opts.observer_gain);
        let arm = Dob::new(
            DobPdConfig {
                kp: opts.arm.kp,
                kd: opts.arm.kd,
                cutoff: opts.arm.cutoff,
                m_n: nominal.m44,
            },
            opts.ts,
        )?
        .with_gain(opts.observer_gain);
        let yaw = Dob::new(
            DobPdConfig {
                kp: opts.yaw.kp,
                kd: opts.yaw.kd,
                cutoff: opts.yaw.cutoff,
                m_n: nominal.m22,
            },
            opts.ts,
        )?
        .with_gain(opts.observer_gain);
        Ok(Self {
            opts,
            prior,
            f_limit: Self::limit_for(&opts, &prior),
            model,
            spado_nominal,
            model_nominal: nominal,
            spado,
            rtob,
            arm,
            yaw,
            a1,
            b1,
            last_f_d: 0.0,
            last_tau: Torque::zeros(),
            motion_start: None,
            latched: false,
            ticks: 0,
            last_good_tau: Torque::zeros(),
            bad_ticks: 0,
            resync_needed: false,
            was_reset: false,
            posture_avg: (0.0, FRAC_PI_2),
            b1_avg: None,
            monitor: Monitor::new(
                opts.monitor,
                force_limit(
                    prior.wheel_gear_ratio,
                    prior.wheel_torque_limit,
                    prior.wheel_radius,
                ) / nominal.m11,
                opts.ts,
            ),
            attitude: AttitudeEstimator::new(opts.attitude, opts.ts, prior.gravity),
            rate_lp: None,
            status: Status::default(),
            info: TickInfo::default(),
        })
    }

    /// Faults latched since reset.
    pub fn status(&self) -> Status {
        self.status
    }

    /// The signals of the last tick.
    pub fn info(&self) -> TickInfo {
        self.info
    }

    /// The channel monitor ([`crate::monitor`]).
    pub fn monitor(&self) -> &Monitor {
        &self.monitor
    }

    /// The options.
    pub fn options(&self) -> &SharedOptions {
        &self.opts
    }

    /// The a priori model.
    pub fn prior(&self) -> &RobotParams {
        &self.prior
    }

    /// The model as currently believed (its load may have been estimated).
    pub fn model(&self) -> &Plant {
        &self.model
    }

    /// The internal model's nominal inertias (they follow the estimated load).
    pub fn model_nominal(&self) -> &NominalInertias {
        &self.model_nominal
    }

    /// SPADO's nominal inertias (the a priori model's).
    pub fn spado_nominal(&self) -> &NominalInertias {
        &self.spado_nominal
    }

    /// `(a1, b1)` currently in the model (N m).
    pub fn a1_b1(&self) -> (f64, f64) {
        (self.a1, self.b1)
    }

    /// The internal model (18)-(24) of the current beliefs (`a1`, `b1` and
    /// the nominal inertias, which follow the estimated load) for period
    /// `ts` (s): `B3` from `b3` (22)/(45) times `b3_scale`, `B4 = Ts`, and
    /// `E3` with the sign `e_m_sign` (24) (docs/model.md, section 2 item 1).
    /// Every model-based law (PFC, LQR, MPC) designs on it.
    pub fn internal_model(
        &self,
        b3: B3Source,
        b3_scale: f64,
        ts: f64,
        e_m_sign: EmSign,
    ) -> InternalModel {
        let r = self.prior.wheel_radius;
        let n = &self.model_nominal;
        let den = n.den(r);
        InternalModel {
            a1: self.a1,
            den,
            b3: b3.b3(n, r, ts) * b3_scale,
            b4: ts,
            e3: e_m_sign.e3(self.b1, den, ts),
        }
    }

    /// `f_d^limit` (N), eq. (37), or the traction bound
    /// `traction_limit * N_hat` if it is lower.
    pub fn force_limit(&self) -> f64 {
        self.f_limit
    }

    /// The bound on `|f_d|` (N) while a slip lasts:
    /// [`MonitorOptions::slip_traction`] times the believed robot's weight
    /// (`inf` without it).
    pub fn slip_force_bound(&self) -> f64 {
        let mu = self.opts.monitor.slip_traction;
        if mu.is_finite() {
            let p = self.model.params();
            let mass = p.body_mass + p.arm_mass + p.load_mass + 2.0 * p.wheel_mass;
            mu * mass * p.gravity
        } else {
            f64::INFINITY
        }
    }

    /// The force limit for the believed robot `p`: (37), and the traction
    /// bound of [`SharedOptions::traction_limit`] with `N_hat` its weight.
    fn limit_for(opts: &SharedOptions, p: &RobotParams) -> f64 {
        let motors = force_limit(p.wheel_gear_ratio, p.wheel_torque_limit, p.wheel_radius);
        if opts.traction_limit.is_finite() {
            let mass = p.body_mass + p.arm_mass + p.load_mass + 2.0 * p.wheel_mass;
            motors.min(opts.traction_limit * mass * p.gravity)
        } else {
            motors
        }
    }

    /// Put the load mass `m` (kg) into the model: `a1`, `b1` (25)-(26) and
    /// the internal model's nominal inertias follow it.
    ///
    /// Two guards, neither in the paper:
    /// - the belief is clamped to `0..=`[`MAX_LOAD_BELIEF`] kg: (44) gives the
    ///   load through `b1 / sin psi`, so a transient of the RTOB (or a `psi`
    ///   near the guard of [`crate::observers::load_mass_from_b1`]) can imply
    ///   a negative or an enormous mass, and a wild estimate must not reach
    ///   the model (a negative mass has no inertia, and 100 kg is far beyond
    ///   what the robot lifts). Tested by `load_belief_is_clamped`.
    /// - `b1` is recomputed at the nominal arm posture `psi = pi/2` (the arm
    ///   horizontal, which the arm loop (47) holds), not at the measured
    ///   `psi`: `b1` enters the model as the load's *parameter*, the
    ///   torque of the horizontal arm, and the arm's momentary angle during a
    ///   transient would otherwise leak into the pitch command (49) and
    ///   `E_M` (24). The paper's (26) writes `sin(theta_p + theta_a)`; at the
    ///   held posture the two agree. Tested by
    ///   `latched_b1_is_the_horizontal_arm_value`.
    fn set_load(&mut self, m: f64) {
        let m = m.clamp(0.0, MAX_LOAD_BELIEF);
        if self.model.set_load_mass(m).is_err() {
            self.status.model_update_failed = true;
            return;
        }
        self.a1 = self.model.a1();
        self.b1 = self.model.b1(0.0, FRAC_PI_2);
        let (tp, ta) = self.opts.nominal_posture;
        self.model_nominal = NominalInertias::from_plant(&self.model, tp, ta);
        self.f_limit = Self::limit_for(&self.opts, self.model.params());
    }

    /// Start a run from `initial`, following a command that starts moving at
    /// `motion_start` (s).
    pub fn reset(&mut self, initial: &State, motion_start: Option<f64>) {
        let fresh = Self::new(self.prior, self.opts);
        if let Ok(fresh) = fresh {
            *self = fresh;
        }
        self.motion_start = motion_start;
        self.posture_avg = (initial[2], initial[2] + initial[3]);
        if self.opts.load_from_initial_posture && self.opts.load_estimation != LoadEstimation::Off {
            if let Some(m) = load_from_posture(&self.prior, initial[2], initial[3]) {
                self.set_load(m);
            }
        }
        if self.rtob.reset_to(self.a1, self.b1).is_err() {
            self.status.model_update_failed = true;
        }
        self.info = TickInfo::default();
        self.was_reset = true;
    }

    /// The time (s) the command starts moving (latches the load with
    /// [`LoadEstimation::LatchAtStart`]): set after [`Shared::reset`] once
    /// the command is shaped for the model it left.
    pub(crate) fn set_motion_start(&mut self, motion_start: Option<f64>) {
        self.motion_start = motion_start;
    }

    /// Run the observers on the measurement of tick `t` (s), with last tick's
    /// applied inputs, and apply the load estimation policy. Returns `true` if
    /// the internal model changed (the caller recomputes its gains).
    pub fn observe(&mut self, t: f64, x: &State) -> bool {
        self.ticks += 1;
        if self.resync_needed {
            // Measurements were bad for `bad_ticks` ticks: a rate from the
            // last good sample would be a spike, so the observers start from
            // this sample with their estimates kept.
            self.spado.resync();
            self.rtob.resync();
            self.arm.resync();
            self.yaw.resync();
            self.resync_needed = false;
        }
        self.bad_ticks = 0;
        self.spado.update(self.last_f_d, x[6]);
        let q = nalgebra::Vector4::new(x[0], x[1], x[2], x[3]);
        let qd = nalgebra::Vector4::new(x[4], x[5], x[6], x[7]);
        self.rtob
            .update(&self.model, &q, &qd, self.last_f_d, self.last_tau[2]);
        self.arm
            .observe(self.prior.arm_gear_ratio * self.last_tau[2], x[7]);
        let r = self.prior.wheel_radius;
        let yaw_gen = self.prior.tread * self.prior.wheel_gear_ratio / (2.0 * r)
            * (self.last_tau[0] - self.last_tau[1]);
        self.yaw.observe(yaw_gen, x[5]);
        match self.opts.load_estimation {
            LoadEstimation::Off => false,
            LoadEstimation::LatchAtStart => {
                let started = self.motion_start.is_some_and(|s| t >= s);
                let track = self.opts.hold_tracking_period;
                // While the command holds, the robot is near standstill, where
                // the RTOB's b1 does not depend on the inertias: follow it
                // every `hold_tracking_period` ticks (0: never), then latch.
                let tracking = !started
                    && track > 0
                    && self.ticks > u64::from(track)
                    && self.ticks.is_multiple_of(u64::from(track));
                if !started {
                    let k = (self.opts.ts / self.opts.posture_average_time).min(1.0);
                    let (tp, psi) = self.posture_avg;
                    self.posture_avg = (tp + k * (x[2] - tp), psi + k * (x[2] + x[3] - psi));
                    let b1 = self.rtob.b1();
                    if b1.is_finite() {
                        self.b1_avg = Some(self.b1_avg.map_or(b1, |a| a + k * (b1 - a)));
                    }
                }
                if (started && !self.latched) || tracking {
                    self.latched = started;
                    let m = match (started, self.opts.latch_source) {
                        (true, LatchSource::AveragePosture) => {
                            let (tp, psi) = self.posture_avg;
                            load_from_posture(&self.prior, tp, psi - tp)
                        }
                        (true, LatchSource::RtobAverage) => match self.b1_avg {
                            Some(b1) => {
                                crate::observers::load_mass_from_b1(&self.model, b1, x[2] + x[3])
                            }
                            None => self.rtob.load_mass(&self.model, x[2] + x[3]),
                        },
                        _ => self.rtob.load_mass(&self.model, x[2] + x[3]),
                    };
                    if let Some(m) = m {
                        self.set_load(m);
                        return true;
                    }
                }
                false
            }
            LoadEstimation::Continuous {
                period,
                update_inertias,
            } => {
                if !self.ticks.is_multiple_of(u64::from(period.max(1))) {
                    return false;
                }
                if update_inertias {
                    if let Some(m) = self.rtob.load_mass(&self.model, x[2] + x[3]) {
                        self.set_load(m);
                    }
                }
                let (a1, b1) = (self.rtob.a1(), self.rtob.b1());
                if a1.is_finite() && b1.is_finite() && a1 > 0.0 {
                    self.a1 = a1;
                    self.b1 = b1;
                }
                true
            }
        }
    }

    /// The pitch command (49): by default as docs/model.md reads it
    /// (section 2, item 1), `theta_p^cmd = (R_w m_n11 + m_n31) / a1 * d''^cmd
    /// + b1 / a1` (rad); with [`PitchCommand::Paper49`] the printed `-b1/a1`.
    pub fn theta_p_cmd(&self, d_ddot_cmd: f64) -> f64 {
        let b1 = match self.opts.pitch_command {
            PitchCommand::Balanced => self.b1,
            PitchCommand::Paper49 => -self.b1,
        };
        (self.model_nominal.den(self.prior.wheel_radius) * d_ddot_cmd + b1) / self.a1
    }

    /// SPADO's estimate `tau_s^dis` (N m), eq. (17).
    pub fn tau_s(&self) -> f64 {
        self.spado.estimate()
    }

    /// The force that gives pitch acceleration `u` (rad/s^2) by SPADO's model
    /// (16): `f_d = -(m_n11 / m_n31) (m_n33 u + tau_s^dis)` (N).
    pub fn force_for(&self, u: f64) -> f64 {
        let n = &self.spado_nominal;
        -(n.m11 / n.m31) * (n.m33 * u + self.spado.estimate())
    }

    /// The bounds (38)-(39) on the pitch acceleration this tick.
    pub fn bounds(&self) -> InputBounds {
        let n = &self.spado_nominal;
        InputBounds::new(self.f_limit, n.m11, n.m31, n.m33, self.spado.estimate())
    }

    /// Close the tick: clamp `f_d` to `+-f_d^limit`, run the arm (47) and yaw
    /// (48) DOB + PD, split into wheel torques, and remember what was applied.
    /// The yaw PD gets `phi_cmd` (rad) and `phi_dot_cmd` (rad/s), both zero
    /// in the paper (48); a turning command sets them.
    /// A non-finite `f_d` latches a numerical fault and gives the fallback
    /// torque ([`Shared::fallback`]).
    pub fn finish(&mut self, x: &State, f_d: f64, phi_cmd: f64, phi_dot_cmd: f64) -> Torque {
        let p = &self.prior;
        if !f_d.is_finite() {
            self.status.numerical_fault = true;
            return self.fallback();
        }
        let f_d = clamp(f_d, self.f_limit);
        // (47): keep the arm horizontal, theta_a^cmd = pi/2 - theta_p.
        let arm_gen = self.arm.command(FRAC_PI_2 - x[2], -x[6], x[3], x[7]);
        let tau_a = clamp(arm_gen / p.arm_gear_ratio, p.arm_torque_limit);
        // (48): phi_v^cmd and phi_v'^cmd (zero in the paper).
        let yaw_gen = self.yaw.command(phi_cmd, phi_dot_cmd, x[1], x[5]);
        let (tr, tl) = wheel_torques(
            f_d,
            yaw_gen,
            p.wheel_radius,
            p.tread,
            p.wheel_gear_ratio,
            p.wheel_torque_limit,
        );
        let tau = Torque::new(tr, tl, tau_a);
        if !(tau[0].is_finite() && tau[1].is_finite() && tau[2].is_finite()) {
            self.status.numerical_fault = true;
            return self.fallback();
        }
        self.apply(tau);
        self.last_good_tau = tau;
        self.info.f_d = self.last_f_d;
        self.info.tau_s = self.spado.estimate();
        self.info.a1 = self.a1;
        self.info.b1 = self.b1;
        self.info.load_mass = self.model.params().load_mass;
        tau
    }

    /// Record the signals only the controller knows: the commands `d^cmd` (m)
    /// and `theta_p^cmd` (rad), and the input before and after its limits
    /// (rad/s^2). The rest of [`TickInfo`] is filled by [`Shared::finish`].
    pub fn record(&mut self, d_cmd: f64, theta_p_cmd: f64, u: f64, u_limited: f64) {
        let info = &mut self.info;
        info.d_cmd = d_cmd;
        info.theta_p_cmd = theta_p_cmd;
        info.u_pfc = u;
        info.u_limited = u_limited;
    }

    /// Record the state the tick acted on (its `d` and `theta_p`) and, for a
    /// tick given raw IMU channels (`estimated`), the estimated gyro bias.
    pub(crate) fn record_state(&mut self, x: &State, estimated: bool) {
        self.info.d = x[0];
        self.info.theta_p = x[2];
        self.info.gyro_bias = if estimated { self.attitude.bias() } else { 0.0 };
    }

    /// Remember `tau` as applied (the observers see it next tick).
    fn apply(&mut self, tau: Torque) {
        let p = &self.prior;
        self.last_f_d = p.wheel_gear_ratio / p.wheel_radius * (tau[0] + tau[1]);
        self.last_tau = tau;
    }

    /// The output of a faulty tick: the last good torque while the fault has
    /// lasted at most `fault_hold_ticks` ticks, zero torque after that.
    pub fn fallback(&mut self) -> Torque {
        let tau = if self.bad_ticks <= self.opts.fault_hold_ticks {
            self.last_good_tau
        } else {
            Torque::zeros()
        };
        self.apply(tau);
        self.info.f_d = self.last_f_d;
        tau
    }

    /// Check the measurement and the time of a tick. A non-finite entry
    /// latches `bad_measurement` (until reset) and returns `false`: the caller
    /// outputs [`Shared::fallback`] and skips the observers. Control resumes
    /// with the next finite measurement.
    ///
    /// Before the first [`Shared::reset`] every tick is refused the same way
    /// and latches `not_reset`; its fallback is zero torque, since no good
    /// torque was ever output.
    pub fn accept(&mut self, t: f64, x: &State) -> bool {
        self.accept_and_monitor(t, x, x) != Verdict::Refused
    }

    /// The state of a tick given the encoders' channels `encoders` and an
    /// IMU's raw channels ([`crate::control::Controller::tick_imu`]): the
    /// pitch and its rate from the attitude estimator ([`crate::attitude`]),
    /// and `d = encoders[0] + R_w theta_p`, `d' = encoders[4] + R_w
    /// theta_p'` (eq. 1). A non-finite IMU sample (or a finite one too large
    /// to compute with), or a tick before reset, leaves the estimator as it
    /// was and gives a `NaN` pitch, which [`Shared::accept_and_monitor`]
    /// refuses.
    pub fn estimate_attitude(&mut self, encoders: &State, imu: &ImuSample) -> State {
        let mut x = *encoders;
        if !(self.was_reset && imu.is_finite()) {
            x[2] = f64::NAN;
            return x;
        }
        let (theta, rate) = self.attitude.update(imu);
        // (NaN for a sample too large to compute with: refused below.)
        let r = self.prior.wheel_radius;
        x[0] += r * theta;
        x[4] += r * rate;
        x[2] = theta;
        x[6] = rate;
        x
    }

    /// `x` with the fused pitch rate ([`SharedOptions::pitch_rate_time_constant`]),
    /// for the law and the arm loop; `x` itself with it off.
    pub(crate) fn fused_pitch_rate(&mut self, x: &State) -> State {
        let tf = self.opts.pitch_rate_time_constant;
        if tf <= 0.0 {
            return *x;
        }
        let k = self.opts.ts / (self.opts.ts + tf);
        // The last tick's limited pitch acceleration: what SPADO's model
        // (16) made of it is theta_p'' (the high frequencies, no lag), the
        // gyro the low ones.
        let u = self.info.u_limited;
        let u = if u.is_finite() { u } else { 0.0 };
        let w = match self.rate_lp {
            Some(w) => {
                let p = w + self.opts.ts * u;
                p + k * (x[6] - p)
            }
            None => x[6],
        };
        self.rate_lp = Some(w);
        let mut y = *x;
        y[6] = w;
        y
    }

    /// The attitude estimator ([`crate::attitude`]).
    pub fn attitude(&self) -> &AttitudeEstimator {
        &self.attitude
    }

    /// Tell the attitude estimator the state `x` the tick acts on (its
    /// speed makes the next tick's acceleration estimate).
    pub(crate) fn acted_on(&mut self, x: &State) {
        self.attitude.acted_on(x[4]);
    }

    /// [`Shared::accept`] and the channel monitor ([`crate::monitor`]) for
    /// the state `x` to act on, read from the sensor channels `channels`
    /// (`x` itself, or for [`Shared::estimate_attitude`] the channels as
    /// read, whose repeats the monitor's stale rules look for).
    pub fn accept_and_monitor(&mut self, t: f64, x: &State, channels: &State) -> Verdict {
        if !self.was_reset {
            self.status.not_reset = true;
            return Verdict::Refused;
        }
        if !(t.is_finite() && x.iter().all(|v| v.is_finite())) {
            self.status.bad_measurement = true;
            self.bad_ticks = self.bad_ticks.saturating_add(1);
            self.resync_needed = true;
            self.monitor.forget();
            return Verdict::Refused;
        }
        let (a1, b1, f_d) = (self.a1, self.b1, self.last_f_d);
        let (n, r) = (&self.model_nominal, self.prior.wheel_radius);
        let model = self.opts.monitor.acceleration_model;
        let plant = &self.model;
        let accel = || match model {
            AccelerationModel::Balance => {
                let den = n.den(r);
                ((a1 * x[2] - b1) / den, (n.m33 + r * n.m31) / den)
            }
            AccelerationModel::Force => {
                // The wheels' force less the believed axle friction (the
                // generalized friction force on d, eq. 5).
                let q = nalgebra::Vector4::new(x[0], x[1], x[2], x[3]);
                let qd = nalgebra::Vector4::new(x[4], x[5], x[6], x[7]);
                let friction = plant.friction(&q, &qd)[0];
                ((f_d + friction) / n.m11, n.m31 / n.m11)
            }
        };
        match self
            .monitor
            .observe(&self.opts.monitor, x, channels, accel, &mut self.status)
        {
            None => Verdict::Accepted,
            Some((d, d_dot)) => Verdict::Reckoned { d, d_dot },
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    /// A robot other than the reference one (the guards hold for any).
    fn robot() -> RobotParams {
        RobotParams {
            body_mass: 12.0,
            arm_mass: 1.5,
            load_distance: 0.35,
            load_mass: 0.0,
            ..RobotParams::default()
        }
    }

    fn at_rest(theta_p: f64, theta_a: f64) -> State {
        State::from([0.0, 0.0, theta_p, theta_a, 0.0, 0.0, 0.0, 0.0])
    }

    /// Shared::set_load clamps the belief to 0..=MAX_LOAD_BELIEF: 250 kg is
    /// believed as 100 kg, -3 kg as 0 kg (the model refuses a negative mass,
    /// so without the clamp the update would fail and be flagged).
    #[test]
    fn load_belief_is_clamped() {
        let mut s = Shared::new(robot(), SharedOptions::default()).unwrap();
        s.set_load(250.0);
        assert_eq!(s.model().params().load_mass, MAX_LOAD_BELIEF);
        s.set_load(1.0);
        s.set_load(-3.0);
        assert_eq!(s.model().params().load_mass, 0.0);
        assert!(!s.status.model_update_failed);
        // a1 (25) follows the clamped belief.
        let p = robot();
        let a1 = (p.body_mass * p.body_com_height + p.arm_mass * p.arm_joint_height) * p.gravity;
        assert!((s.a1_b1().0 - a1).abs() < 1e-9);
    }

    /// The load read at reset from a posture whose arm is not horizontal
    /// (`psi = pi/2 + 0.4`) enters the model as the horizontal arm's `b1`
    /// (26) with `sin psi = 1`, `-(m_a l_a + m_l l_l) g`, not as the measured
    /// arm's, which is `cos 0.4 = 0.92` times that.
    #[test]
    fn latched_b1_is_the_horizontal_arm_value() {
        let p = robot();
        let mut s = Shared::new(p, SharedOptions::default()).unwrap();
        let (tp, psi) = (-0.2, FRAC_PI_2 + 0.4);
        let m = load_from_posture(&p, tp, psi - tp).unwrap();
        assert!(m > 0.5, "the posture must imply a load: {m}");
        s.reset(&at_rest(tp, psi - tp), None);
        assert!((s.model().params().load_mass - m).abs() < 1e-12);
        let horizontal = -(p.arm_mass * p.arm_com_length + m * p.load_distance) * p.gravity;
        let b1 = s.a1_b1().1;
        assert!((b1 - horizontal).abs() < 1e-9, "{b1} vs {horizontal}");
        assert!((b1 - horizontal * math::sin(psi)).abs() > 0.05 * horizontal.abs());
    }

    /// With `LoadEstimation::Continuous`, an RTOB `a1 <= 0` never reaches
    /// the model. A wheel force of -1e5 N reported as applied over one step
    /// at rest drives the pitch RTOB's estimate up by `(1 - a) R_w 1e5`
    /// (about 900 N m), so (43) at `sin theta_p = sin 0.3` gives a negative
    /// `a1`; the model keeps its positive one and the pitch command stays
    /// finite.
    #[test]
    fn continuous_estimation_rejects_a_non_positive_a1() {
        let opts = SharedOptions {
            load_estimation: LoadEstimation::Continuous {
                period: 1,
                update_inertias: false,
            },
            load_from_initial_posture: false,
            ..SharedOptions::default()
        };
        let mut s = Shared::new(robot(), opts).unwrap();
        let x = at_rest(0.3, FRAC_PI_2 - 0.3);
        s.reset(&x, None);
        let a1_before = s.a1_b1().0;
        assert!(s.observe(0.0, &x)); // primes the RTOB
        s.last_f_d = -1e5;
        s.observe(1e-3, &x);
        assert!(
            s.rtob.a1() < 0.0,
            "the RTOB must propose a1 <= 0: {}",
            s.rtob.a1()
        );
        assert_eq!(s.a1_b1().0, a1_before);
        assert!(s.theta_p_cmd(0.0).is_finite());
    }
}
