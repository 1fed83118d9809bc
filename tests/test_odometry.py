"""Wheel slip on encoder odometry: docs/faults.md's slip table (friction 0.6
column) against a fresh run, and the same on a robot with a 14 kg body.

The slip model (studies/slip.py's setup, 25 us steps) takes about a
second per run.
"""

from __future__ import annotations

from pathlib import Path

import _docs
import numpy as np
import pytest

import twmr

ROOT = Path(__file__).resolve().parent.parent


def _study():
    return _docs.study("traction")


def _documented_column(name: str, col: int) -> list[str]:
    text = _docs.between("faults.md", f"traction.{name}")
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()[2:]]
    return [r[col] for r in rows]


def test_the_slip_tables_friction_06_column_is_a_fresh_run() -> None:
    study = _study()
    fresh = [study.cell(make, 0.6) for make in study.SLIP.values()]
    assert _documented_column("slip", 3) == fresh
    # No controller falls with slip detection (the plain ones do: the
    # traction table's first column of falls).
    assert not any(c.startswith("fell") for c in fresh)
    assert all(c.startswith("fell") for c in _documented_column("traction", 3)[::2])


@pytest.mark.parametrize("mu", [1.0, 0.6])
def test_slip_detection_keeps_another_robot_up(mu: float) -> None:
    # A robot with a 14 kg body, 3 kg unknown, odometry on the slip model:
    # the PFC for exact measurements (preset="ideal", the former default)
    # falls in the first second; the offset-free PFC with slip detection sees
    # the slip and stays within 3 cm, and so does the robot-ready default.
    study = _study()
    p = twmr.RobotParams(body_mass=14.0, body_inertia=(0.42, 0.42, 0.07))
    sc = study.ss.slip_scenario(mu).replace(params=p)
    plain = twmr.simulate(sc, twmr.PfcController(preset="ideal"))
    assert plain.fallen and plain.fall_time < 1.0
    for c in (twmr.PfcController(preset="offset_free", slip_speed=0.3), twmr.PfcController()):
        r = twmr.simulate(sc, c)
        assert not r.fallen and r.status["wheel_slip"], c
        m = study.ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
        assert m["rms"] <= 0.03 and m["final"] <= 0.03, c


# The targets for a robot with encoders, with noisy sensors besides: at most 5 % of ticks at
# the force limit and a true-position RMS within 0.025 m.
NOISY_SAT, NOISY_RMS = 0.05, 0.025


@pytest.mark.parametrize("mu", [2.0, 0.6])
def test_the_fused_speed_keeps_noisy_sensors_off_the_limit(mu: float) -> None:
    # The 14 kg robot, 3 kg unknown, odometry on the slip model, 1024-count
    # encoders (their rates differenced over a tick) and 0.01 rad/s gyro
    # noise. Slip detection alone is not enough at friction 0.6: the
    # differenced rates' noise drives force spikes past the traction mu N,
    # the wheels slip again and again and the force sits at its limit.
    # speed_estimate="fused" replaces d' by the complementary filter of the
    # encoders' speed and the linearized balance's acceleration
    # (twmr_core::monitor::SpeedEstimate), which takes the noise out of the
    # loop.
    study = _study()
    p = twmr.RobotParams(body_mass=14.0, body_inertia=(0.42, 0.42, 0.07))
    sc = study.ss.slip_scenario(mu).replace(params=p, encoder_counts=1024, gyro_noise=0.01)
    make = dict(preset="offset_free", slip_speed=0.3)
    fused = twmr.simulate(sc, twmr.PfcController(**make, speed_estimate="fused"))
    assert not fused.fallen
    m = study.ss._summary(np.asarray(fused.t), np.asarray(fused.state), sc)
    assert fused.metrics()["saturation_fraction"] <= NOISY_SAT
    assert m["rms"] <= NOISY_RMS and m["final"] <= 0.03
    if mu == 0.6:
        plain = twmr.simulate(sc, twmr.PfcController(**make))
        assert plain.fallen or plain.metrics()["saturation_fraction"] > NOISY_SAT


def test_the_noisy_tables_friction_06_column_is_a_fresh_run() -> None:
    study = _study()
    fresh = [study.noisy_cell(make, 0.6) for make in study.NOISY.values()]
    assert _documented_column("noisy", 3) == fresh


def test_the_false_alarm_table_is_a_fresh_run() -> None:
    # docs/faults.md's table of slip alarms over every example file and kind
    # (about a minute). With the onset rule no run on the rolling plant of
    # a load grabbed at t = 0 raises a slip, which without it every kind did.
    study = _study()
    fresh = study.alarms_table()
    assert _docs.between("faults.md", "traction.false-alarms") == fresh
    gap_alone, with_onset = fresh.splitlines()[2:]
    assert gap_alone.count("paper_grab") == 4
    assert "paper_grab" not in with_onset
