//! Physical laws the slip contact model (`twmr_core::slip`) must obey, each
//! derived in its comment. Each runs on the reference robot and on a second
//! one (heavier, larger wheels, geared rotors and axle friction).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use core::f64::consts::FRAC_PI_2;
use twmr_core::slip::{SlipContact, SlipPlant, SlipState};
use twmr_core::{External, Integrator, Plant, RobotParams, State, Torque};

fn robots() -> [RobotParams; 2] {
    [
        RobotParams::default(),
        RobotParams {
            body_mass: 25.0,
            wheel_radius: 0.15,
            wheel_mass: 2.0,
            wheel_spin_inertia: 0.02,
            wheel_diametral_inertia: 0.011,
            wheel_rotor_inertia: 2e-5,
            load_mass: 5.0,
            ..RobotParams::default()
        },
    ]
}

fn contact(mu: f64, vs: f64) -> SlipContact {
    SlipContact {
        friction: mu,
        slip_velocity: vs,
    }
}

/// The slip plant of `p` on ground of friction `mu` (regularized over
/// `vs`, m/s), and its state balanced at rest with the arm horizontal.
fn balanced(p: RobotParams, mu: f64, vs: f64) -> (SlipPlant, SlipState) {
    let sp = SlipPlant::new(p, contact(mu, vs)).unwrap();
    let (x0, _) = sp.plant().equilibrium(None, FRAC_PI_2).unwrap();
    let xs = sp.from_rolling(&x0);
    (sp, xs)
}

/// A step that keeps `lambda dt` at `0.5` (well inside RK4's stability).
fn stable_dt(sp: &SlipPlant, x: &SlipState) -> f64 {
    (0.5 / sp.stiffness(x)).min(2.5e-4)
}

/// Rolling limit: with a friction coefficient far above what the motion asks
/// for, the contact force never saturates and the law is viscous, `F = -mu N
/// s / v_s`, so the wheels creep at `s = -F v_s / (mu N)`: the slip model
/// must tend to the rolling model of eq. (5)-(10) (whose constraint force is
/// that F) with differences proportional to `v_s / mu`. The fall with small
/// wheel torques from the balanced posture (the arm's holding torque
/// withdrawn: the body moves by about 0.5 rad and turns by 0.1 rad in 0.3 s)
/// is run at `mu = 20` and `mu = 80`: the differences are under 0.1 mm and
/// 0.1 mrad (measured: 13 um and 48 urad on the reference robot), and four
/// times smaller at four times the friction.
#[test]
fn large_friction_is_the_rolling_limit() {
    for p in robots() {
        let plant = Plant::new(p).unwrap();
        let (x0, _) = plant.equilibrium(None, FRAC_PI_2).unwrap();
        let tau = Torque::new(0.05, 0.02, 0.0);
        let run = |mu: f64| {
            let sp = SlipPlant::new(p, contact(mu, 0.05)).unwrap();
            let mut xs = sp.from_rolling(&x0);
            let dt = stable_dt(&sp, &xs);
            let n = (0.3 / dt).round() as usize;
            let mut x = x0;
            let mut worst = [0.0f64; 4];
            for _ in 0..n {
                x = plant.step(&x, &tau, &External::NONE, dt, Integrator::Rk4);
                xs = sp.step(&xs, &tau, &External::NONE, dt, Integrator::Rk4);
                let r = SlipPlant::rolling(&xs);
                for (i, w) in worst.iter_mut().enumerate() {
                    *w = w.max((r[i] - x[i]).abs());
                }
            }
            assert!((x[2] - x0[2]).abs() > 0.3, "it falls");
            assert!(x[1].abs() > 0.02, "it turns ({} rad)", x[1]);
            (worst, xs)
        };
        let (worst, xs) = run(20.0);
        assert!(worst[0] < 1e-4, "d differs by {} m", worst[0]);
        assert!(worst[1] < 1e-4, "yaw differs by {} rad", worst[1]);
        assert!(worst[2] < 1e-4, "pitch differs by {} rad", worst[2]);
        assert!(worst[3] < 1e-4, "arm differs by {} rad", worst[3]);
        let (finer, _) = run(80.0);
        for i in 0..4 {
            let ratio = finer[i] / worst[i];
            assert!((0.2..0.3).contains(&ratio), "coordinate {i}: ratio {ratio}");
        }
        // The wheels turn as rolling asks: encoder odometry reads d but for
        // the creep (about 0.6 mm/s at the 20 N of traction of this fall).
        let [ar, al, _, _] = SlipPlant::wheels(&xs);
        let odo = 0.5 * p.wheel_radius * (ar + al) + p.wheel_radius * xs[2];
        assert!((odo - xs[0]).abs() < 5e-4, "{odo} {}", xs[0]);
    }
}

