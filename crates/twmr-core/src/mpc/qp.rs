//! A small dense quadratic-program solver for box constraints, written for
//! the MPC's condensed QP:
//!
//! `min 1/2 x' H x + q' x   subject to   lo <= x <= hi`,
//!
//! `H` symmetric positive definite, at most [`MAX_VARS`] variables. The
//! Hessian and its Cholesky factor are fixed per problem ([`BoxQp`], built
//! once per model update); each solve takes `q`, `lo` and `hi`.
//!
//! **Method** ([`ActiveSetSolver::solve`]): a primal active-set method
//! (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithm 16.3)
//! specialized to bounds, where a working constraint simply fixes a variable
//! at a bound:
//!
//! 1. **Unconstrained step first**: `x = -H^-1 q` with the stored factor
//!    (`n^2` multiply-adds). If it is within the box it is the solution
//!    (strict convexity), after zero iterations: the common case of the MPC.
//! 2. Otherwise a feasible start: the equality-constrained minimizer of the
//!    **warm-start** working set (the active set of the previous solve) or,
//!    without one, the unconstrained step, clipped to the box; the clipped
//!    variables join the working set.
//! 3. Iterations: minimize over the free variables with the working set
//!    fixed (a Cholesky factorization of the free block of `H`, at most
//!    `n^3/6` multiply-adds); step towards that minimizer until a bound
//!    blocks (the blocking variable joins the set), or, at the minimizer,
//!    release the working variable whose Lagrange multiplier is most
//!    negative; stop when every multiplier is `>= -tol`. Each iteration
//!    adds or releases one bound, and a step of nonzero length lowers the
//!    objective, so with strict convexity the method terminates in exact
//!    arithmetic unless degenerate (zero-length) steps cycle; the count is
//!    capped (`max_iter`) in any case, which bounds the worst-case time to
//!    `max_iter` factorizations of at most `n` variables.
//!
//! **Failure modes** ([`QpStatus`]): the iteration cap reached
//! ([`QpStatus::IterationLimit`]: the returned point is feasible but not
//! proven optimal), non-finite data or an empty box
//! ([`QpStatus::InvalidInput`]), a free block that does not factor
//! (numerically not positive definite, [`QpStatus::Numerical`]). The caller
//! decides what to do; the MPC falls back to its LQR law for each.
//!
//! Fixed-size storage (`nalgebra` arrays of [`MAX_VARS`]), no heap, no
//! panics: usable without `std`.

use crate::error::CoreError;
use nalgebra::{SMatrix, SVector};

/// The largest number of variables (the MPC's horizon is bounded by it).
pub const MAX_VARS: usize = 32;

/// A square matrix of the largest size; a problem of `n` variables uses its
/// leading `n x n` block.
pub type QpMatrix = SMatrix<f64, MAX_VARS, MAX_VARS>;

/// A vector of the largest size; a problem of `n` variables uses its first
/// `n` entries.
pub type QpVector = SVector<f64, MAX_VARS>;

/// The Cholesky factor `L` (`A = L L'`) of the leading `n x n` block of `a`,
/// in place: `a`'s lower triangle becomes `L` (its upper triangle is not
/// read). `false` if a pivot is not positive and finite.
fn cholesky(a: &mut QpMatrix, n: usize) -> bool {
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let djj = crate::math::sqrt(d);
        a[(j, j)] = djj;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / djj;
        }
    }
    true
}

/// Solve `L L' x = b` in place (`b` becomes `x`) on the leading `n` entries.
fn cholesky_solve(l: &QpMatrix, n: usize, b: &mut QpVector) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// The fixed part of a box-constrained QP: `n` variables, the Hessian `H`
/// and its Cholesky factor.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxQp {
    n: usize,
    h: QpMatrix,
    l: QpMatrix,
    /// `1 / L_ii`: the unconstrained step multiplies instead of dividing.
    inv_diag: QpVector,
}

