//! The full nonlinear model of the two-wheeled robot with an arm, eq. (5)-(10).
//!
//! `M(q) q'' + C(q, q') + G(q) = E tau + Q_friction + Q_push`, with
//! `q = [d, phi_v, theta_p, theta_a]`. The model is derived with Kane's method
//! (rolling without slip is nonholonomic); `tests/test_derivation.py` checks it
//! against an independent symbolic derivation.
//!
//! Conventions (docs/model.md, section 1):
//! - `d` (m) is the distance travelled by the axle centre, `phi_v` (rad) the
//!   yaw, `theta_p` (rad) the body pitch from vertical (positive leaning
//!   towards +d), `theta_a` (rad) the arm angle relative to the body, so that
//!   `psi = theta_p + theta_a` is the arm's absolute angle from vertical and
//!   `psi = pi/2` holds it horizontal, pointing forward.
//! - The state is `[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']`,
//!   the torque `[tau_r, tau_l, tau_a]` on the motor side of the gears.
//! - Each wheel motor acts between body and wheel, which gives the paper's `E`
//!   of eq. (9). Rotor inertia is the reflected-inertia model: a rotor adds
//!   `J n^2 (omega_joint)^2 / 2` of kinetic energy, its gyroscopic terms are
//!   neglected (they are of order `1/n`).
//! - The mass matrix has the structure of eq. (6): yaw decouples, and the
//!   `(d, theta_p, theta_a)` block is a symmetric 3x3 solved in closed form.

use crate::error::{check_finite, CoreError};
use crate::math::{self, Dual, Real};
use crate::params::RobotParams;
use nalgebra::{Matrix4, RowVector3, SMatrix, SVector, Vector3, Vector4};

/// The longest step [`check_step`] accepts (s). The body falls with a
/// time constant of about `sqrt(l / g)`, 0.1-0.2 s for robots of this kind, so
/// a fixed step of more than 0.1 s integrates no motion of the robot; it is
/// refused rather than returning numbers that look like a state.
pub const MAX_STEP: f64 = 0.1;

/// Full state `[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']`
/// (m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
pub type State = SVector<f64, 8>;
/// Motor-side torques `[tau_r, tau_l, tau_a]` (N m).
pub type Torque = Vector3<f64>;
/// Planar position `[x, y]` of the axle centre (m).
pub type Pose = nalgebra::Vector2<f64>;
/// `A = d f / d x` of the state equation `x' = f(x, tau)` (8 x 8).
pub type StateMatrix = SMatrix<f64, 8, 8>;
/// `B = d f / d tau` (8 x 3).
pub type InputMatrix = SMatrix<f64, 8, 3>;

/// External inputs besides the motor torques.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct External {
    /// Horizontal push on the body along the heading (N; positive pushes
    /// towards +d).
    pub push_force: f64,
    /// Where the push acts: distance from the axle along the body's axis (m).
    pub push_height: f64,
}

impl External {
    /// No external input.
    pub const NONE: External = External {
        push_force: 0.0,
        push_height: 0.0,
    };
}

/// Fixed-step integrators. Both are deterministic: the same inputs give
/// bit-identical outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Integrator {
    /// Classical fourth-order Runge-Kutta (default).
    #[default]
    Rk4,
    /// Semi-implicit (symplectic) Euler: velocities first, then positions
    /// with the new velocities.
    SemiImplicitEuler,
}

impl Integrator {
    /// The accepted names, as used in Python and TOML.
    pub const NAMES: &'static str = "rk4, semi_implicit_euler";

    /// Parse `"rk4"` or `"semi_implicit_euler"`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "rk4" => Some(Self::Rk4),
            "semi_implicit_euler" => Some(Self::SemiImplicitEuler),
            _ => None,
        }
    }

    /// The name of this integrator.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rk4 => "rk4",
            Self::SemiImplicitEuler => "semi_implicit_euler",
        }
    }
}

/// Trigonometric and inertial terms at one configuration, shared by the mass
/// matrix, the bias and the dynamics (each sine and cosine computed once).
pub(crate) struct Config<T> {
    pub(crate) sp: T,
    pub(crate) cp: T,
    pub(crate) sa: T,
    pub(crate) spsi: T,
    pub(crate) cpsi: T,
    pub(crate) m13: T,
    pub(crate) m14: T,
    pub(crate) m22: T,
    pub(crate) m33: T,
    pub(crate) m34: T,
    /// `d m22 / d theta_p`, `d m22 / d theta_a`.
    pub(crate) dm22_p: T,
    pub(crate) dm22_a: T,
}

