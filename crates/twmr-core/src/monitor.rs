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
//! [`Monitor::active`] tells whether the condition still holds.
//!
//! The one degraded mode ([`MonitorOptions::dead_reckoning`]): while the
//! encoders are stale, `d` and `d'` come from dead reckoning on the IMU. A
//! frozen measurement or a stale IMU leaves nothing to balance on and is only
//! named. docs/faults.md gives which faults the robot survives.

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
    /// While the encoders are stale, replace `d` and `d'` by dead reckoning
    /// from the IMU (default on): from the last moving sample, integrate
    /// `d'' = (a1 theta_p - b1) / (R_w m_n11 + m_n31)`, the balance of (49)
    /// read backwards (the lean an acceleration needs is the acceleration a
    /// lean gives). Off: detection only.
    pub dead_reckoning: bool,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        Self {
            stale_ticks: 10,
            rotation_rate: 0.05,
            dead_reckoning: true,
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
    /// Dead-reckoned `(d, d')` (m, m/s), integrated from the last moving
    /// sample during a run of repeated encoders.
    reckoned: (f64, f64),
    ts: f64,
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
            reckoned: (0.0, 0.0),
            ts,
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
    /// rule has held for `stale_ticks` ticks. `accel` gives this tick's
    /// dead-reckoning acceleration `(a1 theta_p - b1) / den` (m/s^2), called
    /// only during a run of repeated encoders. Returns, with
    /// `dead_reckoning` while the encoders are stale, the reckoned `d` (m)
    /// and `d'` (m/s) to act on in place of the measured ones.
    pub fn observe(
        &mut self,
        x: &State,
        accel: impl FnOnce() -> f64,
        status: &mut Status,
    ) -> Option<(f64, f64)> {
        let Some(p) = self.prev else {
            self.prev = Some(*x);
            return None;
        };
        // Bit i: channel i repeats the previous sample exactly.
        let mut same = 0u8;
        for i in 0..8 {
            if x[i].to_bits() == p[i].to_bits() {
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
        let enc_run = encoders_same && !all && x[4] == 0.0 && x[5] == 0.0 && x[7] == 0.0;
        if enc_run {
            if self.enc == 0 {
                // The first tick of the run: did the speed fall to 0 at once?
                self.enc_evidence = (x[4] - p[4]).abs() > self.max_dv;
                self.reckoned = (p[0], p[4]);
            }
            self.enc_evidence |= x[6].abs() > self.opts.rotation_rate;
            // Semi-implicit Euler from the last moving sample.
            let a = accel();
            let (d, v) = self.reckoned;
            let v = v + self.ts * if a.is_finite() { a } else { 0.0 };
            self.reckoned = (d + self.ts * v, v);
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
        (self.active.encoders && self.opts.dead_reckoning).then_some(self.reckoned)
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
        for (i, x) in xs.enumerate() {
            m.observe(&x, || 0.0, &mut st);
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

    /// At cruise (pitch rate near 0) the encoders stop: their speed falls
    /// from 7.5 m/s to 0 in one tick, far beyond `2 a Ts`, so the run of
    /// repeats is flagged, and dead reckoning carries `d` on at 7.5 m/s
    /// (`accel` 0 here).
    #[test]
    fn a_dropout_at_cruise_is_flagged_and_reckoned() {
        let mut m = Monitor::new(MonitorOptions::default(), 26.0, 1e-3);
        let cruise = |k: u32| {
            let mut x = at_rest(k);
            x[0] = 7.5e-3 * f64::from(k);
            x[4] = 7.5;
            x
        };
        let mut st = Status::default();
        for k in 0..100 {
            assert_eq!(m.observe(&cruise(k), || 0.0, &mut st), None);
        }
        let mut held = cruise(99);
        held[4] = 0.0;
        let mut out = None;
        for k in 100..130 {
            let mut x = held;
            x[2] = at_rest(k)[2];
            x[6] = at_rest(k)[6];
            out = m.observe(&x, || 0.0, &mut st);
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
