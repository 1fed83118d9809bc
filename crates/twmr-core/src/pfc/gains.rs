//! Predictive functional control (PFC): the precomputation of the gains and
//! the allocation-free control law (paper section III-B, eqs. 18-36).
//!
//! # Internal model (18)-(24)
//!
//! State `x_M = [d, theta_p, d_dot, theta_p_dot]` (m, rad, m/s, rad/s), one
//! input `u_pfc` (the pitch acceleration that SPADO turns into `f_d`, rad/s^2),
//! sampling period `Ts`:
//!
//! ```text
//! x[k+1] = A x[k] + B u[k] + E,   y[k] = C x[k] = [d, theta_p]
//! A = I + N,  N[0][2] = Ts, N[1][3] = Ts, N[2][1] = Ts a1 / den,  den = R_w m_n11 + m_n31
//! B = [0, 0, b3, b4]^T   (defaults (45)-(46): b3 = -Ts m_n33 / den, b4 = Ts)
//! E = [0, 0, e3, 0]^T    (e3 = -Ts b1 / den, see "Sign of E" below)
//! ```
//!
//! `N^4 = 0`, so every power and every sum of powers of `A` has an exact closed
//! form with binomial coefficients and no loop over the horizon:
//!
//! ```text
//! A^h                      = sum_{r=0}^{3} C(h, r)   N^r
//! sum_{q=1}^{h} A^{q-1} E  = sum_{r=0}^{3} C(h, r+1) N^r E
//! G_p[i] = sum_{q=1}^{i} C A^{q-1} B (i-q)^p
//!        = sum_{r=0}^{3} C N^r B  sum_{j=0}^{p} S(p, j) j! C(i, r+j+1)
//! ```
//!
//! The last line writes `(i-1-m)^p = sum_j S(p,j) j! C(i-1-m, j)` (Stirling
//! numbers of the second kind) and uses Vandermonde's identity
//! `sum_{m=0}^{i-1} C(m, r) C(i-1-m, j) = C(i, r+j+1)`.
//!
//! # Choices where the paper is inconsistent or silent
//!
//! * **Basis scaling.** This module uses the basis of (27) in *ticks*:
//!   `u[k+i] = sum_l mu_l i^l`, hence `G_p[i] = sum_q C A^{q-1} B (i-q)^p`.
//!   The paper's (34) writes `((i-q) Ts)^p`, the same basis in *seconds*;
//!   the two differ only by the rescaling `mu_l(seconds) = mu_l(ticks) / Ts^l`,
//!   and `mu_0 = u[k]` (36), the only coefficient applied, is the same in
//!   both. The gains computed here are therefore identical for either reading.
//!   (Internally the columns of `G_F` are equilibrated before the solve, which
//!   also leaves `mu_0` unchanged.)
//! * **Pseudo-inverse (35), docs/model.md section 2 item 3.** `G_F` is `(2 n_h) x n_B` (tall for
//!   the paper's 6x3), so `G_F^T (G_F G_F^T)^-1` as printed is singular. The
//!   least-squares form `G_F^+ = (G_F^T W^2 G_F)^-1 G_F^T W^2` is used, with
//!   optional diagonal output weights `W = diag(w_d, w_theta)` in (31).
//! * **Sign of E (24), docs/model.md section 2 item 1.** With `G3 = -a1 sin(theta_p) + b1` the
//!   linearized translational dynamics are
//!   `den d'' = a1 theta_p - b1 - (m33 + R_w m13) theta_p''`, so
//!   `E_3 = -Ts b1 / den` (the paper prints `+`). [`InternalModel::nominal`]
//!   uses the minus sign; [`InternalModel::e3`] is a plain input so a caller
//!   can choose otherwise.
//! * **Affine term and preview (32), docs/model.md section 2 item 4.** The paper's (32) drops
//!   `E_M` from the prediction and uses `s[k]` where (28) uses the future
//!   command `s[k+h_j]`. Both are options ([`PfcDesign::affine`],
//!   [`PfcDesign::preview`]); [`PfcDesign::paper`] turns both off.
//! * **Coincidence points (30), docs/model.md section 2 item 5.** `T_CLRT / (Ts (n_h - j + 1))`
//!   is not an integer in general (200/3 for the paper); see
//!   [`CoincidenceRounding`].
//!
//! # The control law
//!
//! Only `u[k] = mu_0` is applied (36), so only the first row
//! `g = [g_1^T ... g_{n_h}^T]` of `G_F^+` is needed. With the target of point
//! `j`
//!
//! ```text
//! t_j = y_R[k+h_j] - C A^{h_j} x[k] - C sum_{q=1}^{h_j} A^{q-1} E
//! y_R[k+h_j] = s[k+h_j] - alpha^{h_j} (s[k] - y_P[k])            (28), alpha = exp(-3 Ts / T_CLRT) (29)
//! ```
//!
//! the law `u[k] = sum_j g_j . t_j` folds into
//!
//! ```text
//! u[k] = kx . x[k] + sum_j g_j . s[k+h_j] + ky . (s[k] - y_P[k]) + u_aff
//! kx    = -sum_j (C A^{h_j})^T g_j
//! ky    = -sum_j alpha^{h_j} g_j
//! u_aff = -sum_j g_j . C sum_{q=1}^{h_j} A^{q-1} E      (0 with the affine term off)
//! ```
//!
//! and without preview `s[k+h_j]` is replaced by `s[k]`.
//!
//! **Equivalence with the printed (32).** For a constant command `s` and
//! `y_P = C x` (the realigned model, docs/model.md section 2 item 8), without the affine term,
//! `t_j = s - alpha^{h_j}(s - y_P) - C A^{h_j} x
//!      = (s - y_P)(1 - alpha^{h_j}) + y_P - C A^{h_j} x
//!      = (s - y_P)(1 - alpha^{h_j}) + C (I - A^{h_j}) x`, which is exactly the
//! paper's stacked vector in (32). (The unit test
//! `printed_form_32_is_equivalent` checks this numerically.)
//!
//! **Closed loop.** For a constant command and `y_P = C x`,
//! `u = (kx - C^T ky) . x + const`, so the state obeys
//! `x+ = (A + B (kx - C^T ky)^T) x + const`; see
//! [`PfcGains::closed_loop_matrix`] and [`spectral_radius`]. For the
//! reference robot (docs/model.md section 4, `B_3 = -Ts 3.265 / 6.8`) the largest
//! eigenvalue magnitude is 1.00174 per tick for [`PfcDesign::paper`]
//! (`n_h = 3`, unstable) and 0.98505 for [`PfcDesign::default`] (`n_h = 2`),
//! as docs/model.md section 3 reports.
//!
//! # Numerics
//!
//! * `n_B` is the *number* of basis functions (degrees `0..n_B`), which is
//!   what the sum in (27) says; the text calls it "the maximum degree".
//! * `alpha^{h_j}` is evaluated as `exp(-3 Ts h_j / T_CLRT)`.
//! * The least squares are solved by Householder QR of the weighted,
//!   column-equilibrated `W G_F` rather than by the normal equations: with the
//!   basis in ticks the unequilibrated normal matrix of the default design has
//!   a condition number near `1e14` (`1e18` for `n_B = 4`), while the
//!   equilibrated `W G_F` has about `2e4`. The gains of `n_h = 2` are large
//!   (`|kx| ~ 1e5`) and cancel in the law, so keep them in `f64`.

