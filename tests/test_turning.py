"""Turning: yaw commands, planar paths, and the nonholonomic terms of the model.

The steady turn
---------------
At constant forward speed ``v = d'`` and yaw rate ``w = phi_v'``, with the
pitch and the arm at rest (``theta_p' = theta_a' = 0``, the arm held at
``psi = theta_p + theta_a``), every acceleration is zero and the rows of the
model ``M q'' + C + G = F`` (plant.rs, eq. 5-10) reduce to ``C + G = F``. With
``s = A sin(theta_p) + B sin(psi)`` (``A = m_b l_p + (m_a + m_l) L_p``,
``B = m_a l_a + m_l l_l``) and ``tau_sum`` the total axle torque on the wheels
(``F_1 = tau_sum / R_w``, ``F_3 = -tau_sum``; wheel friction acts between body
and wheel, so it is inside ``tau_sum`` and drops out):

- d row:     ``C_1 = -s w^2`` (nonholonomic)         ->  ``tau_sum = -R_w s w^2``
- pitch row: ``C_3 = -1/2 dm22/dtheta_p w^2``, ``G_3 = -g s``
  ->  ``-1/2 dm22/dtheta_p w^2 - g s = -tau_sum = R_w s w^2``
- yaw row:   ``C_2 = s v w`` (nonholonomic)         ->  yaw torque ``= s v w``

so the balance pitch in the turn solves

    s(theta_p) (g + R_w w^2) + 1/2 w^2 dm22/dtheta_p (theta_p, psi) = 0,

with ``m22 = m22c + p22 sin^2(theta_p) + q22 sin^2(psi) + 2 B L_p sin(theta_p)
sin(psi)``. The centrifugal pitch torque ``1/2 dm22/dtheta_p w^2`` leans the
body; the forward centrifugal force on the offset mass, ``s w^2``, has to be
held by the wheels at the ground, ``R_w`` below the axle, which adds
``R_w s w^2``. A naive Lagrangian of ``(d, phi_v)`` as if they were holonomic
coordinates misses both nonholonomic terms (``-s phi'^2`` in the d row,
``s v phi'`` in the yaw row): it predicts ``tau_sum = 0``, a yaw torque of 0,
and the pitch of ``s g + 1/2 w^2 dm22/dtheta_p = 0``. The pitch does not depend
on ``v``; the yaw torque does.

The closed loop reaches that steady state whatever the controller (its
observers remove the constant disturbances), so the simulated pitch checks the
model's physics. At ``w = 2 rad/s`` the two predictions differ by 0.016 deg
(2.8e-4 rad) and the simulation matches the nonholonomic one to 1e-6 deg
(docs/turning.md quotes the figure of a fresh run).
"""

from __future__ import annotations

import math

import _docs
import numpy as np
import pytest

import twmr
from twmr.analysis import steady_turn_pitch
from twmr.commands import command_path, lemniscate


def _constants(p: twmr.RobotParams) -> tuple[float, float]:
    """``A`` and ``B`` of the model (plant.rs Consts)."""
    a = p.body_mass * p.body_com_height + (p.arm_mass + p.load_mass) * p.arm_joint_height
    b = p.arm_mass * p.arm_com_length + p.load_mass * p.load_distance
    return a, b


def steady_pitch(p: twmr.RobotParams, w: float, psi: float, *, nonholonomic: bool) -> float:
    """The balance pitch (rad) of a steady turn (the derivation above)."""
    return steady_turn_pitch(p, w, psi, nonholonomic=nonholonomic)


def _settled(v: float, w: float) -> dict[str, float]:
    # The steady turn of studies/turning.py (the run behind
    # docs/turning.md's table), which must stand.
    st = _docs.study("turning").settled(v, w)
    assert not st["fallen"]
    return st


