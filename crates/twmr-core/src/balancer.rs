//! The one tick every controller runs: [`Balancer`] around a [`PitchLaw`].
//!
//! The paper's two methods (Fig. 2 and Fig. 6) and the two stronger
//! baselines differ only in how they choose the pitch acceleration `u`
//! (rad/s^2) that SPADO's model (16) turns into the translational force.
//! Everything else is one sequence, here:
//!
//! 0. **estimate** the pitch and its rate from an IMU's raw channels, when
//!    the tick is given them ([`Controller::tick_imu`], [`crate::attitude`]);
//! 1. **accept** the measurement ([`Shared::accept`]): a non-finite entry, or a
//!    tick before reset, gives the fallback torque and skips the rest; the
//!    channel monitor ([`crate::monitor`]) names stale channels, and
//!    dead-reckons `d`, `d'` while the encoders are stale;
//! 2. **observe** ([`Shared::observe`]): SPADO (17), the RTOB (41)-(44), the
//!    arm and yaw DOBs, and the load estimation; if the internal model
//!    changed, the law is **redesigned** ([`PitchLaw::design`]: gains in
//!    closed form, a Riccati solution, a condensed QP);
//! 3. **command** `s = [d^cmd, ...]` sampled at `t` (the command as shaped
//!    at reset, [`crate::shaping`]); the **bounds** (38)-(39) on `u` from the
//!    force limit (37) are [`Shared::bounds`], for the laws that use them;
//! 4. the **law** ([`PitchLaw::law`]): `u` before and after its limits, the
//!    commands it followed; a non-finite `u` latches a numerical fault;
//! 5. the **force** `f_d` for the limited `u` by SPADO's model (16);
//! 6. **finish** ([`Shared::finish`]): clamp `f_d` (37), the arm (47) and yaw
//!    (48) DOB + PD, the wheel split (11);
//! 7. **record** the tick's signals ([`TickInfo`]).
//!
//! A feature that concerns every controller (limits on the force, the
//! command, fault handling) belongs in this sequence or in [`Shared`], once.
//!
//! # Adding a controller
//! Implement [`PitchLaw`] for a struct holding the law's options and state,
//! give `Balancer<YourLaw>` a constructor (see
//! [`crate::cascade::CascadeLaw`], the smallest), and add the law to
//! `controller_for_laws!` at the end of this file. The tick, status,
//! fallback and logging come with [`Balancer`].

use crate::attitude::ImuSample;
use crate::command::{CommandSample, Trajectory};
use crate::control::{Controller, Status, TickInfo};
use crate::error::CoreError;
use crate::plant::{State, Torque};
use crate::shaping::{ShapedCommand, ShapingReport};
use crate::shared::{Shared, Verdict};

/// What a [`PitchLaw`] sees in one tick.
#[derive(Clone, Copy, Debug)]
pub struct LawInput<'a> {
    /// The tick's time (s).
    pub t: f64,
    /// The measured state (finite in every entry).
    pub x: &'a State,
    /// The command being followed, shaped ([`crate::shaping`]; for
    /// preview, sample it at later times).
    pub command: &'a ShapedCommand,
    /// The command at `t`.
    pub sample: CommandSample,
}

/// What a [`PitchLaw`] decides in one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput {
    /// `u` before the limits (rad/s^2); may be non-finite, which latches
    /// [`Status::numerical_fault`].
    pub u: f64,
    /// `u` after them (rad/s^2), what SPADO's model (16) turns into `f_d`.
    pub u_limited: f64,
    /// The position command followed, `d^cmd` (m), for the log.
    pub d_cmd: f64,
    /// The pitch command followed, `theta_p^cmd` (rad), for the log.
    pub theta_p_cmd: f64,
    /// Another of the law's computations became non-finite this tick (its
    /// state was kept); latches [`Status::numerical_fault`].
    pub fault: bool,
}

impl LawOutput {
    /// `u` and `u_limited` (rad/s^2) following `d_cmd` (m) and `theta_p_cmd`
    /// (rad), with no other fault.
    pub fn new(u: f64, u_limited: f64, d_cmd: f64, theta_p_cmd: f64) -> Self {
        Self {
            u,
            u_limited,
            d_cmd,
            theta_p_cmd,
            fault: false,
        }
    }
}

/// The part of a controller that chooses the pitch acceleration.
///
/// Implementations must not allocate or panic in [`PitchLaw::law`] and
/// [`PitchLaw::reset`], with one documented exception: the MPC's optional
/// Clarabel solver ([`crate::mpc::MpcSolver`], `std` only) allocates.
pub trait PitchLaw {
    /// (Re)design from the current beliefs of `shared` (its `a1`, `b1` and
    /// nominal inertias): called at reset and whenever the observers change
    /// the internal model. On an error the previous design is kept and
    /// [`Status::model_update_failed`] latches.
    ///
    /// # Errors
    /// The law's, e.g. gains that do not exist for the model.
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError>;
    /// Forget the last run's state (integrals, internal models, warm
    /// starts) and start from `initial`. Called after [`PitchLaw::design`].
    fn reset(&mut self, initial: &State);
    /// One tick's pitch acceleration.
    fn law(&mut self, shared: &Shared, input: &LawInput<'_>) -> LawOutput;
}

/// A controller: the shared observers and loops ([`Shared`]), a pitch law,
/// and the command, run through the one tick of the module docs.
#[derive(Clone, Debug)]
pub struct Balancer<L> {
    shared: Shared,
    law: L,
    command: ShapedCommand,
}

impl<L: PitchLaw> Balancer<L> {
    /// Put together `shared` and a law already designed for it. Use the
    /// controllers' own constructors (e.g. [`crate::pfc::PfcController::new`]).
    pub(crate) fn from_parts(shared: Shared, law: L) -> Self {
        Self {
            shared,
            law,
            command: ShapedCommand::default(),
        }
    }