use crate::math;
use nalgebra::{Matrix2x4, Matrix4, Vector2, Vector4};

/// Largest number of coincidence points `n_h` (30) supported by the fixed-size
/// gain arrays.
pub const MAX_NH: usize = 8;

/// Largest number of basis functions `n_B` (27): degrees 0 to 3.
pub const MAX_NB: usize = 4;

/// Rows of `G_F` (33) at most: two outputs per coincidence point.
const MAX_ROWS: usize = 2 * MAX_NH;

/// Largest coincidence point, in ticks, accepted by [`PfcDesign`]
/// (`T_CLRT / Ts` above this is rejected as [`PfcError::CoincidenceTooLong`]).
pub const MAX_POINT_TICKS: usize = 1_000_000;

/// Largest accepted condition number of the weighted, column-equilibrated
/// `W G_F D` (33) (`D` scales every column to unit 2-norm), measured as
/// `||R||_1 ||R^-1||_1` of its QR factor `R`. Above it,
/// [`PfcGains::compute`] returns [`PfcError::SingularGf`]. The least-squares
/// solve is by Householder QR (not the normal equations, which square the
/// condition number), so the gains keep about `16 - log10(condition)`
/// significant digits; `1e8` leaves about eight. (Reference robot: about 330
/// for the paper's `n_h = 3`, `2e4` for `n_h = 2`, `n_B = 3`.)
pub const MAX_CONDITION: f64 = 1e8;

/// Relative tolerance within which `T_CLRT / (Ts (n_h - j + 1))` counts as an
/// integer before [`CoincidenceRounding`] applies (so that `0.2 / 1e-3` floors
/// to 200, not 199).
const INTEGER_SNAP: f64 = 1e-9;

/// `S(p, j) j!` (Stirling numbers of the second kind times `j!`), `p, j < 4`:
/// `x^p = sum_j S(p, j) j! C(x, j)`.
const STIRLING_FACT: [[f64; MAX_NB]; MAX_NB] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 1.0, 2.0, 0.0],
    [0.0, 1.0, 6.0, 6.0],
];

/// Errors of the PFC precomputation.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PfcError {
    /// A field of [`PfcDesign`] is outside its range.
    #[error("invalid PFC design `{field}` = {value}: expected {expected}")]
    InvalidDesign {
        /// Field name.
        field: &'static str,
        /// The rejected value (integers converted to `f64`).
        value: f64,
        /// What was expected, in words.
        expected: &'static str,
    },
    /// A field of [`InternalModel`] is outside its range.
    #[error("invalid PFC internal model `{field}` = {value}: expected {expected}")]
    InvalidModel {
        /// Field name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What was expected, in words.
        expected: &'static str,
    },
    /// The coincidence points (30) are shorter than one tick or two of them
    /// coincide after rounding: `T_CLRT / Ts` is too small for `n_h` points.
    #[error(
        "coincidence points (30) with t_clrt = {t_clrt} s, ts = {ts} s, n_h = {n_h}: \
         point {j} is {h} ticks (must be >= 1 and after the previous point)"
    )]
    CoincidenceTooShort {
        /// Closed-loop response time `T_CLRT` (s).
        t_clrt: f64,
        /// Sampling period `Ts` (s).
        ts: f64,
        /// Number of coincidence points.
        n_h: usize,
        /// The offending point (1-based, as in (30)).
        j: usize,
        /// Its value after rounding (ticks).
        h: usize,
    },
    /// The last coincidence point `T_CLRT / Ts` exceeds [`MAX_POINT_TICKS`].
    #[error("coincidence point t_clrt / ts = {t_clrt} / {ts} exceeds {max_ticks} ticks")]
    CoincidenceTooLong {
        /// Closed-loop response time `T_CLRT` (s).
        t_clrt: f64,
        /// Sampling period `Ts` (s).
        ts: f64,
        /// The limit, [`MAX_POINT_TICKS`].
        max_ticks: usize,
    },
    /// `G_F^T W^2 G_F` (33) is singular or ill-conditioned: `n_B > 2 n_h`, a
    /// zero column (e.g. `b3 = b4 = 0`), or a condition number above
    /// [`MAX_CONDITION`].
    #[error(
        "G_F^T W^2 G_F is singular or ill-conditioned for n_b = {n_b}, n_h = {n_h} \
         (condition number {condition}, limit {MAX_CONDITION})"
    )]
    SingularGf {
        /// Number of basis functions.
        n_b: usize,
        /// Number of coincidence points.
        n_h: usize,
        /// Condition number of the equilibrated `W G_F D` (see
        /// [`MAX_CONDITION`]; `inf` when structurally singular).
        condition: f64,
    },
}

