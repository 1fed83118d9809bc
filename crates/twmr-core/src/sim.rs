//! The closed-loop simulator: the plant at a physics substep, a controller at
//! its sampling period with zero-order hold, events, an optional sensor model,
//! logging every tick into buffers allocated before the loop, and fall
//! detection.
//!
//! This module needs the heap (the logs and the event list) and sits apart
//! from the `no_std`-ready core.

use crate::attitude::ImuSample;
use crate::command::Trajectory;
use crate::control::{Controller, Status, TickInfo};
use crate::error::{check_finite, ensure, CoreError};
use crate::math;
use crate::params::RobotParams;
use crate::plant::{External, Integrator, Plant, Pose, State, Torque};
use crate::slip::{SlipContact, SlipPlant, SlipState};
use std::vec::Vec;

/// The most controller ticks one run may have: 10^7 (2.8 h at 1 kHz). Every
/// tick is logged (about 200 bytes), so this caps a run's log near 2 GB;
/// a longer run is refused by [`Scenario::validate`] before anything is
/// allocated.
pub const MAX_TICKS: usize = 10_000_000;
/// The most physics substeps per controller tick: 10^4 (e.g. a 1 ms period
/// at a 0.1 us substep).
pub const MAX_SUBSTEPS: usize = 10_000;
/// The most physics steps (ticks times substeps) one run may take: 10^9,
/// a few minutes of RK4 on one core.
pub const MAX_PHYSICS_STEPS: usize = 1_000_000_000;
/// The most controller ticks of all the runs of one batch together: the
/// logs of a batch are all held at once.
pub const MAX_BATCH_TICKS: usize = 20_000_000;
/// Work between two calls of the interrupt check of [`simulate_with`], in
/// units of a controller tick or a physics substep: the check comes within
/// a bounded time whatever the substeps per tick (docs/limits.md gives the
/// measured delays).
pub const INTERRUPT_INTERVAL: usize = 1024;

/// How big a run is, from [`Scenario::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunSize {
    /// Controller ticks, `round(duration / ts)`, at least 1.
    pub ticks: usize,
    /// Physics substeps per tick, `ts / physics_dt`.
    pub substeps: usize,
}

/// What happens during a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// A horizontal push on the body along the heading: `force` (N) for
    /// `duration` (s) at `height` (m along the body axis from the axle).
    Push {
        /// Force (N), positive towards +d.
        force: f64,
        /// Duration (s); the impulse is `force * duration` (N s).
        duration: f64,
        /// Where it acts (m from the axle along the body axis).
        height: f64,
    },
    /// The load mass changes to `mass` (kg), e.g. a load grabbed or dropped.
    /// The state is kept; the controller is not told.
    LoadChange {
        /// New load mass (kg).
        mass: f64,
    },
    /// A sensor fault for `duration` (s).
    SensorFault {
        /// What fails.
        fault: SensorFault,
        /// How long (s).
        duration: f64,
    },
    /// The motors deliver at most `factor` times their torque limits for
    /// `duration` (s) (e.g. a weak supply); the controller is not told.
    ActuatorLimit {
        /// Fraction of the torque limits available, in `[0, 1]`.
        factor: f64,
        /// How long (s).
        duration: f64,
    },
}

/// Sensor faults, applied to the measurement after the sensor model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// Every channel repeats the last measurement before the fault.
    Freeze,
    /// Every channel reads `NaN`.
    NotANumber,
    /// The encoders stop counting: `d`, `phi_v` and `theta_a` hold their
    /// last value before the fault and their rates read zero.
    EncoderDropout,
    /// The IMU stops: `theta_p` and `theta_p'` hold their last value before
    /// the fault.
    ImuDropout,
    /// The pitch-rate gyro reads `bias` (rad/s) too high.
    GyroBias {
        /// Bias (rad/s).
        bias: f64,
    },
}

/// An event at `time` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// When it starts (s).
    pub time: f64,
    /// What it is.
    pub kind: EventKind,
}

