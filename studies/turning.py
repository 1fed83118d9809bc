"""The measured numbers and figures behind docs/turning.md: the curve and the
figure-eight of examples/*.toml (planar path, tracking error, pitch and yaw),
and steady turns at several yaw rates against the model's prediction with and
without the nonholonomic terms.

Run: python -m studies --write turning --figures
Deterministic (no noise); a few seconds. tests/test_turning.py checks the
tables against a fresh run, and the same physics.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import twmr  # noqa: E402
from studies import Part  # noqa: E402
from twmr import config, plotting  # noqa: E402
from twmr.analysis import steady_turn_pitch  # noqa: E402
from twmr.commands import command_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def steady_turn(v: float, w: float, t_end: float = 40.0, dt: float = 0.02) -> twmr.Samples:
    """Speed ``v`` and yaw rate ``w`` ramped up smoothly from 1 s to 5 s, then
    held; the samples run past the simulation, so it never stops
    (tests/test_turning.py runs it too)."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    s = np.clip((t - 1.0) / 4.0, 0.0, 1.0)
    # Integral of the smoothstep 3 s^2 - 2 s^3 over time.
    x = 4.0 * (s**3 - 0.5 * s**4) + np.maximum(t - 5.0, 0.0)
    return twmr.Samples(
        t=tuple(t.tolist()),
        d=tuple((v * x).tolist()),
        phi=tuple((w * x).tolist()),
        interpolation="spline",
    )


def settled(v: float, w: float, duration: float = 25.0) -> dict[str, float]:
    """The steady turn of :func:`steady_turn` with the default PFC (the
    robot-ready one; any design reaches the plant's steady state): whether it
    fell (0 or 1), and the averages over the last 3 s of ``duration`` of the
    speed, yaw rate, pitch (and its spread), ``psi`` and the wheel torques.

    Command shaping is off: the samples end (at 40 s, after the run) with a
    stop from full speed within one 20 ms segment, which shaping would make
    feasible by slowing the whole command down; this is about the steady
    turn before it.
    """
    c = twmr.PfcController(shaping=False)
    r = twmr.simulate(twmr.Scenario(command=steady_turn(v, w), duration=duration), c)
    m = r.t > duration - 3.0
    x = r.state[m]
    return {
        "fallen": float(r.fallen),
        "v": float(x[:, 4].mean()),
        "w": float(x[:, 5].mean()),
        "theta_p": float(x[:, 2].mean()),
        "theta_p_std": float(x[:, 2].std()),
        "psi": float((x[:, 2] + x[:, 3]).mean()),
        "tau_r": float(r.tau[m, 0].mean()),
        "tau_l": float(r.tau[m, 1].mean()),
    }


def paths(out: Path | None, values: dict[str, str] | None = None) -> str:
    """The table of the example paths (the figures drawn into ``out``); the
    numbers the page's sentences quote go into ``values``."""
    lines = [
        "| path | length (m) | max speed (m/s) | max yaw rate (rad/s) | max path error (m) "
        "| final error (m) | max yaw error (deg) | pitch range (deg) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in ("curve", "figure_eight"):
        cfg = config.load(ROOT / "examples" / f"{name}.toml")
        s = cfg.scenario
        c = s.command
        assert isinstance(c, twmr.Samples)
        r = cfg.run()
        assert not r.fallen
        want = command_path(c, r.t)
        err = np.hypot(*(r.pose - want).T)
        moving = r.t >= c.t[0]
        cmd = c.sample(r.t)
        yaw_err = np.degrees(np.abs(r.state[:, 1] - cmd["phi"]))
        pitch = np.degrees(r.state[moving, 2])
        if values is not None and name == "figure_eight":
            values["eight_yaw_rate"] = f"{np.abs(cmd['phi_dot']).max():.1f}"
        lines.append(
            f"| {s.name} | {c.d[-1]:.2f} | {cmd['d_dot'].max():.2f} "
            f"| {np.abs(cmd['phi_dot']).max():.2f} | {err[moving].max():.3f} | {err[-1]:.3f} "
            f"| {yaw_err.max():.2f} | {pitch.min():.2f} to {pitch.max():.2f} |"
        )
        if out is None:
            continue
        fig = r.plot_path()
        plotting.save(fig, out / f"turning_{name}_path.png")
        plt.close(fig)
        fig = r.plot(signals=("position", "pitch", "yaw"))
        plotting.save(fig, out / f"turning_{name}_signals.png")
        plt.close(fig)
    return "\n".join(lines)


def steady(v: float = 1.5, values: dict[str, str] | None = None) -> str:
    """Steady turns at ``v`` (averages over the last 3 s of 25 s); the
    numbers the page's sentences quote go into ``values``."""
    p = twmr.RobotParams()
    duration = 25.0
    base = None
    lines = [
        "| yaw rate (rad/s) | simulated pitch (deg) | change (deg) | predicted change (deg) "
        "| naive Lagrangian change (deg) | sim - prediction (deg) | naive - prediction (deg) |",
        "|---|---|---|---|---|---|---|",
    ]
    agreement, naive_at_2 = 0.0, (0.0, 0.0)
    for w in (0.0, 0.5, 1.0, 2.0, 3.0):
        st = settled(v, w, duration)
        tp, psi = st["theta_p"], st["psi"]
        full = steady_turn_pitch(p, w, psi)
        naive = steady_turn_pitch(p, w, psi, nonholonomic=False)
        if base is None:
            base = (tp, full)
        agreement = max(agreement, abs(math.degrees(tp - full)))
        if w == 2.0:
            naive_at_2 = (math.degrees(naive - full), math.degrees(full - base[1]))
        lines.append(
            f"| {w:g} | {math.degrees(tp):.4f} | {math.degrees(tp - base[0]):.4f} "
            f"| {math.degrees(full - base[1]):.4f} | {math.degrees(naive - base[1]):.4f} "
            f"| {math.degrees(tp - full):.1e} | {math.degrees(naive - full):.1e} |"
        )
    if values is not None:
        off, change = naive_at_2
        values["agreement"] = f"{agreement:.0e}"
        values["naive_2"] = f"{abs(off):.3f}"
        values["naive_2_share"] = f"{100 * off / change:.1f}"
        values["orders"] = f"{math.floor(math.log10(abs(off) / agreement)):d}"
    return "\n".join(lines)


def _paths(figures: Path | None) -> dict[str, str]:
    values: dict[str, str] = {}
    return {"paths": paths(figures, values), **values}


def _steady(_figures: Path | None) -> dict[str, str]:
    values: dict[str, str] = {}
    return {"steady": steady(values=values), **values}


PARTS = (
    Part("paths", _paths, ("paths", "eight_yaw_rate"), seconds=1),
    Part("steady", _steady, ("steady", "agreement", "naive_2", "naive_2_share", "orders"), 1),
)
