"""The slip contact model and the sensors as a robot has them: properties of
the simulator's new channels, the scenario file keys, the MuJoCo loop's
sensors and events, and docs/mujoco.md's tables against a fresh run. Each
feature is also exercised on a robot other than the reference one (OTHER).
"""

from __future__ import annotations

import math
from pathlib import Path

import _docs
import numpy as np
import pytest

import twmr
from twmr import config, sensing
from twmr.exceptions import InputError

ROOT = Path(__file__).resolve().parent.parent
OTHER = twmr.RobotParams(
    body_mass=15.0,
    wheel_radius=0.12,
    wheel_spin_inertia=0.008,
    wheel_diametral_inertia=0.004,
    load_mass=2.0,
)


def _study():
    return _docs.study("slip")


def _short(params: twmr.RobotParams, duration: float = 3.0) -> twmr.Scenario:
    return twmr.scenarios.paper().replace(params=params, duration=duration)


@pytest.mark.parametrize("params", [twmr.RobotParams(), OTHER])
def test_odometry_on_rolling_wheels_is_the_truth(params):
    # Rolling without slip: d = R_w ((alpha_r + alpha_l) / 2 + theta_p) holds
    # exactly (eq. 1-2), so encoder odometry gives the controller the true d
    # and d' up to rounding, and the run is the ideal one to 1e-9.
    sc = _short(params)
    a = twmr.simulate(sc, twmr.PfcController())
    b = twmr.simulate(sc.replace(odometry=True), twmr.PfcController())
    assert not a.fallen
    np.testing.assert_allclose(b.state, a.state, atol=1e-9)


@pytest.mark.parametrize("params", [twmr.RobotParams(), OTHER])
def test_slip_model_with_good_grip_tracks_like_rolling(params):
    # With the exact state measured, slip only matters at the trapezoid's
    # corners (brief spins): over the hold and the first corner the PFC's
    # error on the slip model stays within 2 mm RMS of the rolling one, and
    # the wheels do spin there (slip > 0.5 m/s: the model is exercised).
    # The PFC for exact measurements (preset="ideal"): the robot-ready
    # default's traction control keeps the wheels from spinning at all.
    sc = _short(params)
    ideal = {"preset": "ideal"}
    ref = twmr.simulate(sc, twmr.PfcController(**ideal))
    r, wheels = twmr.sim.simulate_with_wheels(sc.replace(friction=1.0), twmr.PfcController(**ideal))
    assert wheels is not None and not r.fallen
    x = r.state
    slip = x[:, 4] - params.wheel_radius * (0.5 * (wheels[:, 2] + wheels[:, 3]) + x[:, 6])
    assert np.abs(slip).max() > 0.5
    got, want = r.metrics()["rms_position_error"], ref.metrics()["rms_position_error"]
    assert abs(got - want) < 2e-3, (got, want)


def test_encoders_count_the_slip():
    # The sensor reads d from the wheel angles: a wheel spun 1 rad past
    # rolling reads R_w / 2 more travel (the mean of both wheels), and the
    # rate likewise; with the wheels rolling it reads the true d.
    p = OTHER
    sc = twmr.Scenario(params=p, odometry=True)
    s = sensing.Sensors(sc)
    x = np.array([0.3, 0.0, 0.1, 1.4, 0.5, 0.0, 0.2, 0.0])
    w = sensing.rolling_wheels(p, x)
    np.testing.assert_allclose(s.read(x, w, 1e-3)[0][[0, 4]], x[[0, 4]], atol=1e-12)
    spun = w + np.array([1.0, 0.0, 10.0, 0.0])
    m = s.read(x, spun, 1e-3)[0]
    assert m[0] == pytest.approx(x[0] + 0.5 * p.wheel_radius, abs=1e-12)
    assert m[4] == pytest.approx(x[4] + 5.0 * p.wheel_radius, abs=1e-12)
    # Heading from the wheel difference: R_w / L_t (alpha_r - alpha_l).
    assert m[1] == pytest.approx(p.wheel_radius / p.tread, abs=1e-12)