/// An IMU on the body: a pitch-rate gyro and a two-axis accelerometer.
///
/// The accelerometer at `height` (m) along the body axis from the axle
/// measures the specific force `a - g` in body axes,
/// `f_x = a_x cos(theta_p) - (a_z + g) sin(theta_p)`,
/// `f_z = a_x sin(theta_p) + (a_z + g) cos(theta_p)` with the point's
/// acceleration `a_x = d'' + h (cos(theta_p) theta_p'' - sin(theta_p) theta_p'^2)`,
/// `a_z = -h (sin(theta_p) theta_p'' + cos(theta_p) theta_p'^2)` (the
/// simulator takes `d''` and `theta_p''` as the differences of the true rates
/// over the last tick), each component with white noise `accel_noise`; the
/// gyro reads the pitch rate with the sensor model's noise and bias.
///
/// What the controller is given depends on [`ImuOutput`]:
/// - [`ImuOutput::Raw`] (the default): the raw gyro and accelerometer
///   channels ([`crate::attitude::ImuSample`]); the controller estimates the
///   pitch itself ([`crate::control::Controller::tick_imu`],
///   [`crate::attitude`], compensated for its own acceleration).
/// - [`ImuOutput::Angle`]: the pitch from the IMU chip's own filter, an
///   uncompensated complementary filter: its tilt `atan2(-f_x, f_z)` is
///   `theta_p` at rest and off by about `-d'' / g` while the robot
///   accelerates, fused with the gyro as
///   `est <- k (est + ts gyro) + (1 - k) tilt`, `k = T / (T + ts)`, `T` the
///   `time_constant`; it starts at the first tilt. A gyro bias `b` leaves a
///   steady error of about `b T`.
///
/// Not in the paper (its robot measured the pitch; the paper does not say
/// how).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuModel {
    /// Time constant `T` of the chip's complementary filter (s), with
    /// [`ImuOutput::Angle`]: below it the accelerometer's tilt dominates,
    /// above it the integrated gyro.
    pub time_constant: f64,
    /// Standard deviation of each accelerometer component (m/s^2).
    pub accel_noise: f64,
    /// Mounting height of the accelerometer along the body axis (m).
    pub height: f64,
    /// What the controller is given: the raw channels or the chip's angle.
    pub output: ImuOutput,
}

/// What an [`ImuModel`] hands the controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImuOutput {
    /// The raw gyro and accelerometer channels (the default): the
    /// controller's attitude estimator reads them.
    #[default]
    Raw,
    /// The pitch of the IMU chip's own (uncompensated) complementary filter,
    /// in the measured state's pitch, and the gyro in its rate.
    Angle,
}

impl Default for ImuModel {
    fn default() -> Self {
        Self {
            time_constant: 0.5,
            accel_noise: 0.0,
            height: 0.0,
            output: ImuOutput::Raw,
        }
    }
}

/// How the wheels meet the floor.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum GroundContact {
    /// Rolling without slip, the paper's model (eq. 1-10); the default.
    #[default]
    Rolling,
    /// Regularized Coulomb friction with the wheel spin free
    /// ([`crate::slip`]).
    Slip(SlipContact),
}

/// Optional sensor imperfections (all off by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// Motor encoder resolution (counts per motor revolution); `0` for ideal.
    /// Wheel and arm positions are quantized at the joint to
    /// `2 pi / (counts n)`, and their rates are the backward differences of
    /// the quantized positions over one tick.
    pub encoder_counts: u32,
    /// Standard deviation of the pitch-rate gyro noise (rad/s).
    pub gyro_noise: f64,
    /// Standard deviation of the pitch-angle noise (rad).
    pub pitch_noise: f64,
    /// Deliver each measurement one tick late.
    pub one_tick_delay: bool,
    /// Seed of the noise generator (runs are reproducible).
    pub seed: u64,
    /// Wheel-encoder odometry: `d`, `phi_v` and their rates from the wheel
    /// angles relative to the body and the pitch, `d = R_w ((alpha_r +
    /// alpha_l) / 2 + theta_p)`, `phi_v = R_w / L_t (alpha_r - alpha_l)`
    /// (eq. 1-2 inverted), so a slipping wheel corrupts them. With
    /// `encoder_counts > 0` this is always so (the rates differenced); with
    /// `0` and this flag the angles and rates are exact. The pitch in it is
    /// the true one, or the IMU chip's estimate with [`SensorModel::imu`]
    /// and [`ImuOutput::Angle`] (and its rate the gyro's); with
    /// [`ImuOutput::Raw`] the controller adds the pitch of its own estimate
    /// ([`crate::control::Controller::tick_imu`]). With rolling contact the
    /// odometry equals the truth.
    pub odometry: bool,
    /// Constant bias of the pitch-rate gyro (rad/s).
    pub gyro_bias: f64,
    /// An IMU instead of a pitch measurement ([`ImuModel`]).
    pub imu: Option<ImuModel>,
}