/// How the non-integer coincidence points of (30),
/// `h_j = T_CLRT / (Ts (n_h - j + 1))`, are turned into ticks.
///
/// Values within a relative `1e-9` of an integer are taken as that integer
/// first, whatever the mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CoincidenceRounding {
    /// Nearest integer, halves up (paper design: 66.7, 100, 200 -> 67, 100, 200).
    #[default]
    Round,
    /// Largest integer not above (66.7 -> 66).
    Floor,
    /// Smallest integer not below (66.7 -> 67).
    Ceil,
}

/// Design parameters of the PFC (section III-B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PfcDesign {
    /// Sampling period `Ts` of the PFC (s), (18)-(24), (29), (30).
    pub ts: f64,
    /// Closed-loop response time `T_CLRT` (s), (29)-(30).
    pub t_clrt: f64,
    /// Number of coincidence points `n_h` (30)-(31), `1..=MAX_NH`.
    pub n_h: usize,
    /// Number of polynomial basis functions `n_B` (27), degrees `0..n_B`,
    /// `1..=MAX_NB`; at most `2 n_h` for `G_F` (33) to have full column rank.
    pub n_b: usize,
    /// Rounding of the coincidence points (30).
    pub rounding: CoincidenceRounding,
    /// Use the future command `s[k+h_j]` in the reference trajectory (28)
    /// (`true`), or `s[k]` as in the printed (32) (`false`). docs/model.md section 2 item 4.
    pub preview: bool,
    /// Include the affine term `E_M` (24) in the prediction (`true`), or drop
    /// it as the printed (32) does (`false`). docs/model.md section 2 item 4.
    pub affine: bool,
    /// Diagonal output weights `[w_d, w_theta]` of the cost (31),
    /// `J = sum_j ||W (y_hat - y_R)||^2`, `W = diag(w_d, w_theta)`; the paper
    /// uses `[1, 1]`. Units: `w_d` per m, `w_theta` per rad (only ratios matter).
    pub output_weights: [f64; 2],
}

impl Default for PfcDesign {
    /// The working default: `Ts = 1 ms`, `T_CLRT = 0.2 s`, `n_h = 2`
    /// (coincidence points 100 and 200 ticks), `n_B = 3`, rounding to nearest,
    /// preview and affine term on, unit weights. The paper's `n_h = 3` is
    /// unstable on the linear model (docs/model.md section 3); see [`PfcDesign::paper`].
    fn default() -> Self {
        Self {
            ts: 1e-3,
            t_clrt: 0.2,
            n_h: 2,
            n_b: 3,
            rounding: CoincidenceRounding::Round,
            preview: true,
            affine: true,
            output_weights: [1.0, 1.0],
        }
    }
}

impl PfcDesign {
    /// The design as printed in the paper (section III-B and (32)): `n_h = 3`,
    /// `n_B = 3`, `T_CLRT = 0.2 s`, `Ts = 1 ms`, no preview, no affine term,
    /// unit weights, coincidence points rounded to 67, 100, 200 ticks.
    pub fn paper() -> Self {
        Self {
            n_h: 3,
            preview: false,
            affine: false,
            ..Self::default()
        }
    }

    /// Check every field's range.
    ///
    /// # Errors
    /// [`PfcError::InvalidDesign`] naming the first offending field.
    pub fn validate(&self) -> Result<(), PfcError> {
        let positive = "a finite number > 0";
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(invalid_design("ts", self.ts, positive));
        }
        if !(self.t_clrt.is_finite() && self.t_clrt > 0.0) {
            return Err(invalid_design("t_clrt", self.t_clrt, positive));
        }
        if self.n_h < 1 || self.n_h > MAX_NH {
            return Err(invalid_design(
                "n_h",
                self.n_h as f64,
                "an integer in 1..=8",
            ));
        }
        if self.n_b < 1 || self.n_b > MAX_NB {
            return Err(invalid_design(
                "n_b",
                self.n_b as f64,
                "an integer in 1..=4",
            ));
        }
        let [w_d, w_theta] = self.output_weights;
        if !(w_d.is_finite() && w_d > 0.0) {
            return Err(invalid_design("output_weights[0]", w_d, positive));
        }
        if !(w_theta.is_finite() && w_theta > 0.0) {
            return Err(invalid_design("output_weights[1]", w_theta, positive));
        }
        Ok(())
    }

    /// The damping factor `alpha = exp(-3 Ts / T_CLRT)` of (29) (per tick).
    pub fn alpha(&self) -> f64 {
        math::exp(-3.0 * self.ts / self.t_clrt)
    }

    /// The coincidence points (30) in ticks, `h_j = T_CLRT / (Ts (n_h - j + 1))`
    /// rounded by [`PfcDesign::rounding`]; entries `n_h..MAX_NH` are 0.
    ///
    /// # Errors
    /// [`PfcError::InvalidDesign`] for an invalid design,
    /// [`PfcError::CoincidenceTooLong`] if `T_CLRT / Ts > MAX_POINT_TICKS`,
    /// [`PfcError::CoincidenceTooShort`] if a point is below one tick or
    /// coincides with the previous one after rounding.
    pub fn coincidence_points(&self) -> Result<[usize; MAX_NH], PfcError> {
        self.validate()?;
        let ratio = self.t_clrt / self.ts;
        if !(ratio.is_finite() && ratio <= MAX_POINT_TICKS as f64) {
            return Err(PfcError::CoincidenceTooLong {
                t_clrt: self.t_clrt,
                ts: self.ts,
                max_ticks: MAX_POINT_TICKS,
            });
        }
        let mut h = [0_usize; MAX_NH];
        let mut previous = 0_usize;
        for (idx, slot) in h.iter_mut().take(self.n_h).enumerate() {
            let j = idx + 1;
            let x = ratio / (self.n_h - j + 1) as f64;
            let value = round_ticks(x, self.rounding);
            if value < 1 || value <= previous {
                return Err(PfcError::CoincidenceTooShort {
                    t_clrt: self.t_clrt,
                    ts: self.ts,
                    n_h: self.n_h,
                    j,
                    h: value,
                });
            }
            *slot = value;
            previous = value;
        }
        Ok(h)
    }
}

