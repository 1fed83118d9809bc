"""Robot logs: the format (write, read, validate) and replay."""

from __future__ import annotations

import numpy as np
import pytest

import twmr
from twmr.exceptions import ConfigError, InputError
from twmr.log import REQUIRED

OTHER = twmr.RobotParams(
    body_mass=8.0, body_com_height=0.22, arm_mass=1.5, load_mass=2.0, load_distance=0.35
)


def _noisy_run(controller=None, duration=3.0, **changes):
    # Every part of the sensor model at once: quantized encoders (and the
    # velocities differenced from them), gyro and pitch noise, a one-tick delay.
    sc = twmr.scenarios.paper().replace(
        params=OTHER,
        duration=duration,
        encoder_counts=1024,
        gyro_noise=0.01,
        pitch_noise=0.001,
        one_tick_delay=True,
        **changes,
    )
    return twmr.simulate(sc, controller or twmr.PfcController())


def test_csv_and_parquet_round_trip_exactly(tmp_path):
    # %.17g and Parquet's float64 both keep every bit, and the metadata is
    # JSON either way: a log read back equals the log written.
    run = _noisy_run()
    log = twmr.log.result_log(run, truth=True)
    for name in ("run.csv", "run.parquet"):
        path = log.write(tmp_path / name)
        assert twmr.read_log(path) == log
    assert list(log.columns())[: len(REQUIRED)] == list(REQUIRED)
    # The state columns are what the controller measured, not the truth:
    # with this sensor model they differ, and the true_* columns hold the truth.
    assert not np.array_equal(log.state, run.state)
    assert np.array_equal(log.true_state(), run.state)
    assert log.robot() == OTHER


def test_encoder_counts_reproduce_the_measured_positions():
    # The raw channels are the simulator's counts: d = R/2 (w_r + w_l) + R theta_p
    # with w = counts * 2 pi / (counts per rev * gear ratio), eq. (1)-(2). With
    # pitch noise off the measured d is exactly that.
    sc = twmr.scenarios.paper().replace(params=OTHER, duration=2.0, encoder_counts=1024)
    run = twmr.simulate(sc)
    log = twmr.log.result_log(run)
    step = 2 * np.pi / (1024 * OTHER.wheel_gear_ratio)
    wr, wl = log.extra["enc_r"] * step, log.extra["enc_l"] * step
    d = 0.5 * OTHER.wheel_radius * (wr + wl) + OTHER.wheel_radius * run.state[:, 2]
    assert np.allclose(d, log.state[:, 0], rtol=0, atol=1e-12)


def _write(path, header, rows):
    path.write_text(
        ",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n",
        encoding="utf-8",
    )
    return path


def _rows(n=20, dt=0.001):
    return [[k * dt] + [0.0] * (len(REQUIRED) - 1) for k in range(n)]


def test_a_plain_csv_without_metadata_is_a_valid_log(tmp_path):
    log = twmr.read_log(_write(tmp_path / "robot.csv", REQUIRED, _rows()))
    assert len(log) == 20 and log.meta == {} and log.command() is None
    assert log.period == pytest.approx(0.001)


def test_read_log_names_each_problem(tmp_path):
    rows = _rows()
    with pytest.raises(InputError, match="missing column.*tau_a"):
        twmr.read_log(_write(tmp_path / "a.csv", REQUIRED[:-1], [r[:-1] for r in rows]))
    back = [list(r) for r in rows]
    back[5][0] = back[3][0]
    with pytest.raises(InputError, match="increase strictly: row 6"):
        twmr.read_log(_write(tmp_path / "b.csv", REQUIRED, back))
    nan = [list(r) for r in rows]
    nan[7][3] = float("nan")
    with pytest.raises(InputError, match="'theta_p' is not finite.*row 8"):
        twmr.read_log(_write(tmp_path / "c.csv", REQUIRED, nan))
    assert not np.isfinite(
        twmr.read_log(_write(tmp_path / "c2.csv", REQUIRED, nan), allow_nan=True).state[7, 2]
    )
    gap = [list(r) for r in rows]
    for r in gap[10:]:
        r[0] += 0.01
    with pytest.raises(InputError, match="a gap of 0.011 s"):
        twmr.read_log(_write(tmp_path / "d.csv", REQUIRED, gap))
    word = [list(r) for r in rows]
    word[2][1] = "fast"
    with pytest.raises(ConfigError, match="not a number"):
        twmr.read_log(_write(tmp_path / "e.csv", REQUIRED, word))
    bad_meta = tmp_path / "f.csv"
    bad_meta.write_text("# twmr-log: {nope\n" + (tmp_path / "a.csv").read_text(), "utf-8")
    with pytest.raises(ConfigError, match="not JSON"):
        twmr.read_log(bad_meta)
    with pytest.raises(ConfigError, match="cannot read"):
        twmr.read_log(tmp_path / "missing.csv")


@pytest.mark.parametrize(
    "make",
    [twmr.PfcController, twmr.CascadeController, twmr.LqrController, twmr.MpcController],
)
def test_a_twmr_log_replays_bit_identically(tmp_path, make):
    # The controllers are deterministic functions of (t, measurement) after a
    # reset: fed what the controller measured (after noise, quantization and
    # the delay), at the same times, from the same reset state and command,
    # a fresh controller commands the logged torques bit for bit.
    controller = make(OTHER.replace(load_mass=0.0))
    run = _noisy_run(controller, duration=2.0)
    path = run.to_log(tmp_path / "run.csv")
    replay = twmr.replay(path, controller)
    assert replay.identical(), replay.max_abs_difference()
    assert np.array_equal(replay.tau_replayed, run.tau)


def test_replay_shows_what_another_controller_would_do(tmp_path):
    run = _noisy_run(duration=2.0)
    log = twmr.log.result_log(run)
    other = twmr.replay(log, twmr.PfcController(n_h=3))
    assert not other.identical()
    # Every torque a controller commands is within the motor limits.
    assert np.all(np.abs(other.tau_replayed[:, :2]) <= OTHER.wheel_torque_limit)


def test_replay_differs_only_where_the_run_clamped_the_torque():
    # An ActuatorLimit event clamps the applied torque after the controller:
    # the log holds the applied torque, the replay the commanded one, so they
    # differ inside the event window (if the limit bit) and nowhere before it.
    limit = twmr.ActuatorLimit(time=1.2, duration=0.3, factor=0.2)
    run = _noisy_run(duration=2.0, events=(limit,))
    rep = twmr.replay(twmr.log.result_log(run), twmr.PfcController())
    diff = np.any(rep.difference != 0, axis=1)
    assert diff.any()
    assert not diff[rep.t < 1.2 - 1e-9].any()


def test_replay_refuses_a_log_at_another_period(tmp_path):
    rows = _rows(dt=0.002)
    log = twmr.read_log(_write(tmp_path / "slow.csv", REQUIRED, rows))
    with pytest.raises(InputError, match="period"):
        twmr.replay(log, twmr.PfcController())
