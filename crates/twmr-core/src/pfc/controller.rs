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
use nalgebra::{Matrix4, Vector2, Vector4};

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

/// Integral action in the PFC. Not in the paper: its PFC (18)-(36) has none,
/// so a wrong model leaves a steady position error (the law's static offset,
/// `docs/design.md`; the robustness map of `docs/comparison.md`). A named
/// option, off in [`PfcOptions::paper`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OffsetFree {
    /// (Default.) No integral action, as in the paper.
    #[default]
    Off,
    /// The classic PFC offset compensation, a disturbance state of the
    /// internal model (18)-(24): the one-step prediction error of its `d_dot`
    /// row on the measurements, updated every tick,
    ///
    /// ```text
    /// r[k] = v[k] - v[k-1] - (Ts a1 / den) theta_p[k-1]
    ///        - (B3 / b3_scale) (theta_p_dot[k] - theta_p_dot[k-1]) / Ts - E3
    /// ```
    ///
    /// (`v = d_dot`; the measured pitch acceleration stands for the input,
    /// `B4 = Ts`), low-pass filtered with [`PfcOptions::offset_time_constant`]
    /// into `w`, is
    /// added to `E3` (24) in the prediction, and the pitch command (49) is
    /// moved to the lean at which the model with `E3 + w` is at rest,
    /// `theta_p^cmd + delta`, `delta = -w den / (Ts a1)`. At a constant
    /// command the model then has the robot's equilibrium, so the closed
    /// loop's fixed point is on the position command whatever the model
    /// error: the offset goes to zero. Cost: a few flops per tick. On in
    /// [`PfcOptions::offset_free`].
    Disturbance,
    /// As [`OffsetFree::Disturbance`], but `w` is updated only while the
    /// command is at rest (zero velocity and acceleration) and held during
    /// the motion: a re-latch of the balance at standstill.
    DisturbanceAtRest,
    /// The disturbance `w` of [`OffsetFree::Disturbance`], entering the law
    /// the same way, but integrated from the position error instead of
    /// estimated from the prediction error:
    /// `w[k+1] = w[k] + (Ts / T_i) (d[k] - d^cmd[k]) / S`, frozen while `u`
    /// is limited (38)-(40). `S` is the design's static sensitivity, the
    /// steady position offset of the closed loop on its own model per unit of
    /// an unmodelled `E3`, `S = [(I - A_M - B_M k_eff^T)^-1]_{0,2}` (the
    /// offset of `docs/design.md`); so on the model the offset decays with
    /// the time constant `T_i` = [`PfcOptions::offset_time_constant`], and
    /// at a fixed point `d = d^cmd` whatever the model error.
    PositionIntegral,
}

impl OffsetFree {
    /// The option's names, in the order of the variants.
    pub const NAMES: &'static str = "off, disturbance, disturbance_at_rest, position_integral";

    /// The variant named `name` (see [`OffsetFree::NAMES`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "off" => Some(Self::Off),
            "disturbance" => Some(Self::Disturbance),
            "disturbance_at_rest" => Some(Self::DisturbanceAtRest),
            "position_integral" => Some(Self::PositionIntegral),
            _ => None,
        }
    }
}