@pytest.mark.parametrize("params", [twmr.RobotParams(), OTHER])
def test_imu_estimate_bias_and_acceleration(params):
    # Complementary filter est <- k (est + ts g) + (1 - k) tilt, k = T/(T+ts).
    # At rest with a gyro bias b its fixed point is est - tilt = k ts b /
    # (1 - k) = T b exactly. Under a constant acceleration a (accelerometer
    # at the axle) the tilt is theta_p - atan2(a, g) exactly (f_x = a cos -
    # g sin, f_z = a sin + g cos), and so is the estimate, gyro unbiased.
    ts, tc, bias = 1e-3, 0.2, 0.01
    # The IMU chip's own filter (output="angle").
    chip = sensing.Imu(time_constant=tc, output="angle")
    sc = twmr.Scenario(params=params, gyro_bias=bias, imu=chip)
    s = sensing.Sensors(sc)
    x = np.array([0.0, 0.0, 0.05, 1.4, 0.0, 0.0, 0.0, 0.0])
    w = sensing.rolling_wheels(params, x)
    for _ in range(5000):  # 25 time constants
        m = s.read(x, w, ts)[0]
    assert m[2] - x[2] == pytest.approx(tc * bias, rel=1e-6)
    assert m[6] == pytest.approx(bias, abs=1e-15)
    s = sensing.Sensors(twmr.Scenario(params=params, imu=chip))
    a = 2.0
    for k in range(5000):
        x[4] = a * k * ts
        m = s.read(x, sensing.rolling_wheels(params, x), ts)[0]
    assert m[2] == pytest.approx(x[2] - math.atan2(a, params.gravity), abs=1e-9)


def test_simulate_and_the_python_loop_share_the_sensor_model():
    # run_closed_loop(engine="twmr") measures through twmr.sensing.Sensors,
    # the simulator's own code: with quantized odometry, gyro noise, bias,
    # an IMU, a sensor fault and an actuator limit it reproduces simulate()
    # bit for bit, on a robot other than the reference one.
    from twmr import mujoco_check as mc
    from twmr.events import ActuatorLimit, SensorFault

    sc = _short(OTHER, 1.5).replace(
        encoder_counts=1024,
        gyro_noise=0.01,
        gyro_bias=0.005,
        imu=sensing.Imu(time_constant=0.3, accel_noise=0.05, height=0.3),
        events=(
            SensorFault(time=0.5, duration=0.05, fault="freeze"),
            ActuatorLimit(time=0.8, duration=0.2, factor=0.5),
        ),
    )
    ref = twmr.simulate(sc, twmr.LqrController())
    run = mc.run_closed_loop(sc, twmr.LqrController().for_robot(OTHER), engine="twmr")
    np.testing.assert_array_equal(run.state, ref.state[: len(run.t)])


def test_scenario_fields_and_files():
    sc = twmr.scenarios.paper().replace(
        params=OTHER,
        friction=0.6,
        slip_velocity=0.05,
        odometry=True,
        gyro_bias=0.01,
        imu=sensing.Imu(time_constant=0.3, accel_noise=0.05, height=0.2),
    )
    back = config.loads(config.dumps(sc)).scenario
    assert back == sc
    # A file without [contact] is rolling contact.
    assert config.loads(config.dumps(twmr.scenarios.paper())).scenario.friction is None
    with pytest.raises(InputError, match="friction"):
        twmr.Scenario(friction=-1.0)
    with pytest.raises(InputError, match="slip_velocity"):
        twmr.Scenario(slip_velocity=0.0)
    with pytest.raises(InputError, match="time_constant"):
        sensing.Imu(time_constant=0.0)
    with pytest.raises(twmr.exceptions.ConfigError, match="frction"):
        config.loads("[contact]\nfrction = 1.0\n")
    # Too stiff for the step: refused before the run, naming the field.
    with pytest.raises(InputError, match="slip_velocity"):
        twmr.simulate(sc.replace(friction=2.0, slip_velocity=0.001), twmr.PfcController())