    /// The shared parts (observers, model), for inspection.
    pub fn shared(&self) -> &Shared {
        &self.shared
    }

    /// The pitch law, for inspection.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The command being followed (as given and as shaped).
    pub fn command(&self) -> &ShapedCommand {
        &self.command
    }

    fn redesign(&mut self) {
        if self.law.design(&self.shared).is_err() {
            self.shared.status.model_update_failed = true;
        }
    }
}

impl<L: PitchLaw> Balancer<L> {
    /// [`Controller::reset`], for every law.
    fn reset_impl(&mut self, command: &Trajectory, initial: &State) {
        self.shared.reset(initial, command.start());
        // Shaped for the model the reset left (its load read from the
        // initial posture); the shaped command may start later.
        let shaping = self.shared.options().shaping;
        self.command = ShapedCommand::new(
            command,
            shaping.limits(&self.shared),
            shaping.min_phase_time,
            shaping.enabled,
        );
        self.shared.set_motion_start(self.command.start());
        self.redesign();
        self.law.reset(initial);
    }

    /// [`Controller::tick`] and [`Controller::tick_imu`], for every law: the
    /// sequence of the module docs. With `imu`, the pitch and its rate come
    /// from the attitude estimator ([`crate::attitude`]) and `measured` holds
    /// the encoders' channels ([`Controller::tick_imu`]).
    #[inline(always)]
    fn tick_impl(&mut self, t: f64, measured: &State, imu: Option<&ImuSample>) -> Torque {
        let estimated;
        let (mut x, channels) = match imu {
            None => (*measured, None),
            Some(imu) => {
                // The channels as read, for the monitor's stale rules: the
                // accelerometer stands in the pitch's place.
                let mut c = *measured;
                c[2] = imu.accel_x;
                c[6] = imu.gyro;
                estimated = self.shared.estimate_attitude(measured, imu);
                (estimated, Some(c))
            }
        };
        match self
            .shared
            .accept_and_monitor(t, &x, channels.as_ref().unwrap_or(&x))
        {
            Verdict::Refused => return self.shared.fallback(),
            Verdict::Accepted => {}
            Verdict::Reckoned { d, d_dot } => {
                x[0] = d;
                x[4] = d_dot;
            }
        }
        if imu.is_some() {
            self.shared.acted_on(&x);
        }
        if self.shared.observe(t, &x) {
            self.redesign();
        }
        let x = &self.shared.fused_pitch_rate(&x);
        let sample = self.command.sample(t);
        let input = LawInput {
            t,
            x,
            command: &self.command,
            sample,
        };
        let out = self.law.law(&self.shared, &input);
        if out.fault || !out.u.is_finite() {
            // The limits map a non-finite u to zero force; flag it.
            self.shared.status.numerical_fault = true;
        }
        let mut f_d = self.shared.force_for(out.u_limited);
        if self.shared.monitor().active().slipping {
            // Traction control: less force while a wheel spins.
            f_d *= self.shared.options().monitor.slip_force_factor;
            // Bounded, a NaN kept (finish latches it as a numerical fault).
            let bound = self.shared.slip_force_bound();
            if f_d.abs() > bound {
                f_d = bound.copysign(f_d);
            }
        }
        let tau = self.shared.finish(x, f_d, sample.phi, sample.phi_dot);
        self.shared
            .record(out.d_cmd, out.theta_p_cmd, out.u, out.u_limited);
        self.shared.record_state(x, imu.is_some());
        tau
    }
}

/// The [`Controller`] of each law: one concrete impl per law, so that the
/// tick is compiled (and its calls into [`Shared`] inlined) in this crate
/// rather than in each crate that uses it. A generic impl over every
/// `PitchLaw` made the PFC's tick about 40 % slower from another crate
/// (criterion, `tick/no_update`, the same session: 90 ns before the common
/// tick, 128 ns with a generic impl). A new law adds its type here.
macro_rules! controller_for_laws {
    ($($law:ty),* $(,)?) => {$(
        impl Controller for Balancer<$law> {
            fn reset(&mut self, command: &Trajectory, initial: &State) {
                self.reset_impl(command, initial);
            }

            fn tick(&mut self, t: f64, measured: &State) -> Torque {
                self.tick_impl(t, measured, None)
            }

            fn tick_imu(&mut self, t: f64, encoders: &State, imu: &ImuSample) -> Torque {
                self.tick_impl(t, encoders, Some(imu))
            }

            fn info(&self) -> TickInfo {
                self.shared.info
            }

            fn status(&self) -> Status {
                self.shared.status
            }

            fn ts(&self) -> f64 {
                self.shared.options().ts
            }

            fn shaping(&self) -> ShapingReport {
                self.command.report()
            }
        }
    )*};
}

controller_for_laws!(
    crate::pfc::PfcLaw,
    crate::cascade::CascadeLaw,
    crate::lqr::LqrLaw,
    crate::mpc::MpcLaw,
);
