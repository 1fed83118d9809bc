//! A constrained linear MPC baseline: the LQR's model and cost
//! ([`crate::lqr`]) over a finite horizon with the torque limit as a hard
//! constraint, the command previewed over the horizon, solved as a quadratic
//! program by Clarabel (an interior-point solver) at every tick.
//!
//! - **Model**: the pitch-translation model with the integral of the position
//!   error, `x = [d, theta_p, d', theta_p', z]`, discretized exactly for a
//!   zero-order hold over a block of `block` ticks ([`AugmentedModel`]).
//! - **Decision variables**: the pitch acceleration `u_j` on each of the
//!   `horizon` blocks (move blocking: the input is held for a block). The
//!   first is applied for one tick, then the problem is solved again
//!   (receding horizon).
//! - **Cost**: `sum_i block (e_i' Q e_i + r u_i^2)` with the LQR's per-tick
//!   weights, `e_i` the predicted error to the reference
//!   `[d^cmd, theta_p^cmd (49), d'^cmd, 0, 0]` at the end of block `i`, and
//!   the terminal cost `e_N' P e_N` from the Riccati equation of the blocked
//!   model (the unconstrained infinite-horizon cost to go).
//! - **Constraints**: `u_j` within the bounds (38)-(39) of this tick, i.e.
//!   `|f_d| <= f_d^limit` (37) with SPADO's estimate held over the horizon.
//! - **Condensed**: the states are eliminated, so the QP has `horizon`
//!   variables, a dense Hessian computed once per model update, and
//!   `2 horizon` inequality rows; each tick only the linear term and the
//!   bounds change.
//!
//! Unlike the other controllers, a tick **allocates**: Clarabel builds its
//! solver (KKT factorization workspace) for every solve. If the solver does
//! not return a solution, the tick falls back to the LQR law of the same
//! model, saturated (counted in [`MpcController::solver_failures`]).

use crate::command::{CommandSample, Trajectory};
use crate::constraints::ConstraintMode;
use crate::control::{Controller, Status, TickInfo};
use crate::error::{ensure, CoreError};
use crate::lqr::{internal_model, lqr_gain, AugmentedModel, LqrWeights};
use crate::params::RobotParams;
use crate::plant::{State, Torque};
use crate::shared::{B3Source, Shared, SharedOptions};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector, Matrix5, RowVector5, Vector5};

/// Options of [`MpcController`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcOptions {
    /// The cost per tick (as the LQR's).
    pub weights: LqrWeights,
    /// Number of blocks in the horizon (decision variables), >= 1.
    pub horizon: usize,
    /// Ticks per block, >= 1. Default 12 blocks of 40 ticks: 0.48 s, about
    /// the PFC's 0.4 s of coincidence points. 20 blocks of 25 ticks track
    /// a little closer (RMS 0.005 m against 0.006 m on the paper scenario)
    /// at twice the compute time (`docs/comparison.md`).
    pub block: usize,
    /// `B3` of the model (as for the PFC).
    pub b3: B3Source,
    /// Multiply the model's `B3` by this factor (> 0); default 1.
    pub b3_scale: f64,
    /// Interior-point iterations allowed per solve.
    pub max_iter: u32,
    /// Observers, arm and yaw loops, load estimation (the same as the PFC's).
    pub shared: SharedOptions,
}

impl Default for MpcOptions {
    fn default() -> Self {
        Self {
            weights: LqrWeights::default(),
            horizon: 12,
            block: 40,
            b3: B3Source::Linearized,
            b3_scale: 1.0,
            max_iter: 50,
            shared: SharedOptions::default(),
        }
    }
}

/// The condensed QP of one model: `min 1/2 u' H u + (G (f - r))' u`.
#[derive(Clone, Debug)]
struct Condensed {
    /// Blocked model.
    model: AugmentedModel,
    /// Upper triangle of `H = Gamma' Qbar Gamma + R` (Clarabel's `P`).
    hessian: CscMatrix<f64>,
    /// `[I; -I]`, the box constraints.
    constraints: CscMatrix<f64>,
    /// `G = Gamma' Qbar` (horizon x 5 horizon).
    g: DMatrix<f64>,
    /// The per-tick LQR gain, for the fallback.
    k_tick: RowVector5<f64>,
}

