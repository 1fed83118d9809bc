"""Robot-ready by default: the pitch from raw IMU channels inside the
controller, options given once for every kind, and the same bits on any
machine. (The defaults' figures are checked against docs/defaults.md by
tests/test_defaults.py.)"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import twmr
from twmr import config, kinds
from twmr.exceptions import ConfigError
from twmr.sensing import Imu, Sensors, rolling_wheels

ROOT = Path(__file__).resolve().parents[1]
SLIP = ROOT / "examples" / "slip.toml"
# A robot other than the reference one.
OTHER = twmr.RobotParams(body_mass=13.0, body_com_height=0.28, arm_mass=1.8, load_mass=2.0)


def _imu_scenario(**kw: object) -> twmr.Scenario:
    """The paper command on OTHER, rolling, encoders quantized, a noisy biased
    gyro and a raw IMU 0.3 m up."""
    sc = twmr.presets.paper().replace(
        params=OTHER,
        encoder_counts=1024,
        gyro_noise=0.01,
        gyro_bias=0.005,
        imu=Imu(accel_noise=0.05, height=0.3),
        duration=12.0,
    )
    return dataclasses.replace(sc, **kw)


def test_a_python_loop_through_tick_with_imu_is_the_simulator_to_the_bit() -> None:
    """The sensor model's raw reading handed to ``tick(t, encoders, imu)``
    from Python, with the plant stepped in Python, gives the simulator's
    torques bit for bit: the estimator is inside the controller, not in the
    simulator."""
    sc = _imu_scenario(duration=2.0)
    p = sc.params
    run = twmr.simulate(sc, twmr.PfcController())
    c = twmr.PfcController(p.replace(load_mass=0.0))
    plant = twmr.Plant(p)
    x = sc.resolved_initial_state()
    c.reset(sc.command, x)
    meter = Sensors(sc)
    sub = int(round(c.ts / sc.physics_dt))
    lim = np.array([p.wheel_torque_limit, p.wheel_torque_limit, p.arm_torque_limit])
    for k in range(len(run.t)):
        m, imu = meter.read(x, rolling_wheels(p, x), c.ts)
        assert imu is not None and np.isnan(m[2])
        tau = np.asarray(c.tick(k * c.ts, m, imu))
        assert tau.tobytes() == run.tau_command[k].tobytes(), k
        x = np.asarray(plant.rollout(x, np.clip(tau, -lim, lim), sc.physics_dt, sub))[-1]


def _pitch_error(compensation: bool) -> float:
    """The largest |pitch estimate - true pitch| (rad) of the default PFC
    while it accelerates the trapezoid (1.5 m/s^2, t = 1-6 s; after the
    first 2 s, once the start has decayed)."""
    sc = _imu_scenario(imu=Imu(height=0.0))
    c = twmr.PfcController(attitude_compensation=compensation)
    p = sc.params
    cc = c.for_robot(p)
    plant = twmr.Plant(p)
    x = sc.resolved_initial_state()
    cc.reset(sc.command, x)
    meter = Sensors(sc)
    sub = int(round(cc.ts / sc.physics_dt))
    worst = 0.0
    for k in range(6000):
        m, imu = meter.read(x, rolling_wheels(p, x), cc.ts)
        tau = np.asarray(cc.tick(k * cc.ts, m, imu))
        if k >= 2000:
            worst = max(worst, abs(cc.info()["theta_p"] - x[2]))
        x = np.asarray(plant.rollout(x, tau, sc.physics_dt, sub))[-1]
    return worst


def test_the_estimator_subtracts_the_robots_own_acceleration() -> None:
    """While the robot accelerates at 1.5 m/s^2 the accelerometer's tilt is
    off by atan(1.5 / 9.81) = 0.15 rad. The uncompensated filter lets that
    through its low-pass at 1/T (T = 2 s: the acceleration lasts 5 s, so most
    of it); compensated, the estimate stays within 0.02 rad (the noise of
    the differenced encoders and gyro, and the gyro-bias state still
    converging to the 0.005 rad/s bias)."""
    compensated, plain = _pitch_error(True), _pitch_error(False)
    assert compensated < 0.02, compensated
    assert plain > 0.05 and plain > 4 * compensated, (plain, compensated)


@pytest.mark.parametrize("kind", kinds.NAMES)
def test_raw_imu_runs_log_and_replay_bit_identically(tmp_path: Path, kind: str) -> None:
    """A run whose controller estimated its pitch logs the raw channels (the
    encoders' d before the pitch is added, the gyro and the accelerometer)
    beside the state it acted on, and replays through the tick bit for bit."""
    sc = dataclasses.replace(config.load(SLIP).scenario, duration=2.0)
    r = twmr.simulate(sc, kinds.get(kind).cls())
    lg = twmr.read_log(r.to_log(tmp_path / "run.csv"))
    for c in ("d_wheels", "d_wheels_dot", "gyro_pitch", "accel_x", "accel_z"):
        assert c in lg.extra, c
    assert np.all(np.isfinite(lg.state))
    # The state columns: the estimate, near the true pitch.
    assert np.max(np.abs(lg.state[500:, 2] - r.state[500:, 2])) < 0.05
    assert twmr.replay(lg, kinds.get(kind).cls()).identical()


def test_the_chips_own_angle_is_still_an_input() -> None:
    """``Imu(output="angle")``: the measured state's pitch is the chip's
    uncompensated filter (the run hands no raw IMU to the tick), and it is
    worse than the controller's estimator while accelerating."""
    raw = twmr.simulate(_imu_scenario(), twmr.PfcController())
    angle_sc = _imu_scenario(imu=Imu(height=0.3, output="angle"))
    angle = twmr.simulate(angle_sc, twmr.PfcController())
    assert not raw.fallen and not angle.fallen
    out = twmr._rust.core.simulate(
        angle_sc.to_dict(), twmr.PfcController(OTHER.replace(load_mass=0.0))
    )
    assert out["imu"] is None and np.all(np.isfinite(out["measured"][:, 2]))
    # While accelerating (t = 2-6 s), the chip's pitch is off by about
    # atan(1.5 / g) at its steady state; the controller's estimate is not.
    chip_error = np.abs(out["measured"][2000:6000, 2] - out["state"][2000:6000, 2]).max()
    assert chip_error > 0.05
    assert raw.metrics()["rms_position_error"] < angle.metrics()["rms_position_error"]


SHARED_FILE = """
name = "shared options"
duration = 2.0
[controller]
kind = "pfc"
slip_speed = 0.4
traction_limit = 0.9
[pfc]
t_clrt = 0.5
[lqr]
q_position = 500.0
"""


def test_options_every_kind_has_are_given_once_and_kept_by_switching_kind() -> None:
    sf = config.loads(SHARED_FILE)
    for kind in kinds.NAMES:
        c = sf.make_controller(kind)
        assert c.options["slip_speed"] == 0.4 and c.options["traction_limit"] == 0.9
    assert sf.make_controller("pfc").options["t_clrt"] == 0.5
    assert "t_clrt" not in sf.make_controller("lqr").options
    assert sf.make_controller("lqr").options["q_position"] == 500.0
    # Written back, the shared options go to [controller] again.
    r = twmr.simulate(twmr.presets.paper().replace(duration=0.1), sf.make_controller("lqr"))
    back = config.loads(_dump(r))
    assert back.common == {"slip_speed": 0.4, "traction_limit": 0.9}
    assert back.controller == "lqr" and back.options["lqr"] == {"q_position": 500.0}


def _dump(r: twmr.SimResult) -> str:
    return config.dumps(
        r.scenario, controller=r.controller_kind, options={r.controller_kind: r.controller_options}
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[pfc]\nslip_speed = 0.3\n", "pfc.slip_speed: an option every controller kind has"),
        ('[controller]\nkind = "lqr"\nt_clrt = 0.5\n', "controller.t_clrt: an option of pfc only"),
        (
            "[controller]\nt_clrt = 0.5\n",
            r"controller.t_clrt: an option of pfc only: give it in \[pfc\]",
        ),
        ("[controller]\nhorizon = 10\n", "controller.horizon: an option of mpc only"),
        ("[controller]\nslip_sped = 0.3\n", "did you mean `slip_speed`"),
    ],
)
def test_an_option_the_kind_does_not_have_is_an_error_that_names_it(
    text: str, message: str
) -> None:
    with pytest.raises(ConfigError, match=message.replace("`", ".")):
        config.loads(text)


