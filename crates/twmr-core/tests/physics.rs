//! Physical laws the plant must obey, each derived in its comment.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{q_of, qd_of, reference};

use core::f64::consts::{FRAC_PI_2, PI};
use nalgebra::{SMatrix, Vector3, Vector4};
use twmr_core::{External, Integrator, Plant, RobotParams, State, Torque};

/// A small deterministic generator (xorshift64*) so the tests need no crate.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    fn state(&mut self, vel: f64) -> State {
        State::from_fn(|i, _| match i {
            0..=3 => self.uniform(-PI, PI),
            _ => self.uniform(-vel, vel),
        })
    }
}

/// With tau = 0, no friction and no push, the only forces that do work are
/// conservative, and the rolling constraint forces do none (they act at the
/// contact points, which do not move), so T + V is constant. RK4's local error
/// is O(dt^5): at dt = 1 ms over 10 s of a fast tumbling motion (the body
/// swinging through full turns, the arm spinning, the robot turning) the
/// relative drift must stay below 1e-6.
#[test]
fn energy_is_conserved_without_input() {
    let p = reference();
    let mut x = State::from([0.0, 0.0, 0.3, -0.5, 1.0, 2.0, 6.0, -4.0]);
    let e0 = p.energy(&x);
    let tau = Torque::zeros();
    let mut worst: f64 = 0.0;
    let mut max_pitch_rate: f64 = 0.0;
    for _ in 0..10_000 {
        x = p.step(&x, &tau, &External::NONE, 1e-3, Integrator::Rk4);
        worst = worst.max((p.energy(&x) - e0).abs());
        max_pitch_rate = max_pitch_rate.max(x[6].abs());
    }
    let rel = worst / e0.abs();
    println!("energy drift over 10 s at dt = 1 ms: {rel:.3e} (E0 = {e0:.4} J)");
    assert!(max_pitch_rate > 5.0, "the start must really tumble");
    assert!(rel < 1e-6, "relative energy drift {rel:e}");
}

/// Along any motion, d/dt (T + V) = q'^T (E tau + Q_friction + Q_push), since
/// the constraint forces do no work. With tau and the push set, and friction
/// on, the energy change over a short step must equal the work of these forces
/// (trapezoidal quadrature of the power over a tiny step).
#[test]
fn power_balance_with_torques_friction_and_push() {
    let params = RobotParams {
        wheel_viscous_friction: 0.2,
        wheel_coulomb_friction: 0.1,
        arm_viscous_friction: 0.05,
        arm_coulomb_friction: 0.03,
        wheel_rotor_inertia: 2e-5,
        arm_rotor_inertia: 1e-5,
        ..Default::default()
    };
    let p = Plant::new(params).unwrap();
    let ext = External {
        push_force: 7.0,
        push_height: 0.6,
    };
    let mut rng = Rng(7);
    for _ in 0..50 {
        let x0 = rng.state(3.0);
        let tau = Vector3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.5);
        let power = |x: &State| {
            let (q, qd) = (q_of(x), qd_of(x));
            let push_point_speed = qd[0] + ext.push_height * x[2].cos() * qd[2];
            qd.dot(&(p.input_matrix() * tau + p.friction(&q, &qd)))
                + ext.push_force * push_point_speed
        };
        let dt = 1e-6;
        let x1 = p.step(&x0, &tau, &ext, dt, Integrator::Rk4);
        let de = p.energy(&x1) - p.energy(&x0);
        let work = 0.5 * (power(&x0) + power(&x1)) * dt;
        assert!(
            (de - work).abs() < 1e-9 * (1.0 + work.abs() / dt * 1e-6),
            "{de} vs {work}"
        );
    }
}

/// M(q) is the kinetic-energy matrix of rigid bodies with positive masses and
/// inertias: symmetric, and positive definite at every configuration.
#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng(1);
    let p = Plant::new(RobotParams {
        wheel_rotor_inertia: 1e-4,
        arm_rotor_inertia: 1e-4,
        ..Default::default()
    })
    .unwrap();
    for _ in 0..1000 {
        let q = q_of(&rng.state(0.0));
        let m = p.mass_matrix(&q);
        assert_eq!(m, m.transpose());
        assert!(m.cholesky().is_some(), "not positive definite at {q}");
    }
}