/// The default [`PfcOptions::offset_time_constant`] (s): of 1, 2, 3 and 5 s
/// in [`PfcOptions::offset_free`], 2 and 3 s gave the best robustness map
/// (`docs/comparison.md`), 2 s converges faster.
pub const DEFAULT_OFFSET_TIME_CONSTANT: f64 = 2.0;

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
    /// Integral action ([`OffsetFree`]); not in the paper.
    pub offset_free: OffsetFree,
    /// Time constant (s, > 0) of the disturbance filter of
    /// [`OffsetFree::Disturbance`]; unused when it is off.
    pub offset_time_constant: f64,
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

    /// The design of [`PfcOptions::ideal`] with the disturbance state
    /// ([`OffsetFree::Disturbance`], time constant
    /// [`DEFAULT_OFFSET_TIME_CONSTANT`]) and `T_CLRT = 0.6 s`, the fastest
    /// `n_h = 2` design that stays stable for model `B3` errors of +-20 %
    /// (`docs/design.md`). Without integral action its larger static offset
    /// makes `T_CLRT = 0.4 s` the better choice; with the disturbance state
    /// the offset is gone and the robustness decides: the robustness map of
    /// `docs/comparison.md` goes from 85 % ([`PfcOptions::ideal`]) to 99 %,
    /// the paper scenario's RMS error from 0.019 to 0.009 m. With the shared
    /// options of [`SharedOptions::ideal`] (exact measurements); the default
    /// is this design with the robot-ready [`SharedOptions::default`]. Not in
    /// the paper.
    pub fn offset_free() -> Self {
        Self {
            design: PfcDesign {
                t_clrt: 0.6,
                ..Self::default_design()
            },
            offset_free: OffsetFree::Disturbance,
            ..Self::ideal()
        }
    }

    /// The defaults before the robot-ready ones, for exact measurements:
    /// [`PfcOptions::default_design`] without integral action, the shared
    /// options of [`SharedOptions::ideal`]. The configuration of the paper
    /// reproduction's PFC (`docs/reproduction.md`, Figs. 7-10): the paper's
    /// method with twmr's readings of its inconsistencies.
    pub fn ideal() -> Self {
        Self {
            design: Self::default_design(),
            constraint: ConstraintMode::Saturate,
            b3: B3Source::Linearized,
            b3_scale: 1.15,
            realign: true,
            e_m_sign: EmSign::Consistent,
            offset_free: OffsetFree::Off,
            offset_time_constant: DEFAULT_OFFSET_TIME_CONSTANT,
            shared: SharedOptions::ideal(),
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
        let d = SharedOptions::ideal();
        Self {
            design: PfcDesign::paper(),
            constraint: ConstraintMode::Paper40,
            b3: B3Source::Paper45,
            b3_scale: 1.0,
            realign: true,
            e_m_sign: EmSign::Paper24,
            offset_free: OffsetFree::Off,
            offset_time_constant: DEFAULT_OFFSET_TIME_CONSTANT,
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
    /// The robot-ready defaults, chosen by the study of `docs/defaults.md`:
    /// the design of [`PfcOptions::offset_free`] (integral action, `T_CLRT =
    /// 0.6 s`) with the PFC's robot-ready shared options ([`SharedOptions::pfc`]:
    /// slip detection and traction control, the fused speed on the force
    /// model).
    fn default() -> Self {
        Self {
            shared: SharedOptions::pfc(),
            ..Self::offset_free()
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
    /// The disturbance state `w` of [`OffsetFree::Disturbance`] (m/s per
    /// tick, added to `E3`).
    w: f64,
    /// `u` per unit of `w`: `d u_aff / d e3 - (g_sum + ky)_theta / c` with
    /// `c = Ts a1 / den`, the effect of `w` in the prediction and of the
    /// moved pitch command (0 if not finite).
    kw: f64,
    /// `-1 / c`: the pitch command's shift per unit of `w` (rad per m/s).
    dtheta_per_w: f64,
    /// [`OffsetFree::PositionIntegral`]: `Ts / (T_i S)`, `w` per tick per m
    /// of position error (0 if not finite).
    ki: f64,
    /// `(theta_p, d_dot, theta_p_dot)` of the last tick, for the prediction
    /// error; `None` after reset.
    last: Option<(f64, f64, f64)>,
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

impl PfcLaw {
    /// `(kw, dtheta_per_w, ki)` for gains `g` on model `m` (see the fields).
    fn disturbance_gains(opts: &PfcOptions, g: &PfcGains, m: &DiscreteModel) -> (f64, f64, f64) {
        let c = m.n()[(2, 1)];
        let dtheta = -1.0 / c;
        let kw = g.u_aff_per_e3() + (g.g_sum()[1] + g.ky()[1]) * dtheta;
        let a_cl = g.closed_loop_matrix(&m.a(), &m.b());
        let sensitivity = (Matrix4::identity() - a_cl)
            .try_inverse()
            .map_or(f64::NAN, |inv| inv[(0, 2)]);
        let ki = opts.design.ts / (opts.offset_time_constant * sensitivity);
        let ki = if ki.is_finite() { ki } else { 0.0 };
        if kw.is_finite() && dtheta.is_finite() {
            (kw, dtheta, ki)
        } else {
            (0.0, 0.0, 0.0)
        }
    }

    /// The `d_dot` row's acceleration per tick on the model `m` at pitch
    /// `theta_p`, without the input: `c theta_p + E3` (m/s).
    fn free_increment(m: &DiscreteModel, theta_p: f64) -> f64 {
        m.n()[(2, 1)] * theta_p + m.e()[2]
    }

    /// [`OffsetFree::Disturbance`]: update `w` from this tick's measurement
    /// `x` (finite) and return it (0 when off).
    fn disturbance(&mut self, x: &State, at_rest: bool) -> f64 {
        let at_rest_only = match self.opts.offset_free {
            OffsetFree::Off | OffsetFree::PositionIntegral => return self.w,
            OffsetFree::Disturbance => false,
            OffsetFree::DisturbanceAtRest => true,
        };
        let time_constant = self.opts.offset_time_constant;
        let now = (x[2], x[4], x[6]);
        if let Some((tp, v, tpd)) = self.last {
            if at_rest || !at_rest_only {
                let ts = self.opts.design.ts;
                let m = &self.model;
                // B3 without the margin b3_scale: the margin is a deliberate
                // error of the model, and the residual must not feed it back.
                let b3 = m.b()[2] / self.opts.b3_scale;
                let r = now.1 - v - Self::free_increment(m, tp) - b3 * (now.2 - tpd) / ts;
                let k = (ts / time_constant).min(1.0);
                let w = self.w + k * (r - self.w);
                if w.is_finite() {
                    self.w = w;
                }
            }
        }
        self.last = Some(now);
        self.w
    }
}

impl PitchLaw for PfcLaw {
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError> {
        let (g, m) = Self::gains(&self.opts, shared)?;
        // Keep the disturbance-corrected model's acceleration at the last
        // measured pitch: w absorbs only what the new model still misses.
        if let Some((tp, _, _)) = self.last {
            let w = self.w + Self::free_increment(&self.model, tp) - Self::free_increment(&m, tp);
            if w.is_finite() {
                self.w = w;
            }
        }
        (self.kw, self.dtheta_per_w, self.ki) = Self::disturbance_gains(&self.opts, &g, &m);
        self.gains = g;
        self.model = m;
        Ok(())
    }

    fn reset(&mut self, initial: &State) {
        self.x_model = Vector4::new(initial[0], initial[2], initial[4], initial[6]);
        self.w = 0.0;
        self.last = None;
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
        let at_rest = input.sample.d_dot == 0.0 && input.sample.d_ddot == 0.0;
        let w = self.disturbance(x, at_rest);
        let u = self.gains.control(&x_m, &y_p, &s_now, &s_future) + self.kw * w;
        let u_lim = self.opts.constraint.apply(u, &shared.bounds());
        if self.opts.offset_free == OffsetFree::PositionIntegral && u_lim == u {
            // Next tick's w; frozen while limited (no wind-up).
            let next = w + self.ki * (x[0] - s_now[0]);
            if next.is_finite() {
                self.w = next;
            }
        }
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
            theta_p_cmd: s_now[1] + self.dtheta_per_w * w,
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
        let tc = opts.offset_time_constant;
        if !(tc.is_finite() && tc > 0.0) {
            return Err(CoreError::InvalidArgument {
                name: "offset_time_constant",
                value: tc,
                expected: "a finite time > 0 s",
            });
        }
        let shared = Shared::new(model, opts.shared)?;
        let (gains, model) = PfcLaw::gains(&opts, &shared)?;
        let (kw, dtheta_per_w, ki) = PfcLaw::disturbance_gains(&opts, &gains, &model);
        let law = PfcLaw {
            opts,
            gains,
            model,
            x_model: Vector4::zeros(),
            w: 0.0,
            kw,
            dtheta_per_w,
            ki,
            last: None,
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