@pytest.mark.parametrize(("v", "w"), [(1.5, 2.0), (1.0, 3.0)])
def test_turning_changes_the_pitch_as_the_nonholonomic_model_predicts(v: float, w: float) -> None:
    p = twmr.RobotParams()
    turn = _settled(v, w)
    straight = _settled(v, 0.0)
    assert turn["v"] == pytest.approx(v, abs=1e-6)
    assert turn["w"] == pytest.approx(w, abs=1e-6)
    assert turn["theta_p_std"] < 1e-6  # a steady state
    full = steady_pitch(p, turn["w"], turn["psi"], nonholonomic=True)
    naive = steady_pitch(p, turn["w"], turn["psi"], nonholonomic=False)
    base = steady_pitch(p, 0.0, straight["psi"], nonholonomic=True)
    tol = 1e-6  # rad
    assert straight["theta_p"] == pytest.approx(base, abs=tol)
    # Turning leans the body back (0.47 deg at 2 rad/s, 0.86 deg at 3 rad/s) ...
    change = turn["theta_p"] - straight["theta_p"]
    assert change < -math.radians(0.3)
    assert change == pytest.approx(full - base, abs=tol)
    # ... and the naive Lagrangian's pitch is off by far more than the tolerance.
    assert abs(naive - full) > 100 * tol
    assert abs(turn["theta_p"] - naive) > 100 * tol

    # The two nonholonomic terms directly: the wheels' total axle torque holds
    # the forward centrifugal force, tau_sum = -R_w s w^2, and the yaw torque
    # is s v w; both would be 0 in the naive model.
    a, b = _constants(p)
    s = a * math.sin(turn["theta_p"]) + b * math.sin(turn["psi"])
    n, r, h = p.wheel_gear_ratio, p.wheel_radius, 0.5 * p.tread
    tau_sum = n * (turn["tau_r"] + turn["tau_l"])
    yaw = n * (turn["tau_r"] - turn["tau_l"]) * h / r
    assert tau_sum == pytest.approx(-r * s * turn["w"] ** 2, rel=1e-3)
    assert yaw == pytest.approx(s * turn["v"] * turn["w"], rel=1e-3)
    assert abs(s * turn["v"] * turn["w"]) > 0.05  # N m: not a vanishing check


def test_zero_yaw_samples_change_nothing() -> None:
    t = (0.0, 1.0, 4.0, 8.0)
    d = (0.0, 0.0, 2.0, 3.0)
    plain = twmr.Samples(t=t, d=d)
    zero = twmr.Samples(t=t, d=d, phi=(0.0,) * 4)
    assert "phi" not in plain.to_dict()
    a = twmr.simulate(twmr.Scenario(command=plain, duration=9.0))
    b = twmr.simulate(twmr.Scenario(command=zero, duration=9.0))
    assert np.array_equal(a.state, b.state)
    assert np.array_equal(a.tau, b.tau)
    c = plain.sample(np.linspace(0, 9, 50))
    assert not c["phi"].any() and not c["phi_dot"].any()


def test_yaw_samples_are_interpolated_like_the_position() -> None:
    c = twmr.Samples.from_points([(0, 0, 0), (1, 1, 0.5), (3, 2, 1.5)], interpolation="spline")
    assert c.phi == (0.0, 0.5, 1.5)
    s = c.sample([1.0, 2.0, 5.0])
    assert s["phi"][0] == pytest.approx(0.5)
    assert s["phi"][2] == pytest.approx(1.5) and s["phi_dot"][2] == 0.0
    h = 1e-6
    fd = (c.sample([2.0 + h])["phi"] - c.sample([2.0 - h])["phi"]) / (2 * h)
    assert s["phi_dot"][1] == pytest.approx(fd[0], rel=1e-6)
    with pytest.raises(twmr.exceptions.InputError):
        twmr.Samples.from_points([(0, 0, 0), (1, 1)])
    with pytest.raises(twmr.exceptions.InputError):
        twmr.Samples(t=(0, 1), d=(0, 1), phi=(0,))