impl Default for SensorModel {
    fn default() -> Self {
        Self {
            encoder_counts: 0,
            gyro_noise: 0.0,
            pitch_noise: 0.0,
            one_tick_delay: false,
            seed: 1,
            odometry: false,
            gyro_bias: 0.0,
            imu: None,
        }
    }
}

/// How the simulation runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// Physics substep (s); the controller's period must be a whole multiple.
    pub physics_dt: f64,
    /// Integrator of the plant.
    pub method: Integrator,
    /// The run ends as fallen when `|theta_p|` exceeds this (rad).
    pub fall_angle: f64,
    /// Sensor imperfections.
    pub sensor: SensorModel,
    /// The wheel-ground contact (default: rolling without slip).
    pub contact: GroundContact,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_dt: 2.5e-4,
            method: Integrator::Rk4,
            fall_angle: 75f64.to_radians(),
            sensor: SensorModel::default(),
            contact: GroundContact::Rolling,
        }
    }
}

/// A closed-loop experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The real robot (its load included).
    pub params: RobotParams,
    /// State at `t = 0`.
    pub initial_state: State,
    /// The command the controller follows.
    pub command: Trajectory,
    /// Length of the run (s).
    pub duration: f64,
    /// Pushes and load changes.
    pub events: Vec<Event>,
    /// Simulation settings.
    pub config: SimConfig,
}

/// Everything logged, one entry per controller tick (the state at the start
/// of the tick, the torque applied during it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimLog {
    /// Tick times (s).
    pub t: Vec<f64>,
    /// True states.
    pub state: Vec<State>,
    /// What the controller was given at each tick: the true state after the
    /// sensor model, the delay and any sensor fault (a log of the closed
    /// loop replays from it).
    pub measured: Vec<State>,
    /// Planar position of the axle centre (m).
    pub pose: Vec<Pose>,
    /// Applied motor torques (N m): the commanded ones clamped to the true
    /// robot's motor limits (times the factor of an active
    /// [`EventKind::ActuatorLimit`]).
    pub tau: Vec<Torque>,
    /// Motor torques the controller commanded (N m).
    pub tau_command: Vec<Torque>,
    /// The controller's internal signals.
    pub info: Vec<TickInfo>,
    /// Time at which `|theta_p|` exceeded the fall angle, if it did (s).
    pub fall_time: Option<f64>,
    /// The controller's latched faults at the end.
    pub status: Status,
    /// What command shaping did to the command ([`crate::shaping`]).
    pub shaping: crate::shaping::ShapingReport,
    /// With [`GroundContact::Slip`] only (empty otherwise): the true wheel
    /// angles relative to the body and their rates `[alpha_r, alpha_l,
    /// alpha_r', alpha_l']` (rad, rad/s), one entry per tick.
    pub wheels: Vec<[f64; 4]>,
    /// With an IMU of [`ImuOutput::Raw`] only (empty otherwise): the raw
    /// IMU sample the controller was given, one entry per tick
    /// ([`Reading::imu`]; [`SimLog::measured`] then holds the encoders'
    /// channels).
    pub imu: Vec<ImuSample>,
}

/// Whether the runs of `config` hand the controller raw IMU channels.
fn cfg_imu_raw(config: &SimConfig) -> bool {
    matches!(
        config.sensor.imu,
        Some(ImuModel {
            output: ImuOutput::Raw,
            ..
        })
    )
}

#[derive(Clone, Debug)]
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        // xorshift64*: deterministic, no allocation, good enough for noise.
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        // Box-Muller.
        let (u, v) = (self.next_f64(), self.next_f64());
        math::sqrt(-2.0 * math::ln(u)) * math::cos(core::f64::consts::TAU * v)
    }
}

/// The sensor model of a run (public so that other loops, such as the
/// MuJoCo check's, measure the same way; [`SensorModel`] describes it).
#[derive(Clone, Debug)]
pub struct Sensor {
    model: SensorModel,
    rng: Rng,
    prev_quantized: Option<[f64; 3]>,
    pending: Option<Reading>,
    step_wheel: f64,
    step_arm: f64,
    r: f64,
    tread: f64,
    /// The IMU's pitch estimate and the true rates of the last tick.
    pitch_est: Option<f64>,
    prev_rates: Option<[f64; 2]>,
    g: f64,
}

/// The wheel angles relative to the body and their rates `[alpha_r,
/// alpha_l, alpha_r', alpha_l']` of a rolling state (eq. 1-2).
pub fn rolling_wheels(x: &State, r: f64, tread: f64) -> [f64; 4] {
    let h = 0.5 * tread;
    [
        (x[0] + h * x[1]) / r - x[2],
        (x[0] - h * x[1]) / r - x[2],
        (x[4] + h * x[5]) / r - x[6],
        (x[4] - h * x[5]) / r - x[6],
    ]
}