/// Plain inputs of the internal model (21)-(24); see the module docs.
///
/// `b3`, `b4` and `e3` are per-tick increments (already multiplied by `Ts`),
/// so they must be built with the same `Ts` as the [`PfcDesign`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalModel {
    /// Gravity coefficient `a1 = (m_b l_p + (m_a + m_l) L_p) g` (25) (N m),
    /// possibly the RTOB estimate (43).
    pub a1: f64,
    /// `den = R_w m_n11 + m_n31` (kg m), the denominator of (21), (22), (24).
    pub den: f64,
    /// `B_3`, the input's effect on `d_dot` per tick ((22), (45)) (s, i.e.
    /// (m/s) per (rad/s^2)); nominal `-Ts m_n33 / den`.
    pub b3: f64,
    /// `B_4`, the input's effect on `theta_p_dot` per tick ((22), (46)) (s);
    /// nominal `Ts`.
    pub b4: f64,
    /// `E_3`, the affine increment of `d_dot` per tick (24) (m/s); nominal
    /// `-Ts b1 / den` (docs/model.md section 2 item 1: the paper prints `+`).
    pub e3: f64,
}

impl InternalModel {
    /// The nominal model (21)-(24), (45)-(46):
    /// `den = r_w m_n11 + m_n31`, `b3 = -ts m_n33 / den`, `b4 = ts`,
    /// `e3 = -ts b1 / den`.
    ///
    /// `ts` sampling period (s), `r_w` wheel radius (m), `m_n11` (kg), `m_n31`
    /// (kg m), `m_n33` (kg m^2) nominal inertias (12), `a1` (25) (N m), `b1`
    /// (26) (N m). docs/model.md section 3: the closed loop needs `B_3` to match the
    /// plant, i.e. `m_n33` should be the plant's `m33 + R_w m13` (the
    /// "nominal inertia tuning" of (45)), not the SPADO value.
    ///
    /// # Errors
    /// [`PfcError::InvalidModel`] if an input is not finite or `den <= 0`,
    /// [`PfcError::InvalidDesign`] if `ts` is not finite and positive.
    pub fn nominal(
        ts: f64,
        r_w: f64,
        m_n11: f64,
        m_n31: f64,
        m_n33: f64,
        a1: f64,
        b1: f64,
    ) -> Result<Self, PfcError> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(invalid_design("ts", ts, "a finite number > 0"));
        }
        for (field, value) in [
            ("r_w", r_w),
            ("m_n11", m_n11),
            ("m_n31", m_n31),
            ("m_n33", m_n33),
            ("b1", b1),
        ] {
            if !value.is_finite() {
                return Err(invalid_model(field, value, "a finite number"));
            }
        }
        let den = r_w * m_n11 + m_n31;
        let model = Self {
            a1,
            den,
            b3: -ts * m_n33 / den,
            b4: ts,
            e3: -ts * b1 / den,
        };
        model.validate()?;
        Ok(model)
    }

    /// Check every field: all finite, `den > 0`.
    ///
    /// # Errors
    /// [`PfcError::InvalidModel`] naming the first offending field.
    pub fn validate(&self) -> Result<(), PfcError> {
        if !(self.den.is_finite() && self.den > 0.0) {
            return Err(invalid_model("den", self.den, "a finite number > 0"));
        }
        for (field, value) in [
            ("a1", self.a1),
            ("b3", self.b3),
            ("b4", self.b4),
            ("e3", self.e3),
        ] {
            if !value.is_finite() {
                return Err(invalid_model(field, value, "a finite number"));
            }
        }
        Ok(())
    }

    /// The discrete matrices `A_M`, `B_M`, `E_M` for sampling period `ts` (s).
    ///
    /// # Errors
    /// [`PfcError::InvalidDesign`] for a bad `ts`, [`PfcError::InvalidModel`]
    /// for a bad field.
    pub fn discretize(&self, ts: f64) -> Result<DiscreteModel, PfcError> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(invalid_design("ts", ts, "a finite number > 0"));
        }
        self.validate()?;
        let c = ts * self.a1 / self.den;
        if !c.is_finite() {
            return Err(invalid_model("a1", self.a1, "ts * a1 / den finite"));
        }
        let mut n = Matrix4::zeros();
        n[(0, 2)] = ts;
        n[(1, 3)] = ts;
        n[(2, 1)] = c;
        // N has three entries, so its powers have one or two: N^2 = Ts c
        // (e_0 e_1^T + e_2 e_3^T), N^3 = Ts^2 c e_0 e_3^T. These are the
        // entries of `n * n` and `n * n * n` bit for bit (each is a single
        // product; the other terms of the sums are zeros).
        let mut n2 = Matrix4::zeros();
        n2[(0, 1)] = ts * c;
        n2[(2, 3)] = c * ts;
        let mut n3 = Matrix4::zeros();
        n3[(0, 3)] = (ts * c) * ts;
        let n_pow = [Matrix4::identity(), n, n2, n3];
        let b = Vector4::new(0.0, 0.0, self.b3, self.b4);
        // C N^r B: the first two entries of N^r B (C selects them; its
        // zeros multiply finite numbers). N^r e_2 is the third column of N^r.
        let mut c_n_b = [Vector2::zeros(); 4];
        let mut n_unit = [Vector4::zeros(); 4];
        for ((cnb, nu), nr) in c_n_b.iter_mut().zip(n_unit.iter_mut()).zip(n_pow.iter()) {
            let nb = nr * b;
            *cnb = Vector2::new(nb[0], nb[1]);
            *nu = nr.column(2).into_owned();
        }
        Ok(DiscreteModel {
            ts,
            n_pow,
            b,
            e: Vector4::new(0.0, 0.0, self.e3, 0.0),
            c_n_b,
            n_unit,
        })
    }
}

/// The output matrix `C_M` (23): selects `d` and `theta_p`.
pub fn output_matrix() -> Matrix2x4<f64> {
    Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
}

/// The discrete internal model (18)-(24) with the closed forms of its powers
/// and responses (exact because `N = A - I` is nilpotent, `N^4 = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteModel {
    ts: f64,
    /// `I, N, N^2, N^3`.
    n_pow: [Matrix4<f64>; 4],
    b: Vector4<f64>,
    e: Vector4<f64>,
    /// `C N^r B`, `r = 0..4`, for the forced responses.
    c_n_b: [Vector2<f64>; 4],
    /// `N^r [0, 0, 1, 0]^T`, for the affine response.
    n_unit: [Vector4<f64>; 4],
}