/// Combinations of parameters used by the dynamics, precomputed whenever the
/// parameters (or the load) change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Consts {
    pub(crate) g: f64,
    pub(crate) r: f64,
    pub(crate) half_tread: f64,
    pub(crate) n_w: f64,
    pub(crate) n_a: f64,
    /// `m_b l_p + (m_a + m_l) L_p` (kg m); `a1 = A g`, eq. (25).
    pub(crate) a: f64,
    /// `m_a l_a + m_l l_l` (kg m); `b1 = -B g sin(psi)`, eq. (26).
    pub(crate) b: f64,
    /// `B L_p` (kg m^2).
    pub(crate) bl: f64,
    pub(crate) m11: f64,
    /// Constant part of `m13` (rotor reflection, `-2 n_w^2 J_mw / R_w`).
    pub(crate) m13c: f64,
    pub(crate) m33c: f64,
    pub(crate) m34c: f64,
    pub(crate) m44: f64,
    pub(crate) m22c: f64,
    /// Coefficients of `m22 = m22c + p sin^2 tp + q sin^2 psi + 2 L_p B sin tp sin psi`.
    pub(crate) p22: f64,
    pub(crate) q22: f64,
    pub(crate) b_w: f64,
    pub(crate) c_w: f64,
    pub(crate) b_a: f64,
    pub(crate) c_a: f64,
    pub(crate) inv_omega_c: f64,
}

impl Consts {
    fn new(p: &RobotParams) -> Self {
        let [ibx, iby, ibz] = p.body_inertia;
        let [iax, iay, iaz] = p.arm_inertia;
        let r = p.wheel_radius;
        let lt = p.tread;
        let (mb, ma, ml, mw) = (p.body_mass, p.arm_mass, p.load_mass, p.wheel_mass);
        let (lp, big_lp, la, ll) = (
            p.body_com_height,
            p.arm_joint_height,
            p.arm_com_length,
            p.load_distance,
        );
        let jw = p.wheel_rotor_inertia * p.wheel_gear_ratio * p.wheel_gear_ratio;
        let ja = p.arm_rotor_inertia * p.arm_gear_ratio * p.arm_gear_ratio;
        let a = mb * lp + (ma + ml) * big_lp;
        let b = ma * la + ml * ll;
        let m_t = mb + ma + ml + 2.0 * mw;
        let arm_pt = ma * la * la + ml * ll * ll;
        Consts {
            g: p.gravity,
            r,
            half_tread: 0.5 * lt,
            n_w: p.wheel_gear_ratio,
            n_a: p.arm_gear_ratio,
            a,
            b,
            bl: b * big_lp,
            m11: m_t + 2.0 * (p.wheel_spin_inertia + jw) / (r * r),
            m13c: -2.0 * jw / r,
            m33c: iby + iay + mb * lp * lp + (ma + ml) * big_lp * big_lp + arm_pt + 2.0 * jw,
            m34c: iay + arm_pt,
            m44: iay + arm_pt + ja,
            m22c: 2.0 * p.wheel_diametral_inertia
                + lt * lt * (0.5 * mw + (p.wheel_spin_inertia + jw) / (2.0 * r * r))
                + ibz
                + iaz,
            p22: ibx - ibz + mb * lp * lp + (ma + ml) * big_lp * big_lp,
            q22: iax - iaz + arm_pt,
            b_w: p.wheel_viscous_friction,
            c_w: p.wheel_coulomb_friction,
            b_a: p.arm_viscous_friction,
            c_a: p.arm_coulomb_friction,
            inv_omega_c: 1.0 / p.friction_smoothing_velocity,
        }
    }

    #[inline(always)]
    pub(crate) fn config<T: Real>(&self, tp: T, ta: T) -> Config<T> {
        let (sp, cp) = tp.sin_cos();
        let (sa, ca) = ta.sin_cos();
        // psi = tp + ta by the angle-sum identities: no extra sin/cos.
        let spsi = sp * ca + cp * sa;
        let cpsi = cp * ca - sp * sa;
        let two = T::cst(2.0);
        // sin(tp + psi) = sin(2 tp + ta)
        let s_tp_psi = sp * cpsi + cp * spsi;
        Config {
            m13: cp.scale(self.a) + cpsi.scale(self.b) + T::cst(self.m13c),
            m14: cpsi.scale(self.b),
            m22: T::cst(self.m22c)
                + (sp * sp).scale(self.p22)
                + (spsi * spsi).scale(self.q22)
                + (sp * spsi).scale(2.0 * self.bl),
            m33: T::cst(self.m33c) + ca.scale(2.0 * self.bl),
            m34: T::cst(self.m34c) + ca.scale(self.bl),
            dm22_p: (two * sp * cp).scale(self.p22)
                + (two * spsi * cpsi).scale(self.q22)
                + s_tp_psi.scale(2.0 * self.bl),
            dm22_a: (two * spsi * cpsi).scale(self.q22) + (sp * cpsi).scale(2.0 * self.bl),
            sp,
            cp,
            sa,
            spsi,
            cpsi,
        }
    }