def test_a_contact_too_stiff_for_the_step_is_refused_before_it_can_fall():
    # The slip law is stiff where it is linear: the slip decays at a rate
    # lambda (SlipPlant::stiffness, taken at the initial state with the
    # static load), and RK4 is stable for lambda dt up to 2.785 only for
    # that load and pose. The defaults study's heavy robot (14 kg body, 3 kg
    # load) on a 2 m step under the default PFC with slip.toml's sensors at
    # friction 1.9 runs at lambda dt 1.62 with slip.toml's 50 us: accepted
    # under the former limit of 2, it fell at 3.5 s, a numerical instability
    # of the contact (the loop leans and loads the wheels beyond the static
    # estimate). The limit is 1 now: refused, naming the field, before any
    # work; at half the step (lambda dt 0.81) the same run stands, and it is
    # converged: a quarter of the step gives the same path within 1 mm.
    defaults = _docs.study("defaults")
    sc = defaults._robot_sensing(
        twmr.Scenario(
            command=twmr.Step(start=1.0, distance=2.0), params=defaults.HEAVY, duration=6.0
        ),
        1.9,
    )
    assert sc.physics_dt == 5e-5 and sc.slip_velocity == 0.02
    with pytest.raises(InputError, match="slip_velocity.*lambda dt"):
        twmr.simulate(sc, twmr.PfcController(defaults.HEAVY))
    half, quarter = (
        twmr.simulate(sc.replace(physics_dt=sc.physics_dt / k), twmr.PfcController(defaults.HEAVY))
        for k in (2, 4)
    )
    assert half.fall_time is None and quarter.fall_time is None
    assert np.max(np.abs(half.state[:, 0] - quarter.state[:, 0])) < 1e-3


def test_slip_rollout_default_is_the_cores():
    x0 = sensing.slip_state(OTHER, twmr.Plant(OTHER).equilibrium()[0])
    tau = (1.0, 1.0, 0.0)
    a = sensing.slip_rollout(OTHER, x0, tau, 2.5e-4, 50, friction=0.5)
    b = sensing.slip_rollout(
        OTHER, x0, tau, 2.5e-4, 50, friction=0.5, slip_velocity=sensing.DEFAULT_SLIP_VELOCITY
    )
    np.testing.assert_array_equal(a, b)
    c = twmr._core.slip_rollout(OTHER, 0.5, x0, tau, 2.5e-4, 50)
    np.testing.assert_array_equal(a, c)


def _documented(name: str) -> str:
    return _docs.between("mujoco.md", f"slip.{name}")


def test_odometry_table_of_the_slip_model_matches_a_fresh_run():
    # docs/mujoco.md's table of the controllers on encoder odometry in
    # twmr's slip model, rerun (12 paper-scenario runs) and compared as text.
    assert _documented("odometry-twmr") == _study().odometry_table("twmr")


def test_mujoco_open_loop_slip_agrees():
    # The full wheel torque on a floor of friction 2.0: the wheels spin up
    # to 40 m/s of slip within 0.1 s. twmr's slip model follows MuJoCo
    # (documented: 1.28 mm, 4.14 mrad, spin 455.6 / 454.5 rad/s); the
    # rolling model, which cannot spin a wheel, is 0.2 m and 0.4 rad off.
    pytest.importorskip("mujoco")
    study = _study()
    p = twmr.RobotParams()
    hold = float(twmr.Plant(p).equilibrium()[1][2])
    lim = p.wheel_torque_limit
    c = study.open_loop_case(p, 2.0, (lim, lim, hold), 0.1)
    mj, sl, ro = c["mujoco"], c["slip"], c["rolling"]
    assert np.abs(c["mujoco_slip"]).max() > 10.0
    assert np.abs(sl[:, 0] - mj[:, 0]).max() < 5e-3
    assert np.abs(sl[:, 2] - mj[:, 2]).max() < 15e-3
    assert np.abs(ro[:, 0] - mj[:, 0]).max() > 0.1
    spin_mj = c["mujoco_wheels"][-1, 2] + mj[-1, 6]
    assert sl[-1, 10] + sl[-1, 8] == pytest.approx(spin_mj, rel=0.02)
    row = study.open_loop_table([("full wheel torque (1.25 N m), mu 2.0, 0.1 s", c)])
    assert row.splitlines()[2] in _documented("open-loop")