impl Condensed {
    fn new(opts: &MpcOptions, shared: &Shared) -> Result<Self, CoreError> {
        let ts = opts.shared.ts;
        let im = internal_model(shared, opts.b3, opts.b3_scale, ts);
        let tick_model = AugmentedModel::new(&im, ts, ts)?;
        let (k_tick, _) = lqr_gain(
            &tick_model.a,
            &tick_model.b,
            &opts.weights.q(),
            opts.weights.r,
        )?;
        let blk = opts.block as f64;
        let model = AugmentedModel::new(&im, ts, ts * blk)?;
        let q = opts.weights.q() * blk;
        let r = opts.weights.r * blk;
        let (_, p) = lqr_gain(&model.a, &model.b, &q, r)?;
        let n = opts.horizon;
        // Gamma: block row i (state after block i+1), column j <= i:
        // A^(i-j) B.
        let mut gamma = DMatrix::<f64>::zeros(5 * n, n);
        let mut a_pow_b = Vec::with_capacity(n);
        let mut v = model.b;
        for _ in 0..n {
            a_pow_b.push(v);
            v = model.a * v;
        }
        for i in 0..n {
            for j in 0..=i {
                gamma
                    .view_mut((5 * i, j), (5, 1))
                    .copy_from(&a_pow_b[i - j]);
            }
        }
        let mut qbar_gamma = DMatrix::<f64>::zeros(5 * n, n);
        for i in 0..n {
            let w: Matrix5<f64> = if i + 1 == n { p } else { q };
            let rows = gamma.view((5 * i, 0), (5, n));
            qbar_gamma
                .view_mut((5 * i, 0), (5, n))
                .copy_from(&(w * rows));
        }
        let g = qbar_gamma.transpose();
        let h = &g * &gamma + DMatrix::<f64>::identity(n, n) * r;
        crate::error::check_finite("mpc hessian", h.as_slice())?;
        // Upper triangle, column by column.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..n {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(0.5 * (h[(i, j)] + h[(j, i)]));
            }
            colptr.push(rowval.len());
        }
        let hessian = CscMatrix::new(n, n, colptr, rowval, nzval);
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(2 * n);
        let mut nzval = Vec::with_capacity(2 * n);
        colptr.push(0);
        for j in 0..n {
            rowval.push(j);
            nzval.push(1.0);
            rowval.push(n + j);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        let constraints = CscMatrix::new(2 * n, n, colptr, rowval, nzval);
        Ok(Self {
            model,
            hessian,
            constraints,
            g,
            k_tick,
        })
    }
}

/// Constrained linear MPC with integral action and SPADO. See the module docs.
#[derive(Clone, Debug)]
pub struct MpcController {
    opts: MpcOptions,
    shared: Shared,
    qp: Condensed,
    integral: f64,
    command: Trajectory,
    failures: u64,
    iterations: u32,
    deviation: DVector<f64>,
}

impl MpcController {
    /// A controller that believes the robot is `model`.
    ///
    /// # Errors
    /// [`CoreError`] for invalid parameters, options or weights without a
    /// stabilizing solution.
    pub fn new(model: RobotParams, opts: MpcOptions) -> Result<Self, CoreError> {
        opts.weights.validate()?;
        ensure(
            "b3_scale",
            opts.b3_scale,
            opts.b3_scale > 0.0,
            "a finite factor > 0",
        )?;
        for (name, v) in [("horizon", opts.horizon), ("block", opts.block)] {
            ensure(name, v as f64, (1..=1000).contains(&v), "1 to 1000")?;
        }
        ensure(
            "max_iter",
            f64::from(opts.max_iter),
            opts.max_iter >= 1,
            "at least 1",
        )?;
        let shared = Shared::new(model, opts.shared)?;
        let qp = Condensed::new(&opts, &shared)?;
        Ok(Self {
            deviation: DVector::zeros(5 * opts.horizon),
            opts,
            shared,
            qp,
            integral: 0.0,
            command: Trajectory::Hold,
            failures: 0,
            iterations: 0,
        })
    }

    fn update_model(&mut self) {
        match Condensed::new(&self.opts, &self.shared) {
            Ok(qp) => self.qp = qp,
            Err(_) => self.shared.status.model_update_failed = true,
        }
    }

    /// The options.
    pub fn options(&self) -> &MpcOptions {
        &self.opts
    }