/// The motors' generalized forces are E tau with E of eq. (9). Check the
/// plant's accelerations respond to tau exactly as M^-1 E tau with the
/// printed E, and that E follows from the virtual power of the motors: each
/// wheel motor drives the wheel against the body, so its power is
/// n_w tau (omega_wheel - theta_p'), with omega_wheel = (v +- L_t phi'/2) / R_w.
#[test]
fn input_matrix_is_equation_9() {
    let p = reference();
    let prm = p.params();
    let (n, r, lt, na) = (
        prm.wheel_gear_ratio,
        prm.wheel_radius,
        prm.tread,
        prm.arm_gear_ratio,
    );
    let e9 = SMatrix::<f64, 4, 3>::new(
        n / r,
        n / r,
        0.0,
        lt * n / (2.0 * r),
        -lt * n / (2.0 * r),
        0.0,
        -n,
        -n,
        0.0,
        0.0,
        0.0,
        na,
    );
    assert_eq!(p.input_matrix(), e9);
    let mut rng = Rng(3);
    for _ in 0..100 {
        let x = rng.state(2.0);
        let tau = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        );
        let qdd = |t: &Torque| {
            let xd = p.dynamics(&x, t, &External::NONE);
            Vector4::new(xd[4], xd[5], xd[6], xd[7])
        };
        let m = p.mass_matrix(&q_of(&x));
        let response = m * (qdd(&tau) - qdd(&Torque::zeros()));
        assert!((response - e9 * tau).norm() < 1e-10 * (e9 * tau).norm());
        let qd = qd_of(&x);
        let w_r = (qd[0] + 0.5 * lt * qd[1]) / r - qd[2];
        let w_l = (qd[0] - 0.5 * lt * qd[1]) / r - qd[2];
        let motor_power = n * tau[0] * w_r + n * tau[1] * w_l + na * tau[2] * qd[3];
        assert!((qd.dot(&(e9 * tau)) - motor_power).abs() < 1e-10);
    }
}

/// Energy conservation requires q'^T C(q, q') = q'^T M'(q) q' / 2 (the power
/// of the velocity terms equals the rate of change of the inertia), while the
/// two nonholonomic terms -s phi'^2 (d row) and +s v phi' (yaw row) do no work
/// together: their power is v (-s phi'^2) + phi' (s v phi') = 0. Check the
/// first identity with M' from a central difference along q'.
#[test]
fn velocity_terms_satisfy_the_power_identity() {
    let p = reference();
    let mut rng = Rng(11);
    for _ in 0..200 {
        let x = rng.state(4.0);
        let (q, qd) = (q_of(&x), qd_of(&x));
        let h = 1e-6;
        let m_dot = (p.mass_matrix(&(q + qd * h)) - p.mass_matrix(&(q - qd * h))) / (2.0 * h);
        let lhs = qd.dot(&p.coriolis(&q, &qd));
        let rhs = 0.5 * qd.dot(&(m_dot * qd));
        assert!(
            (lhs - rhs).abs() < 1e-6 * (1.0 + rhs.abs()),
            "{lhs} vs {rhs}"
        );
    }
}

/// Gravity is the gradient of the potential V(q) = energy at zero velocity.
#[test]
fn gravity_is_the_gradient_of_the_potential() {
    let p = reference();
    let mut rng = Rng(5);
    for _ in 0..200 {
        let mut x = rng.state(0.0);
        for v in x.iter_mut().skip(4) {
            *v = 0.0;
        }
        let g = p.gravity(&q_of(&x));
        for i in 0..4 {
            let h = 1e-6;
            let mut xp = x;
            let mut xm = x;
            xp[i] += h;
            xm[i] -= h;
            let dv = (p.energy(&xp) - p.energy(&xm)) / (2.0 * h);
            assert!((dv - g[i]).abs() < 1e-6, "row {i}: {dv} vs {}", g[i]);
        }
    }
}

/// Balanced at rest (eq. 25-26): sin(theta_p) = b1 / a1 with the arm
/// horizontal, so G3 = 0, and the arm motor carries G4 = b1. Nothing moves,
/// and the linearization about it has exactly one unstable mode (the inverted
/// pendulum), whose rate is close to sqrt(a1 / m_eff) for the pitch-translation
/// pair.
#[test]
fn equilibrium_is_stationary_and_unstable() {
    let p = reference();
    for load in [0.0, 1.0, 3.0, 5.0] {
        let (x0, tau0) = p.equilibrium(Some(load), FRAC_PI_2).unwrap();
        let plant = {
            let mut q = p.clone();
            q.set_load_mass(load).unwrap();
            q
        };
        let xd = plant.dynamics(&x0, &tau0, &External::NONE);
        assert!(xd.norm() < 1e-12, "load {load}: {xd}");
        assert!((x0[2] + x0[3] - FRAC_PI_2).abs() < 1e-15);
        let (a, _) = plant.linearize(&x0, &tau0);
        let eig = a.complex_eigenvalues();
        let unstable = eig.iter().filter(|l| l.re > 1e-3).count();
        assert_eq!(unstable, 1, "load {load}: {eig}");
    }
}