impl BoxQp {
    /// The problem of `n` variables with Hessian the leading `n x n` block of
    /// `h` (symmetrized: `(H + H') / 2`).
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] if `n` is 0 or above [`MAX_VARS`], or
    /// `H` is not finite and positive definite.
    pub fn new(n: usize, h: &QpMatrix) -> Result<Self, CoreError> {
        crate::error::ensure(
            "qp variables",
            n as f64,
            (1..=MAX_VARS).contains(&n),
            "1 to MAX_VARS (32)",
        )?;
        let mut sym = QpMatrix::zeros();
        for j in 0..n {
            for i in 0..n {
                sym[(i, j)] = 0.5 * (h[(i, j)] + h[(j, i)]);
            }
        }
        let mut l = sym;
        if !cholesky(&mut l, n) {
            return Err(CoreError::InvalidArgument {
                name: "qp hessian",
                value: f64::NAN,
                expected: "a finite, symmetric positive definite matrix",
            });
        }
        let mut inv_diag = QpVector::zeros();
        for i in 0..n {
            inv_diag[i] = 1.0 / l[(i, i)];
        }
        Ok(Self {
            n,
            h: sym,
            l,
            inv_diag,
        })
    }

    /// The number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The Hessian (its leading `n x n` block; zero elsewhere).
    pub fn hessian(&self) -> &QpMatrix {
        &self.h
    }

    /// The unconstrained minimizer `-H^-1 q` into `x` (`n^2` multiply-adds,
    /// no division).
    pub fn unconstrained(&self, q: &QpVector, x: &mut QpVector) {
        let (n, l, d) = (self.n, &self.l, &self.inv_diag);
        for i in 0..n {
            let mut s = -q[i];
            for k in 0..i {
                s -= l[(i, k)] * x[k];
            }
            x[i] = s * d[i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in (i + 1)..n {
                s -= l[(k, i)] * x[k];
            }
            x[i] = s * d[i];
        }
    }

    /// The objective `1/2 x' H x + q' x`.
    pub fn objective(&self, q: &QpVector, x: &QpVector) -> f64 {
        let mut v = 0.0;
        for i in 0..self.n {
            let mut hx = 0.0;
            for j in 0..self.n {
                hx += self.h[(i, j)] * x[j];
            }
            v += x[i] * (0.5 * hx + q[i]);
        }
        v
    }

    /// Row `i` of `H x + q` (the gradient).
    fn gradient(&self, q: &QpVector, x: &QpVector, i: usize) -> (f64, f64) {
        let mut g = q[i];
        let mut scale = q[i].abs();
        for j in 0..self.n {
            let t = self.h[(i, j)] * x[j];
            g += t;
            scale += t.abs();
        }
        (g, scale)
    }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// The unconstrained minimizer is within the box (no iteration).
    Unconstrained,
    /// Optimal with some bounds active (every multiplier `>= -tol`).
    Optimal,
    /// `max_iter` iterations without proof of optimality; the point returned
    /// is feasible and no worse than the start, but not the solution.
    IterationLimit,
    /// Non-finite `q`, `lo` or `hi`, or `lo > hi` somewhere: nothing solved.
    InvalidInput,
    /// A free block of `H` failed to factor (not numerically positive
    /// definite): nothing reliable returned.
    Numerical,
}

impl QpStatus {
    /// Whether the returned point is the solution.
    pub fn solved(self) -> bool {
        matches!(self, Self::Unconstrained | Self::Optimal)
    }
}

/// The result of a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QpOutcome {
    /// How it ended.
    pub status: QpStatus,
    /// Active-set iterations (0 for the unconstrained step).
    pub iterations: u32,
    /// Variables at a bound in the returned point's working set.
    pub active: usize,
}

/// Where a variable is in the working set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Free,
    Lower,
    Upper,
    /// `lo == hi`: fixed, never released.
    Fixed,
}

/// Relative size of a multiplier treated as zero: far above the rounding of
/// the gradient (about `n` machine epsilons of the sum of `|H_ij x_j|`), far
/// below any multiplier that matters. Releasing a bound whose multiplier is
/// only rounding would make the next step leave the box at once and the set
/// cycle.
const MULTIPLIER_TOL: f64 = 1e-11;

/// The primal active-set solver with its warm start (the working set of the
/// last solve) and workspace. See the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveSetSolver {
    max_iter: u32,
    set: [Side; MAX_VARS],
    free: [usize; MAX_VARS],
    factor: QpMatrix,
    rhs: QpVector,
}

impl ActiveSetSolver {
    /// A solver allowing `max_iter` (>= 1) active-set iterations per solve,
    /// with an empty warm start.
    pub fn new(max_iter: u32) -> Self {
        Self {
            max_iter: max_iter.max(1),
            set: [Side::Free; MAX_VARS],
            free: [0; MAX_VARS],
            factor: QpMatrix::zeros(),
            rhs: QpVector::zeros(),
        }
    }

    /// Forget the warm start.
    pub fn reset(&mut self) {
        self.set = [Side::Free; MAX_VARS];
    }

    /// The number of the first `n` variables in the warm-start working set.
    pub fn active(&self, n: usize) -> usize {
        self.set
            .iter()
            .take(n)
            .filter(|s| **s != Side::Free)
            .count()
    }

