//! Stale and lost channels: a measurement that stops changing where the
//! robot cannot be still. Not in the paper (its measurements are exact).
//!
//! A sensor that freezes, or an encoder that stops counting, gives finite,
//! plausible values, which [`crate::shared::Shared::accept`] cannot refuse.
//! [`Monitor`] runs in the common tick ([`crate::balancer::Balancer`]) on
//! every finite measurement and names what it finds in
//! [`crate::control::Status`]. Its rules, over the last `stale_ticks` ticks
//! (default 10, 10 ms at 1 kHz):
//!
//! - **frozen**: all eight channels repeat the previous sample bit for bit.
//!   A real sensor has noise, and a moving robot changes its position: ten
//!   repeats in a row happen only if the data path stopped.
//! - **IMU stale**: the pitch and the pitch rate repeat bit for bit while a
//!   wheel or arm encoder changes: the body cannot hold an exactly constant
//!   angle and rate while the wheels move under it.
//! - **encoders stale**: the wheel and arm encoders repeat bit for bit and
//!   their rates read exactly 0 while the body rotates (`|theta_p'|` above
//!   `rotation_rate` on some tick: a balancing robot moves its wheels to
//!   follow its pitch), or right after a drop of the speed that no force of
//!   the robot could give (`|delta d'| > 2 f_d^limit / m_n11 * Ts`: at
//!   cruise the pitch rate is near 0, but the encoder's speed falls to 0 at
//!   once).
//!
//! A flag is raised once its rule has held for `stale_ticks` ticks, so the
//! detection latency is `stale_ticks` ticks; it latches until reset, and
//! [`Monitor::active`] tells whether the condition still holds. Detection
//! only names the fault: the controller acts on the measurements as before
//! (a false alarm then costs nothing; docs/reliability.md gives which faults
//! the robot survives).

use crate::control::Status;
use crate::error::{ensure, CoreError};
use crate::plant::State;

/// Options of the [`Monitor`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitorOptions {
    /// Ticks a rule must hold before its flag is raised (>= 1; default 10).
    pub stale_ticks: u32,
    /// `|theta_p'|` (rad/s) above which the body counts as rotating
    /// (default 0.05; five standard deviations of a 0.01 rad/s gyro).
    pub rotation_rate: f64,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        Self {
            stale_ticks: 10,
            rotation_rate: 0.05,
        }
    }
}

impl MonitorOptions {
    /// Check the options.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the option.
    pub fn validate(&self) -> Result<(), CoreError> {
        ensure(
            "stale_ticks",
            f64::from(self.stale_ticks),
            self.stale_ticks >= 1,
            "at least 1 tick",
        )?;
        ensure(
            "rotation_rate",
            self.rotation_rate,
            self.rotation_rate >= 0.0,
            "a finite rate >= 0 rad/s",
        )
    }
}

/// Which stale condition holds now (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Active {
    /// Every channel repeats.
    pub frozen: bool,
    /// The pitch and its rate repeat while the encoders change.
    pub imu: bool,
    /// The encoders repeat with zero rates while the body rotates.
    pub encoders: bool,
}

/// The channel monitor (module docs). Allocation-free.
#[derive(Clone, Debug, PartialEq)]
pub struct Monitor {
    opts: MonitorOptions,
    /// `2 f_d^limit / m_n11 * Ts` (m/s): twice the largest change of `d'`
    /// the force limit can give in one tick.
    max_dv: f64,
    prev: Option<State>,
    all: u32,
    imu: u32,
    enc: u32,
    /// The current run of repeated encoders has seen a rotation or an
    /// impossible drop of the speed.
    enc_evidence: bool,
    active: Active,
}

impl Monitor {
    /// A monitor for a robot whose force limit over `m_n11` is
    /// `accel_limit` (m/s^2), sampled every `ts` (s).
    pub fn new(opts: MonitorOptions, accel_limit: f64, ts: f64) -> Self {
        Self {
            opts,
            max_dv: 2.0 * accel_limit * ts,
            prev: None,
            all: 0,
            imu: 0,
            enc: 0,
            enc_evidence: false,
            active: Active::default(),
        }
    }

    /// Forget the history (after a gap in the measurements, or a reset).
    pub fn forget(&mut self) {
        self.prev = None;
        self.all = 0;
        self.imu = 0;
        self.enc = 0;
        self.enc_evidence = false;
        self.active = Active::default();
    }

    /// What holds now.
    pub fn active(&self) -> Active {
        self.active
    }

    /// Take the finite measurement `x`; raise the flags of `status` whose
    /// rule has held for `stale_ticks` ticks.
    pub fn observe(&mut self, x: &State, status: &mut Status) {
        let Some(p) = self.prev else {
            self.prev = Some(*x);
            return;
        };
        let same = |i: usize| x[i].to_bits() == p[i].to_bits();
        let bump = |n: u32, hold: bool| if hold { n.saturating_add(1) } else { 0 };
        let all = (0..8).all(same);
        let encoders_same = [0, 1, 3].into_iter().all(same);
        let encoders_zero = [4, 5, 7].into_iter().all(|i| x[i] == 0.0);
        let imu_same = same(2) && same(6);
        self.all = bump(self.all, all);
        self.imu = bump(self.imu, imu_same && !encoders_same);
        let enc_run = encoders_same && encoders_zero && !all;
        if enc_run {
            if self.enc == 0 {
                // The first tick of the run: did the speed fall to 0 at once?
                self.enc_evidence = (x[4] - p[4]).abs() > self.max_dv;
            }
            self.enc_evidence |= x[6].abs() > self.opts.rotation_rate;
        } else {
            self.enc_evidence = false;
        }
        self.enc = bump(self.enc, enc_run);
        let n = self.opts.stale_ticks;
        self.active = Active {
            frozen: self.all >= n,
            imu: self.imu >= n,
            encoders: self.enc >= n && self.enc_evidence,
        };
        status.frozen |= self.active.frozen;
        status.imu_stale |= self.active.imu;
        status.encoders_stale |= self.active.encoders;
        self.prev = Some(*x);
    }
}