    /// Solves that gave no solution since reset (the LQR fallback was used).
    pub fn solver_failures(&self) -> u64 {
        self.failures
    }

    /// Interior-point iterations of the last solve.
    pub fn last_iterations(&self) -> u32 {
        self.iterations
    }

    /// The blocked model of the prediction.
    pub fn model(&self) -> &AugmentedModel {
        &self.qp.model
    }

    /// The shared parts, for inspection.
    pub fn shared(&self) -> &Shared {
        &self.shared
    }

    fn reference(&self, c: &CommandSample) -> Vector5<f64> {
        Vector5::new(c.d, self.shared.theta_p_cmd(c.d_ddot), c.d_dot, 0.0, 0.0)
    }

    /// Solve the QP from `x0` at time `t` within `[lo, hi]`; `None` if the
    /// solver gives no solution.
    fn solve(&mut self, t: f64, x0: &Vector5<f64>, lo: f64, hi: f64) -> Option<f64> {
        let n = self.opts.horizon;
        let m = self.qp.model;
        let mut f = *x0;
        for i in 0..n {
            let t_i = t + (i as f64) * m.dt;
            let d_ref = self.command.sample(t_i).d;
            f = m.a * f + m.e;
            f[4] -= m.dt * d_ref;
            let r = self.reference(&self.command.sample(t_i + m.dt));
            self.deviation.rows_mut(5 * i, 5).copy_from(&(f - r));
        }
        let q = &self.qp.g * &self.deviation;
        let mut b = Vec::with_capacity(2 * n);
        b.extend(core::iter::repeat_n(hi, n));
        b.extend(core::iter::repeat_n(-lo, n));
        let cones = [NonnegativeConeT(2 * n)];
        let settings = DefaultSettings {
            verbose: false,
            max_iter: self.opts.max_iter,
            presolve_enable: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(
            &self.qp.hessian,
            q.as_slice(),
            &self.qp.constraints,
            &b,
            &cones,
            settings,
        )
        .ok()?;
        solver.solve();
        self.iterations = solver.solution.iterations;
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let u = *solver.solution.x.first()?;
                u.is_finite().then_some(u)
            }
            _ => None,
        }
    }
}

impl Controller for MpcController {
    fn reset(&mut self, command: &Trajectory, initial: &State) {
        self.command.clone_from(command);
        self.shared.reset(initial, command.start());
        self.update_model();
        self.integral = 0.0;
        self.failures = 0;
        self.iterations = 0;
    }

    fn tick(&mut self, t: f64, x: &State) -> Torque {
        if !self.shared.accept(t, x) {
            return self.shared.fallback();
        }
        if self.shared.observe(t, x) {
            self.update_model();
        }
        let c = self.command.sample(t);
        let theta_cmd = self.shared.theta_p_cmd(c.d_ddot);
        let bounds = self.shared.bounds();
        let (lo, hi) = (
            bounds.u_min.min(bounds.u_max),
            bounds.u_min.max(bounds.u_max),
        );
        let x0 = Vector5::new(x[0], x[2], x[4], x[6], self.integral);
        let u = match self.solve(t, &x0, lo, hi) {
            Some(u) => u,
            None => {
                self.failures += 1;
                let e = x0 - self.reference(&c);
                -(self.qp.k_tick * e)[0]
            }
        };
        // The solver's solution is within the bounds up to its tolerance;
        // saturate exactly (and map a non-finite value to zero force).
        let u_lim = ConstraintMode::Saturate.apply(u, &bounds);
        let f_d = self.shared.force_for(u_lim);
        let tau = self.shared.finish(x, f_d, c.phi, c.phi_dot);
        // Conditional integration, as the LQR: frozen at the bounds.
        let next = self.integral + self.opts.shared.ts * (x[0] - c.d);
        let margin = 1e-6 * (hi - lo).abs();
        if next.is_finite() && u_lim > lo + margin && u_lim < hi - margin {
            self.integral = next;
        }
        self.shared.record(c.d, theta_cmd, u, u_lim);
        tau
    }

    fn info(&self) -> TickInfo {
        self.shared.info
    }

    fn status(&self) -> Status {
        self.shared.status
    }

    fn ts(&self) -> f64 {
        self.opts.shared.ts
    }
}