impl DiscreteModel {
    /// Sampling period `Ts` (s).
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// `A_M` (21).
    pub fn a(&self) -> Matrix4<f64> {
        self.n_pow[0] + self.n_pow[1]
    }

    /// The nilpotent part `N = A_M - I` (`N^4 = 0`).
    pub fn n(&self) -> Matrix4<f64> {
        self.n_pow[1]
    }

    /// `B_M` (22).
    pub fn b(&self) -> Vector4<f64> {
        self.b
    }

    /// `E_M` (24).
    pub fn e(&self) -> Vector4<f64> {
        self.e
    }

    /// `A_M^h = sum_{r=0}^{3} C(h, r) N^r`, exact for every `h`.
    pub fn a_pow(&self, h: usize) -> Matrix4<f64> {
        self.a_pow_with(&binoms(h))
    }

    /// [`DiscreteModel::a_pow`] from the binomials [`binoms`] of `h`.
    fn a_pow_with(&self, bh: &[f64; N_BINOMS]) -> Matrix4<f64> {
        let mut out = Matrix4::zeros();
        for (nr, &b) in self.n_pow.iter().zip(bh) {
            out += nr * b;
        }
        out
    }

    /// Free response of the affine term, `sum_{q=1}^{h} A_M^{q-1} E_M
    /// = sum_{r=0}^{3} C(h, r+1) N^r E_M` (state units), 0 for `h = 0`.
    pub fn affine_response(&self, h: usize) -> Vector4<f64> {
        self.unit_affine_response(h) * self.e[2]
    }

    /// [`DiscreteModel::affine_response`] for `e3 = 1`.
    fn unit_affine_response(&self, h: usize) -> Vector4<f64> {
        self.unit_affine_response_with(&binoms(h))
    }

    /// [`DiscreteModel::unit_affine_response`] from the binomials of `h`.
    fn unit_affine_response_with(&self, bh: &[f64; N_BINOMS]) -> Vector4<f64> {
        let mut out = Vector4::zeros();
        for (nu, &b) in self.n_unit.iter().zip(&bh[1..]) {
            out += nu * b;
        }
        out
    }

    /// `G_p[i] = sum_{q=1}^{i} C_M A_M^{q-1} B_M (i-q)^p` (34), basis in ticks
    /// (27): the output at step `i` (m, rad) due to the input `u[k+n] = n^p`
    /// (with `0^0 = 1`). Closed form
    /// `sum_r C N^r B sum_j S(p,j) j! C(i, r+j+1)`, no loop over `i`.
    ///
    /// `None` if `p >= MAX_NB`.
    pub fn forced_response(&self, p: usize, i: usize) -> Option<Vector2<f64>> {
        self.forced_response_with(p, &binoms(i))
    }

    /// [`DiscreteModel::forced_response`] from the binomials of `i`.
    fn forced_response_with(&self, p: usize, bi: &[f64; N_BINOMS]) -> Option<Vector2<f64>> {
        let coeffs = STIRLING_FACT.get(p)?;
        let mut out = Vector2::zeros();
        for (r, cnb) in self.c_n_b.iter().enumerate() {
            let mut s = 0.0;
            for (j, &sj) in coeffs.iter().enumerate() {
                if sj != 0.0 {
                    s += sj * bi[r + j + 1];
                }
            }
            if s != 0.0 {
                out += cnb * s;
            }
        }
        Some(out)
    }

    /// The output prediction `y_hat[k+h] = C A^h x + sum_l mu_l G_l[h]
    /// (+ C sum_{q=1}^{h} A^{q-1} E if `affine`)` for the input
    /// `u[k+i] = sum_l mu_l i^l` (27) (m, rad). Unused `mu` entries must be 0.
    pub fn predict(
        &self,
        x: &Vector4<f64>,
        mu: &[f64; MAX_NB],
        h: usize,
        affine: bool,
    ) -> Vector2<f64> {
        let c = output_matrix();
        let mut y = c * (self.a_pow(h) * x);
        for (p, &m) in mu.iter().enumerate() {
            if m != 0.0 {
                if let Some(g) = self.forced_response(p, h) {
                    y += g * m;
                }
            }
        }
        if affine {
            y += c * self.affine_response(h);
        }
        y
    }
}

/// The precomputed PFC law: the first row of `G_F^+` (35) folded into gain
/// vectors, so a tick is a few dot products (see the module docs):
///
/// ```text
/// u[k] = kx . x[k] + sum_j g_j . s[k+h_j] + ky . (s[k] - y_P[k]) + u_aff
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PfcGains {
    n_h: usize,
    n_b: usize,
    preview: bool,
    affine: bool,
    h: [usize; MAX_NH],
    alpha: f64,
    alpha_h: [f64; MAX_NH],
    kx: Vector4<f64>,
    g: [Vector2<f64>; MAX_NH],
    g_sum: Vector2<f64>,
    ky: Vector2<f64>,
    u_aff: f64,
    u_aff_per_e3: f64,
    condition: f64,
}

