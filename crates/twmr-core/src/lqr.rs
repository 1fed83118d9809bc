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
    /// Observers, arm and yaw loops, load estimation (the same as the PFC's).
    pub shared: SharedOptions,
}

impl Default for LqrOptions {
    fn default() -> Self {
        Self {
            weights: LqrWeights::default(),
            b3: B3Source::Linearized,
            b3_scale: 1.0,
            shared: SharedOptions::default(),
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
}

/// Discrete LQR with integral action and SPADO (see the module docs):
/// [`LqrLaw`] in the common tick of [`Balancer`].
pub type LqrController = Balancer<LqrLaw>;

impl LqrLaw {
    fn design_for(
        opts: &LqrOptions,
        shared: &Shared,
    ) -> Result<(AugmentedModel, RowVector5<f64>, Matrix5<f64>), CoreError> {
        let ts = opts.shared.ts;
        let im = shared.internal_model(opts.b3, opts.b3_scale, ts, EmSign::Consistent);
        let m = AugmentedModel::new(&im, ts, ts)?;
        let (k, x) = lqr_gain(&m.a, &m.b, &opts.weights.q(), opts.weights.r)?;
        Ok((m, k, x))
    }
}

impl PitchLaw for LqrLaw {
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError> {
        let (m, k, x) = Self::design_for(&self.opts, shared)?;
        self.model = m;
        self.k = k;
        self.x_riccati = x;
        Ok(())
    }

    fn reset(&mut self, _initial: &State) {
        self.integral = 0.0;
    }

    fn law(&mut self, shared: &Shared, input: &LawInput<'_>) -> LawOutput {
        let (c, x) = (&input.sample, input.x);
        let theta_cmd = shared.theta_p_cmd(c.d_ddot);
        let e = Vector5::new(
            x[0] - c.d,
            x[2] - theta_cmd,
            x[4] - c.d_dot,
            x[6],
            self.integral,
        );
        let u = -(self.k * e)[0];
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
        let (m, k, x) = LqrLaw::design_for(&opts, &shared)?;
        let law = LqrLaw {
            opts,
            model: m,
            k,
            x_riccati: x,
            integral: 0.0,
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
    fn exact_discretization_matches_the_euler_step_to_first_order() {
        let m = model();
        assert!((m.a[(0, 2)] - 1e-3).abs() < 1e-9);
        assert!((m.a[(2, 1)] - 1e-3 * 49.05 / 6.8).abs() < 1e-9);
        assert!((m.b[3] - 1e-3).abs() < 1e-12);
        assert!((m.b[2] + 0.552e-3).abs() < 1e-8);
    }
}
