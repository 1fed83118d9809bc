//! A stronger baseline than the paper's cascade: discrete LQR with integral
//! action on the same pitch-translation model as the PFC, with the same SPADO,
//! load estimation, torque limit, arm and yaw loops ([`Shared`]).
//!
//! The model is the PFC's internal model (18)-(24) in continuous time,
//! `d'' = (a1 / den) theta_p + (B3 / Ts) u - b1 / den`, `theta_p'' = u`, where
//! `u` is the pitch acceleration that SPADO's model (16) turns into `f_d`,
//! extended by the integral of the position error `z' = d - d^cmd`. It is
//! discretized exactly (zero-order hold; the continuous matrix is nilpotent,
//! so the series ends at the fourth power) at the controller period, and the
//! gain comes from the discrete algebraic Riccati equation, solved by the
//! structure-preserving doubling algorithm ([`dare`]).
//!
//! One tick, allocation-free: the error to the reference
//! `[d^cmd, theta_p^cmd (49), d'^cmd, 0]` and the integral, `u = -K e`,
//! saturated to the bounds (38)-(39) so `|f_d| <= f_d^limit` (37), and the
//! integral frozen while saturated (conditional integration, the
//! anti-windup). Gains are recomputed when the load estimate changes the
//! model (once, at the motion start, by default).
//!
//! The reference ([`LqrReference`], a named option, not in the paper):
//! `"balanced"` (the default) is the state above with `u^ref = 0`; it is a
//! trajectory of the model except where `d''^cmd` jumps (the lean (49)
//! jumps with it), and there the causal law lags, first leaning the wrong
//! way (the model's zeros at `+-omega_0`). `"inversion"` follows the
//! model's stable inversion of the command instead: the pitch that makes
//! `d = d^cmd` exactly, from the command previewed over `6 / omega_0`
//! (docs/faults.md, "The LQR's reference").

use crate::balancer::{Balancer, LawInput, LawOutput, PitchLaw};
use crate::constraints::ConstraintMode;
use crate::error::{ensure, CoreError};
use crate::params::RobotParams;
use crate::pfc::{EmSign, InternalModel};
use crate::plant::State;
use crate::shared::{B3Source, Shared, SharedOptions};
use nalgebra::{Matrix5, RowVector5, Vector5};

/// Weights of the quadratic cost `sum e' Q e + r u^2` per tick, on the error
/// `e = [d - d^cmd, theta_p - theta_p^cmd, d' - d'^cmd, theta_p', z]`
/// (`z` the integral of the position error, m s) and the pitch acceleration
/// `u` (rad/s^2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrWeights {
    /// Position error (1/m^2).
    pub q_position: f64,
    /// Pitch error (1/rad^2).
    pub q_pitch: f64,
    /// Velocity error (s^2/m^2).
    pub q_velocity: f64,
    /// Pitch rate (s^2/rad^2).
    pub q_pitch_rate: f64,
    /// Integral of the position error (1/(m s)^2); 0 leaves out integral
    /// action (the integral state is then uncontrollable but stable at 0
    /// weight, so the gain on it is 0).
    pub q_integral: f64,
    /// Input, the pitch acceleration (s^4/rad^2).
    pub r: f64,
}

/// The defaults were chosen on the paper scenario with sensor noise
/// (`docs/comparison.md`): ten times the position weight lowers the RMS error
/// by a fifth but makes the force chatter at its limit with 1024-count
/// encoders and a noisy gyro.
impl Default for LqrWeights {
    fn default() -> Self {
        Self {
            q_position: 1000.0,
            q_pitch: 10.0,
            q_velocity: 10.0,
            q_pitch_rate: 1.0,
            q_integral: 100.0,
            r: 0.01,
        }
    }
}