impl Sensor {
    /// The sensors of robot `p` (its wheel radius, tread, gear ratios and
    /// gravity) with imperfections `model`.
    pub fn new(model: SensorModel, p: &RobotParams) -> Self {
        let counts = f64::from(model.encoder_counts);
        let tau = core::f64::consts::TAU;
        Self {
            model,
            rng: Rng(model.seed.max(1)),
            prev_quantized: None,
            pending: None,
            step_wheel: if counts > 0.0 {
                tau / (counts * p.wheel_gear_ratio)
            } else {
                0.0
            },
            step_arm: if counts > 0.0 {
                tau / (counts * p.arm_gear_ratio)
            } else {
                0.0
            },
            r: p.wheel_radius,
            tread: p.tread,
            pitch_est: None,
            prev_rates: None,
            g: p.gravity,
        }
    }

    /// What the controller is given for the true state `x` (the axle's true
    /// motion) and the true wheel angles and rates `wheels` (`[alpha_r,
    /// alpha_l, alpha_r', alpha_l']`, rad and rad/s; [`rolling_wheels`] for a
    /// rolling plant), one call per controller tick of period `ts` (s): a
    /// measured state, or with an IMU of [`ImuOutput::Raw`] the encoders'
    /// channels and the IMU's raw sample ([`Reading`]).
    pub fn read(&mut self, x: &State, wheels: &[f64; 4], ts: f64) -> Reading {
        let (r, tread) = (self.r, self.tread);
        let mut m = *x;
        let mut imu_sample = None;
        // The pitch the odometry adds to the wheels' travel: the measured
        // one, the IMU chip's estimate, or with raw channels none (the
        // controller adds its own estimate).
        let mut pitch = x[2];
        let mut pitch_rate = x[6];
        if let Some(imu) = self.model.imu {
            let mut gyro = x[6] + self.model.gyro_bias;
            if self.model.gyro_noise > 0.0 {
                gyro += self.model.gyro_noise * self.rng.gauss();
            }
            let (dd, tpdd) = match self.prev_rates {
                Some([v, w]) => ((x[4] - v) / ts, (x[6] - w) / ts),
                None => (0.0, 0.0),
            };
            self.prev_rates = Some([x[4], x[6]]);
            let (sp, cp) = math::sin_cos(x[2]);
            let (h, w2) = (imu.height, x[6] * x[6]);
            let ax = dd + h * (cp * tpdd - sp * w2);
            let az = -h * (sp * tpdd + cp * w2);
            let mut fx = ax * cp - (az + self.g) * sp;
            let mut fz = ax * sp + (az + self.g) * cp;
            if imu.accel_noise > 0.0 {
                fx += imu.accel_noise * self.rng.gauss();
                fz += imu.accel_noise * self.rng.gauss();
            }
            match imu.output {
                ImuOutput::Angle => {
                    let tilt = math::atan2(-fx, fz);
                    let k = imu.time_constant / (imu.time_constant + ts);
                    let est = match self.pitch_est {
                        Some(e) => k * (e + ts * gyro) + (1.0 - k) * tilt,
                        None => tilt,
                    };
                    self.pitch_est = Some(est);
                    pitch = est;
                    pitch_rate = gyro;
                    m[2] = est;
                }
                ImuOutput::Raw => {
                    imu_sample = Some(ImuSample {
                        gyro,
                        accel_x: fx,
                        accel_z: fz,
                    });
                    pitch = 0.0;
                    pitch_rate = 0.0;
                    // No pitch is measured.
                    m[2] = f64::NAN;
                    if self.step_wheel == 0.0 && !self.model.odometry {
                        // Exact positions, less what the pitch adds (eq. 1).
                        m[0] = x[0] - r * x[2];
                        m[4] = x[4] - r * x[6];
                    }
                }
            }
            m[6] = gyro;
        }
        if self.step_wheel > 0.0 {
            // Wheel angles relative to the body, quantized at the joint.
            let q = |v: f64, s: f64| (v / s).round() * s;
            let (wr, wl) = (q(wheels[0], self.step_wheel), q(wheels[1], self.step_wheel));
            let ta = q(x[3], self.step_arm);
            let d = 0.5 * r * (wr + wl) + r * pitch;
            let phi = r / tread * (wr - wl);
            let now = [d, phi, ta];
            let prev = self.prev_quantized.unwrap_or(now);
            m[0] = d;
            m[1] = phi;
            m[3] = ta;
            m[4] = (now[0] - prev[0]) / ts;
            m[5] = (now[1] - prev[1]) / ts;
            m[7] = (now[2] - prev[2]) / ts;
            self.prev_quantized = Some(now);
        } else if self.model.odometry {
            m[0] = 0.5 * r * (wheels[0] + wheels[1]) + r * pitch;
            m[1] = r / tread * (wheels[0] - wheels[1]);
            m[4] = 0.5 * r * (wheels[2] + wheels[3]) + r * pitch_rate;
            m[5] = r / tread * (wheels[2] - wheels[3]);
        }
        if self.model.pitch_noise > 0.0 && imu_sample.is_none() {
            m[2] += self.model.pitch_noise * self.rng.gauss();
        }
        if self.model.imu.is_none() {
            if self.model.gyro_noise > 0.0 {
                m[6] += self.model.gyro_noise * self.rng.gauss();
            }
            if self.model.gyro_bias != 0.0 {
                m[6] += self.model.gyro_bias;
            }
        }
        let now = Reading {
            state: m,
            imu: imu_sample,
        };
        if self.model.one_tick_delay {
            let out = self.pending.unwrap_or(now);
            self.pending = Some(now);
            out
        } else {
            now
        }
    }
}

