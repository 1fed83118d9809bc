"""Parameter identification: the regressor against the plant, the filter,
the physical estimate and its solver, identification from an excitation
log with the default prior and others, the warnings and the report, the
shipped experiment, the wheel-radius calibration, the CLI, and the figures
of docs/identification.md against a fresh run."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import tomllib
import warnings
from pathlib import Path
from typing import Any

import _doc_numbers
import _docs
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import twmr
from twmr import identification as idn

ROOT = Path(__file__).resolve().parents[1]


def _study():
    return _docs.study("identification")


# The doc's other robot (lighter, rotor inertias and friction).
OTHER = _study().other_robot()


@given(
    scale=st.floats(0.5, 2.0),
    seed=st.integers(0, 2**32 - 1),
    robot=st.sampled_from([twmr.RobotParams(), OTHER, OTHER.replace(tread=0.5, gravity=9.7)]),
)
def test_regressor_times_base_parameters_is_the_plants_equation(scale, seed, robot):
    # Y(q, q', q'') theta(p) must equal M(q) q'' + C(q, q') + G(q) - F(q')
    # (the left side of eq. 5 with the friction moved over) computed by the
    # Rust plant, for any robot with that geometry and any state: to rounding
    # (1e-12 of the largest term).
    p = robot.replace(body_mass=robot.body_mass * scale, arm_com_length=0.2 * scale)
    plant = twmr.Plant(p)
    rng = np.random.default_rng(seed)
    theta = idn.base_parameters(p)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 4)
        qd = rng.uniform(-3, 3, 4)
        qdd = rng.uniform(-10, 10, 4)
        lhs = plant.mass_matrix(q) @ qdd + plant.bias(q, qd) - plant.friction(q, qd)
        y = idn.regressor(p, q, qd, qdd)[0] @ theta
        assert np.max(np.abs(y - lhs)) <= 1e-12 * max(1.0, np.max(np.abs(lhs)))
        # And E tau is the input side: the torques that give q'' solve it.
        tau = rng.uniform(-1, 1, 3)
        acc = plant.dynamics(np.concatenate([q, qd]), tau)[4:]
        y2 = idn.regressor(p, q, qd, acc)[0] @ theta
        e_tau = idn.input_torques(p, tau)[0]
        assert np.max(np.abs(y2 - e_tau)) <= 1e-12 * max(1.0, np.max(np.abs(e_tau)))


@pytest.mark.parametrize("robot", [twmr.RobotParams(), OTHER.replace(tread=0.5)])
def test_mass_matrix_its_rate_and_the_acceleration_columns_are_the_plants(robot):
    # mass_matrix(theta(p)) is the plant's M(q) (eq. 6) to rounding; the
    # acceleration columns of the regressor times theta are M(q) q''; and
    # mass_rate_regressor(q, q') theta is dM/dt q' = (dM/dq . q') q', which
    # a central difference of M along q' gives to O(eps^2) (~1e-9 here).
    plant = twmr.Plant(robot)
    theta = idn.base_parameters(robot)
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (20, 4))
    qd = rng.uniform(-3, 3, (20, 4))
    a = rng.uniform(-10, 10, (20, 4))
    m = idn.mass_matrix(robot, theta, q)
    for i in range(len(q)):
        assert np.max(np.abs(m[i] - plant.mass_matrix(q[i]))) <= 1e-12 * np.max(np.abs(m[i]))
    zero = np.zeros_like(q)
    acc = idn.regressor(robot, q, zero, a) - idn.regressor(robot, q, zero, zero)
    assert np.max(np.abs(idn._acc_regressor(robot, q, a) - acc)) <= 1e-12
    # The closed form of regressor(q, q', 0) - mass_rate_regressor(q, q')
    # (the Coulomb columns, handled per tick, left out).
    diff = idn.regressor(robot, q, qd, zero) - idn.mass_rate_regressor(robot, q, qd)
    diff[:, :, [idn.BASE.index("c_w"), idn.BASE.index("c_a")]] = 0.0
    assert np.max(np.abs(idn._bias_less_mass_rate(robot, q, qd) - diff)) <= 1e-12 * max(
        1.0, float(np.max(np.abs(diff)))
    )
    eps = 1e-5
    dm = (
        idn.mass_matrix(robot, theta, q + eps * qd) - idn.mass_matrix(robot, theta, q - eps * qd)
    ) / (2 * eps)
    mdot_qd = np.einsum("nij,nj->ni", dm, qd)
    assert np.max(np.abs(idn.mass_rate_regressor(robot, q, qd) @ theta - mdot_qd)) <= 1e-7 * max(
        1.0, float(np.max(np.abs(mdot_qd)))
    )


def test_tick_mean_tanh_is_the_mean_along_a_linear_ramp():
    # A zero-order-hold torque makes the velocity linear along a tick; the
    # Coulomb term's mean over the tick is int tanh(v(s)/w_c) ds / dt, which
    # a fine midpoint rule (10^5 points, error ~1e-10 here) must reproduce,
    # for ramps across zero, within the smoothing band, far from it, and
    # ramps so short that the closed form's difference quotient switches to
    # its series.
    wc = 0.01
    rng = np.random.default_rng(5)
    v0 = np.concatenate([rng.uniform(-0.05, 0.05, 30), [0.3, -0.2, 0.004, 2.0]])
    v1 = np.concatenate([rng.uniform(-0.05, 0.05, 30), [-0.4, -0.2 + 1e-9, 0.004 + 5e-6, 2.1]])
    s = (np.arange(100_000) + 0.5) / 100_000
    quad = np.tanh((v0[:, None] + s[None, :] * (v1 - v0)[:, None]) / wc).mean(axis=1)
    assert np.max(np.abs(idn.tick_mean_tanh(v0, v1, wc) - quad)) <= 1e-8


def test_the_fine_state_recovers_what_the_filter_averages_away():
    # With 1024-count encoders a PFC on the encoders' differenced speed
    # (preset "ideal") chatters its wheel torque from tick to tick, so the
    # true wheel speed (relative to the body) ripples about the filter's
    # smooth velocity by far more than the friction smoothing velocity
    # (0.01 rad/s): a tanh of the smooth velocity misses most
    # crossings of zero, which biased the Coulomb friction 6-7 % low.
    # The model's response to the torque (fine_velocity) restores the
    # ripple: with the true robot as the model its error is below 2 % of
    # the ripple (the residual is the filter's smooth error), and with
    # the 20 %-off prior (no rotor inertia) still below a third of it,
    # which the second pass (about the first identification) removes.
    prior = _study().prior_of(OTHER)
    sc = twmr.scenarios.excitation(params=OTHER, duration=6.0)
    run = twmr.simulate(sc, twmr.PfcController(prior, preset="ideal"))
    log = twmr.log.result_log(run)
    w, step = 151, 37
    half = w // 2
    filt = idn._Filtered(log, prior, w, 3, "angle", step)
    truth = run.state[2 * half : len(run.state) - 2 * half, 4:8]
    r, h = OTHER.wheel_radius, 0.5 * OTHER.tread

    def wheel(v):
        return (v[:, 0] + h * v[:, 1]) / r - v[:, 2]

    def rms(x):
        return float(np.sqrt(np.mean(x**2)))

    ripple = rms(wheel(filt.qd[half:-half]) - wheel(truth))
    assert ripple > 10 * OTHER.friction_smoothing_velocity
    fine_true = filt.fine_velocity(idn.base_parameters(OTHER))
    fine_prior = filt.fine_velocity(idn.base_parameters(prior))
    assert rms(wheel(fine_true) - wheel(truth)) < 0.02 * ripple
    assert rms(wheel(fine_prior) - wheel(truth)) < ripple / 3
    arm_ripple = rms(filt.qd[half:-half, 3] - truth[:, 3])
    assert arm_ripple > 2 * OTHER.friction_smoothing_velocity
    assert rms(fine_true[:, 3] - truth[:, 3]) < 0.02 * arm_ripple
    # The positions likewise: the cubic smoothing misses 0.2 mrad of the
    # pitch (RMS), i.e. ~8e-3 N m of this robot's gravity torque A g
    # cos(theta_p) dtheta_p; the fine positions with the true model miss
    # under a tenth of that, with the prior under half.
    pos = run.state[2 * half : len(run.state) - 2 * half, :4]
    smooth_err = rms(filt.q[half:-half, 2] - pos[:, 2])
    assert smooth_err > 1e-4
    q_true, _ = filt.fine_state(idn.base_parameters(OTHER))
    q_prior, _ = filt.fine_state(idn.base_parameters(prior))
    assert rms(q_true[:, 2] - pos[:, 2]) < 0.1 * smooth_err
    assert rms(q_prior[:, 2] - pos[:, 2]) < 0.5 * smooth_err


def test_robot_from_base_parameters_inverts_base_parameters():
    # Changing the base parameters by a few percent and building a robot
    # from them must give back exactly those base parameters.
    theta = idn.base_parameters(OTHER) * np.linspace(0.97, 1.03, len(idn.BASE))
    robot, clamped = idn.robot_from_base(theta, prior=OTHER)
    assert clamped == []
    assert np.allclose(idn.base_parameters(robot), theta, rtol=1e-12, atol=1e-15)


def test_zoh_kernel_makes_the_filtered_acceleration_exact():
    # Positions of a zero-order-hold acceleration sequence (exact double
    # integration per tick): the Savitzky-Golay second derivative at the
    # window centre equals the kernel applied to the per-tick accelerations.
    rng = np.random.default_rng(3)
    dt, w = 1e-3, 41
    a = rng.normal(size=w - 1)
    x, v = [0.3], 0.7
    for ak in a:
        x.append(x[-1] + v * dt + 0.5 * ak * dt * dt)
        v += ak * dt
    sg = idn.savgol(np.array(x), w, 3, 2, dt)[0]
    k = idn.zoh_kernel(w, 3, dt)
    assert sg == pytest.approx(k @ a, rel=1e-9)
    assert k.sum() == pytest.approx(1.0, rel=1e-12)


GEOMETRY_ROBOT = _study().other_geometry()


def _plausible(robot):
    # Loads without allow_implausible (the plausibility check on).
    return twmr.RobotParams(**robot.to_dict())


@pytest.fixture(scope="module")
def other_log():
    # 30 s of the shipped experiment on a robot other than the reference one
    # (rotor inertias, friction), its PFC believing a prior 20 % off and
    # without load.
    prior = _study().prior_of(OTHER)
    run = _study().record(OTHER, prior)
    assert not run.fallen
    return twmr.log.result_log(run), prior


@pytest.fixture(scope="module")
def geometry_log():
    # 30 s of the shipped experiment on a robot of another geometry (wheels,
    # tread, gears, lengths, masses), its PFC believing the reference
    # robot's inertias with that robot's kinematics.
    run = _study().record(GEOMETRY_ROBOT, _study().default_model(GEOMETRY_ROBOT))
    assert not run.fallen
    return twmr.log.result_log(run)


# ------------------------------------------------------------------ the physical parametrization


def _random_robot(rng):
    # A random plausible robot (principal inertias from positive second
    # moments, the wheel within its limits).
    def inertia(scale):
        s = rng.uniform(0.05, 1.0, 3) * scale
        return (s[1] + s[2], s[0] + s[2], s[0] + s[1])

    mw, r = rng.uniform(0.3, 2.0), rng.uniform(0.05, 0.15)
    iws = rng.uniform(0.1, 0.9) * mw * r * r
    return twmr.RobotParams(
        wheel_radius=r,
        tread=rng.uniform(0.2, 0.6),
        wheel_mass=mw,
        wheel_spin_inertia=iws,
        wheel_diametral_inertia=0.5 * iws + rng.uniform(0.0, 0.01),
        body_mass=rng.uniform(3, 20),
        body_com_height=rng.uniform(0.0, 0.4),
        body_inertia=inertia(0.3),
        arm_joint_height=rng.uniform(0.2, 0.7),
        arm_mass=rng.uniform(0.5, 3),
        arm_com_length=rng.uniform(0.0, 0.3),
        arm_inertia=inertia(0.02),
        load_mass=rng.uniform(0, 4),
        load_distance=rng.uniform(0.1, 0.5),
        wheel_gear_ratio=rng.uniform(5, 40),
        arm_gear_ratio=rng.uniform(5, 40),
        wheel_rotor_inertia=rng.uniform(0, 1e-4),
        arm_rotor_inertia=rng.uniform(0, 1e-4),
        wheel_viscous_friction=rng.uniform(0, 0.1),
        wheel_coulomb_friction=rng.uniform(0, 0.1),
        arm_viscous_friction=rng.uniform(0, 0.1),
        arm_coulomb_friction=rng.uniform(0, 0.1),
    )


def test_the_physical_parameters_give_the_base_parameters_and_only_rigid_bodies():
    # The convex form of the estimate: for any robot, theta = C(L_p) x with x
    # its links' standard parameters, and the fields come back from x. And
    # its constraints are the plausibility check: every x strictly inside
    # them (random convex combinations of robots' x, whose set is convex) is
    # a robot that loads without allow_implausible, and moving one link's
    # second moment past zero leaves the set.
    rng = np.random.default_rng(11)
    robots = [_random_robot(rng) for _ in range(12)]
    for robot in robots:
        phys = idn._Physical(idn.Prior(robot=robot), robot, {})
        x = phys.x_of(idn._field_vector(robot))
        c, dc = phys.theta_matrix(robot.arm_joint_height)
        theta = idn.base_parameters(robot)
        assert np.allclose(c @ x, theta, rtol=1e-12, atol=1e-15)
        assert np.allclose(phys.fields(x, robot.arm_joint_height), idn._field_vector(robot))
        # dC/dL_p by a central difference.
        h = 1e-6
        fd = (
            phys.theta_matrix(robot.arm_joint_height + h)[0]
            - phys.theta_matrix(robot.arm_joint_height - h)[0]
        ) / (2 * h)
        assert np.allclose(dc, fd, rtol=1e-6, atol=1e-8)
        assert phys.notes == []
    base = robots[0]
    phys = idn._Physical(idn.Prior(robot=base), base, {})
    g, h_con = phys.constraints()
    xs = [idn._Physical(idn.Prior(robot=p), base, {}).x_of(idn._field_vector(p)) for p in robots]
    for _ in range(50):
        w = rng.dirichlet(np.ones(len(xs)))
        x = sum(wi * xi for wi, xi in zip(w, xs, strict=True))
        # The wheel and the geometry are the base robot's: keep its wheel.
        x[:3] = xs[0][:3]
        assert np.all(g @ x < h_con)
        assert all(x[a] * x[b] > x[c] ** 2 for a, b, c in idn._LINK_DET)
        _plausible(idn._robot_of(phys.fields(x, 0.4), base))
    bad = xs[0].copy()
    bad[5] = -1e-3  # the body's S_x below zero: I_by + I_bz < I_bx
    assert not np.all(g @ bad < h_con)
    with pytest.raises(twmr.exceptions.ParameterError, match="triangle"):
        twmr.RobotParams(**idn._robot_of(phys.fields(bad, 0.4), base).to_dict())


def test_the_barrier_method_solves_constrained_least_squares():
    # Against scipy's NNLS (x >= 0), on random problems with active bounds,
    # and a problem whose solution lies on a determinant constraint.
    scipy_opt = pytest.importorskip("scipy.optimize")
    rng = np.random.default_rng(4)
    for _ in range(10):
        a = rng.normal(size=(12, 6))
        b = rng.normal(size=12)
        x_ref, _ = scipy_opt.nnls(a, b)
        x, _ = idn._barrier(a, b, np.full(6, 0.5), -np.eye(6), np.zeros(6), ())
        assert np.allclose(x, x_ref, atol=1e-5)
        # Within the duality gap (1e-7) of the optimum.
        assert np.sum((a @ x - b) ** 2) <= np.sum((a @ x_ref - b) ** 2) + 1e-7
    # min (x0 - 2)^2 + (x1 - 2)^2 + 100 (x2 - 3)^2 with x0 x1 >= x2^2: the
    # unconstrained optimum (2, 2, 3) breaks it; the solution meets it.
    rows = np.diag([1.0, 1.0, 10.0])
    x, _ = idn._barrier(
        rows,
        rows @ [2.0, 2.0, 3.0],
        np.array([3.0, 3.0, 1.0]),
        -np.eye(3),
        np.zeros(3),
        ((0, 1, 2),),
    )
    assert x[0] * x[1] == pytest.approx(x[2] ** 2, rel=1e-5)
    assert x[0] == pytest.approx(x[1], rel=1e-6) and x[0] > 2.0 and x[2] < 3.0


# ------------------------------------------------------------------ identification


def test_identification_recovers_the_base_parameters(other_log):
    log, prior = other_log
    with warnings.catch_warnings():
        warnings.simplefilter("error", idn.IdentificationWarning)  # none
        ident = twmr.identify(log, prior=_study().stated_prior(OTHER))
    true = idn.base_parameters(OTHER)
    # Every base parameter the log identifies, the friction included, within
    # 2 % of the true robot's; m22c and q22 (the arm held level: their sum)
    # as their sum.
    assert ident.at_zero == []
    for i in np.flatnonzero(ident.identified):
        assert abs(ident.value[i] - true[i]) <= 0.02 * abs(true[i]), idn.BASE[i]
    j, k = idn.BASE.index("m22c"), idn.BASE.index("q22")
    assert ident.value[j] + ident.value[k] == pytest.approx(true[j] + true[k], rel=0.02)
    # The robot found has the estimate's base parameters and is a rigid body.
    assert np.allclose(idn.base_parameters(ident.robot), ident.value, rtol=1e-9, atol=1e-12)
    _plausible(ident.robot)
    err = _study().acceleration_error(OTHER, ident.robot, n=300)
    assert err["median_vector"] < 0.02


def test_the_default_prior_identifies_a_robot_of_other_geometry(geometry_log):
    # `twmr identify LOG`: no prior. The geometry comes from the log's sensor
    # description; the robot is plausible, its accelerations within 3 %
    # (median) and 8 % (90th percentile) of the true robot's, no warning.
    with warnings.catch_warnings():
        warnings.simplefilter("error", idn.IdentificationWarning)
        ident = twmr.identify(geometry_log)
    assert ident.geometry["wheel_radius"] == "log sensor"
    assert ident.robot.wheel_radius == GEOMETRY_ROBOT.wheel_radius
    _plausible(ident.robot)
    err = _study().acceleration_error(GEOMETRY_ROBOT, ident.robot, n=300)
    assert err["median_vector"] <= 0.03 and err["p90_vector"] <= 0.08
    # Without the geometry in the log, the reference robot's is used: one
    # line says so, and the robot found is far off.
    meta = dict(geometry_log.meta)
    meta["sensor"] = {k: v for k, v in meta["sensor"].items() if k not in idn.KINEMATICS}
    meta.pop("controller")
    bare = twmr.Log(t=geometry_log.t, state=geometry_log.state, tau=geometry_log.tau, meta=meta)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        wrong = twmr.identify(bare)
    assert any("geometry is the reference robot's" in str(w.message) for w in caught)
    assert _study().acceleration_error(GEOMETRY_ROBOT, wrong.robot, n=300)["median_vector"] > 0.05


def test_least_squares_mapped_onto_a_robot_is_implausible_identify_is_not(other_log):
    # The least-squares estimate alone, matched one field per base parameter
    # with the others kept at the prior (robot_from_base, what identify did
    # before), is no rigid body for this robot: with the prior 20 % off the
    # arm's inertias break the triangle inequality, and so with the default
    # prior. identify's robot is a rigid body, and accurate.
    log, prior = other_log
    for pr in (_study().stated_prior(OTHER), None):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", idn.IdentificationWarning)
            ident = twmr.identify(log, prior=pr)
        geometry, _ = idn.prior_geometry(idn._as_prior(pr), log)
        robot, _ = idn.robot_from_base(
            ident.unconstrained,
            prior=geometry,
            identified=ident.identified,
            weak=ident.weak_directions,
        )
        with pytest.raises(twmr.exceptions.ParameterError, match="arm_inertia"):
            _plausible(robot)
        _plausible(ident.robot)
        assert _study().acceleration_error(OTHER, ident.robot, n=300)["median_vector"] < 0.01


def test_fields_the_log_puts_below_zero_are_held_at_zero(other_log):
    # A log whose wheel friction is negative: the other robot's log with the
    # wheel torques less twice the friction torque, b_w * (wheel rate
    # relative to the body) / n_w at each wheel, as if the motors delivered
    # more than logged. The least squares find b_w = -0.05; the robot holds
    # it at 0, says so, and warns that the least-squares estimate is far
    # from every physical robot. Every field that may be 0 stays >= 0.
    log, prior = other_log
    run = _study().record(OTHER, prior)
    truth = twmr.log.result_log(run, truth=True).true_state()
    r, h, n = OTHER.wheel_radius, 0.5 * OTHER.tread, OTHER.wheel_gear_ratio
    wr = (truth[:, 4] + h * truth[:, 5]) / r - truth[:, 6]
    wl = (truth[:, 4] - h * truth[:, 5]) / r - truth[:, 6]
    tau = log.tau.copy()
    tau[:, 0] -= 2 * OTHER.wheel_viscous_friction * wr / n
    tau[:, 1] -= 2 * OTHER.wheel_viscous_friction * wl / n
    odd = twmr.Log(t=log.t, state=log.state, tau=tau, extra=log.extra, meta=log.meta)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = twmr.identify(odd, prior=_study().stated_prior(OTHER))
    i = idn.BASE.index("b_w")
    assert ident.unconstrained[i] == pytest.approx(-OTHER.wheel_viscous_friction, rel=0.05)
    assert ident.robot.wheel_viscous_friction == 0.0
    assert "wheel_viscous_friction" in ident.at_zero
    assert any("from the nearest physical robot" in str(w.message) for w in caught)
    assert ident.physical_distance > idn.DISTANCE_LIMIT
    for field in idn.ABSOLUTE:
        assert getattr(ident.robot, field) >= 0
    _plausible(ident.robot)


def test_a_prior_that_disagrees_with_the_log_is_reported(other_log):
    # A prior 20 % off that claims 1 %: the estimate, which the log decides
    # where it sees, puts fields many of the prior's stated standard
    # deviations from it: one line names the furthest. The true robot
    # claiming 1 %: no such warning.
    log, _ = other_log
    wrong = idn.Prior(robot=_study().prior_of(OTHER), default_uncertainty=0.01)
    with pytest.warns(idn.IdentificationWarning, match="the prior disagrees with the log"):
        twmr.identify(log, prior=wrong)
    right = idn.Prior(robot=OTHER, default_uncertainty=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error", idn.IdentificationWarning)
        ident = twmr.identify(log, prior=right)
    assert ident.prior_distance < idn.DISTANCE_LIMIT


def test_the_prior_decides_what_the_log_cannot_see(geometry_log):
    # A measured total mass pins it (the log sees m11, which mixes the mass
    # with the wheels' inertia); a field the log hardly informs (the wheel's
    # mass) follows a prior that states it.
    total = GEOMETRY_ROBOT.body_mass + GEOMETRY_ROBOT.arm_mass + GEOMETRY_ROBOT.load_mass
    total += 2 * GEOMETRY_ROBOT.wheel_mass

    def mass(r):
        return r.body_mass + r.arm_mass + r.load_mass + 2 * r.wheel_mass

    plain = twmr.identify(geometry_log)
    assert "wheel_mass" in plain.not_identifiable
    assert abs(mass(plain.robot) / total - 1) > 0.01
    measured = idn.Prior(total_mass=total, uncertainty={"total_mass": 0.001}, geometry=frozenset())
    ident = twmr.identify(geometry_log, prior=measured)
    assert mass(ident.robot) == pytest.approx(total, rel=0.002)
    told = idn.Prior(
        robot=twmr.RobotParams(wheel_mass=0.77),
        uncertainty={"wheel_mass": 0.001},
        geometry=frozenset(),
    )
    assert twmr.identify(geometry_log, prior=told).robot.wheel_mass == pytest.approx(
        0.77, rel=0.005
    )


def test_prior_files(tmp_path):
    (tmp_path / "cad.toml").write_text(
        twmr.RobotParams(body_mass=7.5, wheel_radius=0.08).to_toml(), encoding="utf-8"
    )
    (tmp_path / "prior.toml").write_text(
        '[robot]\nfile = "cad.toml"\nbody_com_height = 0.2\n'
        "[uncertainty]\ndefault = 0.1\nbody_mass = 0.01\nwheel_viscous_friction = 0.05\n"
        "[measured]\ntotal_mass = 14.0\n",
        encoding="utf-8",
    )
    prior = idn.Prior.from_toml(tmp_path / "prior.toml")
    assert prior.robot.body_mass == 7.5 and prior.robot.wheel_radius == 0.08
    assert prior.robot.body_com_height == 0.2
    assert prior.sd("body_mass") == 0.01 and prior.sd("arm_mass") == 0.1
    assert prior.sd("wheel_viscous_friction") == 0.05
    assert prior.sd("arm_viscous_friction") == idn.DEFAULT_UNCERTAINTY["arm_viscous_friction"]
    assert prior.total_mass == 14.0
    # The CAD file gives every key: its geometry is measured.
    assert prior.geometry == frozenset(idn.GEOMETRY)
    # A [robot] table without geometry leaves it to the log.
    partial = idn.Prior.from_toml("[robot]\nbody_mass = 9.0\n")
    assert partial.geometry == frozenset() and partial.robot.body_mass == 9.0
    # A plain parameter file (what identify --out writes) is a prior too.
    plain = idn.Prior.from_toml(tmp_path / "cad.toml")
    assert plain.robot.body_mass == 7.5 and plain.geometry == frozenset(idn.GEOMETRY)
    for text, where in (
        ("[uncertainty]\nbogus = 1.0\n", "uncertainty.bogus"),
        ("[uncertainty]\nbody_mass = -1\n", "uncertainty.body_mass"),
        ("[robot]\nbogus = 1.0\n", "robot.bogus"),
        ("[robot]\nbody_mass = -1.0\n", "robot.body_mass"),
        ("[measured]\nheight = 1.0\n", "measured.height"),
        ("body_mass = 1.0\n[robot]\ntread = 0.3\n", "not both"),
    ):
        with pytest.raises(twmr.exceptions.ConfigError, match=re.escape(where)):
            idn.Prior.from_toml(text)


def test_too_little_excitation_is_reported():
    # The paper's trapezoid never turns the robot: the yaw row is never
    # excited, and one line names its parameters (kept at the prior).
    run = twmr.simulate(twmr.presets.paper().replace(duration=8.0))
    with pytest.warns(idn.ExcitationWarning, match="not excited at all: m22c, p22, q22"):
        ident = twmr.identify(twmr.log.result_log(run))
    yaw = [idn.BASE.index(n) for n in ("m22c", "p22", "q22")]
    assert not ident.identified[yaw].any()
    _plausible(ident.robot)
    # Standing still with real encoders: the motion is within a few counts.
    hold = twmr.presets.paper().replace(duration=5.0, command=twmr.Hold(), encoder_counts=1024)
    with pytest.warns(idn.ExcitationWarning):
        twmr.identify(twmr.log.result_log(twmr.simulate(hold)))


def test_one_line_per_warning_the_detail_in_the_report():
    # A log with several problems (no turning, a noisy pitch, no geometry):
    # each warning is one short line; the report and the result's fields
    # hold the detail.
    sc = twmr.presets.paper().replace(duration=8.0, encoder_counts=1024, pitch_noise=0.002)
    log = twmr.log.result_log(twmr.simulate(sc))
    log = twmr.Log(t=log.t, state=log.state, tau=log.tau, meta={})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = twmr.identify(log)
    assert len(ident.warnings) >= 2
    assert [str(w.message) for w in caught] == ident.warnings
    for line in ident.warnings:
        assert "\n" not in line and len(line) <= 200, line
    assert set(ident.details) - {"notes"} <= {
        "excitation",
        "poorly_determined",
        "prior",
        "physical",
        "geometry",
    }
    for key in ident.details:
        if key != "notes":
            assert len(ident.details[key]) > 50
    report = ident.report()
    for line in ident.warnings:
        assert line in report
    for part in ("## Base parameters", "## Parameter groups", "## Fields", "## Geometry"):
        assert part in report
    json.loads(json.dumps(ident.to_dict()))


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "twmr", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_identify_design_and_the_robot_in_a_scenario(tmp_path, geometry_log):
    # The chain: identify with the default prior -> design -> the identified
    # file as a scenario's [robot] and [model] file.
    path = geometry_log.write(tmp_path / "run.csv")
    out = _cli("replay", str(path), "--controller", "pfc")
    assert out.returncode == 0 and "bit-identical" in out.stdout, out.stderr
    out = _cli(
        "identify",
        str(path),
        "--out",
        str(tmp_path / "robot.toml"),
        "--report",
        str(tmp_path / "report.md"),
        "--compare",
    )
    assert out.returncode == 0, out.stderr
    assert "m22c" in out.stdout and "warning" not in out.stdout
    assert "# Identification report" in (tmp_path / "report.md").read_text(encoding="utf-8")
    out = _cli("identify", str(path), "--report", str(tmp_path / "report.json"))
    assert json.loads((tmp_path / "report.json").read_text())["warnings"] == []
    robot = twmr.RobotParams.from_toml(tmp_path / "robot.toml")  # strict
    out = _cli("design", str(tmp_path / "robot.toml"))
    assert out.returncode == 0, out.stderr
    table = tomllib.loads(out.stdout)["pfc"]
    (tmp_path / "scenario.toml").write_text(
        'duration = 8.0\n[command]\nkind = "trapezoid"\nstart = 1.0\naccel = 1.0\n'
        't_accel = 2.0\nt_cruise = 2.0\n[robot]\nfile = "robot.toml"\n'
        '[model]\nfile = "robot.toml"\nload_mass = 0.0\n[pfc]\n'
        + "".join(f"{k} = {json.dumps(v)}\n" for k, v in table.items()),
        encoding="utf-8",
    )
    out = _cli("simulate", str(tmp_path / "scenario.toml"))
    assert out.returncode == 0, out.stderr
    assert "fell at                -" in out.stdout
    spec = twmr.load_scenario(tmp_path / "scenario.toml")
    assert spec.scenario.params == robot
    bad = _cli("identify", str(tmp_path / "nope.csv"))
    assert bad.returncode == 2 and "nope.csv" in bad.stderr


def test_design_and_scenarios_refuse_an_implausible_file_unless_allowed(tmp_path):
    (tmp_path / "odd.toml").write_text("body_inertia = [0.5, 0.1, 0.1]\n", encoding="utf-8")
    out = _cli("design", str(tmp_path / "odd.toml"))
    assert out.returncode == 2 and "triangle" in out.stderr
    assert _cli("design", str(tmp_path / "odd.toml"), "--allow-implausible").returncode == 0
    # allow_implausible in [robot] reaches its file, and [model] starts from it.
    for table, ok in (("[robot]\nallow_implausible = true\n", True), ("[robot]\n", False)):
        (tmp_path / "s.toml").write_text(
            f'duration = 0.2\n{table}file = "odd.toml"\n', encoding="utf-8"
        )
        if ok:
            spec = twmr.load_scenario(tmp_path / "s.toml")
            assert spec.scenario.params.body_inertia == (0.5, 0.1, 0.1)
        else:
            with pytest.raises(twmr.exceptions.ConfigError, match="odd.toml.*triangle"):
                twmr.load_scenario(tmp_path / "s.toml")
    (tmp_path / "m.toml").write_text(
        'duration = 0.2\n[model]\nfile = "odd.toml"\nallow_implausible = true\n', encoding="utf-8"
    )
    assert twmr.load_scenario(tmp_path / "m.toml").model.body_inertia == (0.5, 0.1, 0.1)


# ------------------------------------------------------------------ the experiment


def test_the_shipped_experiment_is_smooth_and_not_flagged(tmp_path):
    # examples/excitation.toml is twmr.presets.excitation() with the PFC of
    # excitation_controller (the default PFC: EXCITATION_PFC adds nothing,
    # and the file has no [controller] or [pfc] option); on the reference
    # robot its f_d is at its limit
    # on at most 5 % of the ticks, what it would identify is reported before
    # recording (from a simulation of the prior), and identify does not flag
    # its log.
    spec = twmr.load_scenario(ROOT / "examples" / "excitation.toml")
    assert spec.scenario == twmr.presets.excitation()
    assert {**spec.common, **spec.options["pfc"]} == idn.EXCITATION_PFC
    assert spec.make_controller("pfc").options == idn.excitation_controller().options
    controller = spec.make_controller("pfc")
    run = twmr.simulate(spec.scenario, controller)
    assert run.metrics()["saturation_fraction"] <= 0.05 and not run.fallen
    with warnings.catch_warnings():
        warnings.simplefilter("error", idn.IdentificationWarning)
        ident = twmr.identify(twmr.log.result_log(run))
    assert max(ident.group_condition.values()) <= 100
    prior = idn.Prior(robot=_study().prior_of(twmr.RobotParams()))
    before = idn.experiment_information(spec.scenario, prior=prior)
    assert not before.flagged and set(before.group_condition) == set(idn.GROUPS)
    assert before.saturation_fraction <= 0.05
    out = _cli("experiment", str(ROOT / "examples" / "excitation.toml"))
    assert out.returncode == 0 and "would not flag" in out.stdout, out.stderr
    (tmp_path / "prior.toml").write_text(prior.robot.to_toml(), encoding="utf-8")
    out = _cli(
        "experiment",
        str(ROOT / "examples" / "excitation.toml"),
        "--prior",
        str(tmp_path / "prior.toml"),
    )
    assert out.returncode == 0 and "the prior's robot" in out.stdout, out.stderr
    assert "would not flag" in out.stdout
    out = _cli(
        "simulate",
        str(ROOT / "examples" / "excitation.toml"),
        "--log",
        str(tmp_path / "run.csv"),
        "--quiet",
    )
    assert out.returncode == 0, out.stderr
    assert len(twmr.read_log(tmp_path / "run.csv")) == 30000
    # A PFC on the encoders' speed (no fused estimate) on the same
    # experiment chatters between its limits.
    ideal = twmr.simulate(spec.scenario, twmr.PfcController(preset="ideal"))
    assert ideal.metrics()["saturation_fraction"] > 0.5


def test_a_weak_experiment_is_flagged_before_recording():
    # A small, slow excitation without turning: the yaw group is not excited.
    sc = twmr.presets.excitation(amplitude=0.02, yaw_amplitude=0.0, f_max=0.3)
    info = idn.experiment_information(sc)
    assert info.flagged and "not excited at all" in " ".join(info.warnings)
    assert "warning:" in info.summary()


# ------------------------------------------------------------------ wheel radius


def _rescaled_log(log, nominal, *, mocap=5e-4):
    # The log as encoders that assume the wheel radius `nominal` measure it
    # (d and phi_v scale with the radius), with a motion-capture column of
    # the true travel.
    true_r = log.meta["sensor"]["wheel_radius"]
    state = log.state.copy()
    state[:, [0, 1, 4, 5]] *= nominal / true_r
    meta = json.loads(json.dumps(log.meta))
    meta["sensor"]["wheel_radius"] = nominal
    ref = log.extra["true_d"] + mocap * np.random.default_rng(3).standard_normal(len(log))
    return twmr.Log(t=log.t, state=state, tau=log.tau, extra={"ref_d": ref}, meta=meta)


def test_the_wheel_radius_is_calibrated_from_a_position_reference():
    # The robot of other geometry rolls on 75 mm; its encoders assume 76.5 mm
    # (+2 %). From a motion-capture column the calibration finds 75 mm within
    # 0.05 %, and identify uses it on its own: the robot found has that
    # radius and accelerations within 0.1 % (0.012 % measured, median); with
    # the nominal radius they are off by 20 times that (0.49 %, 41 times).
    run = _study().record(GEOMETRY_ROBOT, _study().default_model(GEOMETRY_ROBOT))
    truth = twmr.log.result_log(run, truth=True)
    log = _rescaled_log(truth, 1.02 * GEOMETRY_ROBOT.wheel_radius)
    cal = idn.calibrate_wheel_radius(log)
    assert cal.radius == pytest.approx(GEOMETRY_ROBOT.wheel_radius, rel=5e-4)
    assert cal.stderr < 1e-4 * cal.radius
    ident = twmr.identify(log)
    assert ident.wheel_radius is not None and ident.geometry["wheel_radius"] == "calibrated"
    assert ident.robot.wheel_radius == pytest.approx(GEOMETRY_ROBOT.wheel_radius, rel=5e-4)
    err = _study().acceleration_error(GEOMETRY_ROBOT, ident.robot, n=300)
    nominal = twmr.identify(log, wheel_radius=1.02 * GEOMETRY_ROBOT.wheel_radius)
    err_nominal = _study().acceleration_error(GEOMETRY_ROBOT, nominal.robot, n=300)
    assert err["median_vector"] < 0.001
    assert err_nominal["median_vector"] > 20 * err["median_vector"]
    # A straight run and its measured end distance (the paper's trapezoid at
    # 1 m/s^2, as in the doc's radius table: at 1.5 m/s^2 the default PFC
    # falls on this robot).
    straight = twmr.presets.paper().replace(
        params=GEOMETRY_ROBOT,
        duration=12.0,
        encoder_counts=1024,
        command=twmr.Trapezoid(start=1.0, accel=1.0, t_accel=5.0, t_cruise=5.0),
    )
    run = twmr.simulate(straight, idn.excitation_controller(_study().default_model(GEOMETRY_ROBOT)))
    assert not run.fallen
    log = _rescaled_log(twmr.log.result_log(run, truth=True), 1.02 * GEOMETRY_ROBOT.wheel_radius)
    end = round(float(run.state[-1, 0] - run.state[0, 0]), 3)
    cal = idn.calibrate_wheel_radius(log, end_distance=end)
    assert cal.radius == pytest.approx(GEOMETRY_ROBOT.wheel_radius, rel=5e-4)
    out = _cli(
        "calibrate",
        str(log.write(Path(tempfile.mkdtemp()) / "straight.csv")),
        "--end-distance",
        str(end),
    )
    assert out.returncode == 0 and f"{cal.radius:.6g}" in out.stdout, out.stderr
    with pytest.raises(twmr.exceptions.InputError, match="too little"):
        idn.calibrate_wheel_radius(log.slice(0.0, 0.5), end_distance=0.01)


def test_a_mujoco_log_identifies_and_calibrates_the_rolling_radius():
    # MuJoCo's rigid bodies and soft contact make the log (the controller on
    # encoder odometry, a motion-capture column): on a soft tyre whose
    # rolling radius is 1.8 % short of the wheel's, identify with the default
    # prior calibrates it, and the robot found is plausible with
    # accelerations within 3 % (median) and 8 % (90th percentile); the PFC
    # designed from it tracks the paper scenario in MuJoCo. The calibration
    # from the excitation log's reference and from a straight run's end
    # distance are within 0.5 % of the contact's rolling radius.
    pytest.importorskip("mujoco")
    mod = _study()
    r = mod.mujoco_study(GEOMETRY_ROBOT, timeconst=mod.SOFT)
    _plausible(r["ident"].robot)
    assert r["accel"]["median_vector"] <= 0.03 and r["accel"]["p90_vector"] <= 0.08
    assert not r["paper"]["fallen"] and r["paper"]["rms_position_error"] <= 0.025
    _, radii = mod.radius_table(GEOMETRY_ROBOT)
    for label, v in radii.items():
        assert v["end"].radius == pytest.approx(v["rolling"], rel=0.005), label
        assert v["ref"].radius == pytest.approx(v["rolling"], rel=0.005), label
    soft = radii[next(k for k in radii if k.startswith("soft"))]
    assert soft["rolling"] < 0.99 * GEOMETRY_ROBOT.wheel_radius


# ------------------------------------------------------------------ misc


def test_a_noisy_pitch_estimate_needs_the_gyro(other_log):
    # 0.002 rad of white noise on the logged pitch becomes ~0.5 rad/s^2 of
    # noise in its filtered second derivative, an error in the variables
    # that wrecks the fit (warned); the gyro's integral has no such noise, so
    # pitch_from="gyro" keeps the identified inertial parameters within 5 %.
    _, prior = other_log
    sc = twmr.presets.excitation(params=OTHER).replace(pitch_noise=0.002)
    log = twmr.log.result_log(twmr.simulate(sc, idn.excitation_controller(prior)))
    true = idn.base_parameters(OTHER)
    with warnings.catch_warnings():
        warnings.simplefilter("error", idn.IdentificationWarning)
        ident = twmr.identify(log, prior=_study().stated_prior(OTHER), pitch_from="gyro")
    for i, n in enumerate(idn.BASE):
        if ident.identified[i] and n not in ("b_w", "c_w", "b_a", "c_a"):
            assert abs(ident.value[i] - true[i]) <= 0.05 * abs(true[i]), n
    with pytest.warns(idn.IdentificationWarning):
        bad = twmr.identify(log, prior=_study().stated_prior(OTHER), pitch_from="angle")
    assert (
        max(abs(bad.value[i] - true[i]) / abs(true[i]) for i in range(len(true)) if true[i]) > 0.1
    )


def test_a_log_too_long_is_refused_before_work(monkeypatch, other_log):
    # The regressor holds 60 numbers per row: a log beyond MAX_ROWS is refused
    # with a clear error instead of exhausting memory.
    log, prior = other_log
    monkeypatch.setattr(idn, "MAX_ROWS", len(log) - 1)
    with pytest.raises(twmr.exceptions.InputError, match="rows, more than"):
        twmr.identify(log, prior=prior)


# ------------------------------------------------------------------ the doc's tables

# How far a fresh run's figures may be from the documented ones
# (tests/_doc_numbers.py). The logs come from a closed loop in which a
# last-bit difference can flip an encoder count and make another draw of the
# quantization noise; the simulator's transcendental functions come from the
# libm crate, so its runs (and these logs) are bit-identical on any machine.
# What may differ is the identification's own arithmetic (numpy's SIMD
# paths, BLAS), which moves an estimate by about 1e-12 of itself: at most a
# flip of a figure's last printed digit. So every tolerance is one unit of
# the last printed digit (with half a unit of slack for the comparison of
# floats); a fresh run on this machine gives the documented figures exactly.
# (Before the libm crate, glibc's FMA and non-FMA variants made another noise
# draw, and the tolerances were what another draw gives: 4 standard errors,
# twice the spread of five noise seeds.)
#
# An estimate with a standard error (the base parameters, the largest
# errors of the five robots), beyond the rounding of its printed digits, in
# units of the standard error of the difference of two estimates,
# sqrt(se_doc^2 + se_fresh^2): a flip of the 6th significant digit is at
# most 0.69 of it (the reference robot's `B`, 1 with 5.1e-6).
K_STDERR = 1.0
UNDERSTATED: dict[tuple[str, str], float] = {}
TOLERANCE: dict[str, Any] = {
    # The standard error itself (2 significant digits), a ratio (when the
    # same fields are held at 0 in both).
    "stderr_ratio": (0.9, 1.1),
    # Condition numbers (3 significant digits), relative.
    "condition": 0.015,
    # Largest pitch, deg (1 decimal).
    "pitch": 0.15,
    # Acceleration errors (medians, percentiles), percentage points (3 decimals).
    "acceleration": 0.0015,
    # The share of ticks with f_d at its limit, percentage points (1 decimal).
    "saturation": 0.15,
    # The weak direction's coefficients (3 decimals).
    "coefficient": 0.001,
    # The identified combination (6 significant digits), relative, and its
    # error, percentage points (2 decimals).
    "combination": 1.5e-5,
    "combination_error": 0.015,
    # PFC on the paper scenario: RMS and final position error, m (4 decimals).
    "position": 0.00015,
    # Window table, percentage points: the largest inertial error (2
    # decimals), the wheels' and the arm's friction (1 decimal).
    "window_inertial": 0.015,
    "window_wheel": 0.15,
    "window_arm": 0.15,
    # Other noise seeds, percentage points (2 decimals).
    "seeds_inertial": 0.015,
    "seeds_friction": 0.015,
}
# Not compared: the timing (the machine's).


def _within(d: _doc_numbers.Deviation) -> bool:
    if d.kind == "time":
        return True
    if d.kind == "exact":
        return d.amount == 0
    if d.kind == "stderr_ratio":
        lo, hi = TOLERANCE["stderr_ratio"]
        return lo <= d.amount <= hi
    if d.kind == "stderr":
        return d.amount <= K_STDERR * UNDERSTATED.get((d.section, d.name), 1.0)
    return d.amount <= TOLERANCE[d.kind]


def _assert_matches(doc: str, fresh: str) -> None:
    """The same text, and every number within its tolerance."""
    bad = [d for d in _doc_numbers.deviations(doc, fresh) if not _within(d)]
    assert not bad, "\n".join(
        f"{d.where} ({d.kind}): documented {d.doc}, fresh {d.fresh}, {d.amount:.3g}" for d in bad
    )


def _block(key: str) -> str:
    """The table ``identification.<key>`` of docs/identification.md."""
    return _docs.between("identification.md", f"identification.{key}").strip()


def test_doc_default_prior_tables_match_a_fresh_run():
    # The default prior on the robot of other geometry, and on five robots:
    # the targets (a plausible robot, accelerations within 3 %
    # median and 8 % at the 90th percentile, no warning; the robot runs in
    # a scenario from its file and in twmr design), and the documented
    # tables within their uncertainty.
    mod = _study()
    results = mod.default_results(timing_runs=1)
    r = results[mod.DEFAULT_NAME]
    assert r["plausible"] and not r["warnings"]
    assert r["accel"]["median_vector"] <= 0.03 and r["accel"]["p90_vector"] <= 0.08
    for run in (r["usable"]["robot"], r["usable"]["true"], r["paper"]):
        assert not run["fallen"] and run["rms_position_error"] <= 0.025
    assert all(r["replay"].values())
    _assert_matches(_block("default"), mod.default_text(results).strip())
    text, robots = mod.robots_table()
    for name, v in robots.items():
        assert v["plausible"] and not v["warnings"], name
        assert v["accel"]["median_vector"] <= 0.03 and v["accel"]["p90_vector"] <= 0.08, name
    _assert_matches(_block("robots"), text.strip())


def test_doc_study_tables_match_a_fresh_run():
    # The two robots with a prior 20 % off that says so: every identified
    # base parameter (friction included) within 2 %, with every noise seed;
    # accelerations within 2 % (median); the PFC designed from the
    # identified robot tracks the paper scenario on the true robot with RMS
    # <= 0.025 m; the log replays bit-identically.
    mod = _study()
    results = mod.study_results(timing_runs=1)
    for r in results.values():
        for row in r["table"]:
            if row["identified"] and np.isfinite(row["error"]):
                assert abs(row["error"]) <= 0.02, row
        assert all(max(v, 0 if np.isnan(f) else f) <= 0.02 for v, f in r["seeds"])
        assert r["accel"]["median_vector"] < 0.02 and r["plausible"]
        assert not r["paper"]["fallen"] and r["paper"]["rms_position_error"] <= 0.025
        assert all(r["replay"].values())
    _assert_matches(_block("study"), mod.study_text(results).strip())


def test_doc_experiment_and_implausible_tables_match_a_fresh_run():
    # The shipped experiment saturates on at most 5 % of the ticks of every
    # robot and is not flagged, before recording or on its log; the least
    # squares mapped one field per base parameter are no rigid body where
    # identify's robot is.
    mod = _study()
    text, rows = mod.experiment_table()
    for name, v in rows.items():
        if name.endswith("shipped"):
            assert v["saturation"] <= 0.05 and not v["warns"] and not v["before"].flagged, name
    _assert_matches(_block("experiment"), text.strip())
    text, rows = mod.implausible_table()
    for name, v in rows.items():
        assert v["old"] != "plausible" and v["plausible"], name
    _assert_matches(_block("implausible"), text.strip())


def test_doc_mujoco_sections_have_a_fresh_runs_text():
    # MuJoCo's figures are its solver's (not bit-stable across its
    # versions): the sections must have a fresh run's text, their targets
    # are checked above (test_a_mujoco_log_identifies_...).
    pytest.importorskip("mujoco")
    mod = _study()
    fresh = mod.mujoco_text(mod.mujoco_results()).strip().splitlines()
    doc = _block("mujoco").splitlines()
    assert len(doc) == len(fresh)
    for d, f in zip(doc, fresh, strict=True):
        # The same words between the numbers (a field "set to 0" may come
        # and go with the noise).
        assert _doc_numbers.NUMBER.sub("#", _doc_numbers.CLAMPED.sub("", d)) == (
            _doc_numbers.NUMBER.sub("#", _doc_numbers.CLAMPED.sub("", f))
        ), (d, f)
