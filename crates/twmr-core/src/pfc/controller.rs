//! The proposed method (Fig. 2): SPADO + PFC + torque constraint conditions +
//! RTOB, with the arm and yaw DOB + PD of Fig. 5.
//!
//! One tick, allocation-free (steps 1, 5 and 6 are the common tick of
//! [`crate::balancer`], steps 2-4 are [`PfcLaw`]):
//! 1. the observers take the measurement and last tick's applied inputs;
//!    if the load estimate changed the internal model, the gains are
//!    recomputed in closed form ([`PfcGains::compute`]);
//! 2. the output command `s = [d^cmd, theta_p^cmd]` (49) now and, with
//!    preview, at the coincidence points `k + h_j` (28);
//! 3. the PFC law (32)/(36) on the measured state (the realigned internal
//!    model, docs/model.md section 2 item 8) gives `u_pfc`;
//! 4. the constraint conditions (38)-(40)/(51) limit it;
//! 5. SPADO's model (16) turns it into `f_d`, clamped to `+-f_d^limit` (37);
//! 6. arm and yaw DOB + PD, and the wheel split (11).

use super::gains::{DiscreteModel, InternalModel, PfcDesign, PfcGains, MAX_NH};
use crate::balancer::{Balancer, LawInput, LawOutput, PitchLaw};
use crate::constraints::ConstraintMode;
use crate::error::CoreError;
use crate::observers::ObserverGain;
use crate::params::RobotParams;
use crate::plant::State;
use crate::shared::{B3Source, LoadEstimation, PitchCommand, Shared, SharedOptions};
use nalgebra::{Vector2, Vector4};

/// The sign of `b1` in the affine term `E_M` (24) of the internal model. A
/// named option: the printed sign contradicts the paper's own gravity terms
/// (docs/model.md, section 2 item 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EmSign {
    /// (Default.) `E3 = -Ts b1 / (R_w m_n11 + m_n31)`: eliminating `f_d`
    /// from the `d` and `theta_p` rows with `G3 = -a1 sin theta_p + b1` (8)
    /// gives `(R_w m11 + m31) d'' = a1 theta_p - b1 - ...`, so the balanced
    /// lean `theta_p = b1 / a1` is an equilibrium of the model.
    #[default]
    Consistent,
    /// `E3 = +Ts b1 / (R_w m_n11 + m_n31)`, as printed in (24). It acts only
    /// where `E_M` does, i.e. with `affine` on: in the prediction and, with
    /// `realign` off, in the independent internal model (18).
    Paper24,
}

impl EmSign {
    /// `E3` (m/s per tick) for `b1` (N m), `den = R_w m_n11 + m_n31` (kg m)
    /// and period `ts` (s).
    pub fn e3(self, b1: f64, den: f64, ts: f64) -> f64 {
        match self {
            Self::Consistent => -ts * b1 / den,
            Self::Paper24 => ts * b1 / den,
        }
    }
}

/// Options of [`PfcController`]; each a named choice where the paper is silent
/// or inconsistent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PfcOptions {
    /// The PFC design (n_h, n_B, T_CLRT, rounding, preview, affine term,
    /// output weights). Default: [`PfcOptions::default_design`].
    pub design: PfcDesign,
    /// Torque constraint conditions (40)/(51), default saturation.
    pub constraint: ConstraintMode,
    /// `B3` of the internal model (22)/(45).
    pub b3: B3Source,
    /// Multiply the internal model's `B3` by this factor (> 0). The closed
    /// loop tolerates a model `B3` up to twice the robot's but becomes
    /// unstable about 5 percent below it (`docs/reliability.md`), so a factor
    /// above 1 buys robustness to model error at some speed. Default 1.15
    /// (chosen by the robustness study); 1 in [`PfcOptions::paper`]. Not in
    /// the paper.
    pub b3_scale: f64,
    /// Realign the internal model to the measured state every tick (default,
    /// docs/model.md section 2 item 8), or run it independently from the
    /// initial state with the limited input `u~_pfc` (18). The robot is
    /// open-loop unstable, so an independent model drifts from the robot.
    pub realign: bool,
    /// The sign of `b1` in `E_M` (24) ([`EmSign`]).
    pub e_m_sign: EmSign,
    /// Observers, arm and yaw loops, load estimation.
    pub shared: SharedOptions,
}

