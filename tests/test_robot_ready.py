"""Robot-ready by default: the pitch from raw IMU channels inside the
controller, options given once for every kind, and the same bits on any
machine. (The defaults' figures are checked against docs/defaults.md by
tests/test_defaults.py.)"""

from __future__ import annotations

import dataclasses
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
    angle = twmr.simulate(_imu_scenario(imu=Imu(height=0.3, output="angle")), twmr.PfcController())
    assert not raw.fallen and not angle.fallen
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
        (
            '[controller]\nkind = "lqr"\nt_clrt = 0.5\n',
            "controller.t_clrt: not an option of the lqr",
        ),
        (
            "[controller]\nt_clrt = 0.5\n[mpc]\nhorizon = 10\n",
            "controller.t_clrt: not an option of the mpc",
        ),
        ("[controller]\nslip_sped = 0.3\n", "did you mean `slip_speed`"),
    ],
)
def test_an_option_the_kind_does_not_have_is_an_error_that_names_it(
    text: str, message: str
) -> None:
    with pytest.raises(ConfigError, match=message.replace("`", ".")):
        config.loads(text)


def test_switching_kind_with_a_kind_only_option_in_controller_is_refused() -> None:
    sf = config.loads("[controller]\nt_clrt = 0.5\n")
    assert sf.make_controller().options["t_clrt"] == 0.5
    with pytest.raises(ConfigError, match="controller.t_clrt: not an option of the lqr"):
        sf.make_controller("lqr")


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
