//! A constrained linear MPC baseline: the LQR's model and cost
//! ([`crate::lqr`]) over a finite horizon with the torque limit as a hard
//! constraint, the command previewed over the horizon, solved as a box-
//! constrained quadratic program at every tick.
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
//!   variables, a dense Hessian `H = Gamma' Qbar Gamma + R` computed and
//!   factored (Cholesky) once per model update (construction, reset, the
//!   load latch), and box constraints; each tick only the linear term
//!   `Gamma' Qbar (f - r)` (`f` the free response, `r` the previewed
//!   reference) and the bounds change. The linear term is computed by the
//!   adjoint (backward) recursion `l_N = P e_N`, `l_i = Q e_i + A' l_(i+1)`,
//!   `q_i = B' l_i`: `O(25 horizon)` multiply-adds, no `Gamma` stored.
//! - **Solver** ([`MpcSolver`]): by default the dense active-set method of
//!   [`qp`], written for this problem: the unconstrained step first (on the
//!   paper scenario no bound is active on any tick), warm-started from the
//!   last active set, at most `max_iter` iterations. Allocation-free,
//!   fixed-size storage (at most [`MAX_HORIZON`] blocks), no `std`.
//!   Clarabel (interior point, `std` feature) remains as an option: it
//!   allocates on every tick (it builds its solver per solve) and is kept as
//!   the reference the active set is tested against.
//!
//! If the solver gives no solution (see [`qp::QpStatus`]: the iteration cap,
//! non-finite data, a failed factorization; for Clarabel any status but
//! solved), the tick falls back to the LQR law of the same model, saturated
//! (counted in [`MpcController::solver_failures`]).

pub mod qp;

use crate::balancer::{Balancer, LawInput, LawOutput, PitchLaw};
use crate::command::CommandSample;
use crate::constraints::ConstraintMode;
use crate::error::{ensure, CoreError};
use crate::lqr::{check_model_law, lqr_gain, AugmentedModel, LqrWeights};
use crate::params::RobotParams;
use crate::pfc::EmSign;
use crate::plant::State;
use crate::shaping::ShapedCommand;
use crate::shared::{B3Source, Shared, SharedOptions};
use nalgebra::{Matrix5, RowVector5, Vector5};
use qp::{ActiveSetSolver, BoxQp, QpMatrix, QpStatus, QpVector, MAX_VARS};

/// The longest horizon (blocks): the QP's storage is fixed-size, sized for
/// it (an [`MpcController`] takes about 30 KB, mostly the Hessian, its
/// factor and the active set's workspace, three 32 x 32 matrices).
pub const MAX_HORIZON: usize = MAX_VARS;

/// The QP solver of [`MpcController`]. Not in the paper (the MPC is a
/// baseline beyond it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MpcSolver {
    /// The dense active-set method of [`qp`]: allocation-free, the
    /// unconstrained step first, warm-started (the default).
    #[default]
    ActiveSet,
    /// Clarabel, an interior-point solver (`std` feature): builds its solver
    /// on every tick (allocates), `max_iter` interior-point iterations. The
    /// reference the active set is checked against; the same QP.
    #[cfg(feature = "std")]
    Clarabel,
}

impl MpcSolver {
    /// Every solver's name, for error messages.
    #[cfg(feature = "std")]
    pub const NAMES: &'static str = "active_set, clarabel";
    /// Every solver's name, for error messages.
    #[cfg(not(feature = "std"))]
    pub const NAMES: &'static str = "active_set";

    /// The solver named `name` (`"active_set"`, `"clarabel"`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "active_set" => Some(Self::ActiveSet),
            #[cfg(feature = "std")]
            "clarabel" => Some(Self::Clarabel),
            _ => None,
        }
    }

    /// The name of this solver.
    pub fn name(self) -> &'static str {
        match self {
            Self::ActiveSet => "active_set",
            #[cfg(feature = "std")]
            Self::Clarabel => "clarabel",
        }
    }
}

/// Options of [`MpcController`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcOptions {
    /// The cost per tick (as the LQR's).
    pub weights: LqrWeights,
    /// Number of blocks in the horizon (decision variables), 1 to
    /// [`MAX_HORIZON`]. Default 12 blocks of 40 ticks: 0.48 s, about
    /// the PFC's 0.4 s of coincidence points. 20 blocks of 25 ticks track
    /// a little closer (RMS 0.005 m against 0.006 m on the paper scenario,
    /// `docs/comparison.md`).
    pub horizon: usize,
    /// Ticks per block, 1 to 1000.
    pub block: usize,
    /// `B3` of the model (as for the PFC).
    pub b3: B3Source,
    /// Multiply the model's `B3` by this factor (> 0); default 1.
    pub b3_scale: f64,
    /// The QP solver.
    pub solver: MpcSolver,
    /// Iterations allowed per solve (>= 1): active-set iterations (each at
    /// most one factorization of `horizon` variables; the unconstrained step
    /// is not counted), or Clarabel's interior-point iterations.
    pub max_iter: u32,
    /// Observers, arm and yaw loops, load estimation (the same as the PFC's).
    pub shared: SharedOptions,
}

