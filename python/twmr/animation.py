"""Animations of runs: the robot from the side, its path from above.

:func:`animate` turns one or several :class:`twmr.SimResult` into a GIF
(Pillow) or an MP4 (where ffmpeg exists), side by side, one column per run
(PFC against cascade, say); :meth:`twmr.SimResult.animate` and
``twmr animate RESULT.npz --out run.gif`` call it. Each column shows

- the side view: the wheel (a spoke shows its rotation), the body, the arm and
  the load, the command's position as a triangle on the ground, the time, and
  bars of the three motor torques as fractions of their limits (the dotted
  marks move in while an :class:`twmr.ActuatorLimit` lowers them). The camera
  follows the robot; the ground has a tick every 0.5 m to show the motion;
- the top view, for runs that leave the line (``|y| > 5 cm``, or ``top=True``):
  the path so far against the command's path, and the heading.

:func:`frame` draws a single instant as a figure; :class:`Renderer` draws one
robot into an RGB array, which the Gymnasium environments of :mod:`twmr.envs`
use for ``render_mode="rgb_array"``.

Geometry (docs/model.md section 1): the axle at height ``R_w`` above ``d``, the
body axis at ``theta_p`` from vertical (positive towards +d) with the arm joint
``L_p`` along it, the arm at ``theta_p + theta_a`` from vertical, the load
``l_l`` out along the arm.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from twmr.exceptions import ConfigError, InputError
from twmr.result import animate_hook

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from twmr.params import RobotParams
    from twmr.result import SimResult

FPS = 20
"""Frames per second of :func:`animate` (the run is decimated to it)."""
MAX_FRAMES = 400
"""Most frames :func:`animate` writes; longer runs play faster to fit."""
VIEW_WIDTH = 2.4
"""Width of the side view (m)."""
DPI = 80
"""Resolution of animations (dots per inch)."""
BAR_NAMES = ("tau_r", "tau_l", "tau_a")


def _deg(x: float) -> float:
    return math.degrees(x)


def load_mass_at(result: SimResult, t: float) -> float:
    """The true load mass (kg) at time ``t``: the robot's, changed by every
    :class:`twmr.LoadChange` up to ``t``."""
    from twmr.events import LoadChange

    m = result.scenario.params.load_mass
    for e in sorted(
        (e for e in result.scenario.events if isinstance(e, LoadChange)), key=lambda e: e.time
    ):
        if e.time <= t:
            m = e.mass
    return m


class SideView:
    """The side view of one robot on ``ax``; :meth:`update` moves it.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw (its limits and aspect are set here).
    params : RobotParams
        The robot's geometry and torque limits.
    color : str
        The body's colour.
    bars : bool
        Draw the torque bars (an inset at the top right).
    ground : (float, float)
        The range of ``d`` (m) over which to draw ground ticks.
    """

    def __init__(
        self,
        ax: Axes,
        params: RobotParams,
        *,
        color: str = "tab:blue",
        bars: bool = True,
        ground: tuple[float, float] = (-5.0, 5.0),
        width: float = VIEW_WIDTH,
    ) -> None:
        from matplotlib.patches import Circle, Polygon, Rectangle

        self.ax, self.p, self.width = ax, params, width
        p = params
        reach = p.arm_joint_height + p.load_distance + 0.15
        ax.set_aspect("equal")
        ax.set_ylim(-0.14, reach)
        ax.set_yticks([])
        ax.set_xlabel("d (m)")
        for side in ("top", "right", "left"):
            ax.spines[side].set_visible(False)
        lo, hi = math.floor(ground[0] - width), math.ceil(ground[1] + width)
        ax.axhline(0.0, color="0.3", lw=1.2, zorder=1)
        ticks = np.arange(lo, hi + 0.5, 0.5)
        ax.vlines(ticks, -0.05, 0.0, color="0.5", lw=1.0, zorder=1)
        self.wheel = Circle((0, p.wheel_radius), p.wheel_radius, fc="0.85", ec="0.2", zorder=3)
        ax.add_patch(self.wheel)
        (self.spoke,) = ax.plot([], [], color="0.2", lw=1.5, zorder=4)
        self.body = Polygon(np.zeros((4, 2)), closed=True, fc=color, ec="k", alpha=0.8, zorder=2)
        ax.add_patch(self.body)
        (self.arm,) = ax.plot([], [], color="0.25", lw=4, solid_capstyle="round", zorder=5)
        self.load = Rectangle((0, 0), 0.08, 0.08, fc="tab:orange", ec="k", zorder=6)
        ax.add_patch(self.load)
        # The command's position: a triangle under the ground line, or an
        # arrow at the edge with the distance when it is out of view.
        (self.cmd,) = ax.plot([], [], "^", color="k", ms=9, zorder=6, label="command")
        self.cmd_off = ax.text(0.0, 0.0, "", fontsize=8, va="bottom", zorder=6)
        self.time = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top", fontsize=9)
        self.note = ax.text(0.02, 0.86, "", transform=ax.transAxes, va="top", fontsize=9)
        self.bars: Any = None
        if bars:
            inset = ax.inset_axes((0.66, 0.70, 0.32, 0.28))
            inset.set_xlim(-1.05, 1.05)
            inset.set_yticks(range(3), BAR_NAMES, fontsize=7)
            inset.set_xticks([-1, 0, 1], ["-lim", "0", "+lim"], fontsize=6)
            inset.invert_yaxis()
            inset.axvline(0.0, color="0.5", lw=0.6)
            self.bars = inset.barh(range(3), [0, 0, 0], color=color, height=0.6)
            self.marks = [inset.plot([], [], "|", color="k", ms=8, mew=1.5)[0] for _ in range(3)]
            self.inset = inset

    def update(
        self,
        state: np.ndarray,
        *,
        t: float | None = None,
        d_cmd: float | None = None,
        tau: np.ndarray | None = None,
        limit_factor: float = 1.0,
        load_mass: float | None = None,
        note: str = "",
        center: float | None = None,
    ) -> None:
        """Move the robot to ``state``; ``d_cmd`` places the command's marker,
        ``tau`` (N m) sets the bars (as fractions of the limits, the marks at
        ``limit_factor``), ``load_mass`` (kg, default the robot's) sizes the
        load (hidden at 0), ``center`` (default ``d``) the camera."""
        p = self.p
        d, tp, ta = float(state[0]), float(state[2]), float(state[3])
        axle = np.array([d, p.wheel_radius])
        up = np.array([math.sin(tp), math.cos(tp)])
        side = np.array([up[1], -up[0]])
        self.wheel.center = (d, p.wheel_radius)
        spin = -d / p.wheel_radius  # rolling: the wheel turns d / R_w
        rim = axle + p.wheel_radius * np.array([math.cos(spin), math.sin(spin)])
        self.spoke.set_data([axle[0], rim[0]], [axle[1], rim[1]])
        half = 0.05
        top = axle + (p.arm_joint_height + 0.04) * up
        self.body.set_xy(
            np.array([axle + half * side, top + half * side, top - half * side, axle - half * side])
        )
        joint = axle + p.arm_joint_height * up
        psi = tp + ta
        arm_dir = np.array([math.sin(psi), math.cos(psi)])
        end = joint + p.load_distance * arm_dir
        self.arm.set_data([joint[0], end[0]], [joint[1], end[1]])
        m = p.load_mass if load_mass is None else load_mass
        size = 0.05 + 0.025 * math.sqrt(max(m, 0.0))
        self.load.set_visible(m > 0)
        self.load.set_width(size)
        self.load.set_height(size)
        self.load.set_xy((end[0] - size / 2, end[1] - size / 2))
        c = d if center is None else center
        lo, hi = c - self.width / 2, c + self.width / 2
        self.ax.set_xlim(lo, hi)
        self.cmd_off.set_text("")
        if d_cmd is not None:
            self.cmd.set_data([d_cmd], [-0.075])
            if not lo <= d_cmd <= hi:
                ahead = d_cmd > hi
                self.cmd_off.set_position((hi - 0.02 if ahead else lo + 0.02, -0.11))
                self.cmd_off.set_horizontalalignment("right" if ahead else "left")
                arrow = "->" if ahead else "<-"
                self.cmd_off.set_text(f"command {d_cmd - d:+.2f} m {arrow}")
        self.time.set_text(
            ("" if t is None else f"t = {t:5.2f} s   ") + f"pitch {_deg(tp):+5.1f} deg"
        )
        self.note.set_text(note)
        if self.bars is not None and tau is not None:
            lims = (p.wheel_torque_limit, p.wheel_torque_limit, p.arm_torque_limit)
            for i, (bar, mark) in enumerate(zip(self.bars, self.marks, strict=True)):
                frac = float(np.clip(tau[i] / lims[i], -1.05, 1.05))
                bar.set_width(frac)
                mark.set_data([-limit_factor, limit_factor], [i, i])


class TopView:
    """The path seen from above on ``ax``: the command's path (dashed), the
    path so far (solid) and the heading (an arrow of 0.4 m)."""

    def __init__(self, ax: Axes, result: SimResult, *, color: str = "tab:blue") -> None:
        from twmr.commands import command_path

        self.ax, self.r = ax, result
        want = command_path(result.scenario.command, result.t)
        ax.plot(want[:, 0], want[:, 1], color="k", ls="--", lw=1.0, label="command")
        (self.path,) = ax.plot([], [], color=color, lw=1.5, label="path")
        (self.head,) = ax.plot([], [], color=color, lw=2.5)
        (self.dot,) = ax.plot([], [], "o", color=color, ms=5)
        pts = np.vstack([want, result.pose])
        lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper left", fontsize=7)

    def update(self, k: int) -> None:
        """Show the path up to tick ``k``."""
        pose, phi = self.r.pose, float(self.r.state[k, 1])
        self.path.set_data(pose[: k + 1, 0], pose[: k + 1, 1])
        x, y = pose[k]
        self.dot.set_data([x], [y])
        self.head.set_data([x, x + 0.4 * math.cos(phi)], [y, y + 0.4 * math.sin(phi)])


def _limit_factor(result: SimResult, t: float) -> float:
    from twmr.events import ActuatorLimit

    f = 1.0
    for e in result.scenario.events:
        if isinstance(e, ActuatorLimit) and e.time <= t + 1e-12 and t < e.time + e.duration:
            f = min(f, e.factor)
    return f


def _wants_top(results: Sequence[SimResult]) -> bool:
    return any(float(np.max(np.abs(r.pose[:, 1]), initial=0.0)) > 0.05 for r in results)


class _Scene:
    """The figure of :func:`animate`: one column per result."""

    def __init__(
        self,
        results: Sequence[SimResult],
        labels: Sequence[str],
        *,
        top: bool,
        width: float,
    ) -> None:
        import matplotlib.pyplot as plt

        from twmr import plotting

        self.rs = list(results)
        n = len(self.rs)
        rows = 2 if top else 1
        self.fig, axes = plt.subplots(
            rows,
            n,
            squeeze=False,
            figsize=(4.6 * n, 2.9 + (4.0 if top else 0.0)),
            gridspec_kw={"height_ratios": [2.9, 4.0] if top else [1]},
            layout="constrained",
        )
        self.side: list[SideView] = []
        self.top: list[TopView] = []
        colors = plotting.colors_of(self.rs)
        for i, (r, name) in enumerate(zip(self.rs, labels, strict=True)):
            color = colors[i]
            span = (float(r.state[:, 0].min()), float(r.state[:, 0].max()))
            view = SideView(axes[0, i], r.scenario.params, color=color, ground=span, width=width)
            axes[0, i].set_title(name, fontsize=10)
            self.side.append(view)
            if top:
                self.top.append(TopView(axes[1, i], r, color=color))

    def show(self, t: float) -> None:
        """Draw every run at time ``t`` (its last tick at or before ``t``)."""
        for i, r in enumerate(self.rs):
            k = int(np.clip(np.searchsorted(r.t, t + 1e-12) - 1, 0, len(r.t) - 1))
            tk = float(r.t[k])
            note = ""
            if r.fallen and r.fall_time is not None and tk >= r.fall_time - 1e-9:
                note = f"fell at {r.fall_time:.2f} s"
            self.side[i].update(
                r.state[k],
                t=tk,
                d_cmd=float(r.command[k, 0]),
                tau=r.tau[k],
                limit_factor=_limit_factor(r, tk),
                load_mass=load_mass_at(r, tk),
                note=note,
            )
            if self.top:
                self.top[i].update(k)


def _results(results: SimResult | Sequence[SimResult]) -> list[SimResult]:
    from twmr.result import SimResult

    rs = [results] if isinstance(results, SimResult) else list(results)
    if not rs:
        raise InputError("no results to animate")
    for r in rs:
        if not isinstance(r, SimResult):
            raise InputError(f"expected twmr.SimResult, got {type(r).__name__}")
        if len(r.t) == 0:
            raise InputError("a result without ticks cannot be animated")
    return rs


def frame_times(
    results: SimResult | Sequence[SimResult],
    *,
    fps: float = FPS,
    speed: float = 1.0,
    max_frames: int = MAX_FRAMES,
) -> np.ndarray:
    """The times (s) :func:`animate` draws: one frame every ``speed / fps``
    seconds of the run (decimating the 1 kHz log), over the longest run, and
    at most ``max_frames`` of them (a longer run plays faster)."""
    rs = _results(results)
    if not (fps > 0 and speed > 0 and math.isfinite(fps) and math.isfinite(speed)):
        raise InputError(f"`fps` and `speed` must be > 0, got {fps!r}, {speed!r}")
    if max_frames < 1:
        raise InputError(f"`max_frames` must be at least 1, got {max_frames!r}")
    end = max(float(r.t[-1]) for r in rs)
    step = max(speed / fps, end / max(max_frames - 1, 1))
    n = min(int(math.floor(end / step + 1e-9)) + 1, max_frames)
    return np.arange(n) * step


def frame(
    results: SimResult | Sequence[SimResult],
    t: float,
    *,
    labels: Sequence[str] | None = None,
    top: bool | None = None,
    width: float = VIEW_WIDTH,
) -> Figure:
    """One frame of :func:`animate`, at time ``t`` (s), as a figure."""
    rs = _results(results)
    names = _labels(rs, labels)
    scene = _Scene(rs, names, top=_wants_top(rs) if top is None else top, width=width)
    scene.show(t)
    return scene.fig


def _labels(rs: Sequence[SimResult], labels: Sequence[str] | None) -> list[str]:
    from twmr import plotting

    names = list(labels) if labels is not None else plotting.labels_of(rs)
    if len(names) != len(rs):
        raise InputError(f"{len(rs)} results but {len(names)} labels")
    return names


def animate(
    results: SimResult | Sequence[SimResult],
    path: str | os.PathLike[str],
    *,
    fps: int = FPS,
    speed: float = 1.0,
    max_frames: int = MAX_FRAMES,
    labels: Sequence[str] | None = None,
    top: bool | None = None,
    width: float = VIEW_WIDTH,
    dpi: int = DPI,
    progress: bool = False,
) -> Path:
    """Write an animation of ``results`` (one column each) to ``path``.

    Parameters
    ----------
    results : SimResult or sequence of SimResult
        The runs, side by side (e.g. PFC and cascade on one scenario).
    path : str or Path
        ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg on the PATH).
    fps, speed, max_frames
        Frames per second (a whole number), playback speed (2: twice real time), and the most
        frames to write (see :func:`frame_times`).
    labels : sequence of str, optional
        Column titles (default: the controllers' kinds, told apart where
        they repeat).
    top : bool, optional
        Add the top view; default: when a run leaves the line by 5 cm.
    width, dpi
        Side view width (m) and resolution.
    progress : bool
        Show a progress bar of the frames on stderr (tqdm; a long run takes
        tens of seconds to draw). ``twmr animate`` shows it unless ``--quiet``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    twmr.exceptions.ConfigError
        An unknown file type, MP4 without ffmpeg, or a file that cannot be
        written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation as mpl_animation

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ConfigError(f"{p}: an animation is a .gif or an .mp4, not {suffix or 'no suffix'}")
    if p.parent != Path() and not p.parent.is_dir():
        raise ConfigError(f"{p}: cannot write the animation: folder {p.parent} does not exist")
    rs = _results(results)
    if isinstance(fps, bool) or not isinstance(fps, int):
        raise InputError(f"`fps` must be a whole number, got {fps!r}")
    times = frame_times(rs, fps=fps, speed=speed, max_frames=max_frames)
    play_fps = int(fps)
    if suffix == ".gif":
        writer: Any = mpl_animation.PillowWriter(fps=play_fps)
    else:
        if not mpl_animation.writers.is_available("ffmpeg"):
            raise ConfigError(f"{p}: MP4 needs ffmpeg on the PATH; write a .gif instead")
        writer = mpl_animation.FFMpegWriter(fps=play_fps, codec="h264", bitrate=1200)
    scene = _Scene(rs, _labels(rs, labels), top=_wants_top(rs) if top is None else top, width=width)
    bar = _frames_bar(len(times), p, progress)
    try:
        with writer.saving(scene.fig, str(p), dpi):
            for t in times:
                scene.show(float(t))
                writer.grab_frame()
                bar.update(1)
    except OSError as e:
        raise ConfigError(f"{p}: cannot write the animation: {e.strerror or e}") from None
    finally:
        bar.close()
        plt.close(scene.fig)
    return p