impl LqrWeights {
    /// Check: every weight finite and `>= 0`, `r > 0`.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] naming the weight.
    pub fn validate(&self) -> Result<(), CoreError> {
        for (name, v) in [
            ("q_position", self.q_position),
            ("q_pitch", self.q_pitch),
            ("q_velocity", self.q_velocity),
            ("q_pitch_rate", self.q_pitch_rate),
            ("q_integral", self.q_integral),
        ] {
            ensure(name, v, v >= 0.0, "a finite weight >= 0")?;
        }
        ensure("r", self.r, self.r > 0.0, "a finite weight > 0")
    }

    /// `Q` per tick.
    pub fn q(&self) -> Matrix5<f64> {
        Matrix5::from_diagonal(&Vector5::new(
            self.q_position,
            self.q_pitch,
            self.q_velocity,
            self.q_pitch_rate,
            self.q_integral,
        ))
    }
}

/// The pitch-translation model with the integral state, discretized exactly
/// for a zero-order-hold input over `dt`:
/// `x+ = A x + B u + E - dt d^cmd e_5` with `x = [d, theta_p, d', theta_p', z]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AugmentedModel {
    /// `A` (5x5).
    pub a: Matrix5<f64>,
    /// `B`.
    pub b: Vector5<f64>,
    /// `E`, the affine term (gravity of the load, `-b1/den`).
    pub e: Vector5<f64>,
    /// The step (s).
    pub dt: f64,
}

impl AugmentedModel {
    /// From the PFC's internal model `m` (built for period `ts`, s), for a
    /// step `dt` (s).
    ///
    /// # Errors
    /// [`CoreError`] for a non-finite or non-positive period or an invalid
    /// model.
    pub fn new(m: &InternalModel, ts: f64, dt: f64) -> Result<Self, CoreError> {
        ensure("ts", ts, ts > 0.0, "a finite period > 0 s")?;
        ensure("dt", dt, dt > 0.0, "a finite step > 0 s")?;
        m.validate()?;
        let mut ac = Matrix5::zeros();
        ac[(0, 2)] = 1.0;
        ac[(1, 3)] = 1.0;
        ac[(2, 1)] = m.a1 / m.den;
        ac[(4, 0)] = 1.0;
        let bc = Vector5::new(0.0, 0.0, m.b3 / ts, m.b4 / ts, 0.0);
        let ec = Vector5::new(0.0, 0.0, m.e3 / ts, 0.0, 0.0);
        // A_c^5 = 0 (the chain theta_p' -> theta_p -> d' -> d -> z), so the
        // series of exp(A_c dt) and of its integral end at the fourth power.
        let mut a = Matrix5::identity();
        let mut gamma = Matrix5::identity() * dt;
        let mut term = Matrix5::identity();
        let mut fact = 1.0;
        for k in 1..5 {
            term *= ac * dt;
            fact *= k as f64;
            a += term / fact;
            gamma += term * (dt / (fact * (k as f64 + 1.0)));
        }
        let out = Self {
            a,
            b: gamma * bc,
            e: gamma * ec,
            dt,
        };
        crate::error::check_finite("augmented model", out.a.as_slice())?;
        Ok(out)
    }
}