impl Default for MpcOptions {
    /// The robot-ready defaults, chosen by the study of `docs/defaults.md`:
    /// [`MpcOptions::ideal`] with the robot-ready shared options
    /// ([`SharedOptions::default`]) and the fused pitch rate of 10 ms
    /// ([`SharedOptions::pitch_rate_time_constant`]: the MPC acts on the
    /// gyro below 100 rad/s and on its own pitch acceleration above, which
    /// takes its torque noise on noisy sensors down about sevenfold).
    fn default() -> Self {
        Self {
            shared: SharedOptions {
                pitch_rate_time_constant: 0.01,
                ..SharedOptions::default()
            },
            ..Self::ideal()
        }
    }
}

impl MpcOptions {
    /// The defaults before the robot-ready ones, for exact measurements (the
    /// shared options of [`SharedOptions::ideal`]).
    pub fn ideal() -> Self {
        Self {
            weights: LqrWeights::default(),
            horizon: 12,
            block: 40,
            b3: B3Source::Linearized,
            b3_scale: 1.0,
            solver: MpcSolver::ActiveSet,
            max_iter: 50,
            shared: SharedOptions::ideal(),
        }
    }
}

/// The condensed QP of one model: `min 1/2 u' H u + q' u`, `q = G (f - r)`.
#[derive(Clone, Debug)]
struct Condensed {
    /// Blocked model.
    model: AugmentedModel,
    /// The stage weight per block, `block Q` (diagonal: its diagonal).
    w_stage: Vector5<f64>,
    /// The terminal weight, the blocked model's Riccati solution `P`.
    w_terminal: Matrix5<f64>,
    /// `H = Gamma' Qbar Gamma + R` and its factor.
    qp: BoxQp,
    /// The per-tick LQR gain, for the fallback.
    k_tick: RowVector5<f64>,
}

impl Condensed {
    /// Allocation-free: every matrix is fixed-size.
    fn new(opts: &MpcOptions, shared: &Shared) -> Result<Self, CoreError> {
        let ts = opts.shared.ts;
        let im = shared.internal_model(opts.b3, opts.b3_scale, ts, EmSign::Consistent);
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
        let n = opts.horizon.clamp(1, MAX_HORIZON);
        // Gamma: block row i (state after block i+1), column j <= i:
        // A^(i-j) B. Column j of H is B' l_k with the adjoint recursion
        // l_k = W_k s_k + A' l_(k+1), s_k = A^(k-j) B for k >= j, else 0.
        let mut a_pow_b = [Vector5::zeros(); MAX_HORIZON];
        let mut v = model.b;
        for s in a_pow_b.iter_mut().take(n) {
            *s = v;
            v = model.a * v;
        }
        let at = model.a.transpose();
        let mut h = QpMatrix::zeros();
        for j in 0..n {
            let mut l = Vector5::zeros();
            for k in (0..n).rev() {
                let w = if k + 1 == n { &p } else { &q };
                l = at * l;
                if k >= j {
                    l += w * a_pow_b[k - j];
                }
                h[(k, j)] = model.b.dot(&l);
            }
            h[(j, j)] += r;
        }
        let qp = BoxQp::new(n, &h)?;
        Ok(Self {
            model,
            w_stage: q.diagonal(),
            w_terminal: p,
            qp,
            k_tick,
        })
    }
}

/// The MPC's pitch law: the condensed box QP over the horizon, its first
/// move applied (the per-tick LQR as the fallback when no solution is
/// found), saturated by the bounds (38)-(39), with conditional integration.
#[derive(Clone, Debug)]
pub struct MpcLaw {
    opts: MpcOptions,
    qp: Condensed,
    solver: ActiveSetSolver,
    integral: f64,
    failures: u64,
    iterations: u32,
    status: Option<QpStatus>,
    /// The predicted errors `e_i = f_i - r_i` of the last tick.
    deviation: [Vector5<f64>; MAX_HORIZON],
    /// The last QP: linear term, bounds, solution.
    q: QpVector,
    bounds: (f64, f64),
    solution: QpVector,
}

/// Constrained linear MPC with integral action and SPADO (see the module
/// docs): [`MpcLaw`] in the common tick of [`Balancer`].
pub type MpcController = Balancer<MpcLaw>;

