"""Animations (twmr.animation): what each frame shows is where the robot is,
the files are what they claim, and their length follows the decimation."""

from __future__ import annotations

import math

import matplotlib
import matplotlib.figure
import matplotlib.pyplot
import numpy as np
import pytest
from PIL import Image

import twmr
from twmr import animation, cli
from twmr.exceptions import ConfigError

matplotlib.use("Agg")
# A robot other than the reference one: lighter body, longer arm, 1 kg load.
ROBOT = twmr.RobotParams(body_mass=8.0, arm_joint_height=0.6, load_mass=1.0)
MODEL = ROBOT.replace(load_mass=0.0)


@pytest.fixture(scope="module")
def runs():
    sc = twmr.Scenario(
        command=twmr.Trapezoid(start=0.1, accel=1.0, t_accel=0.3, t_cruise=0.2),
        params=ROBOT,
        duration=1.2,
        events=[twmr.LoadChange(time=0.8, mass=0.0)],
        name="short trapezoid",
    )
    return [
        twmr.simulate(sc, twmr.PfcController(MODEL)),
        twmr.simulate(sc, twmr.CascadeController(MODEL)),
    ]


def test_side_view_geometry_follows_the_state(runs):
    # The drawn joint is L_p up the body axis from the axle at (d, R_w), the
    # load l_l out along the arm at theta_p + theta_a from vertical; the
    # command marker sits at d^cmd; the wheel spoke turns by d / R_w.
    r = runs[0]
    fig = matplotlib.figure.Figure()
    view = animation.SideView(fig.add_subplot(), ROBOT)
    k = len(r.t) // 2
    x = r.state[k]
    view.update(x, t=float(r.t[k]), d_cmd=float(r.command[k, 0]), tau=r.tau[k])
    d, tp, ta = x[0], x[2], x[3]
    joint = np.array(
        [
            d + ROBOT.arm_joint_height * math.sin(tp),
            ROBOT.wheel_radius + ROBOT.arm_joint_height * math.cos(tp),
        ]
    )
    xs, ys = view.arm.get_data()
    assert np.allclose([xs[0], ys[0]], joint)
    end = joint + ROBOT.load_distance * np.array([math.sin(tp + ta), math.cos(tp + ta)])
    assert np.allclose([xs[1], ys[1]], end)
    load_centre = (
        np.array(view.load.get_xy()) + np.array([view.load.get_width(), view.load.get_height()]) / 2
    )
    assert np.allclose(load_centre, end)
    assert np.isclose(view.cmd.get_data()[0][0], r.command[k, 0])
    sx, sy = view.spoke.get_data()
    angle = math.atan2(sy[1] - sy[0], sx[1] - sx[0])
    assert np.isclose(math.remainder(angle + d / ROBOT.wheel_radius, 2 * math.pi), 0.0, atol=1e-9)
    # Torque bars are the torques as fractions of the limits.
    widths = [b.get_width() for b in view.bars]
    lims = [ROBOT.wheel_torque_limit, ROBOT.wheel_torque_limit, ROBOT.arm_torque_limit]
    assert np.allclose(widths, np.clip(r.tau[k] / lims, -1.05, 1.05))
    # The camera follows the robot.
    lo, hi = view.ax.get_xlim()
    assert np.isclose((lo + hi) / 2, d)


def test_load_shown_as_the_events_set_it(runs):
    r = runs[0]
    assert animation.load_mass_at(r, 0.5) == 1.0
    assert animation.load_mass_at(r, 0.9) == 0.0  # dropped at 0.8 s


def test_frame_times_decimate_and_cap(runs):
    # Ticks at 0 .. 1.199 s; at 20 frames per second of run time a frame
    # every 0.05 s: 0 .. 1.15 s, 24 frames. Capped at 10 frames, the step
    # grows to 1.199 / 9 s so that the frames still span the whole run.
    end = float(runs[0].t[-1])
    t = animation.frame_times(runs, fps=20)
    assert len(t) == math.floor(end / 0.05) + 1 == 24 and np.allclose(np.diff(t), 0.05)
    capped = animation.frame_times(runs, fps=20, max_frames=10)
    assert len(capped) == 10 and np.isclose(capped[-1], end)
    # At twice the speed, half the frames.
    assert len(animation.frame_times(runs, fps=20, speed=2.0)) == math.floor(end / 0.1) + 1


def test_gif_side_by_side(runs, tmp_path):
    out = runs[0].animate(tmp_path / "run.gif", runs[1], fps=10, max_frames=6)
    with Image.open(out) as im:
        assert im.n_frames == 6
        w, h = im.size
        # Two columns side by side: wider than tall.
        assert w > 2 * h
        # Frames differ (the robot moves).
        im.seek(0)
        a = np.asarray(im.convert("RGB"), dtype=int)
        im.seek(5)
        b = np.asarray(im.convert("RGB"), dtype=int)
        assert np.abs(a - b).sum() > 0


def test_cli_animate(runs, tmp_path, capsys):
    paths = [runs[i].save(tmp_path / f"r{i}.npz") for i in range(2)]
    gif = tmp_path / "both.gif"
    argv = ["animate", *map(str, paths), "--out", str(gif), "--max-frames", "3", "-q"]
    assert cli.main(argv) == 0
    with Image.open(gif) as im:
        assert im.n_frames == 3
    assert cli.main(["animate", str(paths[0]), "--out", str(tmp_path / "x.avi"), "-q"]) == 2
    assert ".gif or an .mp4" in capsys.readouterr().err


def test_mp4_needs_ffmpeg(runs, tmp_path):
    from matplotlib import animation as mpl_animation

    if mpl_animation.writers.is_available("ffmpeg"):
        out = animation.animate(runs[0], tmp_path / "run.mp4", max_frames=4)
        # An ISO media file: its first box is `ftyp`.
        assert out.read_bytes()[4:8] == b"ftyp"
    else:
        with pytest.raises(ConfigError, match="ffmpeg"):
            animation.animate(runs[0], tmp_path / "run.mp4", max_frames=4)


def test_top_view_for_turning_paths():
    # A quarter circle of radius 1 m: the top view appears, and its path ends
    # where the result's pose does.
    th = np.linspace(0, math.pi / 2, 30)
    path = np.column_stack([np.sin(th), 1 - np.cos(th)])
    cmd = twmr.Samples.from_path(path, speed=0.5, start=0.2)
    sc = twmr.Scenario(command=cmd, params=ROBOT, duration=3.0)
    r = twmr.simulate(sc, twmr.PfcController(MODEL))
    assert animation._wants_top([r])
    fig = animation.frame(r, 3.0)
    side, top = fig.axes  # the side view (the torque bars are its inset) and the top view
    assert side.get_xlabel() == "d (m)" and top.get_xlabel() == "x (m)"
    line = next(ln for ln in top.get_lines() if ln.get_label() == "path")
    xs, ys = line.get_data()
    assert np.allclose([xs[-1], ys[-1]], r.pose[-1])
    matplotlib.pyplot.close(fig)


def test_renderer_rgb():
    img = animation.Renderer(ROBOT, size=(240, 160)).render(
        twmr.Plant(ROBOT).equilibrium()[0], t=0.0, d_cmd=0.0
    )
    assert img.shape == (160, 240, 3) and img.dtype == np.uint8
    assert img.std() > 0  # not blank
