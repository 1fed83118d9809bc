//! An optional wheel-ground contact model with slip: each wheel's spin is a
//! free degree of freedom, and the ground pushes on each tyre with a
//! regularized Coulomb friction force.
//!
//! [`crate::plant::Plant`] assumes rolling without slip (the paper's model,
//! eq. 1-10): the wheel spin is tied to the axle motion and the ground
//! supplies whatever horizontal force that takes. Here the ground force is
//! bounded by friction instead, so the wheels can spin (at a torque step on
//! a slippery floor) and wheel-encoder odometry can disagree with the true
//! motion. Nothing here changes the rolling plant: the simulator uses this
//! model only when [`crate::sim::SimConfig::contact`] asks for it.
//!
//! # Model (docs/mujoco.md, "twmr's slip model")
//!
//! Coordinates `[d, phi_v, theta_p, theta_a, alpha_r, alpha_l]` and their
//! rates ([`SlipState`], 12 entries): `d` (m) the distance travelled by the
//! axle centre along the heading, `phi_v`, `theta_p`, `theta_a` (rad) as in
//! the rolling model, `alpha_r`, `alpha_l` (rad) each wheel's angle relative
//! to the body (what a wheel encoder reads). The absolute spin rate of a
//! wheel is `omega_i = alpha_i' + theta_p'`. What stays a constraint: the
//! axle at height `R_w` (both wheels on the floor) and no sideways sliding,
//! so the nonholonomic terms of eq. (7) are kept.
//!
//! Kinetic energy: the rolling model's, with the wheel spin taken out of the
//! constraint,
//! `T = T_chassis(q, q') + sum_i [I_ws omega_i^2 / 2 + J_w (omega_i - theta_p')^2 / 2]`
//! (`J_w = n_w^2 J_mw`, the reflected rotor inertia). `T_chassis` has the
//! mass matrix of eq. (6) with `m11 = m_t` (no `2 (I_ws + J_w) / R_w^2`),
//! `m13 = A cos(theta_p) + B cos(psi)` (no rotor term), `m22` without the
//! wheels' spin `L_t^2 (I_ws + J_w) / (2 R_w^2)`, `m33` unchanged (it
//! already holds the rotors' `2 J_w`). In absolute spin coordinates the
//! wheels' rows are `I_w omega_i' - J_w theta_p'' = T_i - R_w F_i` with
//! `I_w = I_ws + J_w`, `T_i` the axle torque (gear-amplified motor torque
//! plus axle friction, between body and wheel: `-T_i` on the pitch row, as
//! eq. 9) and `F_i` (N) the ground's force on tyre `i` along the heading.
//! Eliminating `omega_i'` (a Schur complement) leaves a 3x3 system in
//! `(d, theta_p, theta_a)`:
//! `m33 -> m33 - 2 J_w^2 / I_w`, pitch right-hand side
//! `+ J_w / I_w (T_r + T_l - R_w (F_r + F_l))`; the contact forces enter the
//! `d` row as `F_r + F_l` and the yaw row as `L_t / 2 (F_r - F_l)`.
//!
//! Friction: the contact point of wheel `i` moves along the heading at the
//! slip velocity `s_i = d' +/- (L_t / 2) phi_v' - R_w omega_i` (m/s; `+`
//! right). The ground's force is the regularized Coulomb law
//! `F_i = -mu N_i s_i / sqrt(s_i^2 + v_s^2)`, so `|F_i| < mu N_i` always
//! and `F_i -> -mu N_i sign(s_i)` for `|s_i| >> v_s`; `v_s` is
//! [`SlipContact::slip_velocity`] (m/s). This is not in the paper.
//!
//! Normal load: from the vertical momentum balance of the whole robot, the
//! axle height being fixed,
//! `N = m_t g + m_t z_G'' = m_t g - A (sin(theta_p) theta_p'' + cos(theta_p) theta_p'^2)
//!  - B (sin(psi) psi'' + cos(psi) psi'^2)` (N), with `A`, `B` of eq. (25)-(26).
//! It depends on the accelerations, which depend on the friction forces,
//! which are proportional to `N`: the accelerations are affine in `N`,
//! `q'' = y + z c N`, so `N = (N_0 + n . y) / (1 - c n . z)` in closed form
//! (no iteration). Each wheel carries `N / 2`: the roll moment balance (the
//! load transfer in a turn) is not modelled, as twmr has no roll degree of
//! freedom. If `N` comes out negative (the robot would leave the floor) it is
//! set to zero: no traction, a state outside the model (reported by
//! [`ContactForces::normal`]).
//!
//! Stiffness: for `|s| << v_s` the law is a viscous one, `F = -mu N s / v_s`,
//! and the slip decays at a rate `lambda` of order `mu N / v_s (1 / m + R_w^2 / (2 I_w))`
//! (1/s). An explicit integrator needs `lambda dt` well below 2 in closed
//! loop (1 with RK4: [`SlipPlant::max_stiff_step`], [`SlipPlant::stiffness`];
//! the simulator refuses larger steps).