/// With friction and no input the energy can only decrease: friction torques
/// oppose the relative rates, so their power is -b w^2 - c w tanh(w/w_c) <= 0.
#[test]
fn friction_dissipates() {
    let p = Plant::new(RobotParams {
        wheel_viscous_friction: 0.5,
        wheel_coulomb_friction: 0.2,
        arm_viscous_friction: 0.1,
        arm_coulomb_friction: 0.1,
        ..Default::default()
    })
    .unwrap();
    let mut x = State::from([0.0, 0.0, 0.1, 1.2, 0.5, 1.0, 2.0, -1.0]);
    let mut e = p.energy(&x);
    for _ in 0..2000 {
        x = p.step(
            &x,
            &Torque::zeros(),
            &External::NONE,
            2.5e-4,
            Integrator::Rk4,
        );
        let e1 = p.energy(&x);
        assert!(e1 <= e + 1e-12, "energy rose: {e} -> {e1}");
        e = e1;
    }
}

/// Same inputs, same outputs, to the bit, for both integrators; and the
/// semi-implicit Euler step converges to RK4's as dt shrinks (first order).
#[test]
fn integrators_agree_and_are_deterministic() {
    let p = reference();
    let x0 = State::from([0.0, 0.0, -0.2, 1.7, 0.3, 0.2, 0.5, -0.3]);
    let tau = Torque::new(0.2, 0.1, -0.3);
    let run = |m: Integrator, dt: f64, n: usize| {
        let mut x = x0;
        for _ in 0..n {
            x = p.step(&x, &tau, &External::NONE, dt, m);
        }
        x
    };
    assert_eq!(
        run(Integrator::Rk4, 1e-3, 500),
        run(Integrator::Rk4, 1e-3, 500)
    );
    let reference = run(Integrator::Rk4, 1e-4, 5000);
    let e1 = (run(Integrator::SemiImplicitEuler, 1e-3, 500) - reference).norm();
    let e2 = (run(Integrator::SemiImplicitEuler, 5e-4, 1000) - reference).norm();
    assert!(
        e2 < 0.6 * e1 && e2 > 0.4 * e1,
        "first-order convergence: {e1} -> {e2}"
    );
}

/// The planar position follows x' = v cos(phi), y' = v sin(phi): spinning in
/// place (v = 0) leaves it fixed, driving straight at heading phi moves it
/// along (cos phi, sin phi).
#[test]
fn planar_position_follows_the_heading() {
    let p = reference();
    let (x0, tau0) = p.equilibrium(None, FRAC_PI_2).unwrap();
    let mut x = x0;
    x[1] = 0.7;
    x[4] = 1.0;
    let mut pose = nalgebra::Vector2::zeros();
    for _ in 0..100 {
        (x, pose) = p.step_with_pose(&x, &pose, &tau0, &External::NONE, 1e-3, Integrator::Rk4);
    }
    let heading = nalgebra::Vector2::new(0.7f64.cos(), 0.7f64.sin());
    let travelled = x[0] - x0[0];
    assert!((pose - heading * travelled).norm() < 1e-9 * travelled.abs().max(1.0));
}

/// Finite inputs that `check_step` accepts can overflow the model: a torque
/// of 1e308 N m gives a non-finite state, which `check_result` refuses
/// (the bindings and the C ABI return it as an error, not as a state).
#[test]
fn a_step_that_overflows_is_flagged() {
    use twmr_core::plant::{check_result, check_step};
    let plant = Plant::new(RobotParams::default()).unwrap();
    let (x, _) = plant.equilibrium(None, FRAC_PI_2).unwrap();
    let tau = Torque::new(1e308, 1e308, 1e308);
    check_step(x.as_slice(), &tau, &External::NONE, 1e-3).unwrap();
    for m in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
        let next = plant.step(&x, &tau, &External::NONE, 1e-3, m);
        assert!(matches!(
            check_result(next.as_slice()),
            Err(twmr_core::CoreError::NonFiniteResult { name: "state", .. })
        ));
    }
    // An ordinary step passes.
    let next = plant.step(&x, &Torque::zeros(), &External::NONE, 1e-3, Integrator::Rk4);
    check_result(next.as_slice()).unwrap();
}