/// The stabilizing solution `X` of the discrete algebraic Riccati equation
/// `X = A' X A - A' X B (r + B' X B)^-1 B' X A + Q`, by the
/// structure-preserving doubling algorithm (quadratic convergence, so a few
/// dozen iterations even with closed-loop poles near 1 per tick).
///
/// # Errors
/// [`CoreError::InvalidArgument`] (`lqr weights`) if it does not converge
/// (no stabilizing solution: an unstabilizable or undetectable design).
pub fn dare(
    a: &Matrix5<f64>,
    b: &Vector5<f64>,
    q: &Matrix5<f64>,
    r: f64,
) -> Result<Matrix5<f64>, CoreError> {
    let fail = |v: f64| CoreError::InvalidArgument {
        name: "lqr weights",
        value: v,
        expected: "a stabilizable, detectable design (the Riccati equation has no solution)",
    };
    let mut ak = *a;
    let mut gk = b * b.transpose() / r;
    let mut hk = *q;
    let id = Matrix5::identity();
    for _ in 0..200 {
        let w = (id + gk * hk).try_inverse().ok_or_else(|| fail(f64::NAN))?;
        let a_next = ak * w * ak;
        let g_next = gk + ak * w * gk * ak.transpose();
        let h_next = hk + ak.transpose() * hk * w * ak;
        let change = (h_next - hk).norm();
        let scale = h_next.norm().max(1.0);
        ak = a_next;
        gk = 0.5 * (g_next + g_next.transpose());
        hk = 0.5 * (h_next + h_next.transpose());
        if !hk.iter().all(|v| v.is_finite()) {
            return Err(fail(change));
        }
        if change <= 1e-13 * scale {
            return Ok(hk);
        }
    }
    Err(fail(f64::NAN))
}

/// The LQR gain `K = (r + B' X B)^-1 B' X A` (the law `u = -K x`) and `X`.
///
/// # Errors
/// As [`dare`].
pub fn lqr_gain(
    a: &Matrix5<f64>,
    b: &Vector5<f64>,
    q: &Matrix5<f64>,
    r: f64,
) -> Result<(RowVector5<f64>, Matrix5<f64>), CoreError> {
    let x = dare(a, b, q, r)?;
    let bx = b.transpose() * x;
    let k = (bx * a) / (r + (bx * b)[0]);
    Ok((k, x))
}

/// The checks of the options the LQR and the MPC share: the weights and a
/// `B3` margin `b3_scale` that is a finite factor > 0.
pub(crate) fn check_model_law(weights: &LqrWeights, b3_scale: f64) -> Result<(), CoreError> {
    weights.validate()?;
    ensure("b3_scale", b3_scale, b3_scale > 0.0, "a finite factor > 0")
}

/// The state reference of the LQR law (not in the paper; both are
/// feedforward of the command, the feedback gain is the same).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LqrReference {
    /// (Default.) `[d^cmd, theta_p^cmd, d'^cmd, 0]`, `theta_p^cmd` the
    /// balanced lean (49) for `d''^cmd`, and `u^ref = 0`.
    #[default]
    Balanced,
    /// The model's stable inversion: with `d = d^cmd` the model's `d` row
    /// `d'' = (a1/den) theta_p + (B3/Ts) theta_p'' - b1/den` reads
    /// `theta_p - theta_p'' / omega_0^2 = theta_p^cmd` (49), `omega_0^2 =
    /// -Ts a1 / (B3 den)`, whose one bounded solution is `theta_p^cmd`
    /// smoothed by the two-sided kernel `(omega_0 / 2) exp(-omega_0 |s|)`.
    /// Its past half is a first-order filter of `d''^cmd` (one state), its
    /// future half `omega_0 int_0^inf exp(-omega_0 s) d''^cmd(t + s) ds` is
    /// integrated by parts on `d'^cmd` sampled at [`PREVIEW_NODES`] + 1
    /// points over `6 / omega_0` (exact for `d'^cmd` linear between them; the
    /// command after the horizon taken as constant). The reference is
    /// `[d^cmd, theta_p^ref, d'^cmd, theta_p'^ref]` and `u^ref =
    /// theta_p''^ref`; the law is `u = u^ref - K e`.
    Inversion,
}

/// Intervals of the preview of [`LqrReference::Inversion`].
pub const PREVIEW_NODES: usize = 12;

/// The preview of [`LqrReference::Inversion`] for a model: `omega_0`, the
/// node spacing and the weights of `int_0^H exp(-omega_0 s) v(s) ds` on the
/// velocity samples.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Preview {
    omega: f64,
    /// `den / a1` (rad s^2 / m), the lean per acceleration of (49).
    lean: f64,
    step: f64,
    weights: [f64; PREVIEW_NODES + 1],
    /// `exp(-omega_0 H)`.
    tail: f64,
    /// `exp(-omega_0 Ts)`, the past half's filter.
    decay: f64,
}

