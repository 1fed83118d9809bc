"""The independent physics check: the robot in MuJoCo against twmr's plant.

Skipped without MuJoCo (an optional dependency: ``pip install "twmr[mujoco]"``).
Tolerances: twmr's plant is rigid rolling without slip; MuJoCo's contact is a
soft constraint (5 ms time constant), which sinks the wheels by 0.05 mm
and lets them creep under traction. Over the 0.3 s zero-torque fall (the body
reaches 0.84 rad, 4 rad/s) the measured differences are 0.13 mm in position
and 0.6 mrad in pitch (docs/mujoco.md); the bounds below are about three
times those, well below what a modelling error gives (the body's CoG 10 %
higher moves the pitch at 0.3 s by 55 mrad and the position by 13 mm; see
test_a_modelling_error_is_detected).
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import twmr  # noqa: E402
from twmr import mujoco_check as mc  # noqa: E402


def test_mjcf_builds_with_the_robots_masses():
    p = twmr.RobotParams()
    robot = mc.MujocoRobot(p)
    total = p.body_mass + p.arm_mass + p.load_mass + 2 * p.wheel_mass
    assert float(robot.model.body_mass.sum()) == pytest.approx(total, rel=1e-9)
    # The robot is placed at twmr's equilibrium, read back in twmr's coordinates.
    x0, _ = twmr.Plant(p).equilibrium()
    np.testing.assert_allclose(robot.state(), x0, atol=1e-12)


def test_open_loop_fall_agrees_with_the_twmr_plant():
    mj, tw = mc.open_loop(duration=0.3)
    diff = mc.compare(mj, tw)
    assert abs(tw.state[-1, 2] - tw.state[0, 2]) > 0.4  # it really falls
    assert diff["max_position"] < 5e-4
    assert diff["max_pitch"] < 2e-3
    assert diff["max_arm"] < 4e-3
    assert np.abs(mj.roll).max() < 1e-9  # symmetric: no roll
    assert np.abs(mj.slip).max() < 1e-3  # rolling, not sliding


def test_open_loop_turn_on_the_spot_agrees():
    # Holding torques plus a differential wheel torque: the robot turns on the
    # spot (0.76 rad in 0.3 s) while its pitch and arm fall; yaw agrees too.
    x0, tau0 = twmr.Plant().equilibrium()
    tau = tau0 + np.array([0.1, -0.1, 0.0])
    mj, tw = mc.open_loop(state=x0, tau=tau, duration=0.3)
    diff = mc.compare(mj, tw)
    assert abs(tw.state[-1, 1]) > 0.5
    assert diff["max_yaw"] < 3e-3
    assert diff["max_position"] < 5e-4
    assert diff["max_pitch"] < 2e-3
    assert np.abs(mj.roll).max() < 1e-3  # both wheels stay on the floor


def test_a_modelling_error_is_detected():
    # The check has teeth: the body's CoG 10 % higher in MuJoCo only shows.
    p = twmr.RobotParams()
    x0, _ = twmr.Plant(p).equilibrium()
    robot = mc.MujocoRobot(p.replace(body_com_height=1.1 * p.body_com_height), x0)
    for _ in range(1200):
        robot.step((0.0, 0.0, 0.0))
    ref = twmr.Plant(p).rollout(x0, np.zeros(3), 0.00025, 1200)[-1]
    assert abs(robot.state()[2] - ref[2]) > 2e-2


def test_python_loop_on_twmr_plant_is_simulate():
    # run_closed_loop(engine="twmr") is the same loop as twmr.simulate, so
    # the MuJoCo comparison differs from simulate() only by the physics.
    sc = twmr.scenarios.paper().replace(duration=1.5)
    run = mc.run_closed_loop(sc, twmr.PfcController(), engine="twmr")
    ref = twmr.simulate(sc, twmr.PfcController())
    np.testing.assert_array_equal(run.state, ref.state[: len(run.t)])
    np.testing.assert_array_equal(run.tau, ref.tau[: len(run.t)])


def test_pfc_balances_and_tracks_in_mujoco():
    # 3 s: the hold and the first trapezoid corner, where the wheels slip
    # briefly. Measured: 0.09 mm and 0.24 mrad apart, RMS errors equal to
    # 0.01 mm; the bounds leave about five times that for other MuJoCo builds.
    sc = twmr.scenarios.paper().replace(duration=3.0)
    mj = mc.run_closed_loop(sc, twmr.PfcController())
    tw = mc.run_closed_loop(sc, twmr.PfcController(), engine="twmr")
    got, ref = mc.tracking(mj, sc), mc.tracking(tw, sc)
    assert got["fallen"] == 0.0
    assert got["max_abs_pitch"] < 0.5
    assert got["rms_position_error"] == pytest.approx(ref["rms_position_error"], abs=5e-4)
    diff = mc.compare(mj, tw)
    assert diff["max_position"] < 5e-4
    assert diff["max_pitch"] < 1.5e-3


def test_odometry_reads_d_while_rolling():
    robot = mc.MujocoRobot()
    worst = 0.0
    for _ in range(1200):  # the 0.3 s zero-torque fall: rolling, no slip
        robot.step((0.0, 0.0, 0.0))
        worst = max(worst, abs(robot.odometry()[0] - robot.state()[0]))
    assert 0.0 < worst < 1e-4


def test_odometry_on_a_slipping_floor_in_mujoco():
    # The MuJoCo rows of the targets: the paper scenario, 3 kg unknown, the position
    # from encoder odometry on MuJoCo's own contact at friction 0.6, the
    # default PFC (slip detection, the fused speed): it stays up, within
    # 0.03 m RMS and at the end, and agrees with docs/faults.md's MuJoCo
    # table within 2 mm (MuJoCo's contact solver is not bit-stable across
    # its versions; the table was written with the one CI installs).
    import _docs

    study = _docs.study("traction")
    name = "PFC (default)"
    cell = study.mujoco_cell(study.SLIP[name], 0.6)
    assert not cell.startswith("fell"), cell
    rms, final = (float(v) for v in cell.split(" / "))
    assert rms <= 0.03 and final <= 0.03, cell
    rows = _docs.between("faults.md", "traction.slip-mujoco").splitlines()[2:]
    row = next(r for r in rows if r.startswith(f"| {name} |"))
    doc_rms, doc_final = (float(v) for v in row.strip("|").split("|")[3].split(" / "))
    assert abs(rms - doc_rms) < 2e-3 and abs(final - doc_final) < 2e-3, (cell, row)
