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
//!   once; with the speed estimate of slip detection or the fused speed
//!   running, its smooth speed above that bound when the encoders stop).
//!
//! A flag is raised once its rule has held for `stale_ticks` ticks, so the
//! detection latency is `stale_ticks` ticks; it latches until reset, and
//! [`Monitor::active`] tells whether the condition still holds.
//!
//! The one degraded mode ([`MonitorOptions::dead_reckoning`]): while the
//! encoders are stale, `d` and `d'` come from dead reckoning on the IMU. A
//! frozen measurement or a stale IMU leaves nothing to balance on and is only
//! named. docs/faults.md gives which faults the robot survives.

use crate::control::Status;
use crate::error::{ensure, CoreError};
use crate::plant::State;

/// Where the controllers' `d'` comes from ([`MonitorOptions::speed_estimate`]).
/// Not in the paper, whose measurements are exact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpeedEstimate {
    /// The measured `d'` as given (on a robot: the encoders' differenced
    /// wheel angles). The default; exact measurements stay exact.
    #[default]
    Encoders,
    /// The fused estimate of slip detection, on every tick: the
    /// linearized balance's acceleration `((a1 theta_p - b1) - (m_n33 + R_w
    /// m_n31) theta_p'') / den` integrated (the high frequencies: the IMU and
    /// the model), pulled to the encoders' `d'` with `slip_time_constant`
    /// (the low frequencies). A complementary filter: no lag for a model
    /// that is right, and the differenced encoders' quantization and
    /// half-tick delay filtered at `1 / slip_time_constant`; a wrong model
    /// (an unknown load before the RTOB finds it) biases it by the
    /// acceleration error times `slip_time_constant`.
    Fused,
}

/// The model of the axle's acceleration that the monitor integrates (dead
/// reckoning, slip detection's estimate and the fused speed,
/// [`MonitorOptions::acceleration_model`]). Not in the paper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AccelerationModel {
    /// The linearized balance, the `d` and `theta_p` rows of (5) with `f_d`
    /// eliminated: `den d'' = a1 theta_p - b1 - (m_n33 + R_w m_n31)
    /// theta_p''` (`den = R_w m_n11 + m_n31`; at a steady lean it is (49)
    /// read backwards). It needs no force, but a wrong `b1` (a load not yet
    /// known) biases it by `-delta b1 / den` for as long as it lasts, and the
    /// fused speed with it, by that times `slip_time_constant`.
    #[default]
    Balance,
    /// The `d` row of (5) alone, with the wheel force applied over the tick
    /// and the believed model's axle friction: `m_n11 d'' = f_d + F_fric -
    /// m_n31 theta_p''` (linearized at the nominal posture (12)). An unknown
    /// load errs its inertias by a fraction, which biases it only while the
    /// robot accelerates; at rest and at cruise it is unbiased, whatever the
    /// load. Wheel friction the model does not have biases it at speed (the
    /// bias state of [`MonitorOptions::acceleration_bias_time_constant`]
    /// takes that out).
    Force,
}