impl Preview {
    fn new(m: &InternalModel, ts: f64) -> Result<Self, CoreError> {
        let w2 = -ts * m.a1 / (m.b3 * m.den);
        ensure("omega_0^2", w2, w2 > 0.0, "a model with B3 < 0 and a1 > 0")?;
        let omega = crate::math::sqrt(w2);
        let step = 6.0 / omega / PREVIEW_NODES as f64;
        let e = crate::math::exp(-omega * step);
        // Over one interval of v linear from v_i to v_{i+1}:
        // int_0^h exp(-w s) v = v_i (I0 - I1/h) + v_{i+1} I1/h.
        let i0 = (1.0 - e) / omega;
        let i1 = (1.0 - e * (1.0 + omega * step)) / (omega * omega);
        let mut weights = [0.0; PREVIEW_NODES + 1];
        let mut scale = 1.0;
        for i in 0..PREVIEW_NODES {
            weights[i] += scale * (i0 - i1 / step);
            weights[i + 1] += scale * i1 / step;
            scale *= e;
        }
        Ok(Self {
            omega,
            lean: m.den / m.a1,
            step,
            weights,
            tail: scale,
            decay: crate::math::exp(-omega * ts),
        })
    }

    /// `omega_0 int_0^inf exp(-omega_0 s) d''^cmd(t + s) ds` (m/s^2).
    fn future(&self, input: &LawInput<'_>) -> f64 {
        let w = self.omega;
        let mut acc = 0.0;
        let mut last = input.sample;
        for (i, wi) in self.weights.iter().enumerate() {
            if i > 0 {
                last = input.command.sample(input.t + i as f64 * self.step);
            }
            acc += wi * last.d_dot;
        }
        w * (self.tail * last.d_dot - input.sample.d_dot) + w * w * acc + self.tail * last.d_ddot
    }
}

/// Options of [`LqrController`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrOptions {
    /// The cost.
    pub weights: LqrWeights,
    /// `B3` of the model (as for the PFC).
    pub b3: B3Source,
    /// Multiply the model's `B3` by this factor (> 0); default 1 (the
    /// linearized robot's ratio exactly).
    pub b3_scale: f64,
    /// The state reference the law follows ([`LqrReference`]).
    pub reference: LqrReference,
    /// Observers, arm and yaw loops, load estimation (the same as the PFC's).
    pub shared: SharedOptions,
}

impl Default for LqrOptions {
    /// The robot-ready defaults, chosen by the study of `docs/defaults.md`:
    /// the stable inversion of the previewed command
    /// ([`LqrReference::Inversion`]) with the robot-ready shared options
    /// ([`SharedOptions::default`]). (The fused speed on the balance model
    /// is smoother but falls on `examples/robot.toml`'s robot, a light body
    /// leaning on a load it does not know: a false slip.)
    fn default() -> Self {
        Self {
            reference: LqrReference::Inversion,
            shared: SharedOptions::default(),
            ..Self::ideal()
        }
    }
}

impl LqrOptions {
    /// The defaults before the robot-ready ones, for exact measurements: the
    /// balanced reference ([`LqrReference::Balanced`]) and the shared options
    /// of [`SharedOptions::ideal`].
    pub fn ideal() -> Self {
        Self {
            weights: LqrWeights::default(),
            b3: B3Source::Linearized,
            b3_scale: 1.0,
            reference: LqrReference::Balanced,
            shared: SharedOptions::ideal(),
        }
    }
}