impl PfcGains {
    /// Precompute the PFC gains for `design` and internal `model`
    /// ((27)-(36)). Cost independent of the horizon length (closed forms),
    /// no heap allocation; call again whenever the model changes (e.g. after
    /// an RTOB update of `a1`, (43)); if only `e3` changes, use
    /// [`PfcGains::set_e3`].
    ///
    /// Solves the weighted least squares `min ||W (G_F mu - t)||^2` (31),
    /// `G_F^+ = (G_F^T W^2 G_F)^-1 G_F^T W^2` (docs/model.md section 2 item 3), by Householder
    /// QR of the column-equilibrated `W G_F` (fixed size, no heap).
    ///
    /// # Errors
    /// * [`PfcError::InvalidDesign`], [`PfcError::InvalidModel`] for bad
    ///   inputs (non-finite, out of range);
    /// * [`PfcError::CoincidenceTooShort`], [`PfcError::CoincidenceTooLong`]
    ///   for coincidence points (30) that are unusable;
    /// * [`PfcError::SingularGf`] if `n_B > 2 n_h`, a column of `G_F` is zero,
    ///   or the condition number of the equilibrated `W G_F` exceeds
    ///   [`MAX_CONDITION`].
    ///
    /// # Example
    /// ```
    /// use nalgebra::{Vector2, Vector4};
    /// use twmr_core::pfc::{InternalModel, PfcDesign, PfcGains, MAX_NH};
    ///
    /// let design = PfcDesign::default(); // n_h = 2, n_B = 3, T_CLRT = 0.2 s
    /// // Reference robot, 3 kg load; B_3 from the plant's m33 + R_w m13 = 3.265.
    /// let model = InternalModel::nominal(design.ts, 0.1, 18.0, 5.0, 3.265, 49.05, -15.70)?;
    /// let gains = PfcGains::compute(&design, &model)?;
    /// assert_eq!(gains.coincidence_points(), &[100, 200]);
    ///
    /// // One tick: state measured, 1 m position command held constant.
    /// let x = Vector4::new(0.0, -0.3, 0.0, 0.0);
    /// let y_p = Vector2::new(x[0], x[1]);
    /// let s = Vector2::new(1.0, -0.3);
    /// let u = gains.control(&x, &y_p, &s, &[s; MAX_NH]);
    /// assert!(u.is_finite());
    /// # Ok::<(), twmr_core::pfc::PfcError>(())
    /// ```
    pub fn compute(design: &PfcDesign, model: &InternalModel) -> Result<Self, PfcError> {
        design.validate()?;
        let dm = model.discretize(design.ts)?;
        let h = design.coincidence_points()?;
        let n_h = design.n_h;
        let n_b = design.n_b;
        let singular = |condition: f64| PfcError::SingularGf {
            n_b,
            n_h,
            condition,
        };
        if n_b > 2 * n_h {
            return Err(singular(f64::INFINITY));
        }
        let w = Vector2::new(design.output_weights[0], design.output_weights[1]);

        // The binomials C(h_j, k) of every closed form, once per point.
        let mut bh = [[0.0_f64; N_BINOMS]; MAX_NH];
        for (b, &hj) in bh.iter_mut().zip(h.iter()).take(n_h) {
            *b = binoms(hj);
        }

        // Weighted blocks W G_p[h_j] (33) and their column norms.
        let mut gw = [[Vector2::<f64>::zeros(); MAX_NB]; MAX_NH];
        let mut col_norm = [1.0_f64; MAX_NB];
        for (p, norm) in col_norm.iter_mut().enumerate().take(n_b) {
            let mut sq = 0.0;
            for (row, b) in gw.iter_mut().zip(bh.iter()).take(n_h) {
                let g = dm
                    .forced_response_with(p, b)
                    .ok_or(singular(f64::INFINITY))?;
                let v = g.component_mul(&w);
                sq += v.norm_squared();
                if let Some(slot) = row.get_mut(p) {
                    *slot = v;
                }
            }
            let nrm = math::sqrt(sq);
            if !(nrm.is_finite() && nrm > 0.0) {
                return Err(singular(f64::INFINITY));
            }
            *norm = nrm;
        }

        // Column-equilibrated W G_F, column-major, row 2 j + o = output o at h_j.
        let mut cols = [[0.0_f64; MAX_ROWS]; MAX_NB];
        for (p, col) in cols.iter_mut().enumerate().take(n_b) {
            for (j, row) in gw.iter().enumerate().take(n_h) {
                col[2 * j] = row[p][0] / col_norm[p];
                col[2 * j + 1] = row[p][1] / col_norm[p];
            }
        }
        let (first_row, condition) = match first_row_pinv(cols, 2 * n_h, n_b) {
            Some(v) => v,
            None => return Err(singular(f64::INFINITY)),
        };
        if !(condition.is_finite() && condition <= MAX_CONDITION) {
            return Err(singular(condition));
        }

        // First row of G_F^+ = D (W G_F D)^+ W: scale back by D_00 and W.
        let mut g = [Vector2::<f64>::zeros(); MAX_NH];
        for (j, gj) in g.iter_mut().enumerate().take(n_h) {
            let y = Vector2::new(first_row[2 * j], first_row[2 * j + 1]);
            *gj = y.component_mul(&w) / col_norm[0];
        }

        // Fold into gain vectors.
        let c = output_matrix();
        let alpha = design.alpha();
        let mut alpha_h = [0.0_f64; MAX_NH];
        let mut kx = Vector4::zeros();
        let mut ky = Vector2::zeros();
        let mut g_sum = Vector2::zeros();
        let mut u_aff_per_e3 = 0.0;
        for (((gj, &hj), b), ah) in g
            .iter()
            .zip(h.iter())
            .zip(bh.iter())
            .zip(alpha_h.iter_mut())
            .take(n_h)
        {
            *ah = math::exp(-3.0 * design.ts * hj as f64 / design.t_clrt);
            kx -= dm.a_pow_with(b).transpose() * (c.transpose() * gj);
            ky -= gj * *ah;
            g_sum += gj;
            u_aff_per_e3 -= gj.dot(&(c * dm.unit_affine_response_with(b)));
        }
        let mut out = Self {
            n_h,
            n_b,
            preview: design.preview,
            affine: design.affine,
            h,
            alpha,
            alpha_h,
            kx,
            g,
            g_sum,
            ky,
            u_aff: 0.0,
            u_aff_per_e3,
            condition,
        };
        out.set_e3(model.e3)?;
        Ok(out)
    }

    /// Update the affine term for a new `e3 = E_3` (24) without recomputing
    /// the gains (only `u_aff` depends on `e3`, linearly). No effect on
    /// `u_aff` with the affine term off.
    ///
    /// # Errors
    /// [`PfcError::InvalidModel`] if `e3` is not finite.
    pub fn set_e3(&mut self, e3: f64) -> Result<(), PfcError> {
        if !e3.is_finite() {
            return Err(invalid_model("e3", e3, "a finite number"));
        }
        self.u_aff = if self.affine {
            self.u_aff_per_e3 * e3
        } else {
            0.0
        };
        Ok(())
    }