    /// Minimize over the free variables of the working set with the others
    /// at their bounds (in `x`); the minimizer's free entries into `rhs`
    /// (indexed like `free`). `None` if the free block does not factor.
    fn subproblem(&mut self, qp: &BoxQp, q: &QpVector, x: &QpVector) -> Option<usize> {
        let n = qp.n;
        let mut m = 0;
        for i in 0..n {
            if self.set[i] == Side::Free {
                self.free[m] = i;
                m += 1;
            }
        }
        for a in 0..m {
            let i = self.free[a];
            let mut r = -q[i];
            for j in 0..n {
                if self.set[j] != Side::Free {
                    r -= qp.h[(i, j)] * x[j];
                }
            }
            self.rhs[a] = r;
            for b in 0..m {
                self.factor[(a, b)] = qp.h[(i, self.free[b])];
            }
        }
        if m == n {
            // Nothing fixed: the stored factor.
            cholesky_solve(&qp.l, n, &mut self.rhs);
            return Some(m);
        }
        if !cholesky(&mut self.factor, m) {
            return None;
        }
        cholesky_solve(&self.factor, m, &mut self.rhs);
        Some(m)
    }

    /// Solve the QP `qp` with linear term `q` and bounds `lo`, `hi` (their
    /// first `n` entries); the point into `x`. Warm-started from the last
    /// solve's working set; the new one is kept for the next.
    pub fn solve(
        &mut self,
        qp: &BoxQp,
        q: &QpVector,
        lo: &QpVector,
        hi: &QpVector,
        x: &mut QpVector,
    ) -> QpOutcome {
        let n = qp.n;
        let fail = |status| QpOutcome {
            status,
            iterations: 0,
            active: 0,
        };
        for i in 0..n {
            let ok = q[i].is_finite() && lo[i].is_finite() && hi[i].is_finite();
            if !ok || lo[i] > hi[i] {
                self.reset();
                return fail(QpStatus::InvalidInput);
            }
        }
        // 1. The unconstrained step.
        qp.unconstrained(q, x);
        if (0..n).all(|i| x[i] >= lo[i] && x[i] <= hi[i]) {
            self.reset();
            return QpOutcome {
                status: QpStatus::Unconstrained,
                iterations: 0,
                active: 0,
            };
        }
        // 2. A feasible start: the warm set's minimizer (or the unconstrained
        // step without one), clipped; the clipped variables join the set.
        for i in 0..n {
            if lo[i] == hi[i] {
                self.set[i] = Side::Fixed;
            } else if self.set[i] == Side::Fixed {
                self.set[i] = Side::Free;
            }
            match self.set[i] {
                Side::Lower => x[i] = lo[i],
                Side::Upper => x[i] = hi[i],
                Side::Fixed => x[i] = lo[i],
                Side::Free => {}
            }
        }
        if self.set[..n].iter().any(|s| *s != Side::Free) {
            let Some(m) = self.subproblem(qp, q, x) else {
                self.reset();
                return fail(QpStatus::Numerical);
            };
            for a in 0..m {
                x[self.free[a]] = self.rhs[a];
            }
        }
        for i in 0..n {
            if self.set[i] == Side::Free {
                if x[i] <= lo[i] {
                    x[i] = lo[i];
                    self.set[i] = Side::Lower;
                } else if x[i] >= hi[i] {
                    x[i] = hi[i];
                    self.set[i] = Side::Upper;
                }
            }
        }
        // 3. Iterate.
        let mut iterations = 0;
        while iterations < self.max_iter {
            iterations += 1;
            let Some(m) = self.subproblem(qp, q, x) else {
                self.reset();
                return fail(QpStatus::Numerical);
            };
            // The largest step in [0, 1] towards the minimizer that stays in
            // the box, and the variable that blocks it.
            let mut alpha = 1.0;
            let mut block = None;
            for a in 0..m {
                let i = self.free[a];
                let p = self.rhs[a] - x[i];
                if p < 0.0 && self.rhs[a] < lo[i] {
                    let s = (lo[i] - x[i]) / p;
                    if s < alpha {
                        alpha = s;
                        block = Some((i, Side::Lower));
                    }
                } else if p > 0.0 && self.rhs[a] > hi[i] {
                    let s = (hi[i] - x[i]) / p;
                    if s < alpha {
                        alpha = s;
                        block = Some((i, Side::Upper));
                    }
                }
            }
            let alpha = alpha.max(0.0);
            for a in 0..m {
                let i = self.free[a];
                x[i] = if block.is_none() {
                    self.rhs[a]
                } else {
                    (x[i] + alpha * (self.rhs[a] - x[i])).clamp(lo[i], hi[i])
                };
            }
            if let Some((i, side)) = block {
                x[i] = if side == Side::Lower { lo[i] } else { hi[i] };
                self.set[i] = side;
                continue;
            }
            // At the minimizer of the working set: the multipliers of its
            // bounds (the gradient's sign, positive where the bound holds the
            // variable back).
            let mut worst = None;
            let mut worst_value = 0.0;
            for i in 0..n {
                let sign = match self.set[i] {
                    Side::Lower => 1.0,
                    Side::Upper => -1.0,
                    Side::Free | Side::Fixed => continue,
                };
                let (g, scale) = qp.gradient(q, x, i);
                let lambda = sign * g;
                if lambda < -MULTIPLIER_TOL * scale.max(f64::MIN_POSITIVE) && lambda < worst_value {
                    worst_value = lambda;
                    worst = Some(i);
                }
            }
            match worst {
                Some(i) => self.set[i] = Side::Free,
                None => {
                    return QpOutcome {
                        status: QpStatus::Optimal,
                        iterations,
                        active: self.active(n),
                    };
                }
            }
        }
        QpOutcome {
            status: QpStatus::IterationLimit,
            iterations,
            active: self.active(n),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    /// A one-dimensional QP has the clipped unconstrained minimizer as
    /// solution: `min 1/2 h x^2 + q x` on `[lo, hi]` is `clamp(-q/h)`.
    #[test]
    fn one_variable_is_the_clipped_minimizer() {
        let mut h = QpMatrix::zeros();
        // h = 4: the factor is 2, so -q/h is exact in floating point.
        h[(0, 0)] = 4.0;
        let qp = BoxQp::new(1, &h).unwrap();
        let mut s = ActiveSetSolver::new(10);
        let mut x = QpVector::zeros();
        for (q0, expect) in [(-2.0, 0.5), (-40.0, 1.0), (40.0, -2.0)] {
            let mut q = QpVector::zeros();
            q[0] = q0;
            let mut lo = QpVector::zeros();
            let mut hi = QpVector::zeros();
            lo[0] = -2.0;
            hi[0] = 1.0;
            let out = s.solve(&qp, &q, &lo, &hi, &mut x);
            assert!(out.status.solved(), "{out:?}");
            assert_eq!(x[0], expect);
        }
    }

    /// A variable with `lo == hi` is fixed there and never released: with a
    /// diagonal `H` the variables decouple, so the others take their own
    /// clipped minimizers (`-q_i / h_i`, exact with `h_i = 4`).
    #[test]
    fn equal_bounds_fix_a_variable() {
        let mut h = QpMatrix::zeros();
        h[(0, 0)] = 4.0;
        h[(1, 1)] = 4.0;
        h[(2, 2)] = 4.0;
        let qp = BoxQp::new(3, &h).unwrap();
        let mut s = ActiveSetSolver::new(10);
        let mut q = QpVector::zeros();
        q[0] = -40.0; // unconstrained 10, fixed at 1
        q[1] = 2.0; // unconstrained -0.5, free
        q[2] = 40.0; // unconstrained -10, at its lower bound -1
        let mut lo = QpVector::repeat(-1.0);
        let mut hi = QpVector::repeat(1.0);
        lo[0] = 1.0;
        hi[0] = 1.0;
        let mut x = QpVector::zeros();
        for _ in 0..2 {
            let out = s.solve(&qp, &q, &lo, &hi, &mut x);
            assert_eq!(out.status, QpStatus::Optimal);
            assert_eq!((x[0], x[1], x[2]), (1.0, -0.5, -1.0));
            assert_eq!(out.active, 2);
        }
    }

    /// Non-finite data and an empty box are refused, not solved; a Hessian
    /// that is not positive definite is refused at construction.
    #[test]
    fn refuses_bad_input() {
        let mut h = QpMatrix::zeros();
        h[(0, 0)] = 1.0;
        h[(1, 1)] = -1.0;
        assert!(BoxQp::new(2, &h).is_err());
        assert!(BoxQp::new(0, &h).is_err());
        assert!(BoxQp::new(MAX_VARS + 1, &h).is_err());
        h[(1, 1)] = 1.0;
        let qp = BoxQp::new(2, &h).unwrap();
        let mut s = ActiveSetSolver::new(10);
        let mut x = QpVector::zeros();
        let mut q = QpVector::zeros();
        let lo = QpVector::repeat(-1.0);
        let hi = QpVector::repeat(1.0);
        q[1] = f64::NAN;
        assert_eq!(
            s.solve(&qp, &q, &lo, &hi, &mut x).status,
            QpStatus::InvalidInput
        );
        q[1] = 0.0;
        assert_eq!(
            s.solve(&qp, &q, &hi, &lo, &mut x).status,
            QpStatus::InvalidInput
        );
    }
}