/// The LQR's pitch law: `u = -K e` on the augmented error (position,
/// pitch, velocity, pitch rate, position integral), saturated by the bounds
/// (38)-(39), with conditional integration.
#[derive(Clone, Debug)]
pub struct LqrLaw {
    opts: LqrOptions,
    model: AugmentedModel,
    k: RowVector5<f64>,
    x_riccati: Matrix5<f64>,
    integral: f64,
    /// With [`LqrReference::Inversion`]: the preview for the model.
    preview: Option<Preview>,
    /// The past half of the inversion's kernel on `d''^cmd` (m/s^2), `None`
    /// before the first tick.
    past: Option<f64>,
}

/// Discrete LQR with integral action and SPADO (see the module docs):
/// [`LqrLaw`] in the common tick of [`Balancer`].
pub type LqrController = Balancer<LqrLaw>;

impl LqrLaw {
    fn design_for(opts: &LqrOptions, shared: &Shared) -> Result<Design, CoreError> {
        let ts = opts.shared.ts;
        let im = shared.internal_model(opts.b3, opts.b3_scale, ts, EmSign::Consistent);
        let m = AugmentedModel::new(&im, ts, ts)?;
        let (k, x) = lqr_gain(&m.a, &m.b, &opts.weights.q(), opts.weights.r)?;
        let preview = match opts.reference {
            LqrReference::Balanced => None,
            LqrReference::Inversion => Some(Preview::new(&im, ts)?),
        };
        Ok((m, k, x, preview))
    }

    /// `(theta_p^ref, theta_p'^ref, u^ref)` for this tick.
    fn reference(&mut self, shared: &Shared, input: &LawInput<'_>) -> (f64, f64, f64) {
        let a = input.sample.d_ddot;
        let Some(p) = self.preview else {
            return (shared.theta_p_cmd(a), 0.0, 0.0);
        };
        let past = self.past.unwrap_or(a);
        let future = p.future(input);
        let next = p.decay * past + (1.0 - p.decay) * a;
        if next.is_finite() {
            self.past = Some(next);
        }
        let theta = shared.theta_p_cmd(0.5 * (past + future));
        let theta_dot = p.lean * 0.5 * p.omega * (future - past);
        let u = p.lean * 0.5 * p.omega * p.omega * (future + past - 2.0 * a);
        (theta, theta_dot, u)
    }
}

type Design = (
    AugmentedModel,
    RowVector5<f64>,
    Matrix5<f64>,
    Option<Preview>,
);

impl PitchLaw for LqrLaw {
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError> {
        let (m, k, x, preview) = Self::design_for(&self.opts, shared)?;
        self.model = m;
        self.k = k;
        self.x_riccati = x;
        self.preview = preview;
        Ok(())
    }

    fn reset(&mut self, _initial: &State) {
        self.integral = 0.0;
        self.past = None;
    }

    fn law(&mut self, shared: &Shared, input: &LawInput<'_>) -> LawOutput {
        let (c, x) = (&input.sample, input.x);
        let (theta_cmd, theta_dot_ref, u_ref) = self.reference(shared, input);
        let e = Vector5::new(
            x[0] - c.d,
            x[2] - theta_cmd,
            x[4] - c.d_dot,
            x[6] - theta_dot_ref,
            self.integral,
        );
        let u = u_ref - (self.k * e)[0];
        // Saturation of f_d (37) through the bounds (38)-(39), as the PFC's
        // default; a non-finite u gives zero force.
        let u_lim = ConstraintMode::Saturate.apply(u, &shared.bounds());
        // Conditional integration: freeze the integral while the input is
        // saturated (anti-windup).
        let next = self.integral + self.opts.shared.ts * (x[0] - c.d);
        if next.is_finite() && u == u_lim {
            self.integral = next;
        }
        LawOutput::new(u, u_lim, c.d, theta_cmd)
    }
}