    /// Coriolis and centrifugal terms `C(q, q')`, eq. (7), including the two
    /// nonholonomic terms `-s phi'^2` (d row) and `+s v phi'` (yaw row).
    #[inline(always)]
    pub(crate) fn coriolis<T: Real>(&self, k: &Config<T>, qd: [T; 4]) -> [T; 4] {
        let [v, wphi, wp, wa] = qd;
        let wpsi = wp + wa;
        let s = k.sp.scale(self.a) + k.spsi.scale(self.b);
        let half = T::cst(0.5);
        let c1 = -(k.sp * wp * wp).scale(self.a)
            - (k.spsi * wpsi * wpsi).scale(self.b)
            - s * wphi * wphi;
        let c2 = (k.dm22_p * wp + k.dm22_a * wa) * wphi + s * v * wphi;
        let c3 = -(k.sa * (T::cst(2.0) * wp * wa + wa * wa)).scale(self.bl)
            - half * k.dm22_p * wphi * wphi;
        let c4 = (k.sa * wp * wp).scale(self.bl) - half * k.dm22_a * wphi * wphi;
        [c1, c2, c3, c4]
    }

    /// Gravity `G(q)`, eq. (8): `G3 = -a1 sin tp + b1`, `G4 = b1`.
    #[inline(always)]
    pub(crate) fn gravity<T: Real>(&self, k: &Config<T>) -> [T; 4] {
        let b1 = -k.spsi.scale(self.b * self.g);
        [
            T::cst(0.0),
            T::cst(0.0),
            -k.sp.scale(self.a * self.g) + b1,
            b1,
        ]
    }

    /// Generalized forces: motors (E tau, eq. 9), friction and the push.
    #[inline(always)]
    fn forces<T: Real>(&self, k: &Config<T>, qd: [T; 4], tau: [T; 3], ext: &External) -> [T; 4] {
        let [v, wphi, wp, wa] = qd;
        let inv_r = 1.0 / self.r;
        // Wheel spin relative to the body, right and left (rad/s).
        let w_fwd = v.scale(inv_r) - wp;
        let w_turn = wphi.scale(self.half_tread * inv_r);
        let (wr, wl) = (w_fwd + w_turn, w_fwd - w_turn);
        // Without Coulomb friction (the default) the tanh is skipped: it
        // would be multiplied by zero. With `b >= 0` (validated) the result
        // is bit-identical, signs of zeros included: `w b` and
        // `tanh(w / omega_c) 0` are zeros of the same sign.
        let fric = |w: T, b: f64, c: f64| -> T {
            if c == 0.0 {
                -w.scale(b)
            } else {
                -(w.scale(b) + (w.scale(self.inv_omega_c)).tanh().scale(c))
            }
        };
        // Axle torques on each wheel: gear-amplified motor torque plus friction.
        let tr = tau[0].scale(self.n_w) + fric(wr, self.b_w, self.c_w);
        let tl = tau[1].scale(self.n_w) + fric(wl, self.b_w, self.c_w);
        let sum = tr + tl;
        let push = T::cst(ext.push_force);
        [
            sum.scale(inv_r) + push,
            (tr - tl).scale(self.half_tread * inv_r),
            -sum + push * k.cp.scale(ext.push_height),
            tau[2].scale(self.n_a) + fric(wa, self.b_a, self.c_a),
        ]
    }

    /// Accelerations `q''` from the state and the inputs.
    #[inline(always)]
    fn accel<T: Real>(&self, x: [T; 8], tau: [T; 3], ext: &External) -> [T; 4] {
        let k = self.config(x[2], x[3]);
        let qd = [x[4], x[5], x[6], x[7]];
        let c = self.coriolis(&k, qd);
        let g = self.gravity(&k);
        let f = self.forces(&k, qd, tau, ext);
        let r = [
            f[0] - c[0] - g[0],
            f[1] - c[1] - g[1],
            f[2] - c[2] - g[2],
            f[3] - c[3] - g[3],
        ];
        // Yaw decouples (m12 = m23 = m24 = 0); the (d, theta_p, theta_a) block
        // [[a b c] [b d e] [c e f]] is solved with its adjugate. It is the
        // kinetic-energy matrix of bodies with positive masses and inertias,
        // hence positive definite: the determinant is > 0 for every valid
        // parameter set and configuration.
        let (a, b, cc, d, e, ff) = (
            T::cst(self.m11),
            k.m13,
            k.m14,
            k.m33,
            k.m34,
            T::cst(self.m44),
        );
        let (adj, inv_det) = sym3_adjugate([a, b, cc, d, e, ff]);
        let [d_dd, p_dd, a_dd] = sym3_solve(adj, inv_det, [r[0], r[2], r[3]]);
        [d_dd, r[1] / k.m22, p_dd, a_dd]
    }
}