def test_from_path_tracks_a_curve_and_a_figure_eight() -> None:
    curve = twmr.Samples.from_path(
        [(0, 0), (3, 0), (6, 2), (7, 5), (6, 8)], speed=1.0, accel=0.5, start=1.0
    )
    eight = twmr.Samples.from_path(lemniscate(6.0), speed=1.0, accel=0.5, start=1.0)
    for c, bound, length in ((curve, 0.05, 13.07), (eight, 0.08, 18.29)):
        assert c.d[-1] == pytest.approx(length, abs=0.01)
        r = twmr.simulate(twmr.Scenario(command=c, duration=c.t[-1] + 3.0))
        assert not r.fallen
        want = command_path(c, r.t)
        err = np.hypot(*(r.pose - want).T)
        assert err.max() < bound
    # The figure-eight closes on itself and turns both ways.
    end = command_path(eight, np.linspace(0, eight.t[-1] + 1, 20001))[-1]
    assert np.hypot(*end) < 0.02
    phi_dot = eight.sample(np.linspace(0, eight.t[-1], 2001))["phi_dot"]
    assert phi_dot.max() > 0.3 and phi_dot.min() < -0.3


def test_scenario_files_carry_turning_commands(tmp_path) -> None:
    from twmr import config

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    for name in ("curve.toml", "figure_eight.toml"):
        cfg = config.load(root / "examples" / name)
        c = cfg.scenario.command
        assert isinstance(c, twmr.Samples) and c.phi is not None
        # Written back as [t, d, phi] waypoints, read back equal.
        f = tmp_path / name
        f.write_text(config.dumps(cfg.scenario), encoding="utf-8")
        assert config.load(f).scenario == cfg.scenario
    bad = tmp_path / "bad.toml"
    bad.write_text('[command]\nkind = "path"\nspeed = 1.0\n', encoding="utf-8")
    with pytest.raises(twmr.exceptions.ConfigError, match="either `points`"):
        config.load(bad)
    bad.write_text('[command]\nkind = "path"\npoints = [[0, 0], [1]]\n', encoding="utf-8")
    with pytest.raises(twmr.exceptions.ConfigError, match=r"points\[1\]"):
        config.load(bad)


def test_docs_snippet_runs_and_plot_path_draws_both_paths() -> None:
    import re
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    doc = (Path(__file__).resolve().parents[1] / "docs" / "turning.md").read_text("utf-8")
    block = re.search(r"```python\n(.*?)```", doc, re.S)
    assert block is not None
    env: dict[str, object] = {}
    exec(compile(block.group(1), "docs/turning.md", "exec"), env)
    r = env["r"]
    assert isinstance(r, twmr.SimResult)
    fig = r.plot_path()
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["command", "pfc", "start"]
    assert np.allclose(lines[1].get_xydata(), r.pose)
    plt.close("all")


def test_yaw_panel_draws_the_yaw_command_only_when_there_is_one() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    turn = twmr.Samples.from_points([(0, 0, 0), (1, 0, 0), (3, 1, 1.0)])
    for command, n in ((turn, 2), (twmr.Step(start=0.5, distance=0.2), 1)):
        r = twmr.simulate(twmr.Scenario(command=command, duration=3.5))
        fig = r.plot(signals="yaw")
        assert len(fig.axes[0].get_lines()) == n
        plt.close(fig)


# The inputs docs/turning.md's sentences quote.
INPUTS = [
    "(0.05 s)",
    "3 kg",
    "1.5 m/s",
    "1 m/s",
    "2 rad/s",
    "3 rad/s",
    "1e-6 rad",
    "100 times",
    "0.1 %",
    "has 0",
    "are 0",
]


def test_docs_tables_are_a_fresh_run(tmp_path) -> None:
    # Both tables of docs/turning.md and the numbers its sentences quote,
    # rerun (and the four figures drawn, into a temporary directory).
    from studies import markers

    study = _docs.study("turning")
    values: dict[str, str] = {}
    assert _docs.between("turning.md", "turning.paths") == study.paths(tmp_path, values)
    assert _docs.between("turning.md", "turning.steady") == study.steady(values=values)
    assert len(list(tmp_path.glob("turning_*.png"))) == 4
    text = (markers.ROOT / "docs" / "turning.md").read_text(encoding="utf-8")
    marked = {m.key.removeprefix("turning."): m.text for m in markers.find(text) if not m.block}
    assert marked == values
    assert markers.unmarked_numbers(text, INPUTS) == []
