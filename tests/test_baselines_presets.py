"""The baselines' option sets: ``CascadeController(preset="tuned")`` against
its targets, ``LqrController(reference="inversion")`` against its, and the
docs tables of studies/baselines.py that are cheap to rerun (the loop
analysis, the paper scenario's cascade rows) as fresh runs.
"""

from __future__ import annotations

import _docs
import numpy as np
import pytest

import twmr


def _study():
    return _docs.study("baselines")


def test_the_loop_table_is_a_fresh_run() -> None:
    # docs/shaping.md's linear analysis (closed-loop poles, margins), and what
    # it says in words: Table II's position loop is unstable on every robot
    # and load (a pair of poles right of the axis, a negative phase margin),
    # the tuned one stable with a 40 deg margin.
    study = _study()
    fresh = study.loop_table()
    assert _docs.between("shaping.md", "baselines.loop") == fresh
    for robot, kw in study.shs.ROBOTS.items():
        for load in study.LOOP_LOADS:
            p = twmr.RobotParams(**{**kw, "load_mass": load})
            paper, tuned = study._gains("paper"), study._gains("tuned")
            assert max(study.closed_loop_poles(p, paper).real) > 0, (robot, load)
            assert max(study.closed_loop_poles(p, tuned).real) < -0.15, (robot, load)
            assert study.loop_margins(p, paper)["pm"] < 0
            assert study.loop_margins(p, tuned)["pm"] > 40


def test_the_paper_scenario_cascade_rows_are_a_fresh_run() -> None:
    assert _docs.between("shaping.md", "baselines.cascade-paper") == (
        _study().paper_cascade_table()
    )


def test_the_paper_preset_is_the_default_bit_for_bit() -> None:
    sc = twmr.scenarios.paper().replace(duration=4.0)
    a = twmr.simulate(sc, twmr.CascadeController())
    b = twmr.simulate(sc, twmr.CascadeController(preset="paper"))
    assert np.array_equal(np.asarray(a.state), np.asarray(b.state))
    assert np.array_equal(np.asarray(a.tau), np.asarray(b.tau))


def test_the_tuned_cascade_meets_the_targets_on_a_bounded_set() -> None:
    # The target: no fall, and within 0.02 m of the final command given time.
    # A bounded subset of docs/shaping.md's matrix: the smallest and largest
    # steps, the 2 m step (the slowest to settle with the reference limit),
    # the 10 m/s^2 trapezoid and one waypoint set, 0 and 5 kg unknown, both
    # robots; each run the shaped command's arrival plus 40 s ("given time":
    # with 20 s the worst is 0.023 m, the table in docs/shaping.md).
    shs = _study().shs
    cmds = shs.commands()
    names = ["step 0.2 m", "step 2 m", "step 10 m", "trapezoid 10 m/s^2", "waypoints #3"]
    runs, finals = [], []
    for robot in shs.ROBOTS.values():
        for load in (0.0, 5.0):
            p = twmr.RobotParams(**{**robot, "load_mass": load})
            for name in names:
                final, t_end = shs._end(cmds[name])
                c = twmr.CascadeController(preset="tuned")
                probe = twmr.simulate(twmr.Scenario(command=cmds[name], params=p, duration=1e-3), c)
                delay = probe.shaping["delay"] if probe.shaping else 0.0
                sc = twmr.Scenario(command=cmds[name], params=p, duration=t_end + delay + 40.0)
                runs.append((sc, c, f"{name}, {load} kg, {robot or 'reference'}"))
                finals.append(final)
    results = twmr.simulate_batch([r[0] for r in runs], [r[1] for r in runs])
    for (_, _, what), final, r in zip(runs, finals, results, strict=True):
        assert not r.fallen, what
        assert abs(float(r.state[-1, 0]) - final) <= 0.02, what


def _summary(r: twmr.SimResult | object, sc: twmr.Scenario) -> tuple[bool, float, float]:
    t, x = np.asarray(r.t), np.asarray(r.state)
    e = x[:, 0] - np.asarray(sc.command.position(t))
    fell = bool(np.any(~(np.abs(x[:, 2]) <= sc.fall_angle)))
    return fell, float(np.sqrt(np.mean(e * e))), float(abs(e[-1]))


# The two LQRs of docs/faults.md, "The LQR's reference", that meet its
# target: the inversion reference with the exact-measurement options and
# slip detection, and the default (the inversion on the robot's sensing).
INVERSION_LQRS = {
    "inversion": lambda: twmr.LqrController(preset="ideal", reference="inversion", slip_speed=0.3),
    "default": lambda: twmr.LqrController(),
}


@pytest.mark.parametrize("mu", [2.0, 0.6])
@pytest.mark.parametrize("name", list(INVERSION_LQRS))
def test_the_inversion_lqr_meets_the_target_on_the_slip_model(mu: float, name: str) -> None:
    # The target: paper scenario, 3 kg unknown, position from encoder
    # odometry, slip detection on: no fall, true-position RMS <= 0.03 m and
    # final error <= 0.03 m (documented: 0.006-0.009 / 0.001 m). The former
    # default reference misses it (0.043-0.072 m RMS, docs/faults.md).
    sc = _docs.study("slip").slip_scenario(mu)
    r = twmr.simulate(sc, INVERSION_LQRS[name]())
    fell, rms, final = _summary(r, sc)
    assert not fell and rms <= 0.03 and final <= 0.03, (rms, final)
    if name == "inversion":
        former = twmr.simulate(sc, twmr.LqrController(preset="ideal", slip_speed=0.3))
        assert _summary(former, sc)[1] > 0.03


@pytest.mark.parametrize("name", list(INVERSION_LQRS))
def test_the_inversion_lqr_meets_the_target_in_mujoco(name: str) -> None:
    # The same in MuJoCo's contact physics at friction 0.6 (documented: 0.015
    # / 0.019 m at 2.0, 1.0 and 0.6).
    pytest.importorskip("mujoco")
    from twmr import mujoco_check as mc

    sc = twmr.scenarios.paper().replace(friction=0.6, odometry=True)
    run = mc.run_closed_loop(sc, INVERSION_LQRS[name]())
    fell, rms, final = _summary(run, sc)
    assert not fell and rms <= 0.03 and final <= 0.03, (rms, final)