use crate::error::CoreError;
use crate::math;
use crate::params::RobotParams;
use crate::plant::{sym3_adjugate, sym3_solve, External, Integrator, Plant, Pose, State, Torque};
use nalgebra::SVector;

/// State of the slip model `[d, phi_v, theta_p, theta_a, alpha_r, alpha_l,
/// d', phi_v', theta_p', theta_a', alpha_r', alpha_l']` (m, rad, ..., m/s,
/// rad/s, ...); `alpha_i` is wheel `i`'s angle relative to the body.
pub type SlipState = SVector<f64, 12>;

/// Wheel-ground friction settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipContact {
    /// Coulomb friction coefficient `mu` between tyre and floor (-): rubber
    /// on a dry floor about 1, wet 0.5, ice 0.1.
    pub friction: f64,
    /// Regularization velocity `v_s` of the friction law (m/s): below it the
    /// force grows linearly with the slip velocity (a tyre's creep). Smaller
    /// is closer to ideal Coulomb friction and stiffer to integrate. Wheel
    /// encoders count the creep as travel: for runs on encoder odometry use
    /// 0.01 m/s (with a 25 us step), where the closed loop has converged in
    /// `v_s` (docs/mujoco.md); the default's creep makes a controller on
    /// odometry look worse than it is.
    pub slip_velocity: f64,
}

impl SlipContact {
    /// The default regularization velocity (m/s): stable with RK4 at the
    /// default 0.25 ms step up to `mu` of about 2.5 on the reference robot.
    pub const DEFAULT_SLIP_VELOCITY: f64 = 0.1;

    /// A contact with friction coefficient `friction` and the default
    /// regularization velocity.
    pub fn new(friction: f64) -> Self {
        Self {
            friction,
            slip_velocity: Self::DEFAULT_SLIP_VELOCITY,
        }
    }

    /// Check the settings.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for a friction that is negative or not
    /// finite, or a slip velocity that is not finite and > 0.
    pub fn validate(&self) -> Result<(), CoreError> {
        crate::error::ensure(
            "friction",
            self.friction,
            self.friction >= 0.0,
            "a finite friction coefficient >= 0",
        )?;
        crate::error::ensure(
            "slip_velocity",
            self.slip_velocity,
            self.slip_velocity > 0.0,
            "a finite regularization velocity > 0 m/s",
        )
    }
}

/// The contact forces at one state (what [`SlipPlant::contact`] returns).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForces {
    /// Normal load on each wheel, right and left (N); zero when the model
    /// says the robot would leave the floor.
    pub normal: [f64; 2],
    /// Ground force on each tyre along the heading, right and left (N).
    pub traction: [f64; 2],
    /// Slip velocity of each contact point, right and left (m/s).
    pub slip: [f64; 2],
}

/// The robot with the wheel-ground contact model (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SlipPlant {
    plant: Plant,
    contact: SlipContact,
    /// `I_w = I_ws + n_w^2 J_mw` (kg m^2).
    iw: f64,
    /// `J_w = n_w^2 J_mw` (kg m^2).
    jw: f64,
    /// Total mass `m_t` (kg).
    m_t: f64,
    /// The wheels' spin share of the rolling model's `m22`,
    /// `L_t^2 (I_ws + J_w) / (2 R_w^2)` (kg m^2).
    m22_spin: f64,
}

#[inline(always)]
fn wheel_friction(w: f64, b: f64, c: f64, inv_omega_c: f64) -> f64 {
    // The rolling plant's axle friction law (plant.rs, `Consts::forces`).
    if c == 0.0 {
        -(w * b)
    } else {
        -(w * b + math::tanh(w * inv_omega_c) * c)
    }
}

impl SlipPlant {
    /// A slip plant for the robot `params` on a floor with `contact`.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for invalid parameters,
    /// [`CoreError::InvalidArgument`] for invalid contact settings.
    pub fn new(params: RobotParams, contact: SlipContact) -> Result<Self, CoreError> {
        contact.validate()?;
        let plant = Plant::new(params)?;
        let mut s = Self {
            plant,
            contact,
            iw: 0.0,
            jw: 0.0,
            m_t: 0.0,
            m22_spin: 0.0,
        };
        s.update();
        Ok(s)
    }

