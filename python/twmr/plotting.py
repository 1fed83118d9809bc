"""Figures, in one style for every plot twmr makes (``twmr reproduce``,
``twmr simulate --plot``, :meth:`twmr.SimResult.plot`).

:func:`plot` draws one or several results, one panel per signal, sharing the
time axis; :func:`plot_signal` draws one signal of one result on an axes of
yours; :func:`plot_path` draws the planar path ``(x, y)`` against the
command's. Signals (:data:`SIGNALS`): ``position``, ``error``, ``velocity``,
``pitch``, ``arm``, ``yaw``, ``force``, ``torque``, ``arm_torque``, ``load``.
The command is drawn dashed black on top of the responses, limits dotted.
Needs matplotlib (a dependency of twmr).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from twmr import kinds
from twmr.exceptions import InputError
from twmr.result import plot_hook, plot_path_hook

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from twmr.result import SimResult

DPI = 110
"""Resolution of saved figures (dots per inch)."""
PANEL = (8.0, 2.6)
"""Width and height of one panel of :func:`plot` (inches)."""
COLORS = {k.name: k.color for k in kinds.KINDS.values()}
"""Colour of each controller kind; other results cycle through :data:`CYCLE`."""
CYCLE = ("tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:cyan", "tab:olive")
COMMAND: dict[str, Any] = {"color": "k", "ls": "--", "lw": 1.1, "zorder": 3}
LIMIT: dict[str, Any] = {"color": "k", "ls": ":", "lw": 1.0}
RC: dict[str, Any] = {
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "legend.framealpha": 0.85,
    "lines.linewidth": 1.4,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
}

SIGNALS: dict[str, str] = {
    "position": "d (m)",
    "error": "d - d^cmd (m)",
    "velocity": "d' (m/s)",
    "pitch": "theta_p (deg)",
    "arm": "theta_a (deg)",
    "yaw": "phi_v (deg)",
    "force": "f_d (N)",
    "torque": "wheel torque (N m)",
    "arm_torque": "arm torque (N m)",
    "load": "load (kg)",
}
"""The signals :func:`plot` knows, with their axis labels."""


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Matplotlib settings of twmr's figures, for a ``with`` block."""
    import matplotlib

    with matplotlib.rc_context(RC):  # type: ignore[arg-type, unused-ignore]
        yield


def color_of(result: SimResult, index: int = 0) -> str:
    """The colour of ``result``: by controller kind, or the ``index``-th of
    :data:`CYCLE`."""
    return COLORS.get(result.controller_kind, CYCLE[index % len(CYCLE)])


def colors_of(results: Sequence[SimResult]) -> list[str]:
    """One colour per result: its kind's (:func:`color_of`) where that kind
    appears once; the :data:`CYCLE` colours, in order, for runs that share a
    kind, so that no two lines of a figure look alike."""
    kinds = [r.controller_kind for r in results]
    return [
        color_of(r, i) if kinds.count(r.controller_kind) == 1 else CYCLE[i % len(CYCLE)]
        for i, r in enumerate(results)
    ]


def labels_of(results: Sequence[SimResult]) -> list[str]:
    """A legend label per result that tells the runs apart: the controller's
    kind; where kinds repeat, the scenario's name if the scenarios differ,
    else the controller (its repr: kind and options), else a number."""
    kinds = [r.controller_kind or r.controller for r in results]
    out = list(kinds)
    for i, r in enumerate(results):
        same = [j for j, k in enumerate(kinds) if k == kinds[i]]
        if len(same) == 1:
            continue
        scenarios = {results[j].scenario.name for j in same}
        controllers = {results[j].controller for j in same}
        if len(scenarios) == len(same):
            out[i] = f"{kinds[i]}, {r.scenario.name}"
        elif len(controllers) == len(same):
            out[i] = r.controller
        else:
            out[i] = f"{kinds[i]} #{same.index(i) + 1}"
    return out