def test_as_kind_and_sweeps_keep_the_shared_options_and_refuse_the_others() -> None:
    c = twmr.PfcController(OTHER, slip_speed=0.4)
    lqr = kinds.as_kind(c, "lqr")
    assert isinstance(lqr, twmr.LqrController) and lqr.options == {"slip_speed": 0.4}
    assert lqr.model == OTHER
    with pytest.raises(ConfigError, match="t_clrt: not an option of the mpc"):
        kinds.as_kind(twmr.PfcController(t_clrt=0.5), "mpc")
    calls: list[object] = []

    class Refuse(twmr.batch.SerialExecutor):
        def submit(self, *a: object, **k: object) -> object:
            calls.append(a)
            return super().submit(*a, **k)

    # Refused before any run starts.
    with pytest.raises(ConfigError, match="sweep: t_clrt: not an option of the lqr"):
        twmr.sweep(
            {"controller": ["pfc", "lqr"], "t_clrt": [0.5], "duration": [0.1]},
            executor=Refuse(),
            progress=False,
        )
    assert calls == []


DETERMINISM = textwrap.dedent(
    """
    import dataclasses, hashlib, twmr
    sf = twmr.config.load({slip!r})
    runs = [
        (twmr.presets.paper(), twmr.PfcController()),
        (twmr.presets.paper().replace(encoder_counts=1024, gyro_noise=0.01, gyro_bias=0.005,
                                      duration=6.0), twmr.PfcController()),
        (dataclasses.replace(sf.scenario, duration=4.0), twmr.MpcController()),
        (dataclasses.replace(sf.scenario, duration=4.0), twmr.LqrController()),
    ]
    for sc, c in runs:
        r = twmr.simulate(sc, c)
        print(hashlib.sha256(r.state.tobytes() + r.tau.tobytes()).hexdigest())
    """
)
PROBE = (
    "import hashlib, math, struct; h = hashlib.sha256()\n"
    "for i in range(100000):\n"
    "    x = i * 0.001234567 - 50\n"
    "    h.update(struct.pack('<dd', math.sin(x), math.exp(x / 10)))\n"
    "print(h.hexdigest())"
)