/// What the controller is given in one tick ([`Sensor::read`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The measured state; with `imu`, the encoders' channels of
    /// [`crate::control::Controller::tick_imu`] (the pitch `NaN`: not
    /// measured, and the gyro in the pitch rate's place).
    pub state: State,
    /// The IMU's raw sample, with an IMU of [`ImuOutput::Raw`].
    pub imu: Option<ImuSample>,
}

impl Reading {
    /// Apply the sensor fault `fault` to this reading; `last_clean` is the
    /// last reading outside any fault window.
    pub fn apply_fault(&mut self, fault: SensorFault, last_clean: &Reading) {
        let m = &mut self.state;
        match fault {
            SensorFault::Freeze => *self = *last_clean,
            SensorFault::NotANumber => {
                *m = State::repeat(f64::NAN);
                if let Some(imu) = self.imu.as_mut() {
                    *imu = ImuSample {
                        gyro: f64::NAN,
                        accel_x: f64::NAN,
                        accel_z: f64::NAN,
                    };
                }
            }
            SensorFault::EncoderDropout => {
                for i in [0, 1, 3] {
                    m[i] = last_clean.state[i];
                }
                for i in [4, 5, 7] {
                    m[i] = 0.0;
                }
            }
            SensorFault::ImuDropout => {
                for i in [2, 6] {
                    m[i] = last_clean.state[i];
                }
                if let (Some(imu), Some(last)) = (self.imu.as_mut(), last_clean.imu) {
                    *imu = last;
                }
            }
            SensorFault::GyroBias { bias } => {
                m[6] += bias;
                if let Some(imu) = self.imu.as_mut() {
                    imu.gyro += bias;
                }
            }
        }
    }

    /// Tick `controller` on this reading at time `t` (s).
    pub fn tick<C: Controller + ?Sized>(&self, controller: &mut C, t: f64) -> Torque {
        match &self.imu {
            Some(imu) => controller.tick_imu(t, &self.state, imu),
            None => controller.tick(t, &self.state),
        }
    }
}

impl Scenario {
    /// `params` (the real robot, its load included) balanced at rest with
    /// the arm horizontal ([`Plant::equilibrium`] at `pi/2`), then following
    /// `command` for `duration` s: no events, the default simulation
    /// settings. The paper scenario (IV-B) is
    /// `Scenario::balanced(RobotParams::default(), Trajectory::paper(1.0), 21.0)`.
    ///
    /// # Errors
    /// As [`Plant::new`] and [`Plant::equilibrium`].
    pub fn balanced(
        params: RobotParams,
        command: Trajectory,
        duration: f64,
    ) -> Result<Self, CoreError> {
        let (initial_state, _) =
            Plant::new(params)?.equilibrium(None, core::f64::consts::FRAC_PI_2)?;
        Ok(Self {
            params,
            initial_state,
            command,
            duration,
            events: Vec::new(),
            config: SimConfig::default(),
        })
    }