/// On ice (`mu = 0`) the ground exerts no horizontal force, so the
/// horizontal momentum of the whole robot is conserved whatever the motors
/// do (their torques are internal): `p = m_t d' + m13 theta_p' + m14
/// theta_a'` (the `d` row of the chassis mass matrix; with no yaw rate the
/// nonholonomic term `-s phi_v'^2` vanishes). Meanwhile the wheels spin up
/// freely under the motor torque, `I_w omega' = n tau` with no reaction from
/// the floor.
#[test]
fn on_ice_the_horizontal_momentum_is_conserved() {
    for p in robots() {
        let (sp, mut xs) = balanced(p, 0.0, 0.1);
        xs[6] = 0.4; // moving at 0.4 m/s
        xs[8] = 0.3;
        let p0 = sp.momentum(&xs);
        let tau = Torque::new(1.0, 1.0, 0.5);
        let dt = 2.5e-4;
        for _ in 0..1200 {
            xs = sp.step(&xs, &tau, &External::NONE, dt, Integrator::Rk4);
        }
        let p1 = sp.momentum(&xs);
        assert!((p1 - p0).abs() < 1e-9 * p0.abs().max(1.0), "{p0} -> {p1}");
        // The wheels spun up: 0.3 s at n tau / I_w (minus the body's pitch
        // reaction, which the rotor coupling alone transmits) is tens of rad/s.
        assert!(xs[10] > 10.0, "wheel spin {}", xs[10]);
    }
}

/// Energy balance: with no motor torque, no axle friction and no push, the
/// only non-conservative force is the ground's friction, whose power is
/// `sum_i F_i s_i` (force times the velocity of its point of application,
/// the contact point): `E(t) - E(0) = int sum_i F_i s_i dt`, and that power
/// is never positive (`F_i s_i = -mu N_i s_i^2 / sqrt(s_i^2 + v_s^2) <= 0`).
/// Here the wheels start spinning 30 rad/s faster than rolling: the floor
/// brakes them and the energy falls by a large fraction.
#[test]
fn friction_dissipates_exactly_its_power() {
    for p in robots() {
        let (sp, mut xs) = balanced(p, 0.8, 0.05);
        xs[10] += 30.0;
        xs[11] += 30.0;
        let tau = Torque::zeros();
        let dt = stable_dt(&sp, &xs).min(1e-4);
        let power = |s: &SlipState| {
            let f = sp.contact_forces(s, &tau, &External::NONE);
            f.traction[0] * f.slip[0] + f.traction[1] * f.slip[1]
        };
        let e0 = sp.energy(&xs);
        let mut dissipated = 0.0;
        let mut prev = e0;
        for _ in 0..(0.2 / dt) as usize {
            let p0 = power(&xs);
            assert!(p0 <= 0.0);
            let next = sp.step(&xs, &tau, &External::NONE, dt, Integrator::Rk4);
            dissipated += 0.5 * dt * (p0 + power(&next));
            xs = next;
            let e = sp.energy(&xs);
            assert!(e <= prev + 1e-9, "energy rose {prev} -> {e}");
            prev = e;
        }
        let de = sp.energy(&xs) - e0;
        assert!(de < -0.2, "dissipated {de} J");
        assert!(
            (de - dissipated).abs() < 2e-3 * de.abs(),
            "{de} against {dissipated}"
        );
    }
}