def legend_outside(ax: Axes) -> None:
    """The legend of ``ax`` to the right of it, off the data (nothing when
    nothing is labelled); ``tight_layout`` makes room for it."""
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def _check(signals: Sequence[str]) -> list[str]:
    if isinstance(signals, str):
        signals = [signals]
    out = list(signals)
    for s in out:
        if s not in SIGNALS:
            raise InputError(f"unknown signal {s!r}: expected one of {', '.join(SIGNALS)}")
    if not out:
        raise InputError("no signals to plot")
    return out


def _true_load(result: SimResult) -> tuple[np.ndarray, np.ndarray]:
    from twmr.events import LoadChange

    t = [0.0]
    m = [result.scenario.params.load_mass]
    for e in sorted(
        (e for e in result.scenario.events if isinstance(e, LoadChange)), key=lambda e: e.time
    ):
        t.append(e.time)
        m.append(e.mass)
    t.append(float(result.t[-1]) if len(result.t) else 0.0)
    m.append(m[-1])
    return np.array(t), np.array(m)


def event_label(event: Any) -> str:
    """What :func:`plot` calls an event in its legends: ``push``,
    ``load change``, ``sensor fault: <kind>`` or ``actuator limit x<factor>``."""
    from twmr.events import ActuatorLimit, LoadChange, Push, SensorFault

    if isinstance(event, Push):
        return "push"
    if isinstance(event, LoadChange):
        return "load change"
    if isinstance(event, SensorFault):
        return f"sensor fault: {event.fault}"
    if isinstance(event, ActuatorLimit):
        return f"actuator limit x{event.factor:g}"
    raise InputError(f"unknown event {type(event).__name__}")


def _mark_events(ax: Axes, result: SimResult) -> None:
    """Thin vertical lines at the scenario's events (and the end of each fault)."""
    seen: set[str] = set()
    for e in result.scenario.events:
        name = event_label(e)
        ax.axvline(
            e.time,
            color="0.45",
            lw=0.8,
            ls=(0, (4, 2, 1, 2)),
            label=name if name not in seen else None,
        )
        seen.add(name)


def torque_limit(result: SimResult, t: np.ndarray, *, arm: bool = False) -> np.ndarray:
    """The torque limit the motors have at times ``t`` (N m): the wheel (or,
    with ``arm``, the arm) motor's limit, times the factor of every
    :class:`twmr.ActuatorLimit` in force (from its ``time`` for its
    ``duration``; the smallest where several overlap)."""
    from twmr.events import ActuatorLimit

    p = result.scenario.params
    base = p.arm_torque_limit if arm else p.wheel_torque_limit
    lim = np.full(len(t), base)
    for e in result.scenario.events:
        if isinstance(e, ActuatorLimit):
            # As the simulator clamps (crates/twmr-core/src/sim.rs): overlapping
            # limits give the smallest.
            on = (t + 1e-12 >= e.time) & (t < e.time + e.duration)
            lim[on] = np.minimum(lim[on], e.factor * base)
    return lim


SWEEP_LABELS: dict[str, str] = {
    "load_mass": "load mass (kg)",
    "model_error": "model error (relative, per field)",
    "push": "push impulse (N s)",
    "push_time": "push time (s)",
    "hold": "hold before the command (s)",
}
"""Axis labels, with units, of the fields of :func:`twmr.batch.paper_run`."""


def sweep_label(field: str) -> str:
    """The axis label of a sweep field (:data:`SWEEP_LABELS`; units in
    brackets), or the field's name for one twmr does not know."""
    return SWEEP_LABELS.get(field, field)