    /// Check the scenario before running it with a controller of sampling
    /// period `controller_ts` (s), and size the run.
    ///
    /// # Errors
    /// [`CoreError`] naming the offending field: an invalid value, a
    /// `physics_dt` that does not divide the period
    /// ([`CoreError::StepRatio`]), a duration shorter than half a period, or a
    /// run over [`MAX_TICKS`], [`MAX_SUBSTEPS`] or [`MAX_PHYSICS_STEPS`]
    /// ([`CoreError::TooLarge`]).
    pub fn validate(&self, controller_ts: f64) -> Result<RunSize, CoreError> {
        self.params.validate()?;
        check_finite("initial_state", self.initial_state.as_slice())?;
        self.command.validate()?;
        ensure(
            "duration",
            self.duration,
            self.duration > 0.0,
            "a finite duration > 0 s",
        )?;
        let c = &self.config;
        ensure(
            "physics_dt",
            c.physics_dt,
            c.physics_dt > 0.0,
            "a finite step > 0 s",
        )?;
        ensure(
            "fall_angle",
            c.fall_angle,
            c.fall_angle > 0.0,
            "a finite angle > 0 rad",
        )?;
        ensure(
            "gyro_noise",
            c.sensor.gyro_noise,
            c.sensor.gyro_noise >= 0.0,
            ">= 0 rad/s",
        )?;
        ensure(
            "pitch_noise",
            c.sensor.pitch_noise,
            c.sensor.pitch_noise >= 0.0,
            ">= 0 rad",
        )?;
        ensure(
            "gyro_bias",
            c.sensor.gyro_bias,
            true,
            "a finite bias (rad/s)",
        )?;
        if let Some(imu) = c.sensor.imu {
            ensure(
                "imu_time_constant",
                imu.time_constant,
                imu.time_constant > 0.0,
                "a finite time constant > 0 s",
            )?;
            ensure(
                "accel_noise",
                imu.accel_noise,
                imu.accel_noise >= 0.0,
                ">= 0 m/s^2",
            )?;
            ensure("imu_height", imu.height, true, "a finite height (m)")?;
        }
        ensure(
            "controller ts",
            controller_ts,
            controller_ts > 0.0,
            "a finite sampling period > 0 s",
        )?;
        let ratio = controller_ts / c.physics_dt;
        if ratio > MAX_SUBSTEPS as f64 + 0.5 {
            return Err(CoreError::TooLarge {
                name: "physics_dt",
                value: c.physics_dt,
                requested: ratio,
                what: "physics substeps per controller tick",
                limit: MAX_SUBSTEPS as f64,
                hint: "twmr_core::sim::MAX_SUBSTEPS; use a larger physics_dt",
            });
        }
        let n_sub = ratio.round();
        if !(n_sub >= 1.0 && (ratio - n_sub).abs() < 1e-9 * ratio.max(1.0)) {
            return Err(CoreError::StepRatio {
                physics_dt: c.physics_dt,
                ts: controller_ts,
                ratio,
            });
        }
        if let GroundContact::Slip(contact) = c.contact {
            let sp = SlipPlant::new(self.params, contact)?;
            // The friction law is stiff where it is linear: refuse a step
            // that an explicit integrator cannot follow (crate::slip docs).
            let lambda_dt = sp.stiffness(&sp.from_rolling(&self.initial_state)) * c.physics_dt;
            let limit = SlipPlant::max_stiff_step(c.method);
            if lambda_dt.is_nan() || lambda_dt > limit {
                return Err(CoreError::TooLarge {
                    name: "slip_velocity",
                    value: contact.slip_velocity,
                    requested: lambda_dt,
                    what: "slip stiffness times physics_dt (lambda dt)",
                    limit,
                    hint: "use a larger slip_velocity, a smaller physics_dt or less friction \
                           (twmr_core::slip::SlipPlant::stiffness)",
                });
            }
        }
        let ticks = (self.duration / controller_ts).round();
        ensure(
            "duration",
            self.duration,
            ticks >= 1.0,
            "at least half of the controller's sampling period",
        )?;
        if ticks > MAX_TICKS as f64 {
            return Err(CoreError::TooLarge {
                name: "duration",
                value: self.duration,
                requested: ticks,
                what: "controller ticks",
                limit: MAX_TICKS as f64,
                hint: "twmr_core::sim::MAX_TICKS; split the run or use a shorter duration",
            });
        }
        if ticks * n_sub > MAX_PHYSICS_STEPS as f64 {
            return Err(CoreError::TooLarge {
                name: "duration",
                value: self.duration,
                requested: ticks * n_sub,
                what: "physics steps",
                limit: MAX_PHYSICS_STEPS as f64,
                hint: "twmr_core::sim::MAX_PHYSICS_STEPS; use a larger physics_dt or a shorter run",
            });
        }
        for e in &self.events {
            ensure("event time", e.time, e.time >= 0.0, "a finite time >= 0 s")?;
            match e.kind {
                EventKind::Push {
                    force,
                    duration,
                    height,
                } => {
                    ensure("push force", force, true, "a finite force")?;
                    ensure(
                        "push duration",
                        duration,
                        duration >= 0.0,
                        "a finite duration >= 0 s",
                    )?;
                    ensure("push height", height, true, "a finite height")?;
                }
                EventKind::LoadChange { mass } => {
                    ensure("load mass", mass, mass >= 0.0, "a finite mass >= 0 kg")?;
                }
                EventKind::SensorFault { fault, duration } => {
                    ensure(
                        "fault duration",
                        duration,
                        duration >= 0.0,
                        "a finite duration >= 0 s",
                    )?;
                    if let SensorFault::GyroBias { bias } = fault {
                        ensure("gyro bias", bias, true, "a finite bias (rad/s)")?;
                    }
                }
                EventKind::ActuatorLimit { factor, duration } => {
                    ensure(
                        "limit duration",
                        duration,
                        duration >= 0.0,
                        "a finite duration >= 0 s",
                    )?;
                    ensure(
                        "limit factor",
                        factor,
                        (0.0..=1.0).contains(&factor),
                        "a factor in [0, 1]",
                    )?;
                }
            }
        }
        Ok(RunSize {
            ticks: ticks as usize,
            substeps: n_sub as usize,
        })
    }
}

