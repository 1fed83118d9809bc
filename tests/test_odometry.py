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


def _cells(name: str) -> dict[str, list[str]]:
    """The documented table ``traction.<name>``: row name -> its cells."""
    text = _docs.between("faults.md", f"traction.{name}")
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()[2:]]
    return {r[0]: r[1:] for r in rows}


def _rms_final(cell: str) -> tuple[float, float]:
    rms, final = cell.split(",")[0].split(" / ")
    return float(rms), float(final)


def test_the_slip_table_and_its_figures_are_a_fresh_run() -> None:
    # The whole slip part (27 runs on the slip model, about 10 s): the table
    # and the figures the sentences quote.
    from studies import markers

    study = _study()
    fresh = next(p for p in study.PARTS if p.name == "slip").make(None)
    assert _docs.between("faults.md", "traction.slip") == fresh.pop("slip")
    quoted = markers.read(markers.ROOT / "docs" / "faults.md")
    assert fresh and {k: quoted[f"traction.{k}"] for k in fresh} == fresh


def test_the_slip_tables_claims() -> None:
    # The former defaults fall at every friction; the traction bound saves
    # them only at friction 2. With slip detection nothing falls; the
    # defaults stay within the targets (0.03 m RMS and at the end) on every
    # floor, the former default PFC with slip detection alone does not at
    # friction 0.6, and the MPC never sees a slip.
    traction = _cells("traction")
    for name, cells in traction.items():
        if "traction_limit" in name:
            assert not cells[0].startswith("fell") and all(c.startswith("fell") for c in cells[1:])
        else:
            assert all(c.startswith("fell") for c in cells), name
    slip = _cells("slip")
    assert not any(c.startswith("fell") for cells in slip.values() for c in cells)
    for name in _study().DEFAULTS:
        for c in slip[name]:
            rms, final = _rms_final(c)
            assert rms <= 0.03 and final <= 0.03, (name, c)
    assert _rms_final(slip[_study().IDEAL_SLIP][2])[0] > 0.1
    assert not any("slip seen" in c for n, cells in slip.items() if "MPC" in n for c in cells)


def test_the_slip_tables_friction_06_column_in_mujoco_holds() -> None:
    # The documented MuJoCo table (compared by `python -m studies --check`;
    # one cell rerun by tests/test_mujoco.py): nothing with slip detection
    # falls, and the default PFC stays within the targets.
    mujoco = _cells("slip-mujoco")
    assert all(c.startswith("fell") for c in mujoco["PFC ideal (former default)"])
    rest = [c for n, cells in mujoco.items() if n != "PFC ideal (former default)" for c in cells]
    assert rest and not any(c.startswith("fell") for c in rest)
    for c in mujoco["PFC (default)"]:
        rms, final = _rms_final(c)
        assert rms <= 0.03 and final <= 0.03, c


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
    # encoders' speed and the model's acceleration
    # (twmr_core::monitor::SpeedEstimate), which takes the noise out of the
    # loop: on the balance model of the offset-free preset, and in the
    # robot-ready default (the force model).
    study = _study()
    p = twmr.RobotParams(body_mass=14.0, body_inertia=(0.42, 0.42, 0.07))
    sc = study.ss.slip_scenario(mu).replace(params=p, encoder_counts=1024, gyro_noise=0.01)
    if mu == 2.0:
        # This robot's contact at friction 2.0 is stiffer than the slip
        # scenario's step can follow (lambda dt 1.17, over RK4's limit of 1:
        # twmr_core::slip::SlipPlant::max_stiff_step).
        sc = sc.replace(physics_dt=sc.physics_dt / 2)
    make = dict(preset="offset_free", slip_speed=0.3)
    for c in (twmr.PfcController(**make, speed_estimate="fused"), twmr.PfcController()):
        fused = twmr.simulate(sc, c)
        assert not fused.fallen, c
        m = study.ss._summary(np.asarray(fused.t), np.asarray(fused.state), sc)
        assert fused.metrics()["saturation_fraction"] <= NOISY_SAT, c
        assert m["rms"] <= NOISY_RMS and m["final"] <= 0.03, c
    if mu == 0.6:
        plain = twmr.simulate(sc, twmr.PfcController(**make))
        assert plain.fallen or plain.metrics()["saturation_fraction"] > NOISY_SAT


def test_the_noisy_tables_friction_06_column_is_a_fresh_run() -> None:
    study = _study()
    fresh = [study.noisy_cell(make, 0.6) for make in study.NOISY.values()]
    documented = [cells[2] for cells in _cells("noisy").values()]
    assert documented == fresh


def test_the_noisy_tables_claims() -> None:
    # The defaults meet the targets on every floor (no more than 5 % of the
    # ticks at the force limit, RMS within 0.025 m); the offset-free PFC on
    # the encoders' differenced speed does not at friction 0.6.
    noisy = _cells("noisy")
    for name in _study().DEFAULTS:
        for c in noisy[name]:
            rms, _ = _rms_final(c)
            sat = float(c.split(", ")[1].rstrip(" %"))
            assert rms <= NOISY_RMS and sat <= 100 * NOISY_SAT, (name, c)
    c = noisy[_study().OFFSET_FREE][2]
    assert _rms_final(c)[0] > NOISY_RMS or float(c.split(", ")[1].rstrip(" %")) > 5


def test_the_false_alarm_table_is_a_fresh_run() -> None:
    # docs/faults.md's table of slip alarms over every example file and kind
    # (about a minute). With the onset rule no run on the rolling plant of
    # a load grabbed at t = 0 raises a slip, which without it every former
    # default did; the defaults raise none on the rolling plant with it,
    # and without it only the cascade (the encoders' speed) raises one.
    study = _study()
    fresh = study.alarms_table()
    assert _docs.between("faults.md", "traction.false-alarms") == fresh
    former_gap, former_onset, gap, onset = fresh.splitlines()[2:]
    assert former_gap.count("paper_grab") == 4
    assert "paper_grab" not in former_onset
    rolling = gap.split(" | ")[3]
    alarms = rolling.split(": ", 1)[1].split(", ")
    assert alarms and all(a.endswith(" cascade") for a in alarms), rolling
    assert "| 0: - |" in onset
    assert "excitation pfc (fell)" in former_onset and "robot pfc" in former_onset


def test_the_onset_rule_helps_the_former_default() -> None:
    # docs/faults.md's onset table, the former default PFC with slip
    # detection rerun (the slip model at friction 0.6, with the rule and
    # without), and the documented claim that the rule changes nothing for
    # the fused speed.
    study = _study()
    make = study.SLIP[study.IDEAL_SLIP]
    doc = _cells("onset")
    with_rule = study.fmt_cell(study.cell_data(make, 0.6))
    assert doc[study.IDEAL_SLIP][0] == with_rule
    assert _rms_final(doc[study.IDEAL_SLIP][0])[0] < _rms_final(doc[study.IDEAL_SLIP][1])[0]
    for name in study.FUSED:
        a, b, c, d = doc[name]
        assert a == b and c == d, name