impl MpcController {
    /// A controller that believes the robot is `model`.
    ///
    /// # Errors
    /// [`CoreError`] for invalid parameters, options or weights without a
    /// stabilizing solution.
    pub fn new(model: RobotParams, opts: MpcOptions) -> Result<Self, CoreError> {
        check_model_law(&opts.weights, opts.b3_scale)?;
        ensure(
            "horizon",
            opts.horizon as f64,
            (1..=MAX_HORIZON).contains(&opts.horizon),
            "1 to 32 (MAX_HORIZON)",
        )?;
        ensure(
            "block",
            opts.block as f64,
            (1..=1000).contains(&opts.block),
            "1 to 1000",
        )?;
        ensure(
            "max_iter",
            f64::from(opts.max_iter),
            opts.max_iter >= 1,
            "at least 1",
        )?;
        let shared = Shared::new(model, opts.shared)?;
        let qp = Condensed::new(&opts, &shared)?;
        let law = MpcLaw {
            opts,
            qp,
            solver: ActiveSetSolver::new(opts.max_iter),
            integral: 0.0,
            failures: 0,
            iterations: 0,
            status: None,
            deviation: [Vector5::zeros(); MAX_HORIZON],
            q: QpVector::zeros(),
            bounds: (0.0, 0.0),
            solution: QpVector::zeros(),
        };
        Ok(Balancer::from_parts(shared, law))
    }

    /// The options.
    pub fn options(&self) -> &MpcOptions {
        &self.law().opts
    }

    /// Solves that gave no solution since reset (the LQR fallback was used).
    pub fn solver_failures(&self) -> u64 {
        self.law().failures
    }

    /// Iterations of the last solve (active-set iterations, 0 when the
    /// unconstrained step was the solution; or Clarabel's).
    pub fn last_iterations(&self) -> u32 {
        self.law().iterations
    }

    /// How the last active-set solve ended (`None` before the first, or with
    /// Clarabel).
    pub fn last_status(&self) -> Option<QpStatus> {
        self.law().status
    }

    /// The blocked model of the prediction.
    pub fn model(&self) -> &AugmentedModel {
        &self.law().qp.model
    }

    /// The QP of the last tick: the fixed part (Hessian), the linear term
    /// (first `horizon` entries), the bounds `(lo, hi)` of every variable,
    /// and the solution returned (its first entry applied, unless the
    /// solve failed).
    pub fn last_qp(&self) -> (&BoxQp, &QpVector, (f64, f64), &QpVector) {
        let l = self.law();
        (&l.qp.qp, &l.q, l.bounds, &l.solution)
    }
}

impl MpcLaw {
    fn reference(shared: &Shared, c: &CommandSample) -> Vector5<f64> {
        Vector5::new(c.d, shared.theta_p_cmd(c.d_ddot), c.d_dot, 0.0, 0.0)
    }

    /// The linear term `q = Gamma' Qbar (f - r)` of the QP from `x0` at time
    /// `t` into `self.q`: the free response `f` and the reference `r` block
    /// by block (the command sampled once per block boundary, `horizon + 1`
    /// samples), then the adjoint recursion.
    fn linear_term(&mut self, shared: &Shared, command: &ShapedCommand, t: f64, x0: &Vector5<f64>) {
        let n = self.qp.qp.n();
        let m = self.qp.model;
        let mut f = *x0;
        let mut d_ref = command.sample(t).d;
        for i in 0..n {
            f = m.a * f + m.e;
            f[4] -= m.dt * d_ref;
            // The reference at the end of block i, `t_i + dt` with
            // `t_i = t + i dt` (not `t + (i + 1) dt`: the command's
            // acceleration steps, and the two times may straddle a step by
            // one rounding); its position, continuous, serves as the
            // integral's `d^cmd` over the next block.
            let c = command.sample(t + (i as f64) * m.dt + m.dt);
            d_ref = c.d;
            // theta_p^cmd (49) through `Shared`, the one definition of it
            // (whatever options it has), not a copy of its formula.
            self.deviation[i] = f - Self::reference(shared, &c);
        }
        let at = m.a.transpose();
        let mut l = self.qp.w_terminal * self.deviation[n - 1];
        self.q[n - 1] = m.b.dot(&l);
        for i in (0..n - 1).rev() {
            l = at * l + self.qp.w_stage.component_mul(&self.deviation[i]);
            self.q[i] = m.b.dot(&l);
        }
    }