def test_mujoco_loop_applies_pushes_and_load_changes():
    # A 40 N push for 0.1 s (4 N s) at the body's CoG moves the balancing
    # robot: MuJoCo's trajectory departs from the unpushed one, and the
    # same scenario on twmr's plant departs alike (to 20 %: both conserve
    # the impulse; the contacts differ). A load dropped at 0.3 s shows too.
    pytest.importorskip("mujoco")
    from twmr import mujoco_check as mc

    base = twmr.Scenario(command=twmr.Hold(), params=OTHER, duration=0.8)
    pushed = base.replace(events=(twmr.Push(time=0.2, force=40.0, duration=0.1),))
    a = mc.run_closed_loop(base, twmr.LqrController())
    b = mc.run_closed_loop(pushed, twmr.LqrController())
    ref = twmr.simulate(pushed, twmr.LqrController())
    moved_mj = np.abs(b.state[:, 0] - a.state[:, 0]).max()
    moved_tw = np.abs(ref.state[:, 0]).max()
    assert moved_mj > 0.02
    assert moved_mj == pytest.approx(moved_tw, rel=0.2)
    dropped = base.replace(events=(twmr.LoadChange(time=0.3, mass=0.0),))
    c = mc.run_closed_loop(dropped, twmr.LqrController())
    assert np.abs(c.state[:, 2] - a.state[:, 2]).max() > 0.01


def test_a_log_of_a_slipping_run_counts_the_slipping_wheels():
    # The log's raw encoder columns are the counts of the true wheel angles
    # (the slip model's, not the rolling kinematics', which differ once the
    # wheels spin), and its measured state is what the controller was
    # given (the run repeated), not the true one.
    from twmr.log import result_log

    sc = _short(OTHER, 2.0).replace(friction=0.6, encoder_counts=1024, odometry=True)
    r, wheels = twmr.sim.simulate_with_wheels(sc, twmr.MpcController())
    assert wheels is not None
    log = result_log(r)
    step = 2 * math.pi / (1024 * OTHER.wheel_gear_ratio)
    enc = log.extra["enc_r"]
    assert np.abs(enc - wheels[:, 0] / step).max() <= 0.5 + 1e-9
    rolling = (r.state[:, 0] + 0.5 * OTHER.tread * r.state[:, 1]) / OTHER.wheel_radius
    assert np.abs(enc * step - (rolling - r.state[:, 2])).max() > 10 * step
    assert log.meta["sensor"]["friction"] == 0.6 and log.meta["sensor"]["odometry"]
    # The measured d is the odometry's (the slip counted), not the truth.
    assert np.abs(log.state[:, 0] - r.state[:, 0]).max() > 1e-3


def test_mujoco_wheel_angles_give_its_odometry():
    # MujocoRobot.wheels() in twmr's convention: the simulator's odometry
    # from them is MujocoRobot.odometry() (R_w (mean hinge angle + theta_p)
    # from the start), also while the wheels spin on a slippery floor.
    pytest.importorskip("mujoco")
    from twmr import mujoco_check as mc

    x0 = twmr.Plant(OTHER).equilibrium()[0]
    robot = mc.MujocoRobot(OTHER, x0, contact=mc.Contact(friction=0.3))
    s = sensing.Sensors(twmr.Scenario(params=OTHER, odometry=True))
    worst_slip = 0.0
    for _ in range(200):
        robot.step((1.0, 1.0, 0.0))
        m = s.read(robot.state(), robot.wheels(), 2.5e-4)[0]
        np.testing.assert_allclose(m[[0, 4]], robot.odometry()[[0, 4]], atol=1e-12)
        worst_slip = max(worst_slip, float(np.abs(robot.slip()).max()))
    assert worst_slip > 1.0