def plot_signal(
    ax: Axes,
    result: SimResult,
    signal: str,
    *,
    color: str | None = None,
    label: str | None = None,
    command: bool | str = True,
    command_color: str | None = None,
    limits: bool = True,
) -> None:
    """Draw ``signal`` of ``result`` on ``ax``.

    ``command``: draw the command too (``True``, or the legend label to give
    it), dashed in ``command_color`` (default black); ``limits``: the limits
    (force, torques). ``label`` defaults to the signal's name.
    """
    (signal,) = _check([signal])
    c = color or color_of(result)
    cmd_style = {**COMMAND, "color": command_color or COMMAND["color"]}
    r, t = result, result.t
    cmd_label = command if isinstance(command, str) else "command"
    deg = 180 / math.pi
    lab = label or signal
    if signal == "position":
        ax.plot(t, r.state[:, 0], color=c, label=label or "d")
        if command:
            ax.plot(t, r.command[:, 0], label=cmd_label, **cmd_style)
    elif signal == "error":
        ax.plot(t, r.state[:, 0] - r.command[:, 0], color=c, label=lab)
        ax.axhline(0.0, **LIMIT)
    elif signal == "velocity":
        ax.plot(t, r.state[:, 4], color=c, label=label or "d'")
        if command:
            ax.plot(t, r.scenario.command.sample(t)["d_dot"], label=cmd_label, **cmd_style)
    elif signal == "pitch":
        ax.plot(t, r.state[:, 2] * deg, color=c, label=label or "theta_p")
        if command:
            ax.plot(t, r.command[:, 1] * deg, label=cmd_label, **{**cmd_style, "lw": 1.0})
    elif signal == "arm":
        ax.plot(t, r.state[:, 3] * deg, color=c, label=lab)
    elif signal == "yaw":
        ax.plot(t, r.state[:, 1] * deg, color=c, label=lab)
        # The yaw command, when there is one (turning samples; 0 otherwise).
        if command and getattr(r.scenario.command, "phi", None) is not None:
            ax.plot(t, r.scenario.command.sample(t)["phi"] * deg, label=cmd_label, **cmd_style)
    elif signal == "force":
        ax.plot(t, r.f_d, color=c, lw=0.7, label=label or "f_d")
        if limits:
            for s in (1, -1):
                ax.axhline(s * r.f_limit, label="+-f_d^limit (37)" if s > 0 else None, **LIMIT)
            # Room for a legend outside the limits.
            top = max(1.35 * r.f_limit, float(np.max(np.abs(r.f_d), initial=0.0)) * 1.05)
            ax.set_ylim(-top, top)
    elif signal == "torque":
        ax.plot(t, r.tau[:, 0], color=c, lw=0.8, label=f"{lab}: right" if label else "tau_r")
        ax.plot(
            t, r.tau[:, 1], color=c, lw=0.8, ls="-.", label=f"{lab}: left" if label else "tau_l"
        )
        if limits:
            # Drawn over time: an ActuatorLimit lowers it while in force.
            lim = torque_limit(r, t)
            for s in (1, -1):
                ax.plot(t, s * lim, label="limit" if s > 0 else None, **LIMIT)
    elif signal == "arm_torque":
        ax.plot(t, r.tau[:, 2], color=c, lw=0.8, label=label or "tau_a")
        if limits:
            lim = torque_limit(r, t, arm=True)
            for s in (1, -1):
                ax.plot(t, s * lim, label="limit" if s > 0 else None, **LIMIT)
    else:  # load
        ax.plot(t, r.load_estimate, color=c, label=label or "estimate")
        if command:
            tt, mm = _true_load(r)
            ax.step(tt, mm, where="post", label="true load", **cmd_style)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_ylim(bottom=0.0)
    ax.set_ylabel(SIGNALS[signal])