    fn update(&mut self) {
        let p = self.plant.params();
        self.jw = p.wheel_rotor_inertia * p.wheel_gear_ratio * p.wheel_gear_ratio;
        self.iw = p.wheel_spin_inertia + self.jw;
        self.m_t = p.body_mass + p.arm_mass + p.load_mass + 2.0 * p.wheel_mass;
        let r = p.wheel_radius;
        self.m22_spin = p.tread * p.tread * self.iw / (2.0 * r * r);
    }

    /// The rolling plant with the same parameters.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The contact settings.
    pub fn contact(&self) -> SlipContact {
        self.contact
    }

    /// Change the load mass (kg) during a run; the state is kept.
    ///
    /// # Errors
    /// As [`Plant::set_load_mass`].
    pub fn set_load_mass(&mut self, load_mass: f64) -> Result<(), CoreError> {
        self.plant.set_load_mass(load_mass)?;
        self.update();
        Ok(())
    }

    /// The slip state of a rolling state: the wheels turning as rolling
    /// without slip asks (`alpha_i = (d +/- (L_t / 2) phi_v) / R_w - theta_p`,
    /// the angles the simulator's encoders read from a rolling state).
    pub fn from_rolling(&self, x: &State) -> SlipState {
        let k = self.plant.consts();
        let (r, h) = (k.r, k.half_tread);
        let mut s = SlipState::zeros();
        for i in 0..4 {
            s[i] = x[i];
            s[6 + i] = x[4 + i];
        }
        s[4] = (x[0] + h * x[1]) / r - x[2];
        s[5] = (x[0] - h * x[1]) / r - x[2];
        s[10] = (x[4] + h * x[5]) / r - x[6];
        s[11] = (x[4] - h * x[5]) / r - x[6];
        s
    }

    /// The true motion of the robot as a rolling-model state (the axle
    /// centre's `d`, not the wheels').
    pub fn rolling(xs: &SlipState) -> State {
        State::from([xs[0], xs[1], xs[2], xs[3], xs[6], xs[7], xs[8], xs[9]])
    }

    /// The wheel angles relative to the body and their rates
    /// `[alpha_r, alpha_l, alpha_r', alpha_l']` (rad, rad/s).
    pub fn wheels(xs: &SlipState) -> [f64; 4] {
        [xs[4], xs[5], xs[10], xs[11]]
    }