impl PfcOptions {
    /// The default design: `n_h = 2`, `n_B = 3`, `T_CLRT = 0.4 s`, coincidence
    /// points rounded (200, 400 ticks), preview of the future command and the
    /// affine term `E_M` in the prediction. The printed `n_h = 3` is linearly
    /// unstable (closed-loop eigenvalue 1.0017 per tick, docs/model.md section
    /// 3), and `T_CLRT = 0.2 s` overshoots and falls when the robot starts
    /// from its leaning posture with the 1.5 m/s^2 command.
    pub fn default_design() -> PfcDesign {
        PfcDesign {
            t_clrt: 0.4,
            ..PfcDesign::default()
        }
    }

    /// The controller exactly as printed. Every option, with the equation it
    /// comes from (`paper_preset_is_the_printed_method` checks this list):
    ///
    /// - design (section III-B, (27)-(32), Table II): `n_h = 3`, `n_B = 3`,
    ///   `T_CLRT = 0.2 s`, `Ts = 1 ms`, coincidence points (30) rounded to
    ///   67, 100, 200 ticks (the paper gives no rule for 66.7), unit output
    ///   weights (31), no preview and no `E_M` in the prediction (32);
    /// - `E_M` (24) with its printed sign `+Ts b1 / den` (it acts only in the
    ///   prediction, which (32) drops, so it changes nothing here);
    /// - `B3` of (45), no margin (`b3_scale = 1`);
    /// - the literal condition (40);
    /// - the RTOB (41)-(42) with the Coriolis and friction terms they print
    ///   and *without* the inertia-rate term `(M' q')_i` (not in the paper);
    ///   (43) unguarded (`a1_guard = 0`: only an exact `sin theta_p = 0` is
    ///   skipped); `a1`, `b1` into the model every tick (43)-(44), the
    ///   nominal inertias fixed at (12) with `theta_p = 0`,
    ///   `theta_a = pi/2` (section III-E);
    /// - no load read from the initial posture (not in the paper);
    /// - the pitch command (49) with its printed `-b1/a1`;
    /// - the command followed as given (no shaping, [`crate::shaping`]);
    /// - every observer with the printed rate gain `g` (17), (41)-(42);
    /// - Table II gains for SPADO, RTOB, arm (47) and yaw (48).
    ///
    /// Not printed and kept, because the paper says nothing and the method
    /// cannot run without a choice: the internal model realigned to the
    /// measured state (docs/model.md, section 2 item 8); the safety guards of
    /// [`LoadEstimation::Continuous`] (an RTOB `a1 <= 0` is not accepted) and
    /// of the load belief (clamped to 0-100 kg, `b1` at the horizontal arm);
    /// the fault handling of non-finite measurements (`fault_hold_ticks`).
    /// The terms beyond the paper that the default controller adds and this
    /// preset leaves out: preview, `E_M` in the prediction, the linearized
    /// `B3` and its 1.15 margin, `T_CLRT = 0.4 s` and `n_h = 2`, saturation
    /// in place of (40), the RTOB's inertia-rate term, the guard of (43),
    /// the load from the initial posture and its latch at the motion start,
    /// command shaping,
    /// the exact observer gain, and the balanced sign of (24) and (49).
    pub fn paper() -> Self {
        let d = SharedOptions::default();
        Self {
            design: PfcDesign::paper(),
            constraint: ConstraintMode::Paper40,
            b3: B3Source::Paper45,
            b3_scale: 1.0,
            realign: true,
            e_m_sign: EmSign::Paper24,
            shared: SharedOptions {
                rtob: crate::observers::RtobConfig {
                    inertia_rate: false,
                    a1_guard: 0.0,
                    ..d.rtob
                },
                load_estimation: LoadEstimation::Continuous {
                    period: 1,
                    update_inertias: false,
                },
                load_from_initial_posture: false,
                observer_gain: ObserverGain::Printed,
                pitch_command: PitchCommand::Paper49,
                shaping: crate::shaping::ShapingOptions {
                    enabled: false,
                    ..d.shaping
                },
                ..d
            },
        }
    }
}

impl Default for PfcOptions {
    fn default() -> Self {
        Self {
            design: Self::default_design(),
            constraint: ConstraintMode::Saturate,
            b3: B3Source::Linearized,
            b3_scale: 1.15,
            realign: true,
            e_m_sign: EmSign::Consistent,
            shared: SharedOptions::default(),
        }
    }
}

/// The PFC's pitch law: (28)-(36) on the realigned (or independent)
/// internal model, then the constraint conditions (38)-(40)/(51). The rest
/// of the method is the common tick of [`Balancer`].
#[derive(Clone, Debug)]
pub struct PfcLaw {
    opts: PfcOptions,
    gains: PfcGains,
    model: DiscreteModel,
    /// The independent internal model's state (used when `realign` is off).
    x_model: Vector4<f64>,
}