/// Rows 3 (pitch) and 4 (arm) of the model terms at one state, as the
/// reaction torque observers (41)-(42) use them ([`Plant::pitch_arm_rows`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PitchArmRows {
    /// `(M(q) q')_3`, `(M(q) q')_4`: the generalized momenta (N m s).
    pub momentum: [f64; 2],
    /// `C_3`, `C_4` of eq. (7) (N m).
    pub coriolis: [f64; 2],
    /// Generalized friction forces, rows 3 and 4 of [`Plant::friction`] (N m).
    pub friction: [f64; 2],
    /// `(M'(q) q')_3`, `(M'(q) q')_4`, the rate of the inertia matrix along
    /// the motion, exact (N m).
    pub inertia_rate: [f64; 2],
    /// `sin(theta_p)` (-).
    pub sin_theta_p: f64,
}

/// The robot: parameters and the dynamics evaluated from them.
///
/// ```
/// use twmr_core::plant::{Plant, State, Torque, External, Integrator};
/// use twmr_core::params::RobotParams;
///
/// let plant = Plant::new(RobotParams::default())?;
/// let (x0, tau0) = plant.equilibrium(None, core::f64::consts::FRAC_PI_2)?;
/// // Balanced with the arm horizontal: the state does not move.
/// let x1 = plant.step(&x0, &tau0, &External::NONE, 1e-3, Integrator::Rk4);
/// assert!((x1 - x0).norm() < 1e-12);
/// // The 3 kg load held forward makes the body lean back by 18.7 degrees.
/// assert!((x0[2].to_degrees() + 18.66).abs() < 0.01);
/// # Ok::<(), twmr_core::CoreError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    params: RobotParams,
    k: Consts,
}

#[inline(always)]
fn split(x: &State) -> [f64; 8] {
    [x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]]
}