def _run(code: str, tunables: bool) -> str:
    env = dict(os.environ)
    if tunables:
        env["GLIBC_TUNABLES"] = "glibc.cpu.hwcaps=-AVX2,-FMA"
    else:
        env.pop("GLIBC_TUNABLES", None)
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout


def test_runs_are_bit_identical_whatever_libm_variant_glibc_picks() -> None:
    """glibc picks FMA or plain variants of sin, cos and exp by CPU; twmr's
    simulator and controllers call the libm crate instead, so the ideal,
    noisy and slip-model runs give the same bits with glibc's FMA and AVX2
    variants switched off. (Skipped where the switch changes nothing: a CPU
    without FMA, or another libc.)"""
    if _run(PROBE, False) == _run(PROBE, True):
        pytest.skip("GLIBC_TUNABLES does not change glibc's libm here")
    code = DETERMINISM.format(slip=str(SLIP))
    assert _run(code, False) == _run(code, True)


# ---------------------------------------------------------------- the options


LIGHT = twmr.RobotParams(
    body_mass=7.0,
    body_com_height=0.22,
    body_inertia=(0.2, 0.2, 0.04),
    arm_joint_height=0.42,
    arm_mass=1.5,
    load_distance=0.32,
    wheel_radius=0.085,
    load_mass=1.5,
)


def _on_slip_toml(sc: twmr.Scenario, mu: float) -> twmr.Scenario:
    """``sc`` measured as examples/slip.toml measures, at friction ``mu``."""
    s = config.load(SLIP).scenario
    return dataclasses.replace(
        sc,
        encoder_counts=s.encoder_counts,
        gyro_noise=s.gyro_noise,
        gyro_bias=s.gyro_bias,
        odometry=True,
        imu=s.imu,
        friction=mu,
        slip_velocity=s.slip_velocity,
        physics_dt=s.physics_dt,
    )


def test_slip_traction_lets_a_spinning_wheel_grip_again() -> None:
    """A light robot (12 kg in all) told to step 2 m on a floor of friction
    0.8: the shaped step's acceleration transient breaks a wheel loose (mu N
    is about 94 N). Slip detection halves the force, but half of the
    saturated force is still 294 N and the wheel keeps spinning: the PFC
    falls. Bounded by what the floor transmits while the slip lasts
    (slip_traction 0.5: 59 N) the wheel grips again and the step ends on
    target."""
    sc = _on_slip_toml(
        twmr.Scenario(command=twmr.Step(start=1.0, distance=2.0), params=LIGHT, duration=12.0), 0.8
    )
    bounded = twmr.simulate(sc, twmr.PfcController())
    free = twmr.simulate(sc, twmr.PfcController(slip_traction=math.inf))
    assert free.fallen
    assert not bounded.fallen and bounded.metrics()["final_position_error"] < 0.01
    assert bounded.status["wheel_slip"]