    /// Evaluate the model: the state derivative and the contact forces.
    fn eval(&self, x: &SlipState, tau: &Torque, ext: &External) -> (SlipState, ContactForces) {
        let c = self.plant.consts();
        let (r, h) = (c.r, c.half_tread);
        let (v, wphi, wp, wa) = (x[6], x[7], x[8], x[9]);
        let (war, wal) = (x[10], x[11]);
        let k = c.config(x[2], x[3]);
        let qd = [v, wphi, wp, wa];
        let cor = c.coriolis(&k, qd);
        let grav = c.gravity(&k);
        // Axle torques on each wheel (N m), arm joint torque.
        let tr = tau[0] * c.n_w + wheel_friction(war, c.b_w, c.c_w, c.inv_omega_c);
        let tl = tau[1] * c.n_w + wheel_friction(wal, c.b_w, c.c_w, c.inv_omega_c);
        let tj = tau[2] * c.n_a + wheel_friction(wa, c.b_a, c.c_a, c.inv_omega_c);
        // Slip velocities of the contact points (m/s) and the friction per
        // unit normal load of each wheel (signed, |mu_i| < mu).
        let s_r = v + h * wphi - r * (war + wp);
        let s_l = v - h * wphi - r * (wal + wp);
        let (mu, vs2) = (
            self.contact.friction,
            self.contact.slip_velocity * self.contact.slip_velocity,
        );
        let mu_r = -mu * s_r / math::sqrt(s_r * s_r + vs2);
        let mu_l = -mu * s_l / math::sqrt(s_l * s_l + vs2);
        // Each wheel carries N / 2: F_r + F_l = cs N, F_r - F_l = cd N.
        let cs = 0.5 * (mu_r + mu_l);
        let cd = 0.5 * (mu_r - mu_l);
        let ratio = self.jw / self.iw;
        let push = ext.push_force;
        // Right-hand sides of the (d, theta_p, theta_a) rows without the
        // contact forces, and the direction g of F_r + F_l in them.
        let r1 = push - cor[0] - grav[0];
        let r3 = -(tr + tl) * (1.0 - ratio) + push * k.cp * ext.push_height - cor[2] - grav[2];
        let r4 = tj - cor[3] - grav[3];
        let g3 = -r * ratio;
        // The chassis block, solved with its adjugate (positive definite:
        // the kinetic energy of the chassis with the wheels' spin removed).
        let a = self.m_t;
        let b = k.m13 - c.m13c;
        let cc = k.m14;
        let d = k.m33 - 2.0 * self.jw * ratio;
        let e = k.m34;
        let ff = c.m44;
        let (adj, inv_det) = sym3_adjugate([a, b, cc, d, e, ff]);
        let y = sym3_solve(adj, inv_det, [r1, r3, r4]);
        // The solution for the right-hand side (1, g3, 0).
        let [c11, c12, c13, c22, c23, _] = adj;
        let z = [
            (c11 + c12 * g3) * inv_det,
            (c12 + c22 * g3) * inv_det,
            (c13 + c23 * g3) * inv_det,
        ];
        // N = N0 + n . q'' with n = (0, -(A sp + B spsi), -B spsi).
        let wpsi = wp + wa;
        let n0 = self.m_t * c.g - c.a * k.cp * wp * wp - c.b * k.cpsi * wpsi * wpsi;
        let n_p = -(c.a * k.sp + c.b * k.spsi);
        let n_a = -(c.b * k.spsi);
        let ny = n_p * y[1] + n_a * y[2];
        let nz = n_p * z[1] + n_a * z[2];
        let den = 1.0 - cs * nz;
        let mut normal = (n0 + ny) / den;
        if !(den > 0.0 && normal > 0.0) {
            // Off the floor (or a friction jam): no contact force.
            normal = 0.0;
        }
        let fsum = cs * normal;
        let fr = 0.5 * mu_r * normal;
        let fl = 0.5 * mu_l * normal;
        let dd = y[0] + z[0] * fsum;
        let tpdd = y[1] + z[1] * fsum;
        let tadd = y[2] + z[2] * fsum;
        let m22 = k.m22 - self.m22_spin;
        let phidd = (h * cd * normal - cor[1] - grav[1]) / m22;
        // Wheels: I_w omega_i' = T_i - R_w F_i + J_w theta_p'', alpha'' = omega' - theta_p''.
        let inv_iw = 1.0 / self.iw;
        let ar = (tr - r * fr + self.jw * tpdd) * inv_iw - tpdd;
        let al = (tl - r * fl + self.jw * tpdd) * inv_iw - tpdd;
        let xd = SlipState::from([v, wphi, wp, wa, war, wal, dd, phidd, tpdd, tadd, ar, al]);
        let half = 0.5 * normal;
        (
            xd,
            ContactForces {
                normal: [half, half],
                traction: [fr, fl],
                slip: [s_r, s_l],
            },
        )
    }

    /// The state derivative.
    pub fn dynamics(&self, x: &SlipState, tau: &Torque, ext: &External) -> SlipState {
        self.eval(x, tau, ext).0
    }

    /// The normal loads, traction forces and slip velocities at a state.
    pub fn contact_forces(&self, x: &SlipState, tau: &Torque, ext: &External) -> ContactForces {
        self.eval(x, tau, ext).1
    }

    // The integrators of [`Plant::step`], for the slip state.
    crate::plant::integration_methods!(SlipState, 12);

    /// Kinetic plus potential energy (J), the potential zero with every
    /// centre of gravity at axle height (as [`Plant::energy`]).
    pub fn energy(&self, x: &SlipState) -> f64 {
        let c = self.plant.consts();
        let k = c.config(x[2], x[3]);
        let (v, wphi, wp, wa) = (x[6], x[7], x[8], x[9]);
        let m13 = k.m13 - c.m13c;
        // Chassis: 1/2 q'^T M q' with the spin terms removed (m33 keeps the
        // rotors' 2 J_w, which is the J_w theta_p'^2 of each rotor).
        let chassis = 0.5
            * (self.m_t * v * v
                + (k.m22 - self.m22_spin) * wphi * wphi
                + k.m33 * wp * wp
                + c.m44 * wa * wa)
            + m13 * v * wp
            + k.m14 * v * wa
            + k.m34 * wp * wa;
        let mut wheels = 0.0;
        for w in [x[10], x[11]] {
            let omega = w + wp;
            wheels += 0.5 * self.iw * omega * omega - self.jw * omega * wp;
        }
        chassis + wheels + c.g * (c.a * k.cp + c.b * k.cpsi)
    }

    /// The horizontal momentum of the whole robot along the heading
    /// (kg m/s), `m_t d' + m13 theta_p' + m14 theta_a'` (the chassis row of
    /// the mass matrix; the wheels' spin carries none). With `mu = 0`, no
    /// push and no yaw rate nothing changes it.
    pub fn momentum(&self, x: &SlipState) -> f64 {
        let c = self.plant.consts();
        let k = c.config(x[2], x[3]);
        self.m_t * x[6] + (k.m13 - c.m13c) * x[8] + k.m14 * x[9]
    }