def plot(
    results: SimResult | Sequence[SimResult],
    signals: str | Sequence[str] = ("position", "pitch", "force"),
    *,
    ax: Axes | Sequence[Axes] | None = None,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """One panel per signal, every result on each; returns the figure.

    With ``ax`` (one axes, or one per signal) the panels are drawn there;
    otherwise a new figure is made, :data:`PANEL` per signal. Labels default
    to the controllers' kinds, told apart where they repeat
    (:func:`labels_of`); each panel's legend sits right of it, off the data.
    """
    import matplotlib.pyplot as plt

    rs = [results] if not isinstance(results, Sequence) else list(results)
    if not rs:
        raise InputError("no results to plot")
    sig = _check(signals if not isinstance(signals, str) else [signals])
    names = list(labels) if labels is not None else labels_of(rs)
    if len(names) != len(rs):
        raise InputError(f"{len(rs)} results but {len(names)} labels")
    with style():
        if ax is None:
            fig, axes_ = plt.subplots(
                len(sig),
                1,
                sharex=True,
                squeeze=False,
                figsize=(PANEL[0], PANEL[1] * len(sig) + 0.6),
            )
            axes: list[Axes] = list(axes_[:, 0])
        else:
            axes = [ax] if not isinstance(ax, Sequence) else list(ax)
            if len(axes) != len(sig):
                raise InputError(f"{len(sig)} signals but {len(axes)} axes")
            fig = axes[0].get_figure()  # type: ignore[assignment]
        colors = colors_of(rs)
        for a, s in zip(axes, sig, strict=True):
            for i, (r, name) in enumerate(zip(rs, names, strict=True)):
                # Shared commands once; each result's own pitch command (49).
                own = s == "pitch" and len(rs) > 1
                draw = own or i == len(rs) - 1
                cmd: bool | str = (f"{name}: command" if own else "command") if draw else False
                plot_signal(
                    a,
                    r,
                    s,
                    color=colors[i],
                    label=name if len(rs) > 1 else None,
                    command=cmd,
                    command_color=colors[i] if own else None,
                    limits=i == 0,
                )
            _mark_events(a, rs[0])
            legend_outside(a)
        axes[-1].set_xlabel("time (s)")
        if title is None:
            title = rs[0].scenario.name if len({r.scenario.name for r in rs}) == 1 else None
        if title:
            axes[0].set_title(title)
        if ax is None:
            fig.tight_layout()
    return fig


def plot_path(
    results: SimResult | Sequence[SimResult],
    *,
    ax: Axes | None = None,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """The planar path: the axle centre's ``(x, y)`` of each result (solid)
    and the path its command asks for (dashed black,
    :func:`twmr.commands.command_path`), on equal axes, with the start marked.
    Returns the figure."""
    import matplotlib.pyplot as plt

    from twmr.commands import command_path

    rs = [results] if not isinstance(results, Sequence) else list(results)
    if not rs:
        raise InputError("no results to plot")
    names = list(labels) if labels is not None else labels_of(rs)
    if len(names) != len(rs):
        raise InputError(f"{len(rs)} results but {len(names)} labels")
    with style():
        if ax is None:
            fig, ax = plt.subplots(figsize=(6.0, 5.0))
        else:
            fig = ax.get_figure()  # type: ignore[assignment]
        want = command_path(rs[0].scenario.command, rs[0].t)
        ax.plot(want[:, 0], want[:, 1], label="command", **COMMAND)
        colors = colors_of(rs)
        for i, (r, name) in enumerate(zip(rs, names, strict=True)):
            ax.plot(r.pose[:, 0], r.pose[:, 1], color=colors[i], label=name)
        ax.plot([0.0], [0.0], "ko", ms=4, label="start")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        legend_outside(ax)
        if title is None:
            title = rs[0].scenario.name
        if title:
            ax.set_title(title)
        fig.tight_layout()
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Save ``fig`` as twmr saves its figures (PNG at :data:`DPI`) and close it."""
    import matplotlib.pyplot as plt

    p = Path(path)
    fig.savefig(p, dpi=DPI)
    plt.close(fig)
    return p


# The work of SimResult's method (see twmr._hooks).
plot_hook.implement(plot)
plot_path_hook.implement(plot_path)