def test_the_force_model_does_not_bias_the_fused_speed_with_an_unknown_load() -> None:
    """examples/paper_grab.toml: 3 kg grabbed at t = 0, unknown to the model.
    The balance model's acceleration is off by -delta b1 / den for as long as
    the load is not known, which biases the fused speed and the position with
    it; the force model (the d row with the applied force) is unbiased at
    rest and cruise. (Compared without the acceleration-bias state, which
    takes part of either bias out; the default, with it, meets the target.)"""
    f = config.load(ROOT / "examples" / "paper_grab.toml")
    rms = {
        model: twmr.simulate(
            f.scenario,
            twmr.PfcController(
                f.model, acceleration_model=model, acceleration_bias_time_constant=math.inf
            ),
        ).metrics()["rms_position_error"]
        for model in ("force", "balance")
    }
    assert rms["force"] <= 0.05 and rms["balance"] > 2 * rms["force"], rms
    default = twmr.simulate(f.scenario, twmr.PfcController(f.model))
    assert default.metrics()["rms_position_error"] <= 0.05


def test_the_acceleration_bias_state_takes_out_friction_the_model_does_not_know() -> None:
    """A robot with wheel friction (0.04 N m s/rad viscous, 0.02 N m
    Coulomb) on the paper trapezoid, believed frictionless: at 6 m/s the
    unmodelled friction takes tens of newtons from the wheels, the force
    model's acceleration is off by that over m_n11, and the fused speed runs
    ahead of the encoders by that error times slip_time_constant, past
    slip_speed: a false slip, traction control, a fall. The bias state
    (0.2 s, the default) learns the error; told the friction, the model
    needs no bias at all."""
    p = twmr.RobotParams(
        wheel_radius=0.075, tread=0.32, wheel_mass=0.6, wheel_spin_inertia=0.0015,
        wheel_diametral_inertia=0.0009, body_mass=6.0, body_com_height=0.16,
        body_inertia=(0.12, 0.10, 0.04), arm_joint_height=0.38, arm_mass=1.2,
        arm_com_length=0.14, arm_inertia=(0.012, 0.011, 0.0015), load_mass=1.0,
        load_distance=0.3, wheel_gear_ratio=15.0, arm_gear_ratio=30.0,
        wheel_rotor_inertia=3e-5, arm_rotor_inertia=1e-5, wheel_torque_limit=1.2,
        arm_torque_limit=1.0, wheel_viscous_friction=0.04, wheel_coulomb_friction=0.02,
        arm_viscous_friction=0.03, arm_coulomb_friction=0.015,
    )  # fmt: skip
    told = p.replace(load_mass=0.0)
    untold = told.replace(
        wheel_viscous_friction=0.0, wheel_coulomb_friction=0.0,
        arm_viscous_friction=0.0, arm_coulomb_friction=0.0,
    )  # fmt: skip
    sc = twmr.presets.paper().replace(params=p)
    no_bias = twmr.simulate(
        sc, twmr.PfcController(untold, acceleration_bias_time_constant=math.inf)
    )
    assert no_bias.fallen and no_bias.status["wheel_slip"]
    for model in (untold, told):
        r = twmr.simulate(sc, twmr.PfcController(model))
        assert not r.fallen and r.metrics()["rms_position_error"] <= 0.03, model
    r = twmr.simulate(sc, twmr.PfcController(told, acceleration_bias_time_constant=math.inf))
    assert not r.fallen and r.metrics()["rms_position_error"] <= 0.01


def _torque_noise(r: twmr.SimResult) -> float:
    d = np.diff(r.tau[:, 0])
    return float(np.sqrt(np.mean(d * d)))