    /// The largest `lambda dt` ([`SlipPlant::stiffness`] times the step)
    /// the simulator accepts with `method`: 1.0 with RK4, 0.7 with
    /// semi-implicit Euler.
    ///
    /// RK4's stability interval on the negative real axis ends at 2.785 and
    /// semi-implicit Euler's at 2 for a first-order decay, but
    /// [`SlipPlant::stiffness`] is taken at the initial state with the
    /// static load, and a closed loop leans and loads the wheels beyond it:
    /// the heavy robot of `studies/defaults.py` (14 kg body, 3 kg load) on a
    /// 2 m step under the default PFC, `v_s` = 0.02 m/s, 50 us, stood at
    /// friction 1.7 (`lambda dt` 1.45) and fell at 1.8 and 1.9 (1.53 and
    /// 1.62) and at 2.0 (1.71), each a numerical instability of the contact:
    /// with half the step the same runs stand and agree with a quarter of
    /// it to 0.1 mm (`tests/test_slip.py`). The limits keep a margin of 1.5
    /// below that onset (the former 2.0 and 1.4 let such runs fall).
    pub const fn max_stiff_step(method: Integrator) -> f64 {
        match method {
            Integrator::Rk4 => 1.0,
            Integrator::SemiImplicitEuler => 0.7,
        }
    }

    /// The slip relaxation rate `lambda` (1/s) at state `x` with the static
    /// load `N = m_t g`: the faster decay rate of the slip velocities where
    /// the friction law is linear (derivation in the body). An explicit step
    /// `dt` needs `lambda dt` below [`SlipPlant::max_stiff_step`].
    pub fn stiffness(&self, x: &SlipState) -> f64 {
        let c = self.plant.consts();
        let k = c.config(x[2], x[3]);
        let r = c.r;
        let ratio = self.jw / self.iw;
        let g3 = -r * ratio;
        let (a, b, cc) = (self.m_t, k.m13 - c.m13c, k.m14);
        let (d, e, ff) = (k.m33 - 2.0 * self.jw * ratio, k.m34, c.m44);
        let c11 = d * ff - e * e;
        let c12 = cc * e - b * ff;
        let c13 = b * e - cc * d;
        let c22 = a * ff - cc * cc;
        let det = a * c11 + b * c12 + cc * c13;
        // g^T M^-1 g with g = (1, g3, 0). With F_i = -mu (N / 2) s_i / v_s,
        // s_i' = g^T M^-1 g (F_r + F_l) + R_w^2 / I_w F_i + (L_t / 2)^2 / m22
        // (F_r - F_l) (+/- for the right / left wheel): the common mode (both
        // wheels slipping alike) and the differential one (yaw) decay at
        // mu N / (2 v_s) (2 g^T M^-1 g + R_w^2 / I_w) and
        // mu N / (2 v_s) (2 (L_t / 2)^2 / m22 + R_w^2 / I_w).
        let gmg = (c11 + 2.0 * c12 * g3 + c22 * g3 * g3) / det;
        let h = c.half_tread;
        let m22 = k.m22 - self.m22_spin;
        let wheel = r * r / self.iw;
        let mode = (2.0 * gmg + wheel).max(2.0 * h * h / m22 + wheel);
        let normal = self.m_t * c.g;
        self.contact.friction * 0.5 * normal / self.contact.slip_velocity * mode
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_is_an_equilibrium_with_the_full_weight_on_the_wheels() {
        // Balanced at rest: no slip, no traction, N = m_t g.
        let p = RobotParams::default();
        let sp = SlipPlant::new(p, SlipContact::new(1.0)).unwrap();
        let (x0, tau0) = sp
            .plant()
            .equilibrium(None, core::f64::consts::FRAC_PI_2)
            .unwrap();
        let xs = sp.from_rolling(&x0);
        let f = sp.contact_forces(&xs, &tau0, &External::NONE);
        let m_t = p.body_mass + p.arm_mass + p.load_mass + 2.0 * p.wheel_mass;
        assert!((f.normal[0] + f.normal[1] - m_t * p.gravity).abs() < 1e-9);
        assert!(f.traction[0].abs() < 1e-12 && f.slip[0].abs() < 1e-12);
        let x1 = sp.step(&xs, &tau0, &External::NONE, 1e-3, Integrator::Rk4);
        assert!((x1 - xs).norm() < 1e-12);
    }
}