    /// The PFC input `u_pfc[k] = mu_0[k]` (36) (rad/s^2, the internal model's
    /// input unit), allocation-free:
    /// `kx . x + sum_j g_j . s[k+h_j] + ky . (s[k] - y_P) + u_aff`.
    ///
    /// * `x`: internal-model state `[d, theta_p, d_dot, theta_p_dot]` (20)
    ///   (realigned to the measurement, docs/model.md section 2 item 8);
    /// * `y_p`: measured output `[d, theta_p]` (m, rad), (28);
    /// * `s_now`: output command `s[k]` (m, rad);
    /// * `s_future`: `s_future[j] = s[k + h_j]` for `j < n_h` (the offsets are
    ///   [`PfcGains::coincidence_points`]); the rest is ignored. Ignored
    ///   entirely without preview, where `s[k]` is used in its place.
    #[inline]
    pub fn control(
        &self,
        x: &Vector4<f64>,
        y_p: &Vector2<f64>,
        s_now: &Vector2<f64>,
        s_future: &[Vector2<f64>; MAX_NH],
    ) -> f64 {
        let mut u = self.kx.dot(x) + self.ky.dot(&(s_now - y_p)) + self.u_aff;
        if self.preview {
            for (g, s) in self.g.iter().zip(s_future.iter()).take(self.n_h) {
                u += g.dot(s);
            }
        } else {
            u += self.g_sum.dot(s_now);
        }
        u
    }

    /// [`PfcGains::control`] for a command held constant over the horizon
    /// (`s[k+h_j] = s[k]`), the same with or without preview.
    pub fn control_constant(&self, x: &Vector4<f64>, y_p: &Vector2<f64>, s: &Vector2<f64>) -> f64 {
        self.kx.dot(x) + self.ky.dot(&(s - y_p)) + self.g_sum.dot(s) + self.u_aff
    }

    /// State gain `kx = -sum_j (C A^{h_j})^T g_j` (per m, per rad, per m/s,
    /// per rad/s, times rad/s^2).
    pub fn kx(&self) -> Vector4<f64> {
        self.kx
    }

    /// Command gains `g_j` (first row of `G_F^+` (35), per coincidence point),
    /// `n_h` entries.
    pub fn g(&self) -> &[Vector2<f64>] {
        self.g.get(..self.n_h).unwrap_or(&[])
    }

    /// `sum_j g_j`, the command gain without preview.
    pub fn g_sum(&self) -> Vector2<f64> {
        self.g_sum
    }

    /// Gain on the output error `s[k] - y_P[k]`: `ky = -sum_j alpha^{h_j} g_j`.
    pub fn ky(&self) -> Vector2<f64> {
        self.ky
    }

    /// Constant from the affine term, `u_aff = -sum_j g_j . C sum_{q=1}^{h_j}
    /// A^{q-1} E` (rad/s^2); 0 with the affine term off.
    pub fn u_aff(&self) -> f64 {
        self.u_aff
    }

    /// `d u_aff / d e3`: the law's constant per unit of `E_3` (24) (rad/s^2
    /// per m/s), whether or not the affine term is on. A disturbance `w`
    /// added to `E_3` in the prediction adds `w` times this to `u`
    /// ([`crate::pfc::OffsetFree`]).
    pub fn u_aff_per_e3(&self) -> f64 {
        self.u_aff_per_e3
    }

    /// The coincidence points `h_j` (30) in ticks, `n_h` entries.
    pub fn coincidence_points(&self) -> &[usize] {
        self.h.get(..self.n_h).unwrap_or(&[])
    }

    /// `alpha^{h_j}` (28)-(29) per coincidence point, `n_h` entries.
    pub fn alpha_h(&self) -> &[f64] {
        self.alpha_h.get(..self.n_h).unwrap_or(&[])
    }

    /// The damping factor `alpha` (29).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Number of coincidence points `n_h`.
    pub fn n_h(&self) -> usize {
        self.n_h
    }

    /// Number of basis functions `n_B`.
    pub fn n_b(&self) -> usize {
        self.n_b
    }

    /// Whether the future command is used (28) (see [`PfcDesign::preview`]).
    pub fn preview(&self) -> bool {
        self.preview
    }

    /// Condition number of the column-equilibrated `W G_F` of the solve (see
    /// [`MAX_CONDITION`]; at most that).
    pub fn condition(&self) -> f64 {
        self.condition
    }

    /// Effective state feedback for a constant command and `y_P = C x`:
    /// `u = k_eff . x + const` with `k_eff = kx - C^T ky`.
    pub fn effective_state_gain(&self) -> Vector4<f64> {
        self.kx - output_matrix().transpose() * self.ky
    }

    /// The closed-loop matrix `a + b k_eff^T` of a linear plant
    /// `x+ = a x + b u` (e.g. [`DiscreteModel::a`], [`DiscreteModel::b`], or a
    /// plant's linearization with a different `B_3`) under this law, for a
    /// constant command and `y_P = C x` (realigned internal model).
    pub fn closed_loop_matrix(&self, a: &Matrix4<f64>, b: &Vector4<f64>) -> Matrix4<f64> {
        a + b * self.effective_state_gain().transpose()
    }
}

/// The largest eigenvalue magnitude of a 4x4 matrix (per tick for a discrete
/// closed loop: below 1 is stable). `None` if the Schur iteration does not
/// converge or the matrix is not finite.
pub fn spectral_radius(m: &Matrix4<f64>) -> Option<f64> {
    let mags = eigenvalue_magnitudes(m)?;
    Some(mags[0])
}

/// Eigenvalue magnitudes of a 4x4 matrix, largest first. `None` if the Schur
/// iteration does not converge or the matrix is not finite.
pub fn eigenvalue_magnitudes(m: &Matrix4<f64>) -> Option<[f64; 4]> {
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = nalgebra::linalg::Schur::try_new(*m, f64::EPSILON, 10_000)?;
    let ev = schur.complex_eigenvalues();
    let mut mags = [0.0_f64; 4];
    for (slot, z) in mags.iter_mut().zip(ev.iter()) {
        *slot = math::sqrt(z.re * z.re + z.im * z.im);
    }
    mags.sort_unstable_by(|a, b| b.total_cmp(a));
    Some(mags)
}