def test_the_fused_pitch_rate_smooths_the_lqr_without_lag() -> None:
    """On 1024-count encoders with a 0.01 rad/s gyro, the fused pitch rate
    (10 ms) takes the LQR's tick-to-tick torque change down at least
    threefold and its tracking stays within a millimetre: the rate above
    1/T is the law's own pitch acceleration integrated, which has no lag."""
    sc = twmr.presets.paper().replace(encoder_counts=1024, gyro_noise=0.01, gyro_bias=0.005)
    plain = twmr.simulate(sc, twmr.LqrController())
    fused = twmr.simulate(sc, twmr.LqrController(pitch_rate_time_constant=0.01))
    assert _torque_noise(fused) < _torque_noise(plain) / 3
    assert abs(fused.metrics()["rms_position_error"] - plain.metrics()["rms_position_error"]) < 1e-3


def _imu_faults(*events: twmr.SensorFault, duration: float = 6.0) -> twmr.SimResult:
    sc = _imu_scenario(command=twmr.Hold(), duration=duration, events=events)
    return twmr.simulate(sc, twmr.PfcController())


def test_a_raw_imu_robot_at_rest_raises_no_flag() -> None:
    """Quantized encoders at rest repeat, and their rates read exactly 0, on
    most ticks: with raw channels the wheels' travel has no pitch in it, so
    the stale rules see the encoders as they are. The body is still (its
    estimated rate well under rotation_rate), so nothing is flagged."""
    r = _imu_faults(duration=60.0)
    assert r.status["ok"], r.status


@pytest.mark.parametrize(
    ("fault", "flag"),
    [("freeze", "frozen"), ("imu_dropout", "imu_stale"), ("nan", "bad_measurement")],
)
def test_raw_imu_faults_are_named(fault: str, flag: str) -> None:
    """A fault of the raw channels: the flag the monitor raises for it, on
    the channels as read (a frozen IMU repeats its gyro and accelerometer
    while the estimate, integrating the held gyro, would not), within its
    stale_ticks (10 ms) of a 30 ms fault."""
    r = _imu_faults(twmr.SensorFault(time=3.0, duration=0.03, fault=fault))
    assert r.status[flag], r.status


def test_a_fault_from_the_start_keeps_the_imu() -> None:
    """A freeze from t = 0, before any clean reading: the tick is still given
    the raw IMU (the initial state's encoders with this tick's IMU sample),
    and the run logs one IMU sample per tick."""
    sc = _imu_scenario(
        command=twmr.Hold(),
        duration=1.0,
        events=(twmr.SensorFault(time=0.0, duration=0.05, fault="freeze"),),
    )
    out = twmr._rust.core.simulate(
        sc.to_dict(), twmr.PfcController(sc.params.replace(load_mass=0.0))
    )
    assert out["imu"].shape == (len(out["t"]), 3)


def test_a_gyro_sample_too_large_to_compute_with_is_refused() -> None:
    """A finite but absurd gyro sample (1e200 rad/s, whose square is inf):
    the tick is refused as a bad measurement, the torque stays finite, and
    the estimator, left as it was, takes the next sample."""
    x, _ = twmr.Plant(OTHER).equilibrium()
    c = twmr.PfcController(OTHER.replace(load_mass=0.0))
    c.reset(twmr.Hold(), x)
    enc = np.array(x, dtype=float)
    enc[0] -= OTHER.wheel_radius * x[2]
    g = 9.81
    imu = np.array([0.0, -g * math.sin(x[2]), g * math.cos(x[2])])
    for k in range(5):
        c.tick(k * 1e-3, enc, imu)
    tau = c.tick(5e-3, enc, np.array([1e200, imu[1], imu[2]]))
    assert np.all(np.isfinite(tau)) and c.status["bad_measurement"]
    c.tick(6e-3, enc, imu)
    # Still the pitch (the start at the exact tilt, a few ticks of the
    # compensation's own acceleration estimate since), not NaN.
    assert abs(c.info()["theta_p"] - x[2]) < 1e-3


def test_a_raw_imu_robot_names_encoders_that_stop_while_it_moves() -> None:
    """Encoders that stop counting at cruise (the paper command at 1.5 m/s,
    t = 4 s): the speed estimate says the robot moves while the encoders'
    channels repeat with zero rates, so encoders_stale is raised and the
    robot keeps balancing on dead reckoning through the 0.3 s dropout."""
    sc = _imu_scenario(events=(twmr.SensorFault(time=4.0, duration=0.3, fault="encoder_dropout"),))
    r = twmr.simulate(sc, twmr.PfcController())
    assert r.status["encoders_stale"], r.status
    assert not r.fallen