def _frames_bar(total: int, path: Path, enabled: bool) -> Any:
    """A tqdm bar of ``total`` frames on stderr (a no-op when not enabled)."""
    import sys

    from tqdm import tqdm  # type: ignore[import-untyped, unused-ignore]

    return tqdm(
        total=total,
        desc=f"drawing {path.name}",
        unit="frame",
        disable=not enabled,
        file=sys.stderr,
        leave=False,
        # Every frame (a frame takes tens of ms to draw): the bar always
        # shows the last one before it is cleared, whatever the machine.
        mininterval=0.0,
    )


class Renderer:
    """Draws one robot into an RGB array (``(H, W, 3)`` uint8), reusing one
    figure: what ``render_mode="rgb_array"`` of :mod:`twmr.envs` returns."""

    def __init__(
        self, params: RobotParams, *, size: tuple[int, int] = (480, 320), width: float = VIEW_WIDTH
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.03, 0.16, 0.94, 0.82))
        self.view = SideView(ax, params, ground=(-50.0, 50.0), width=width)

    def set_params(self, params: RobotParams) -> None:
        """Draw a robot with other parameters (limits, load) from now on."""
        self.view.p = params

    def render(self, state: np.ndarray, **kwargs: Any) -> np.ndarray:
        """The robot at ``state`` (keywords as :meth:`SideView.update`)."""
        self.view.update(np.asarray(state, dtype=float), **kwargs)
        self.canvas.draw()  # type: ignore[no-untyped-call]
        rgba = np.asarray(self.canvas.buffer_rgba())  # type: ignore[no-untyped-call]
        return np.array(rgba[..., :3], dtype=np.uint8)


# The work of SimResult's method (see twmr._hooks).
animate_hook.implement(animate)