impl LqrController {
    /// A controller that believes the robot is `model`.
    ///
    /// # Errors
    /// [`CoreError`] for invalid parameters, options or weights without a
    /// stabilizing solution.
    pub fn new(model: RobotParams, opts: LqrOptions) -> Result<Self, CoreError> {
        check_model_law(&opts.weights, opts.b3_scale)?;
        let shared = Shared::new(model, opts.shared)?;
        let (m, k, x, preview) = LqrLaw::design_for(&opts, &shared)?;
        let law = LqrLaw {
            opts,
            model: m,
            k,
            x_riccati: x,
            integral: 0.0,
            preview,
            past: None,
        };
        Ok(Balancer::from_parts(shared, law))
    }

    /// The options.
    pub fn options(&self) -> &LqrOptions {
        &self.law().opts
    }

    /// The gain in use (`u = -K e`).
    pub fn gain(&self) -> RowVector5<f64> {
        self.law().k
    }

    /// The Riccati solution in use.
    pub fn riccati(&self) -> Matrix5<f64> {
        self.law().x_riccati
    }

    /// The discrete model the gain was designed for.
    pub fn model(&self) -> &AugmentedModel {
        &self.law().model
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> AugmentedModel {
        let m = InternalModel {
            a1: 49.05,
            den: 6.8,
            b3: -0.552e-3,
            b4: 1e-3,
            e3: 0.0,
        };
        AugmentedModel::new(&m, 1e-3, 1e-3).unwrap()
    }

    #[test]
    fn dare_solution_satisfies_the_riccati_equation_and_stabilizes() {
        let m = model();
        let w = LqrWeights::default();
        let (k, x) = lqr_gain(&m.a, &m.b, &w.q(), w.r).unwrap();
        let bx = m.b.transpose() * x;
        let rhs = m.a.transpose() * x * m.a
            - (m.a.transpose() * x * m.b) * (bx * m.a) / (w.r + (bx * m.b)[0])
            + w.q();
        assert!((rhs - x).norm() <= 1e-8 * x.norm(), "{}", (rhs - x).norm());
        let cl = m.a - m.b * k;
        let rho = cl
            .complex_eigenvalues()
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        assert!(rho < 1.0, "{rho}");
    }

    #[test]
    fn preview_weights_integrate_linear_velocities_exactly() {
        // int_0^H exp(-w s) v(s) ds for v = 1 and v = s, in closed form:
        // (1 - e)/w and (1 - e (1 + w H))/w^2, e = exp(-w H); the weights
        // assume v linear between nodes, so both are exact (to rounding).
        let m = InternalModel {
            a1: 49.05,
            den: 6.8,
            b3: -0.48e-3,
            b4: 1e-3,
            e3: 0.0,
        };
        let p = Preview::new(&m, 1e-3).unwrap();
        let w = p.omega;
        assert!((w * w - 49.05 / (6.8 * 0.48)).abs() < 1e-9);
        let h = PREVIEW_NODES as f64 * p.step;
        assert!((w * h - 6.0).abs() < 1e-12);
        let e = (-w * h).exp();
        assert!((p.tail - e).abs() < 1e-12);
        let ones: f64 = p.weights.iter().sum();
        let ramp: f64 = p
            .weights
            .iter()
            .enumerate()
            .map(|(i, wi)| wi * i as f64 * p.step)
            .sum();
        assert!((ones - (1.0 - e) / w).abs() < 1e-12, "{ones}");
        assert!(
            (ramp - (1.0 - e * (1.0 + w * h)) / (w * w)).abs() < 1e-12,
            "{ramp}"
        );
        // A model whose B3 is not negative has no inversion.
        assert!(Preview::new(&InternalModel { b3: 0.0, ..m }, 1e-3).is_err());
    }

    #[test]
    fn exact_discretization_matches_the_euler_step_to_first_order() {
        let m = model();
        assert!((m.a[(0, 2)] - 1e-3).abs() < 1e-9);
        assert!((m.a[(2, 1)] - 1e-3 * 49.05 / 6.8).abs() < 1e-9);
        assert!((m.b[3] - 1e-3).abs() < 1e-12);
        assert!((m.b[2] + 0.552e-3).abs() < 1e-8);
    }
}