/// Run `scenario` in closed loop with `controller` (reset first).
///
/// All buffers are allocated before the loop, after [`Scenario::validate`]
/// has bounded their size; the loop itself does not allocate.
///
/// The plant applies the controller's torques clamped to the true robot's
/// motor limits (`scenario.params`), whatever limits the controller's own
/// model claims; the log keeps both ([`SimLog::tau`], [`SimLog::tau_command`]).
///
/// # Errors
/// [`CoreError`] if the scenario is invalid or too large (see
/// [`Scenario::validate`]).
pub fn simulate<C: Controller + ?Sized>(
    scenario: &Scenario,
    controller: &mut C,
) -> Result<SimLog, CoreError> {
    simulate_with(scenario, controller, &mut || false)
}

/// [`simulate`], calling `interrupted` every [`INTERRUPT_INTERVAL`] ticks
/// and physics substeps together (also within the substeps of one tick);
/// when it returns `true` the run stops.
///
/// # Errors
/// As [`simulate`], and [`CoreError::Interrupted`] when `interrupted` said so.
pub fn simulate_with<C: Controller + ?Sized>(
    scenario: &Scenario,
    controller: &mut C,
    interrupted: &mut dyn FnMut() -> bool,
) -> Result<SimLog, CoreError> {
    let ts = controller.ts();
    let RunSize {
        ticks: n_ticks,
        substeps: n_sub,
    } = scenario.validate(ts)?;
    let mut plant = Plant::new(scenario.params)?;
    let mut slip = match scenario.config.contact {
        GroundContact::Rolling => None,
        GroundContact::Slip(c) => Some(SlipPlant::new(scenario.params, c)?),
    };
    let mut log = SimLog {
        t: Vec::with_capacity(n_ticks),
        state: Vec::with_capacity(n_ticks),
        measured: Vec::with_capacity(n_ticks),
        pose: Vec::with_capacity(n_ticks),
        tau: Vec::with_capacity(n_ticks),
        tau_command: Vec::with_capacity(n_ticks),
        info: Vec::with_capacity(n_ticks),
        fall_time: None,
        status: Status::default(),
        shaping: crate::shaping::ShapingReport::default(),
        wheels: Vec::with_capacity(if slip.is_some() { n_ticks } else { 0 }),
        imu: Vec::with_capacity(match cfg_imu_raw(&scenario.config) {
            true => n_ticks,
            false => 0,
        }),
    };
    // Load changes take effect at the first tick at or after their time;
    // pushes are evaluated at every physics substep.
    let mut loads: Vec<(f64, f64)> = Vec::with_capacity(scenario.events.len());
    let mut pushes: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(scenario.events.len());
    let mut faults: Vec<(f64, f64, SensorFault)> = Vec::with_capacity(scenario.events.len());
    let mut limits: Vec<(f64, f64, f64)> = Vec::with_capacity(scenario.events.len());
    for e in &scenario.events {
        let (t0, kind) = (e.time, e.kind);
        match kind {
            EventKind::LoadChange { mass } => loads.push((t0, mass)),
            EventKind::Push {
                force,
                duration,
                height,
            } => pushes.push((t0, t0 + duration, force, height)),
            EventKind::SensorFault { fault, duration } => faults.push((t0, t0 + duration, fault)),
            EventKind::ActuatorLimit { factor, duration } => {
                limits.push((t0, t0 + duration, factor))
            }
        }
    }
    let p = &scenario.params;
    let limit = Torque::new(
        p.wheel_torque_limit,
        p.wheel_torque_limit,
        p.arm_torque_limit,
    );
    // The last reading delivered outside any fault window, for freezes
    // (`None` before the first: then the initial state, with this tick's
    // IMU sample, so that a raw-IMU run keeps handing the tick an IMU).
    let mut last_clean: Option<Reading> = None;
    loads.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next_load = 0;
    let cfg = &scenario.config;
    let dt = ts / n_sub as f64;
    let (r, tread) = (scenario.params.wheel_radius, scenario.params.tread);
    let mut sensor = Sensor::new(cfg.sensor, &scenario.params);
    let mut x = scenario.initial_state;
    let mut xs: SlipState = match &slip {
        Some(sp) => sp.from_rolling(&x),
        None => SlipState::zeros(),
    };
    let mut pose = Pose::zeros();
    controller.reset(&scenario.command, &x);
    // Ticks and substeps since the last interrupt check.
    let mut work = 0usize;
    for k in 0..n_ticks {
        work += 1;
        if work >= INTERRUPT_INTERVAL {
            work = 0;
            if interrupted() {
                return Err(CoreError::Interrupted);
            }
        }
        let t = k as f64 * ts;
        while next_load < loads.len() && loads[next_load].0 <= t + 1e-12 {
            plant.set_load_mass(loads[next_load].1)?;
            if let Some(sp) = slip.as_mut() {
                sp.set_load_mass(loads[next_load].1)?;
            }
            next_load += 1;
        }
        let wheels = match &slip {
            Some(_) => SlipPlant::wheels(&xs),
            None => rolling_wheels(&x, r, tread),
        };
        let mut reading = sensor.read(&x, &wheels, ts);
        let clean = last_clean.unwrap_or(Reading {
            state: scenario.initial_state,
            imu: reading.imu,
        });
        let mut faulty = false;
        for &(start, end, fault) in &faults {
            if t + 1e-12 >= start && t < end {
                faulty = true;
                reading.apply_fault(fault, &clean);
            }
        }
        if !faulty {
            last_clean = Some(reading);
        }
        let command = reading.tick(controller, t);
        // The true robot's motors: its limits, scaled by any active
        // actuator-limit event (the controller is not told).
        let mut factor = 1.0f64;
        for &(start, end, f) in &limits {
            if t + 1e-12 >= start && t < end {
                factor = factor.min(f);
            }
        }
        let mut tau = command;
        for i in 0..3 {
            tau[i] = crate::control::clamp(command[i], factor * limit[i]);
        }
        log.t.push(t);
        log.state.push(x);
        log.measured.push(reading.state);
        if let Some(imu) = reading.imu {
            log.imu.push(imu);
        }
        log.pose.push(pose);
        log.tau.push(tau);
        log.tau_command.push(command);
        log.info.push(controller.info());
        if slip.is_some() {
            log.wheels.push(wheels);
        }
        for s in 0..n_sub {
            work += 1;
            if work >= INTERRUPT_INTERVAL {
                work = 0;
                if interrupted() {
                    return Err(CoreError::Interrupted);
                }
            }
            let t_sub = t + s as f64 * dt;
            let mut ext = External::NONE;
            for &(start, end, force, height) in &pushes {
                if t_sub >= start && t_sub < end {
                    ext.push_force += force;
                    ext.push_height = height;
                }
            }
            match &slip {
                Some(sp) => {
                    (xs, pose) = sp.step_with_pose(&xs, &pose, &tau, &ext, dt, cfg.method);
                }
                None => {
                    (x, pose) = plant.step_with_pose(&x, &pose, &tau, &ext, dt, cfg.method);
                }
            }
        }
        if slip.is_some() {
            x = SlipPlant::rolling(&xs);
        }
        // A NaN pitch counts as fallen too.
        if x[2].is_nan() || x[2].abs() > cfg.fall_angle {
            log.fall_time = Some(t + ts);
            break;
        }
    }
    log.status = controller.status();
    log.shaping = controller.shaping();
    Ok(log)
}