fn invalid_design(field: &'static str, value: f64, expected: &'static str) -> PfcError {
    PfcError::InvalidDesign {
        field,
        value,
        expected,
    }
}

fn invalid_model(field: &'static str, value: f64, expected: &'static str) -> PfcError {
    PfcError::InvalidModel {
        field,
        value,
        expected,
    }
}

/// How many binomials `C(n, k)`, `k = 0..N_BINOMS`, the closed forms use:
/// `k = r + j + 1` with `r, j < MAX_NB` in [`DiscreteModel::forced_response`].
const N_BINOMS: usize = 2 * MAX_NB;

/// `C(n, k)` as `f64` for `k = 0..N_BINOMS` (0 for `k > n`), by the
/// recurrence `C(n, k + 1) = C(n, k) (n - k) / (k + 1)`. Every partial
/// product is an exact binomial, so this is exact while below `2^53`.
fn binoms(n: usize) -> [f64; N_BINOMS] {
    let mut out = [0.0; N_BINOMS];
    let mut b = 1.0;
    for (k, slot) in out.iter_mut().enumerate() {
        if k > n {
            break;
        }
        *slot = b;
        b = b * (n - k) as f64 / (k + 1) as f64;
    }
    out
}

fn abs(x: f64) -> f64 {
    if x < 0.0 {
        -x
    } else {
        x
    }
}

/// `floor` for `0 <= x < 2^63` without `std`.
fn floor_nonneg(x: f64) -> f64 {
    (x as u64) as f64
}

/// Round a non-negative, bounded tick count per `mode`, snapping values within
/// [`INTEGER_SNAP`] of an integer.
fn round_ticks(x: f64, mode: CoincidenceRounding) -> usize {
    let nearest = floor_nonneg(x + 0.5);
    let scale = if nearest > 1.0 { nearest } else { 1.0 };
    let value = if abs(x - nearest) <= INTEGER_SNAP * scale {
        nearest
    } else {
        match mode {
            CoincidenceRounding::Round => nearest,
            CoincidenceRounding::Floor => floor_nonneg(x),
            CoincidenceRounding::Ceil => {
                let f = floor_nonneg(x);
                if f < x {
                    f + 1.0
                } else {
                    f
                }
            }
        }
    };
    value as usize
}

/// First row of the pseudo-inverse of the `m x n` matrix stored column-major
/// in `cols` (`n <= m <= MAX_ROWS`, `n <= MAX_NB`), by Householder QR:
/// `A = Q R`, `A^+ = R^-1 Q^T`, so its first row is `(Q [z; 0])^T` with
/// `z^T` the first row of `R^-1`. Also returns the 1-norm condition number
/// `||R||_1 ||R^-1||_1`. `None` if `R` has a zero or non-finite diagonal.
// Dense triangular algebra reads best with explicit indices.
#[allow(clippy::needless_range_loop)]
fn first_row_pinv(
    mut cols: [[f64; MAX_ROWS]; MAX_NB],
    m: usize,
    n: usize,
) -> Option<([f64; MAX_ROWS], f64)> {
    if n == 0 || n > m || m > MAX_ROWS || n > MAX_NB {
        return None;
    }
    let mut vs = [[0.0_f64; MAX_ROWS]; MAX_NB];
    let mut betas = [0.0_f64; MAX_NB];
    let mut r = [[0.0_f64; MAX_NB]; MAX_NB]; // r[row][col]
                                             // Slices of the live rows `k..m` only (the rest of each array is zero
                                             // or finished), without copies; the arithmetic and its order are those
                                             // of the textbook loops.
    for k in 0..n {
        let xk = &cols[k][k..m];
        let sq = xk.iter().fold(0.0, |s, x| s + x * x);
        let nrm = math::sqrt(sq);
        if !(nrm.is_finite() && nrm > 0.0) {
            return None;
        }
        let alpha = if xk[0] > 0.0 { -nrm } else { nrm };
        let v = &mut vs[k][k..m];
        v.copy_from_slice(xk);
        v[0] -= alpha;
        let v = &*v;
        let vv = v.iter().fold(0.0, |s, e| s + e * e);
        if !(vv.is_finite() && vv > 0.0) {
            return None;
        }
        let beta = 2.0 / vv;
        for (c, col) in cols.iter_mut().enumerate().take(n).skip(k) {
            let col = &mut col[k..m];
            let dot = v.iter().zip(col.iter()).fold(0.0, |s, (a, b)| s + a * b);
            let f = beta * dot;
            for (x, a) in col.iter_mut().zip(v) {
                *x -= f * a;
            }
            r[k][c] = col[0];
        }
        betas[k] = beta;
    }

    // R^-1 by back substitution, column by column.
    let mut rinv = [[0.0_f64; MAX_NB]; MAX_NB];
    for c in 0..n {
        for i in (0..=c).rev() {
            let mut acc = if i == c { 1.0 } else { 0.0 };
            for k in (i + 1)..=c {
                acc -= r[i][k] * rinv[k][c];
            }
            let d = r[i][i];
            if !(d.is_finite() && d != 0.0) {
                return None;
            }
            rinv[i][c] = acc / d;
        }
    }
    let norm1 = |a: &[[f64; MAX_NB]; MAX_NB]| {
        let mut best = 0.0_f64;
        for c in 0..n {
            let s: f64 = a.iter().take(n).map(|row| abs(row[c])).sum();
            if s > best || s.is_nan() {
                best = s;
            }
        }
        best
    };
    let condition = norm1(&r) * norm1(&rinv);

    // y = Q [z; 0] = H_0 H_1 ... H_{n-1} [z; 0], z = first row of R^-1.
    let mut y = [0.0_f64; MAX_ROWS];
    for (slot, &z) in y.iter_mut().zip(rinv[0].iter()).take(n) {
        *slot = z;
    }
    for k in (0..n).rev() {
        let (v, y) = (&vs[k][k..m], &mut y[k..m]);
        let dot = v.iter().zip(y.iter()).fold(0.0, |s, (a, b)| s + a * b);
        let f = betas[k] * dot;
        for (yy, a) in y.iter_mut().zip(v) {
            *yy -= f * a;
        }
    }
    Some((y, condition))
}

#[cfg(test)]
mod tests;