/// The proposed controller (Fig. 2): [`PfcLaw`] in the common tick.
pub type PfcController = Balancer<PfcLaw>;

impl PfcLaw {
    /// The internal model (18)-(24) from the current beliefs of `shared`
    /// ([`Shared::internal_model`]) with this law's `B3` (22)/(45), its
    /// margin and the sign of `E_M` (24) ([`EmSign`]).
    fn model_of(opts: &PfcOptions, shared: &Shared) -> InternalModel {
        shared.internal_model(opts.b3, opts.b3_scale, opts.design.ts, opts.e_m_sign)
    }

    fn gains(opts: &PfcOptions, shared: &Shared) -> Result<(PfcGains, DiscreteModel), CoreError> {
        let m = Self::model_of(opts, shared);
        Ok((
            PfcGains::compute(&opts.design, &m)?,
            m.discretize(opts.design.ts)?,
        ))
    }

    /// The options.
    pub fn options(&self) -> &PfcOptions {
        &self.opts
    }

    /// The gains in use.
    pub fn gains_in_use(&self) -> &PfcGains {
        &self.gains
    }
}

impl PitchLaw for PfcLaw {
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError> {
        let (g, m) = Self::gains(&self.opts, shared)?;
        self.gains = g;
        self.model = m;
        Ok(())
    }

    fn reset(&mut self, initial: &State) {
        self.x_model = Vector4::new(initial[0], initial[2], initial[4], initial[6]);
    }

    fn law(&mut self, shared: &Shared, input: &LawInput<'_>) -> LawOutput {
        let (t, x) = (input.t, input.x);
        let ts = self.opts.design.ts;
        let output_command = |t: f64| {
            let c = input.command.sample(t);
            Vector2::new(c.d, shared.theta_p_cmd(c.d_ddot))
        };
        let s_now = Vector2::new(input.sample.d, shared.theta_p_cmd(input.sample.d_ddot));
        let mut s_future = [s_now; MAX_NH];
        if self.opts.design.preview {
            for (s, &h) in s_future.iter_mut().zip(self.gains.coincidence_points()) {
                *s = output_command(t + h as f64 * ts);
            }
        }
        let measured = Vector4::new(x[0], x[2], x[4], x[6]);
        let x_m = if self.opts.realign {
            measured
        } else {
            self.x_model
        };
        let y_p = Vector2::new(x[0], x[2]);
        let u = self.gains.control(&x_m, &y_p, &s_now, &s_future);
        let u_lim = self.opts.constraint.apply(u, &shared.bounds());
        let mut fault = false;
        if !self.opts.realign {
            // (18) with the input actually applied; E only if the prediction
            // uses it, so model and prediction agree. A non-finite step is
            // not taken, and flagged.
            let e = if self.opts.design.affine {
                self.model.e()
            } else {
                Vector4::zeros()
            };
            let next = self.model.a() * self.x_model + self.model.b() * u_lim + e;
            if next.iter().all(|v| v.is_finite()) {
                self.x_model = next;
            } else {
                fault = true;
            }
        }
        LawOutput {
            u,
            u_limited: u_lim,
            d_cmd: s_now[0],
            theta_p_cmd: s_now[1],
            fault,
        }
    }
}

impl PfcController {
    /// A controller that believes the robot is `model` (the load is usually
    /// not in it: the observers must find it).
    ///
    /// # Errors
    /// [`CoreError`] for invalid parameters, options or a PFC design whose
    /// gains do not exist (e.g. coincidence points that coincide, singular
    /// `G_F`).
    pub fn new(model: RobotParams, mut opts: PfcOptions) -> Result<Self, CoreError> {
        opts.design.ts = opts.shared.ts;
        if !(opts.b3_scale.is_finite() && opts.b3_scale > 0.0) {
            return Err(CoreError::InvalidArgument {
                name: "b3_scale",
                value: opts.b3_scale,
                expected: "a finite factor > 0",
            });
        }
        let shared = Shared::new(model, opts.shared)?;
        let (gains, model) = PfcLaw::gains(&opts, &shared)?;
        let law = PfcLaw {
            opts,
            gains,
            model,
            x_model: Vector4::zeros(),
        };
        Ok(Balancer::from_parts(shared, law))
    }

    /// The internal model the gains were computed for.
    pub fn internal_model(&self) -> InternalModel {
        PfcLaw::model_of(&self.law().opts, self.shared())
    }

    /// The options.
    pub fn options(&self) -> &PfcOptions {
        &self.law().opts
    }

    /// The gains in use.
    pub fn gains_in_use(&self) -> &PfcGains {
        &self.law().gains
    }
}