/// The Coulomb bound `|F_i| <= mu N_i` at every step of a violent run
/// (wheel torque steps of half the limit on a slippery floor), with the
/// bound reached, `|F_i| > 0.99 mu N_i`, while the contact slides fast
/// (`|s| > 10 v_s`, where `|s| / sqrt(s^2 + v_s^2) > 0.995`). And the normal
/// load obeys the vertical momentum balance: the axle stays at height `R_w`,
/// so `int (N - m_t g) dt = m_t z_G'(T) - m_t z_G'(0)` with `m_t z_G =
/// A cos(theta_p) + B cos(psi)` (eq. 25-26), `m_t z_G' = -(A sin(theta_p)
/// theta_p' + B sin(psi) psi')`.
#[test]
fn traction_stays_within_the_friction_cone() {
    for p in robots() {
        let mu = 0.3;
        let (sp, mut xs) = balanced(p, mu, 0.05);
        let dt = stable_dt(&sp, &xs);
        let lim = 0.5 * p.wheel_torque_limit;
        let m_t = p.body_mass + p.arm_mass + p.load_mass + 2.0 * p.wheel_mass;
        let a = p.body_mass * p.body_com_height + (p.arm_mass + p.load_mass) * p.arm_joint_height;
        let b = p.arm_mass * p.arm_com_length + p.load_mass * p.load_distance;
        let vertical = |s: &SlipState| {
            let psi = s[2] + s[3];
            -(a * s[2].sin() * s[8] + b * psi.sin() * (s[8] + s[9]))
        };
        let p0 = vertical(&xs);
        let (mut saturated, mut impulse) = (0, 0.0);
        let torque = |k: usize| {
            let sign = if (k / 100).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
            Torque::new(sign * lim, sign * lim, 0.0)
        };
        let net = |s: &SlipState, tau: &Torque| {
            let f = sp.contact_forces(s, tau, &External::NONE);
            f.normal[0] + f.normal[1] - m_t * p.gravity
        };
        for k in 0..(0.2 / dt) as usize {
            let tau = torque(k);
            let f = sp.contact_forces(&xs, &tau, &External::NONE);
            for i in 0..2 {
                assert!(f.normal[i] > 0.0, "on the floor");
                assert!(f.traction[i].abs() <= mu * f.normal[i] * (1.0 + 1e-12));
                if f.slip[i].abs() > 0.5 {
                    assert!(
                        f.traction[i].abs() > 0.99 * mu * f.normal[i],
                        "{k} {i} {f:?}"
                    );
                    saturated += 1;
                }
            }
            let next = sp.step(&xs, &tau, &External::NONE, dt, Integrator::Rk4);
            impulse += 0.5 * dt * (net(&xs, &tau) + net(&next, &tau));
            xs = next;
        }
        assert!(
            saturated > 100,
            "the wheels really slid ({saturated} samples)"
        );
        let change = vertical(&xs) - p0;
        assert!(change.abs() > 0.5, "the body swung ({change} N s)");
        assert!(
            (impulse - change).abs() < 1e-3 * change.abs(),
            "{impulse} N s against {change} N s"
        );
    }
}

/// The slip state built from a rolling state has the same motion, and reads
/// back to it.
#[test]
fn rolling_state_round_trips() {
    let sp = SlipPlant::new(RobotParams::default(), SlipContact::new(1.0)).unwrap();
    let x = State::from([0.3, 0.2, -0.1, 1.4, 0.5, -0.3, 0.7, 0.1]);
    assert_eq!(SlipPlant::rolling(&sp.from_rolling(&x)), x);
}

/// In the simulator: with the slip contact and encoder odometry the
/// controller is given the wheels' `d` (the slip counted), the log keeps the
/// true wheel angles, the physics is the slip model's (its true `d` differs
/// from the odometry once the wheels spin at the first corner); with
/// rolling contact the wheel log stays empty; and a friction law too stiff
/// for the step is refused before the run.
#[test]
fn the_simulator_runs_the_slip_model_and_refuses_a_stiff_step() {
    use twmr_core::command::Trajectory;
    use twmr_core::lqr::{LqrController, LqrOptions};
    use twmr_core::sim::{simulate, GroundContact, Scenario};

    let truth = RobotParams::default();
    let belief = RobotParams {
        load_mass: 0.0,
        ..truth
    };
    let mut sc = Scenario::balanced(truth, Trajectory::paper(1.0), 2.0).unwrap();
    let mut ctrl = LqrController::new(belief, LqrOptions::default()).unwrap();
    let rolling = simulate(&sc, &mut ctrl).unwrap();
    assert!(rolling.wheels.is_empty());
    sc.config.contact = GroundContact::Slip(contact(1.0, 0.1));
    sc.config.sensor.odometry = true;
    let log = simulate(&sc, &mut ctrl).unwrap();
    assert_eq!(log.wheels.len(), log.t.len());
    let r = truth.wheel_radius;
    let mut worst = 0.0f64;
    for ((m, x), w) in log.measured.iter().zip(&log.state).zip(&log.wheels) {
        let odo = 0.5 * r * (w[0] + w[1]) + r * x[2];
        assert!((m[0] - odo).abs() < 1e-12);
        worst = worst.max((m[0] - x[0]).abs());
    }
    assert!(
        worst > 1e-3,
        "the wheels slipped: odometry off by {worst} m"
    );
    sc.config.contact = GroundContact::Slip(contact(2.0, 0.001));
    let e = simulate(&sc, &mut ctrl).unwrap_err();
    assert!(matches!(
        e,
        twmr_core::CoreError::TooLarge {
            name: "slip_velocity",
            ..
        }
    ));
}