impl Plant {
    /// A plant with validated parameters.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first invalid field.
    pub fn new(params: RobotParams) -> Result<Self, CoreError> {
        params.validate()?;
        Ok(Self {
            params,
            k: Consts::new(&params),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// The precomputed model constants (for the contact model, `crate::slip`).
    pub(crate) fn consts(&self) -> &Consts {
        &self.k
    }

    /// Change the load mass (kg) during a run; the state is kept as it is.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] if `load_mass` is negative or not finite.
    pub fn set_load_mass(&mut self, load_mass: f64) -> Result<(), CoreError> {
        let mut p = self.params;
        p.load_mass = load_mass;
        p.validate()?;
        self.params = p;
        self.k = Consts::new(&p);
        Ok(())
    }

    /// `a1 = (m_b l_p + (m_a + m_l) L_p) g` (N m), eq. (25).
    pub fn a1(&self) -> f64 {
        self.k.a * self.k.g
    }

    /// `b1 = -(m_a l_a + m_l l_l) g sin(theta_p + theta_a)` (N m), eq. (26).
    pub fn b1(&self, theta_p: f64, theta_a: f64) -> f64 {
        -self.k.b * self.k.g * math::sin(theta_p + theta_a)
    }

    /// The input matrix `E` of eq. (9), mapping motor torques to generalized
    /// forces.
    pub fn input_matrix(&self) -> SMatrix<f64, 4, 3> {
        let (n, r, h) = (self.k.n_w, self.k.r, self.k.half_tread);
        // Rows d, phi_v, theta_p, theta_a; columns tau_r, tau_l, tau_a.
        SMatrix::<f64, 4, 3>::from_rows(&[
            RowVector3::new(n / r, n / r, 0.0),
            RowVector3::new(h * n / r, -h * n / r, 0.0),
            RowVector3::new(-n, -n, 0.0),
            RowVector3::new(0.0, 0.0, self.k.n_a),
        ])
    }

    /// The inertia matrix `M(q)` of eq. (6) (SI units; row/column `d` in kg).
    pub fn mass_matrix(&self, q: &Vector4<f64>) -> Matrix4<f64> {
        let k = self.k.config(q[2], q[3]);
        Matrix4::new(
            self.k.m11, 0.0, k.m13, k.m14, //
            0.0, k.m22, 0.0, 0.0, //
            k.m13, 0.0, k.m33, k.m34, //
            k.m14, 0.0, k.m34, self.k.m44,
        )
    }

    /// Coriolis, centrifugal and nonholonomic terms `C(q, q')`, eq. (7).
    pub fn coriolis(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vector4<f64> {
        let k = self.k.config(q[2], q[3]);
        Vector4::from(self.k.coriolis(&k, [qd[0], qd[1], qd[2], qd[3]]))
    }

    /// Gravity terms `G(q)`, eq. (8).
    pub fn gravity(&self, q: &Vector4<f64>) -> Vector4<f64> {
        let k = self.k.config(q[2], q[3]);
        Vector4::from(self.k.gravity(&k))
    }

    /// `C(q, q') + G(q)`.
    pub fn bias(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vector4<f64> {
        self.coriolis(q, qd) + self.gravity(q)
    }

    /// Generalized friction forces at the wheel axles and the arm joint
    /// (they enter on the right-hand side of eq. 5).
    pub fn friction(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vector4<f64> {
        let k = self.k.config(q[2], q[3]);
        let qd = [qd[0], qd[1], qd[2], qd[3]];
        Vector4::from(self.k.forces(&k, qd, [0.0; 3], &External::NONE))
    }

    /// Rows 3 and 4 (pitch and arm) of the terms the reaction torque
    /// observers (41)-(42) need, from one evaluation of the configuration
    /// (two `sin_cos` in all, where [`Plant::mass_matrix`],
    /// [`Plant::coriolis`] and [`Plant::friction`] take two each). Each
    /// entry is bit-identical to the same row of those functions;
    /// `inertia_rate` is `M'(q) q'` in closed form.
    #[inline]
    pub fn pitch_arm_rows(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> PitchArmRows {
        let c = &self.k;
        let k = c.config(q[2], q[3]);
        let qd = [qd[0], qd[1], qd[2], qd[3]];
        let [v, _, wp, wa] = qd;
        let cor = c.coriolis(&k, qd);
        let fric = c.forces(&k, qd, [0.0; 3], &External::NONE);
        // Rows of M(q) q' in the order of `mass_matrix(q) . q'` (the zero
        // entries m32 = m42 = 0 left out: adding `0 * phi_v'` changes nothing).
        let p3 = k.m13 * v + k.m33 * wp + k.m34 * wa;
        let p4 = k.m14 * v + k.m34 * wp + c.m44 * wa;
        // M' = dM/dtheta_p theta_p' + dM/dtheta_a theta_a'; only m13, m14, m33,
        // m34 of rows 3 and 4 depend on the configuration.
        let wpsi = wp + wa;
        let dm13 = -(c.a * k.sp * wp) - c.b * k.spsi * wpsi;
        let dm14 = -(c.b * k.spsi * wpsi);
        let dm34 = -(c.bl * k.sa * wa);
        let dm33 = 2.0 * dm34;
        PitchArmRows {
            momentum: [p3, p4],
            coriolis: [cor[2], cor[3]],
            friction: [fric[2], fric[3]],
            inertia_rate: [dm13 * v + dm33 * wp + dm34 * wa, dm14 * v + dm34 * wp],
            sin_theta_p: k.sp,
        }
    }

    /// The state derivative `x' = [q', q'']`.
    pub fn dynamics(&self, x: &State, tau: &Torque, ext: &External) -> State {
        let qdd = self.k.accel(split(x), [tau[0], tau[1], tau[2]], ext);
        State::from([x[4], x[5], x[6], x[7], qdd[0], qdd[1], qdd[2], qdd[3]])
    }

    integration_methods!(State, 8);

    /// Kinetic plus potential energy (J); the potential is zero with every
    /// centre of gravity at axle height.
    pub fn energy(&self, x: &State) -> f64 {
        let q = Vector4::new(x[0], x[1], x[2], x[3]);
        let qd = Vector4::new(x[4], x[5], x[6], x[7]);
        let k = self.k.config(q[2], q[3]);
        let kinetic = 0.5 * qd.dot(&(self.mass_matrix(&q) * qd));
        kinetic + self.k.g * (self.k.a * k.cp + self.k.b * k.cpsi)
    }

    /// The balanced posture at rest for a load (kg; `None`: the plant's) with
    /// the arm held at absolute angle `arm_angle` (rad; `pi/2`: horizontal),
    /// and the motor torques that hold it.
    ///
    /// Balance needs `G3 = 0`: `sin(theta_p) = b1 / a1` (eq. 25-26,
    /// docs/model.md section 2 item 1); the load held forward makes the body lean
    /// back. The arm motor holds `n_a tau_a = b1`; the wheels need no torque.
    ///
    /// # Errors
    /// [`CoreError::NoEquilibrium`] if `|b1 / a1| > 1`;
    /// [`CoreError::InvalidParameter`] for a negative load;
    /// [`CoreError::NonFinite`] for a non-finite arm angle.
    pub fn equilibrium(
        &self,
        load_mass: Option<f64>,
        arm_angle: f64,
    ) -> Result<(State, Torque), CoreError> {
        check_finite("arm_angle", &[arm_angle])?;
        let mut plant = self.clone();
        if let Some(m) = load_mass {
            plant.set_load_mass(m)?;
        }
        let b1 = -plant.k.b * plant.k.g * math::sin(arm_angle);
        let ratio = b1 / plant.a1();
        if ratio.abs() > 1.0 {
            return Err(CoreError::NoEquilibrium {
                load_mass: plant.params.load_mass,
                arm_angle,
                ratio: ratio.abs(),
            });
        }
        let tp = math::asin(ratio);
        let x = State::from([0.0, 0.0, tp, arm_angle - tp, 0.0, 0.0, 0.0, 0.0]);
        Ok((x, Torque::new(0.0, 0.0, b1 / plant.k.n_a)))
    }

    /// Linearization `x' ~ A (x - x0) + B (tau - tau0) + f(x0, tau0)` about any
    /// state and torque, by exact forward-mode differentiation (dual numbers)
    /// of the same dynamics code; no finite differences.
    pub fn linearize(&self, x0: &State, tau0: &Torque) -> (StateMatrix, InputMatrix) {
        let mut a = StateMatrix::zeros();
        let mut b = InputMatrix::zeros();
        for i in 0..4 {
            a[(i, i + 4)] = 1.0;
        }
        for j in 0..11 {
            let seed = |i: usize, v: f64| Dual::new(v, if i == j { 1.0 } else { 0.0 });
            let mut xs = [Dual::default(); 8];
            for (i, xi) in xs.iter_mut().enumerate() {
                *xi = seed(i, x0[i]);
            }
            let ts = [seed(8, tau0[0]), seed(9, tau0[1]), seed(10, tau0[2])];
            let qdd = self.k.accel(xs, ts, &External::NONE);
            for (i, v) in qdd.iter().enumerate() {
                if j < 8 {
                    a[(4 + i, j)] = v.du;
                } else {
                    b[(4 + i, j - 8)] = v.du;
                }
            }
        }
        (a, b)
    }
}

/// The inverse of a symmetric 3x3 matrix `[[a b c] [b d e] [c e f]]` by
/// its adjugate (the plants' `(d, theta_p, theta_a)` blocks, positive
/// definite): the cofactors `[c11, c12, c13, c22, c23, c33]` and `1 / det`.
#[inline(always)]
pub(crate) fn sym3_adjugate<T: Real>([a, b, c, d, e, f]: [T; 6]) -> ([T; 6], T) {
    let c11 = d * f - e * e;
    let c12 = c * e - b * f;
    let c13 = b * e - c * d;
    let adj = [c11, c12, c13, a * f - c * c, b * c - a * e, a * d - b * b];
    (adj, T::cst(1.0) / (a * c11 + b * c12 + c * c13))
}

/// The solution `x` of `M x = r` from [`sym3_adjugate`]'s `(adj, inv_det)`.
#[inline(always)]
pub(crate) fn sym3_solve<T: Real>(
    [c11, c12, c13, c22, c23, c33]: [T; 6],
    inv_det: T,
    [r1, r2, r3]: [T; 3],
) -> [T; 3] {
    [
        (c11 * r1 + c12 * r2 + c13 * r3) * inv_det,
        (c12 * r1 + c22 * r2 + c23 * r3) * inv_det,
        (c13 * r1 + c23 * r2 + c33 * r3) * inv_det,
    ]
}

/// The integration methods of a plant (`step`, `step_with_pose`), written
/// once for the rolling [`Plant`] and the
/// [`crate::slip::SlipPlant`]: the plant has
/// `dynamics(&self, &$state, &Torque, &External) -> $state`, and its state
/// of `$n` entries is positions then rates (the rates start at `$n / 2`,
/// `d'` first).
macro_rules! integration_methods {
    ($state:ty, $n:literal) => {
        /// One fixed step of length `dt` (s), torques and external input
        /// held.
        ///
        /// Nothing is checked here (this is the simulator's inner loop):
        /// check untrusted input with [`crate::plant::check_step`] first.
        pub fn step(
            &self,
            x: &$state,
            tau: &Torque,
            ext: &External,
            dt: f64,
            method: Integrator,
        ) -> $state {
            crate::plant::step::<$n, { $n / 2 }>(x, dt, method, |s| self.dynamics(s, tau, ext))
        }

        /// One step of the state together with the planar position of the
        /// axle centre, `x' = v cos(phi_v)`, `y' = v sin(phi_v)`, integrated
        /// with the same method.
        pub fn step_with_pose(
            &self,
            x: &$state,
            pose: &Pose,
            tau: &Torque,
            ext: &External,
            dt: f64,
            method: Integrator,
        ) -> ($state, Pose) {
            crate::plant::step_with_pose(
                x,
                pose,
                dt,
                method,
                $n / 2,
                |s| self.dynamics(s, tau, ext),
                |s| self.step(s, tau, ext, dt, method),
            )
        }
    };
}
pub(crate) use integration_methods;
/// One step of `dt` (s) of `x' = f(x)` for a state of `N = 2 H` entries,
/// `H` positions then their rates: RK4, or semi-implicit Euler (rates
/// first, positions from the new rates). The one integrator of
/// [`Plant::step`] and the slip model's.
pub(crate) fn step<const N: usize, const H: usize>(
    x: &nalgebra::SVector<f64, N>,
    dt: f64,
    method: Integrator,
    f: impl Fn(&nalgebra::SVector<f64, N>) -> nalgebra::SVector<f64, N>,
) -> nalgebra::SVector<f64, N> {
    match method {
        Integrator::Rk4 => {
            let k1 = f(x);
            let k2 = f(&(x + k1 * (0.5 * dt)));
            let k3 = f(&(x + k2 * (0.5 * dt)));
            let k4 = f(&(x + k3 * dt));
            x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
        }
        Integrator::SemiImplicitEuler => {
            let xd = f(x);
            let mut out = *x;
            for i in 0..H {
                out[H + i] = x[H + i] + dt * xd[H + i];
                out[i] = x[i] + dt * out[H + i];
            }
            out
        }
    }
}

/// The checks of a step's inputs (of [`Plant::step`] and
/// [`crate::slip::SlipPlant::step`], which check nothing): a finite state
/// `x` (either plant's), torque and push, and `0 < dt <= MAX_STEP`.
///
/// # Errors
/// [`CoreError::NonFinite`] for a non-finite state, torque or push;
/// [`CoreError::InvalidArgument`] for `dt` not finite, > 0 and <=
/// [`MAX_STEP`].
pub fn check_step(x: &[f64], tau: &Torque, ext: &External, dt: f64) -> Result<(), CoreError> {
    check_finite("state", x)?;
    check_finite("tau", tau.as_slice())?;
    check_finite("push", &[ext.push_force, ext.push_height])?;
    if !(dt.is_finite() && dt > 0.0 && dt <= MAX_STEP) {
        return Err(CoreError::InvalidArgument {
            name: "dt",
            value: dt,
            expected: "a finite step > 0 s and <= 0.1 s (twmr_core::plant::MAX_STEP)",
        });
    }
    Ok(())
}

/// Check the result of a step (of either plant): every entry finite.
///
/// # Errors
/// [`CoreError::NonFiniteResult`] naming `"state"` and the first non-finite
/// entry: finite inputs that [`check_step`] accepts can still overflow the
/// model (a torque of 1e308 N m), and a non-finite state must not pass as a
/// result.
pub fn check_result(x: &[f64]) -> Result<(), CoreError> {
    match x.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(CoreError::NonFiniteResult {
            name: "state",
            index,
            value: x[index],
        }),
    }
}

/// One step of `dt` (s) of a state `x` whose entry `v` is the forward speed
/// `d'` and entry 1 the yaw `phi_v`, with the planar position of the axle
/// centre carried along (`x' = d' cos phi_v`, `y' = d' sin phi_v`): RK4 on
/// `f` (the pose with the same stages), or `euler` and the pose from the
/// new state. The one integrator of [`Plant::step_with_pose`] and the slip
/// model's.
pub(crate) fn step_with_pose<const N: usize>(
    x: &nalgebra::SVector<f64, N>,
    pose: &Pose,
    dt: f64,
    method: Integrator,
    v: usize,
    f: impl Fn(&nalgebra::SVector<f64, N>) -> nalgebra::SVector<f64, N>,
    euler: impl Fn(&nalgebra::SVector<f64, N>) -> nalgebra::SVector<f64, N>,
) -> (nalgebra::SVector<f64, N>, Pose) {
    let planar = |s: &nalgebra::SVector<f64, N>| {
        let (sphi, cphi) = math::sin_cos(s[1]);
        Pose::new(s[v] * cphi, s[v] * sphi)
    };
    match method {
        Integrator::Rk4 => {
            let k1 = f(x);
            let x2 = x + k1 * (0.5 * dt);
            let k2 = f(&x2);
            let x3 = x + k2 * (0.5 * dt);
            let k3 = f(&x3);
            let x4 = x + k3 * dt;
            let k4 = f(&x4);
            let xn = x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
            let p = planar(x) + (planar(&x2) + planar(&x3)) * 2.0 + planar(&x4);
            (xn, pose + p * (dt / 6.0))
        }
        Integrator::SemiImplicitEuler => {
            let xn = euler(x);
            (xn, pose + planar(&xn) * dt)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::FRAC_PI_2;

    fn plant() -> Plant {
        Plant::new(RobotParams::default()).unwrap()
    }

    #[test]
    fn reference_numbers_match_the_design_notes() {
        // docs/model.md section 4: a1 = 49.05, b1 = -15.70 (arm horizontal, 3 kg),
        // nominal inertias at theta_p = 0, theta_a = 90 deg.
        let p = plant();
        assert!((p.a1() - 49.05).abs() < 1e-12);
        assert!((p.b1(0.0, FRAC_PI_2) + 15.696).abs() < 1e-9);
        let m = p.mass_matrix(&Vector4::new(0.0, 0.0, 0.0, FRAC_PI_2));
        assert!((m[(0, 0)] - 18.0).abs() < 1e-12);
        assert!((m[(2, 0)] - 5.0).abs() < 1e-12);
        assert!((m[(2, 2)] - 2.765).abs() < 1e-12);
        assert!((m[(3, 3)] - 0.59).abs() < 1e-12);
    }

    #[test]
    fn accelerations_solve_the_equation_of_motion() {
        // M q'' + C + G = E tau + friction must hold for the returned q''.
        let params = RobotParams {
            wheel_viscous_friction: 0.3,
            arm_coulomb_friction: 0.2,
            wheel_rotor_inertia: 1e-5,
            ..Default::default()
        };
        let p = Plant::new(params).unwrap();
        let x = State::from([0.3, 1.0, 0.4, -0.7, 1.2, -0.8, 2.0, 3.0]);
        let tau = Torque::new(0.5, -0.2, 0.7);
        let xd = p.dynamics(&x, &tau, &External::NONE);
        let q = Vector4::new(x[0], x[1], x[2], x[3]);
        let qd = Vector4::new(x[4], x[5], x[6], x[7]);
        let qdd = Vector4::new(xd[4], xd[5], xd[6], xd[7]);
        let lhs = p.mass_matrix(&q) * qdd + p.bias(&q, &qd);
        let rhs = p.input_matrix() * tau + p.friction(&q, &qd);
        assert!((lhs - rhs).norm() < 1e-12 * rhs.norm().max(1.0));
    }

    #[test]
    fn linearization_matches_central_differences() {
        let p = plant();
        let x = State::from([0.1, 0.2, 0.3, 1.1, 0.5, 0.4, -0.6, 0.9]);
        let tau = Torque::new(0.3, 0.1, -0.4);
        let (a, b) = p.linearize(&x, &tau);
        let h = 1e-6;
        for j in 0..8 {
            let mut e = State::zeros();
            e[j] = h;
            let fd = (p.dynamics(&(x + e), &tau, &External::NONE)
                - p.dynamics(&(x - e), &tau, &External::NONE))
                / (2.0 * h);
            assert!((fd - a.column(j)).norm() < 1e-6, "column {j}");
        }
        for j in 0..3 {
            let mut e = Torque::zeros();
            e[j] = h;
            let fd = (p.dynamics(&x, &(tau + e), &External::NONE)
                - p.dynamics(&x, &(tau - e), &External::NONE))
                / (2.0 * h);
            assert!((fd - b.column(j)).norm() < 1e-6, "input {j}");
        }
    }

    #[test]
    fn pitch_arm_rows_match_the_full_terms() {
        let params = RobotParams {
            wheel_viscous_friction: 0.3,
            wheel_coulomb_friction: 0.1,
            arm_coulomb_friction: 0.2,
            wheel_rotor_inertia: 1e-5,
            ..Default::default()
        };
        for p in [plant(), Plant::new(params).unwrap()] {
            for (x, w) in [
                ([0.3, 1.0, 0.4, -0.7], [1.2, -0.8, 2.0, 3.0]),
                ([0.0, 0.0, -0.33, 1.9], [0.5, 0.0, -0.1, 0.1]),
                ([0.0, 0.0, 0.0, 1.5], [0.0; 4]),
            ] {
                let (q, qd) = (Vector4::from(x), Vector4::from(w));
                let rows = p.pitch_arm_rows(&q, &qd);
                let m = p.mass_matrix(&q);
                let mq = m * qd;
                let (c, f) = (p.coriolis(&q, &qd), p.friction(&q, &qd));
                assert_eq!(rows.momentum, [mq[2], mq[3]]);
                assert_eq!(rows.coriolis, [c[2], c[3]]);
                assert_eq!(rows.friction, [f[2], f[3]]);
                assert_eq!(rows.sin_theta_p, q[2].sin());
                // M' q' against a central difference of M along q'.
                let h = 1e-6;
                let dm = (p.mass_matrix(&(q + qd * h)) - p.mass_matrix(&(q - qd * h))) / (2.0 * h);
                let r = dm * qd;
                for (got, want) in rows.inertia_rate.iter().zip([r[2], r[3]]) {
                    assert!(
                        (got - want).abs() < 1e-8 * want.abs().max(1.0),
                        "{got} {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn integrators_are_deterministic() {
        let p = plant();
        let x = State::from([0.0, 0.0, 0.2, 1.0, 0.1, 0.0, 0.3, 0.0]);
        let tau = Torque::new(0.1, 0.2, 0.0);
        for m in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
            let a = p.step(&x, &tau, &External::NONE, 1e-3, m);
            let b = p.step(&x, &tau, &External::NONE, 1e-3, m);
            assert_eq!(a.as_slice(), b.as_slice());
            assert_eq!(Integrator::from_name(m.name()), Some(m));
        }
    }

    #[test]
    fn no_equilibrium_for_an_impossible_load() {
        // A 30 kg load 2 m out: B = 60.4 kg m against A = 18.5 kg m, so
        // |b1 / a1| = 3.3 and no lean can balance it.
        let params = RobotParams {
            load_distance: 2.0,
            ..Default::default()
        };
        let p = Plant::new(params).unwrap();
        let e = p.equilibrium(Some(30.0), FRAC_PI_2).unwrap_err();
        assert!(matches!(e, CoreError::NoEquilibrium { .. }));
    }
}