    /// Solve the QP from `x0` at the tick of `input` within `[lo, hi]`;
    /// `None` if the solver gives no solution.
    fn solve(
        &mut self,
        input: &LawInput<'_>,
        shared: &Shared,
        x0: &Vector5<f64>,
        (lo, hi): (f64, f64),
    ) -> Option<f64> {
        self.linear_term(shared, input.command, input.t, x0);
        self.bounds = (lo, hi);
        match self.opts.solver {
            MpcSolver::ActiveSet => {
                let out = self.solver.solve(
                    &self.qp.qp,
                    &self.q,
                    &QpVector::repeat(lo),
                    &QpVector::repeat(hi),
                    &mut self.solution,
                );
                self.iterations = out.iterations;
                self.status = Some(out.status);
                let u = self.solution[0];
                (out.status.solved() && u.is_finite()).then_some(u)
            }
            #[cfg(feature = "std")]
            MpcSolver::Clarabel => {
                let (x, iterations) = clarabel_box_qp(
                    &self.qp.qp,
                    &self.q,
                    &QpVector::repeat(lo),
                    &QpVector::repeat(hi),
                    self.opts.max_iter,
                    false,
                )?;
                self.iterations = iterations;
                self.status = None;
                for (i, v) in x.iter().enumerate() {
                    self.solution[i] = *v;
                }
                let u = *x.first()?;
                u.is_finite().then_some(u)
            }
        }
    }
}

/// Solve the box QP `min 1/2 x' H x + q' x`, `lo <= x <= hi` (the first
/// `n` entries of each) with Clarabel: the solution and the iterations,
/// `None` unless solved. `tight`: tolerances of 1e-13 instead of Clarabel's
/// defaults (1e-8), for checking other solvers against it. Allocates.
#[cfg(feature = "std")]
pub fn clarabel_box_qp(
    qp: &BoxQp,
    q: &QpVector,
    lo: &QpVector,
    hi: &QpVector,
    max_iter: u32,
    tight: bool,
) -> Option<(Vec<f64>, u32)> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    };
    let n = qp.n();
    let h = qp.hessian();
    // Upper triangle, column by column; then [I; -I].
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..n {
        for i in 0..=j {
            rowval.push(i);
            nzval.push(h[(i, j)]);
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
    let mut b = Vec::with_capacity(2 * n);
    b.extend(hi.iter().take(n));
    b.extend(lo.iter().take(n).map(|v| -v));
    let cones = [NonnegativeConeT(2 * n)];
    let mut settings = DefaultSettings {
        verbose: false,
        max_iter,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    if tight {
        settings.tol_gap_abs = 1e-12;
        settings.tol_gap_rel = 1e-12;
        settings.tol_feas = 1e-12;
        settings.iterative_refinement_reltol = 1e-16;
        settings.iterative_refinement_abstol = 1e-16;
        settings.iterative_refinement_max_iter = 20;
    }
    let mut solver = DefaultSolver::new(
        &hessian,
        &q.as_slice()[..n],
        &constraints,
        &b,
        &cones,
        settings,
    )
    .ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Some((solver.solution.x.clone(), solver.solution.iterations))
        }
        _ => None,
    }
}

impl PitchLaw for MpcLaw {
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError> {
        self.qp = Condensed::new(&self.opts, shared)?;
        Ok(())
    }

    fn reset(&mut self, _initial: &State) {
        self.solver.reset();
        self.integral = 0.0;
        self.failures = 0;
        self.iterations = 0;
        self.status = None;
    }

    fn law(&mut self, shared: &Shared, input: &LawInput<'_>) -> LawOutput {
        let (c, x, bounds) = (&input.sample, input.x, &shared.bounds());
        let theta_cmd = shared.theta_p_cmd(c.d_ddot);
        let (lo, hi) = (
            bounds.u_min.min(bounds.u_max),
            bounds.u_min.max(bounds.u_max),
        );
        let x0 = Vector5::new(x[0], x[2], x[4], x[6], self.integral);
        let u = match self.solve(input, shared, &x0, (lo, hi)) {
            Some(u) => u,
            None => {
                self.failures += 1;
                let e = x0 - Self::reference(shared, c);
                -(self.qp.k_tick * e)[0]
            }
        };
        // The active set's solution is within the bounds exactly, Clarabel's
        // up to its tolerance, the LQR fallback not at all: saturate (and map
        // a non-finite value to zero force).
        let u_lim = ConstraintMode::Saturate.apply(u, bounds);
        // Conditional integration, as the LQR: frozen at the bounds.
        let next = self.integral + self.opts.shared.ts * (x[0] - c.d);
        let margin = 1e-6 * (hi - lo).abs();
        if next.is_finite() && u_lim > lo + margin && u_lim < hi - margin {
            self.integral = next;
        }
        LawOutput::new(u, u_lim, c.d, theta_cmd)
    }
}