/// Options of the [`Monitor`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitorOptions {
    /// Ticks a rule must hold before its flag is raised (>= 1; default 10).
    pub stale_ticks: u32,
    /// `|theta_p'|` (rad/s) above which the body counts as rotating
    /// (default 0.05; five standard deviations of a 0.01 rad/s gyro).
    pub rotation_rate: f64,
    /// While the encoders are stale, replace `d` and `d'` by dead reckoning
    /// from the IMU (default on): from the last moving sample, integrate the
    /// linearized balance `den d'' = a1 theta_p - b1 - (m_n33 + R_w m_n31)
    /// theta_p''` (`den = R_w m_n11 + m_n31`; at a steady lean it is (49)
    /// read backwards). Off: detection only.
    pub dead_reckoning: bool,
    /// Slip detection (m/s; `inf`, the default, for none): the encoders'
    /// speed `d'` is compared with an estimate that integrates the same
    /// dead-reckoning acceleration and is pulled to the encoders with
    /// `slip_time_constant`; a gap above `slip_speed` is a wheel spinning
    /// (or locked). While it lasts, `d` and `d'` come from the estimate (so
    /// odometry does not integrate the spin: afterwards `d` is the encoders'
    /// less the distance they gained in the slip), and the wheel force is
    /// scaled by `slip_force_factor` (traction control). The slip ends when
    /// the gap falls below half of `slip_speed`, or after `max_slip_time`.
    pub slip_speed: f64,
    /// Time constant (s) of the pull of the speed estimate to the encoders
    /// (default 0.2).
    pub slip_time_constant: f64,
    /// The factor on the wheel force while a slip lasts (default 0.5).
    pub slip_force_factor: f64,
    /// While a slip lasts, also bound the wheel force by `slip_traction
    /// N_hat` (a friction coefficient; `N_hat` the believed robot's weight;
    /// default `inf`: the factor alone): a wheel spun by a saturated force
    /// stays spinning at half of it, and a force within what a slippery
    /// floor transmits lets it grip again.
    pub slip_traction: f64,
    /// The longest slip (s, default 0.5): then the encoders are believed
    /// again.
    pub max_slip_time: f64,
    /// Where `d'` comes from (default [`SpeedEstimate::Encoders`]); with
    /// [`SpeedEstimate::Fused`] the estimate runs whether or not slip
    /// detection is on.
    pub speed_estimate: SpeedEstimate,
    /// The onset rule of slip detection (s, default 0.02; `inf` for none): a
    /// slip starts only if, besides the gap above `slip_speed`, a second
    /// estimate pulled to the encoders with this time constant is more than
    /// half of `slip_speed` off. A spinning wheel runs away from the model
    /// within a few ticks, so both gaps open; a wrong model (a load grabbed
    /// and not yet known) parts from the encoders slowly, by about its
    /// acceleration error times the time constant: 0.2 s opens the slow gap,
    /// 0.02 s does not open the fast one. Without it (`inf`) the 3 kg load
    /// grabbed at t = 0 of `examples/paper_grab.toml` raised a slip on every
    /// kind of controller, and the offset-free PFC fell (docs/faults.md).
    pub slip_onset_time: f64,
    /// The acceleration model integrated by dead reckoning, slip detection
    /// and the fused speed (default [`AccelerationModel::Balance`]).
    pub acceleration_model: AccelerationModel,
    /// Time constant `T_b` (s) of an acceleration-bias state of the speed
    /// estimate (`inf`, the default: none): the estimate integrates the
    /// model's acceleration plus a bias `b`, and `b` follows the gap to the
    /// encoders, `b' = (d'_enc - v) / (T T_b)` with `T` the
    /// `slip_time_constant` (held while a slip lasts). A constant error of
    /// the model's acceleration (the force model's unmodelled wheel friction
    /// at speed, the balance model's load not yet known) then leaves no
    /// speed bias, where without it the estimate runs ahead of the encoders
    /// by the error times `T`: on a robot with wheel friction at 6 m/s,
    /// past `slip_speed`.
    pub acceleration_bias_time_constant: f64,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        Self {
            stale_ticks: 10,
            rotation_rate: 0.05,
            dead_reckoning: true,
            slip_speed: f64::INFINITY,
            slip_time_constant: 0.2,
            slip_force_factor: 0.5,
            slip_traction: f64::INFINITY,
            max_slip_time: 0.5,
            speed_estimate: SpeedEstimate::Encoders,
            slip_onset_time: 0.02,
            acceleration_model: AccelerationModel::Balance,
            acceleration_bias_time_constant: f64::INFINITY,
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
        // Positive, `inf` allowed (it switches the rule off).
        for (name, value, expected) in [
            (
                "slip_speed",
                self.slip_speed,
                "a speed > 0 m/s (inf for no slip detection)",
            ),
            (
                "slip_onset_time",
                self.slip_onset_time,
                "a time > 0 s (inf for no onset rule)",
            ),
            (
                "slip_traction",
                self.slip_traction,
                "a friction coefficient > 0 (inf for none)",
            ),
            (
                "acceleration_bias_time_constant",
                self.acceleration_bias_time_constant,
                "a time > 0 s (inf for no bias state)",
            ),
        ] {
            if value.is_nan() || value <= 0.0 {
                return Err(CoreError::InvalidArgument {
                    name,
                    value,
                    expected,
                });
            }
        }
        for (name, v) in [
            ("slip_time_constant", self.slip_time_constant),
            ("max_slip_time", self.max_slip_time),
        ] {
            ensure(name, v, v > 0.0, "a finite time > 0 s")?;
        }
        ensure(
            "slip_force_factor",
            self.slip_force_factor,
            (0.0..=1.0).contains(&self.slip_force_factor),
            "a factor in [0, 1]",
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
    /// A wheel slips (the encoders' speed departs from the estimate).
    pub slipping: bool,
}

/// The channel monitor (module docs). Allocation-free.
#[derive(Clone, Debug, PartialEq)]
pub struct Monitor {
    /// `2 f_d^limit / m_n11 * Ts` (m/s): twice the largest change of `d'`
    /// the force limit can give in one tick.
    max_dv: f64,
    /// The last sample: the state acted on, and the channels as read.
    prev: Option<(State, State)>,
    all: u32,
    imu: u32,
    enc: u32,
    /// The current run of repeated encoders has seen a rotation or an
    /// impossible drop of the speed.
    enc_evidence: bool,
    /// The pitch rate summed over the current run of repeated encoders
    /// (rad/s), for the rotation rule on raw channels.
    enc_rotation: f64,
    active: Active,
    /// Dead-reckoned `(d, d')` (m, m/s), integrated from the last moving
    /// sample during a run of repeated encoders.
    reckoned: (f64, f64),
    ts: f64,
    /// Slip detection: the estimated `(d, d')` (m, m/s), whether it was
    /// started, the encoders' position gained in slips (m), and the ticks
    /// of the current slip.
    estimate: (f64, f64),
    /// The fast estimate of `d'` (m/s) of
    /// [`MonitorOptions::slip_onset_time`].
    fast: f64,
    /// The acceleration bias `b` of the speed estimate (m/s^2) and its gain
    /// per tick, `Ts / (T T_b)` (1/s; 0 without the bias state).
    accel_bias: f64,
    bias_gain: f64,
    /// The per-tick pulls of the estimate and of the fast one to the
    /// encoders: `Ts / slip_time_constant`, `Ts / slip_onset_time` (at most 1).
    pull: f64,
    pull_fast: f64,
    estimating: bool,
    slip_offset: f64,
    slip_ticks: u32,
}

impl Monitor {
    /// A monitor for a robot whose force limit over `m_n11` is
    /// `accel_limit` (m/s^2), sampled every `ts` (s), with the options `opts`
    /// (their per-tick gains computed here; [`Monitor::observe`] is given
    /// the same options every tick: the monitor keeps no copy).
    pub fn new(opts: MonitorOptions, accel_limit: f64, ts: f64) -> Self {
        Self {
            max_dv: 2.0 * accel_limit * ts,
            prev: None,
            all: 0,
            imu: 0,
            enc: 0,
            enc_evidence: false,
            enc_rotation: 0.0,
            active: Active::default(),
            reckoned: (0.0, 0.0),
            ts,
            estimate: (0.0, 0.0),
            fast: 0.0,
            accel_bias: 0.0,
            bias_gain: if opts.acceleration_bias_time_constant.is_finite() {
                ts / (opts.slip_time_constant * opts.acceleration_bias_time_constant)
            } else {
                0.0
            },
            pull: (ts / opts.slip_time_constant).min(1.0),
            pull_fast: (ts / opts.slip_onset_time).min(1.0),
            estimating: false,
            slip_offset: 0.0,
            slip_ticks: 0,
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
        self.estimating = false;
        self.slip_offset = 0.0;
        self.slip_ticks = 0;
    }

    /// What holds now.
    pub fn active(&self) -> Active {
        self.active
    }

    /// Take the finite measurement `x`, read from the sensor channels
    /// `channels` (`x` itself for a measured state; the encoders' channels
    /// with the IMU's `accel_x` and gyro in the pitch's places for a tick
    /// given raw IMU channels, [`crate::control::Controller::tick_imu`]): the
    /// stale rules look at the channels, the estimates at `x`. Raise the
    /// flags of `status` whose rule has held for `stale_ticks` ticks. `accel` gives this tick's
    /// dead-reckoning terms `((a1 theta_p - b1) / den, (m_n33 + R_w m_n31) /
    /// den)` ([`Monitor::speed_change`]), called only when a rule needs
    /// them. Returns, with
    /// `dead_reckoning` while the encoders are stale, the reckoned `d` (m)
    /// and `d'` (m/s) to act on in place of the measured ones.
    pub fn observe(
        &mut self,
        opts: &MonitorOptions,
        x: &State,
        channels: &State,
        accel: impl FnOnce() -> (f64, f64),
        status: &mut Status,
    ) -> Option<(f64, f64)> {
        let Some((p, pc)) = self.prev else {
            self.prev = Some((*x, *channels));
            return None;
        };
        let c = channels;
        // The acceleration, computed at most once, when a rule needs it.
        let mut accel = Some(accel);
        let mut cache: Option<(f64, f64)> = None;
        let mut a = move || match cache {
            Some(v) => v,
            None => {
                let v = accel.take().map_or((0.0, 0.0), |f| f());
                cache = Some(v);
                v
            }
        };
        // Bit i: channel i repeats the previous sample exactly.
        let mut same = 0u8;
        for i in 0..8 {
            if c[i].to_bits() == pc[i].to_bits() {
                same |= 1 << i;
            }
        }
        const ENCODERS: u8 = 0b0000_1011; // d, phi_v, theta_a
        const IMU: u8 = 0b0100_0100; // theta_p, theta_p'
        let all = same == u8::MAX;
        let encoders_same = same & ENCODERS == ENCODERS;
        let imu_same = same & IMU == IMU;
        let bump = |n: u32, hold: bool| if hold { n.saturating_add(1) } else { 0 };
        self.all = bump(self.all, all);
        self.imu = bump(self.imu, imu_same && !encoders_same);
        let enc_run = encoders_same && !all && c[4] == 0.0 && c[5] == 0.0 && c[7] == 0.0;
        if enc_run {
            if self.enc == 0 {
                // The first tick of the run: did the speed fall to 0 at once?
                // With the speed estimate running (slip detection or the
                // fused speed), from its smooth speed of the last tick: the
                // differenced speed of quantized encoders at rest jumps
                // between 0 and a count or two per tick, no drop a force
                // gave, and with raw IMU channels (the wheels' travel without
                // the pitch in it) their positions repeat at rest. Twice the
                // bound: the estimate itself wanders at rest by the force's
                // noise integrated (about a quarter of the bound with a
                // 0.01 rad/s gyro on the reference robot).
                self.enc_evidence = if self.estimating {
                    self.estimate.1.abs() > 2.0 * self.max_dv
                } else {
                    (c[4] - pc[4]).abs() > self.max_dv
                };
                self.reckoned = (p[0], p[4]);
                self.enc_rotation = 0.0;
            }
            // The rotation, from the pitch rate acted on. With the encoders'
            // own channels (a raw IMU: the wheels' travel without the pitch
            // in it, which the gyro's noise does not move) the rate averaged
            // over the run: at 1024 counts a balancing body turns by about a
            // count in the 10 ticks of the rule, and one tick of a 0.01 rad/s
            // gyro's noise on a body turning at 0.03 rad/s is over 0.05.
            if c[2].to_bits() == x[2].to_bits() {
                self.enc_evidence |= x[6].abs() > opts.rotation_rate;
            } else {
                self.enc_rotation += x[6];
            }
            // Semi-implicit Euler from the last moving sample (with the
            // acceleration bias learned before the stop).
            let dv = Self::speed_change(a(), x, &p, self.ts) + self.ts * self.accel_bias;
            let (d, v) = self.reckoned;
            let v = v + dv;
            self.reckoned = (d + self.ts * v, v);
        } else {
            self.enc_evidence = false;
        }
        self.enc = bump(self.enc, enc_run);
        let n = opts.stale_ticks;
        let turned =
            enc_run && (self.enc_rotation / f64::from(self.enc.max(1))).abs() > opts.rotation_rate;
        self.active = Active {
            frozen: self.all >= n,
            imu: self.imu >= n,
            encoders: self.enc >= n && (self.enc_evidence || turned),
            slipping: self.active.slipping,
        };
        status.frozen |= self.active.frozen;
        status.imu_stale |= self.active.imu;
        status.encoders_stale |= self.active.encoders;
        self.prev = Some((*x, *c));
        if self.active.encoders && opts.dead_reckoning {
            // Stale, not slipping: the speed estimate follows the reckoning,
            // and a slip the stop looked like (the encoders' speed fell to 0
            // at once) ends without an offset. Otherwise the estimate, left
            // at the stop, would count the distance the encoders make up
            // when they resume as spin, and subtract it.
            if self.estimating {
                self.estimate = self.reckoned;
                self.fast = self.reckoned.1;
            }
            self.active.slipping = false;
            self.slip_ticks = 0;
            return Some(self.reckoned);
        }
        if opts.slip_speed.is_finite() || opts.speed_estimate == SpeedEstimate::Fused {
            let dv = Self::speed_change(a(), x, &p, self.ts);
            let out = self.slip(opts, x, dv);
            status.wheel_slip |= self.active.slipping;
            return out;
        }
        None
    }

    /// The change of `d'` (m/s) over the tick from `p` to `x` by the
    /// linearized balance (the `d` and `theta_p` rows with `f_d`
    /// eliminated): `den d'' = a1 theta_p - b1 - (m_n33 + R_w m_n31)
    /// theta_p''`, integrated over the tick with `(a, c) = ((a1 theta_p -
    /// b1) / den, (m_n33 + R_w m_n31) / den)`: `Ts a - c (theta_p'[k] -
    /// theta_p'[k-1])` (the rate term needs no differentiated gyro). 0 if
    /// not finite.
    fn speed_change((a, c): (f64, f64), x: &State, p: &State, ts: f64) -> f64 {
        let dv = ts * a - c * (x[6] - p[6]);
        if dv.is_finite() {
            dv
        } else {
            0.0
        }
    }

    /// Slip detection ([`MonitorOptions::slip_speed`]; none when it is
    /// `inf`, as a gap is never above it) and the fused speed
    /// ([`SpeedEstimate::Fused`]) on the sample `x`
    /// with this tick's change of the estimated speed `dv` (m/s); the `d`,
    /// `d'` to act on, if not the measured ones.
    fn slip(&mut self, opts: &MonitorOptions, x: &State, dv: f64) -> Option<(f64, f64)> {
        let ts = self.ts;
        let d_enc = x[0] - self.slip_offset;
        if !self.estimating {
            self.fast = x[4];
            self.estimate = (d_enc, x[4]);
            self.estimating = true;
        }
        let dv = dv + ts * self.accel_bias;
        let (d, v) = self.estimate;
        let v = v + dv;
        let mut d = d + ts * v;
        let mut v = v;
        let gap = x[4] - v;
        let limit = opts.slip_speed;
        // The onset rule's fast estimate, always pulled to the encoders.
        let fast = self.fast + dv;
        let fast_gap = x[4] - fast;
        self.fast = fast + self.pull_fast * fast_gap;
        let onset = !opts.slip_onset_time.is_finite() || fast_gap.abs() > 0.5 * limit;
        if self.active.slipping {
            self.slip_ticks = self.slip_ticks.saturating_add(1);
            let too_long = f64::from(self.slip_ticks) * ts > opts.max_slip_time;
            if gap.abs() < 0.5 * limit || too_long {
                // Traction again: the encoders from here, less what they
                // gained while the wheel spun.
                self.active.slipping = false;
                self.slip_offset = x[0] - d;
                if too_long {
                    v = x[4];
                }
            }
        } else if gap.abs() > limit && onset {
            self.active.slipping = true;
            self.slip_ticks = 0;
        }
        if !self.active.slipping {
            let k = self.pull;
            // The bias learns from the gap before the pull (held in a slip;
            // a gap beyond slip_speed, or 1 m/s, is a spin or a glitch, not
            // a model error, and counts as that bound).
            let cap = limit.min(1.0);
            self.accel_bias += self.bias_gain * (x[4] - v).clamp(-cap, cap);
            v += k * (x[4] - v);
            d += k * ((x[0] - self.slip_offset) - d);
        }
        self.estimate = (d, v);
        if self.active.slipping {
            Some((d, v))
        } else if opts.speed_estimate == SpeedEstimate::Fused {
            Some((x[0] - self.slip_offset, v))
        } else if self.slip_offset != 0.0 {
            Some((x[0] - self.slip_offset, x[4]))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot balancing at rest with 1024-count encoders: positions
    /// quantized (they repeat), rates exactly 0, the pitch and its rate
    /// changing a little every tick. Nothing may be flagged.
    fn at_rest(k: u32) -> State {
        let s = f64::from(k) * 1e-3;
        State::from([
            0.0,
            0.0,
            -0.2 + 1e-4 * s.sin(),
            1.77,
            0.0,
            0.0,
            1e-4 * s.cos(),
            0.0,
        ])
    }

    fn run(m: &mut Monitor, xs: impl Iterator<Item = State>) -> (Status, Option<usize>) {
        let mut st = Status::default();
        let mut first = None;
        let opts = MonitorOptions::default();
        for (i, x) in xs.enumerate() {
            m.observe(&opts, &x, &x, || (0.0, 0.0), &mut st);
            if first.is_none() && st.any() {
                first = Some(i);
            }
        }
        (st, first)
    }

    #[test]
    fn a_robot_at_rest_with_quantized_encoders_is_not_flagged() {
        let mut m = Monitor::new(MonitorOptions::default(), 26.0, 1e-3);
        let (st, _) = run(&mut m, (0..5000).map(at_rest));
        assert_eq!(st, Status::default());
    }

    /// A freeze is flagged on the tenth repeat, and only as a freeze; the
    /// same for the IMU alone while the wheels turn.
    #[test]
    fn repeats_are_flagged_after_stale_ticks() {
        let mut m = Monitor::new(MonitorOptions::default(), 26.0, 1e-3);
        let frozen = at_rest(99);
        let xs = (0..100)
            .map(at_rest)
            .chain(core::iter::repeat_n(frozen, 30));
        let (st, first) = run(&mut m, xs);
        assert!(st.frozen && !st.imu_stale && !st.encoders_stale, "{st:?}");
        assert_eq!(first, Some(100 + 9));
        let mut m = Monitor::new(MonitorOptions::default(), 26.0, 1e-3);
        let moving = |k: u32| {
            let mut x = at_rest(k);
            x[0] = 1e-3 * f64::from(k);
            x[4] = 1.0;
            x
        };
        let stuck_imu = |k: u32| {
            let mut x = moving(k);
            x[2] = at_rest(99)[2];
            x[6] = at_rest(99)[6];
            x
        };
        let xs = (0..100).map(moving).chain((100..130).map(stuck_imu));
        let (st, first) = run(&mut m, xs);
        assert!(st.imu_stale && !st.frozen && !st.encoders_stale, "{st:?}");
        assert_eq!(first, Some(100 + 9));
    }

    /// The fused speed ([`SpeedEstimate::Fused`]) is a complementary filter:
    /// `v[k] = v[k-1] + Ts a + kf (v_enc[k] - v[k-1] - Ts a)` with `kf =
    /// Ts / slip_time_constant`. Its error `e = v - v_true` obeys `e[k] =
    /// (1 - kf) (e[k-1] + Ts (a - a_true)) + kf n[k]` (`n` the encoders'
    /// error), so:
    /// - with the model's acceleration right, a ramp of the speed leaves no
    ///   lag (a low-pass of the encoders would lag by `a_true tau` = 0.1 m/s
    ///   here), and encoder noise at the Nyquist rate (+-0.03 m/s, one count
    ///   of a 1024-count encoder differenced at 1 kHz) is cut to `kf / (2 -
    ///   kf)` of it;
    /// - with the model's acceleration off by `delta`, the estimate settles
    ///   `delta (1 - kf) Ts / kf ~ delta tau` off (the documented bias).
    #[test]
    fn the_fused_speed_is_a_complementary_filter() {
        let opts = MonitorOptions {
            speed_estimate: SpeedEstimate::Fused,
            ..MonitorOptions::default()
        };
        let (ts, a_true, tau) = (1e-3, 0.5, opts.slip_time_constant);
        let kf = ts / tau;
        let run = |delta: f64| {
            let mut m = Monitor::new(opts, 26.0, ts);
            let mut st = Status::default();
            let mut worst_late = 0.0f64;
            let mut last_err = 0.0;
            for k in 0..5000u32 {
                let t = f64::from(k) * ts;
                let v_true = 0.2 + a_true * t;
                let mut x = at_rest(k);
                x[0] = 0.2 * t + 0.5 * a_true * t * t;
                x[4] = v_true + if k % 2 == 0 { 0.03 } else { -0.03 };
                // theta_p' held so that only the acceleration term acts.
                x[6] = 0.0;
                let out = m.observe(&opts, &x, &x, || (a_true + delta, 0.1), &mut st);
                if k == 0 {
                    assert_eq!(out, None, "the first sample primes the monitor");
                    continue;
                }
                let (_, v) = out.expect("the fused speed is acted on every tick");
                last_err = v - v_true;
                // After the start (the estimate starts at a noisy sample) has decayed.
                if t > 10.0 * tau {
                    worst_late = worst_late.max((v - v_true - delta * (1.0 - kf) * ts / kf).abs());
                }
            }
            assert_eq!(st, Status::default(), "no flag: slip detection is off");
            (worst_late, last_err)
        };
        let (worst, _) = run(0.0);
        let noise = 0.03 * kf / (2.0 - kf);
        assert!(
            worst < 1.5 * noise,
            "{worst} vs {noise} (no lag, noise cut)"
        );
        let delta = 0.05;
        let (worst, last) = run(delta);
        assert!(worst < 1.5 * noise, "{worst}");
        assert!(
            (last - delta * tau).abs() < 0.01 * delta * tau + 1.5 * noise,
            "{last}"
        );
    }

    /// The onset rule ([`MonitorOptions::slip_onset_time`]). A model whose
    /// acceleration is `delta` = 4 m/s^2 off (a 3 kg load grabbed and not yet
    /// known) on a robot at rest: the slow estimate parts from the encoders
    /// by about `delta slip_time_constant` = 0.8 m/s, beyond `slip_speed`,
    /// but the fast one by only `delta slip_onset_time` = 0.08 m/s, under
    /// half of it: no slip, where the gap alone raised one. A wheel spinning
    /// up at 100 m/s^2 (its speed, not the robot's) opens both within a few
    /// ticks: a slip, with or without the rule.
    #[test]
    fn the_onset_rule_tells_a_spinning_wheel_from_a_wrong_model() {
        let run = |onset: f64, wheel_accel: f64, delta: f64| {
            let opts = MonitorOptions {
                slip_speed: 0.3,
                slip_onset_time: onset,
                ..MonitorOptions::default()
            };
            let mut m = Monitor::new(opts, 26.0, 1e-3);
            let mut st = Status::default();
            let mut first = None;
            for k in 0..1000u32 {
                let t = f64::from(k) * 1e-3;
                let mut x = at_rest(k);
                x[4] = wheel_accel * t;
                x[0] = 0.5 * wheel_accel * t * t;
                m.observe(&opts, &x, &x, || (delta, 0.0), &mut st);
                if st.wheel_slip && first.is_none() {
                    first = Some(k);
                }
            }
            first
        };
        let default = MonitorOptions::default().slip_onset_time;
        assert_eq!(run(default, 0.0, 4.0), None, "a wrong model is no slip");
        assert!(
            run(f64::INFINITY, 0.0, 4.0).is_some(),
            "the gap alone flags it"
        );
        // 0.3 m/s at 100 m/s^2 takes 3 ticks; the fast estimate follows the
        // encoders a little (1/20 per tick), so a few more.
        let spin = run(default, 100.0, 0.0).expect("a spinning wheel is a slip");
        assert!(spin <= 6, "{spin}");
        assert!(run(f64::INFINITY, 100.0, 0.0).is_some_and(|k| k <= spin));
    }

    /// At cruise (pitch rate near 0) the encoders stop: their speed falls
    /// from 7.5 m/s to 0 in one tick, far beyond `2 a Ts`, so the run of
    /// repeats is flagged, and dead reckoning carries `d` on at 7.5 m/s
    /// (`accel` 0 here).
    #[test]
    fn a_dropout_at_cruise_is_flagged_and_reckoned() {
        let opts = MonitorOptions::default();
        let mut m = Monitor::new(opts, 26.0, 1e-3);
        let cruise = |k: u32| {
            let mut x = at_rest(k);
            x[0] = 7.5e-3 * f64::from(k);
            x[4] = 7.5;
            x
        };
        let mut st = Status::default();
        for k in 0..100 {
            assert_eq!(
                m.observe(&opts, &cruise(k), &cruise(k), || (0.0, 0.0), &mut st),
                None
            );
        }
        let mut held = cruise(99);
        held[4] = 0.0;
        let mut out = None;
        for k in 100..130 {
            let mut x = held;
            x[2] = at_rest(k)[2];
            x[6] = at_rest(k)[6];
            out = m.observe(&opts, &x, &x, || (0.0, 0.0), &mut st);
        }
        assert!(st.encoders_stale && !st.frozen && !st.imu_stale, "{st:?}");
        let (d, v) = out.unwrap();
        assert!((v - 7.5).abs() < 1e-12, "{v}");
        assert!(
            (d - cruise(129)[0]).abs() < 1e-9,
            "{d} vs {}",
            cruise(129)[0]
        );
    }
}
