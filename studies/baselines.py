"""The baselines' option sets: the tables of docs/shaping.md,
"The cascade", and docs/faults.md, "The LQR's reference".

- ``loop``: the cascade's position loop on the linearized robot (pitch
  acceleration as input, SPADO taken as exact, the pitch PD closed, the law
  of ``crates/twmr-core/src/cascade.rs`` discretized at 1 ms as it runs):
  the rightmost closed-loop poles, the phase margin and the gain margins, for
  Table II (``preset="paper"``) and ``preset="tuned"``, each robot and load
  of docs/shaping.md.
- ``cascade``: what ``CascadeController(preset="tuned")`` is meant to do:
  the commands, loads and robots of ``studies/shaping.py``
  (its runs: the shaped command's arrival plus 20 s), and the variants that
  show which part of the preset does what.
- ``lqr``: the paper scenario (3 kg unknown) for ``LqrController`` with
  the exact-measurement options (``preset="ideal"``) and slip detection
  (``slip_speed=0.3``) on ``reference="balanced"`` (the former default) and
  ``"inversion"``, and the default (the inversion on the robot's sensing
  options): ideal sensors, and encoder odometry on twmr's slip model and in
  MuJoCo (``pip install mujoco``) at friction 2.0, 1.0 and 0.6; and the
  numbers docs/faults.md's sentences quote about it (the balanced
  reference's lag at the command's jumps, ``omega_0``).
- ``lqr-ticks``: the median tick time of the two references (timed, so not
  compared by ``--check``).

    python -m studies --write baselines        # rewrite every table
    python -m studies --check baselines.loop   # compare one with a fresh run

- ``cascade loads``: the tuned cascade per robot and load, given 40 s.

``tests/test_baselines_presets.py`` compares the ``loop`` and ``cascade-paper``
tables with a fresh run and checks the preset's properties on
bounded subsets (``crates/twmr-core/tests/baselines.rs`` too); the longer
tables are not compared as text.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part, slug
from studies import shaping as shs
from studies import slip as sls
from studies import table as _table
from studies import traction as ts
from twmr.analysis import _pitch_translation_model

LOOP_LOADS = (0.0, 2.5, 5.0)


def _gains(preset: str) -> dict[str, float]:
    o = twmr.CascadeController(preset=preset).baseline_design()
    assert o is not None
    return {k: float(o[k]) for k in ("kpp", "kdp", "kpt", "kit", "lead_alpha", "lead_t1")}


def _model(p: twmr.RobotParams) -> tuple[float, float, float]:
    """``a1``, ``den = R m11 + m31`` and ``m33 + R m13`` at the nominal posture."""
    pl = twmr.Plant(p)
    m = pl.mass_matrix([0.0, 0.0, 0.0, math.pi / 2])
    r = p.wheel_radius
    return float(pl.a1), float(r * m[0, 0] + m[2, 0]), float(m[2, 2] + r * m[0, 2])


def closed_loop_poles(p: twmr.RobotParams, g: dict[str, float], ts: float = 1e-3) -> np.ndarray:
    """Continuous-time equivalents (1/s) of the eigenvalues of the cascade on
    the linearized robot: state ``[d, theta_p, d', theta_p', lead, integral]``,
    the tick of cascade.rs (lead low-pass by exact zero-order hold, the
    integral of the lead's output, (49), the pitch PD)."""
    a, b = _pitch_translation_model(p, ts, 0.0, math.pi / 2)
    a1, den, _ = _model(p)
    la = math.exp(-ts / g["lead_t1"])
    unit = np.eye(6)
    e = -unit[0]
    lead = la * unit[4] + (1 - la) * e
    e_lead = g["lead_alpha"] * e - (g["lead_alpha"] - 1) * lead
    integral = unit[5] + ts * e_lead
    d_ddot_ref = g["kpt"] * (e_lead + g["kit"] * integral)
    u = g["kpp"] * (den / a1 * d_ddot_ref - unit[1]) - g["kdp"] * unit[3]
    big = np.zeros((6, 6))
    big[:4, :4] = a
    big[:4] += np.outer(b, u)
    big[4], big[5] = lead, integral
    return np.log(np.linalg.eigvals(big).astype(complex)) / ts


def loop_margins(p: twmr.RobotParams, g: dict[str, float]) -> dict[str, float]:
    """Phase margin (deg) at the crossover (rad/s) and the gain margins (dB,
    the least increase and the least decrease) of the position loop broken at
    ``d''^ref``: ``L = K_pt (1 + alpha T1 s)/(1 + T1 s) (1 + K_it/s) *
    T(s) (1 - s^2/omega_0^2) / s^2``, ``T = K_pp / (s^2 + K_dp s + K_pp)`` the
    closed pitch loop, ``omega_0^2 = a1 / (m33 + R m13)`` the zeros of
    ``d''/theta_p''``."""
    a1, _, c = _model(p)
    w0 = math.sqrt(a1 / c)
    w = np.logspace(-3, 2.5, 60000)
    s = 1j * w
    lead = (1 + g["lead_alpha"] * g["lead_t1"] * s) / (1 + g["lead_t1"] * s)
    pitch = g["kpp"] / (s * s + g["kdp"] * s + g["kpp"])
    loop = g["kpt"] * lead * (1 + g["kit"] / s) * pitch * (1 - s * s / w0**2) / (s * s)
    mag = np.abs(loop)
    cross = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    pm = [((np.angle(loop[k], deg=True) + 360.0) % 360.0 - 180.0, w[k]) for k in cross]
    flips = np.nonzero(np.diff(np.sign(loop.imag)))[0]
    gms = [-20 * math.log10(mag[k]) for k in flips if loop.real[k] < 0]
    up = [x for x in gms if x > 0]
    down = [x for x in gms if x < 0]
    worst = min(pm)
    return {
        "omega_0": w0,
        "pm": worst[0],
        "crossover": worst[1],
        "gm_up": min(up) if up else math.inf,
        "gm_down": max(down) if down else -math.inf,
    }


def loop_table() -> str:
    lines = [
        "| gains | robot | load (kg) | oscillatory poles (1/s), slowest | phase margin | crossover "
        "(rad/s) | gain margins |",
        "|---|---|---|---|---|---|---|",
    ]
    for preset in ("paper", "tuned"):
        g = _gains(preset)
        for robot, kw in shs.ROBOTS.items():
            for load in LOOP_LOADS:
                p = twmr.RobotParams(**{**kw, "load_mass": load})
                lam = sorted(closed_loop_poles(p, g), key=lambda v: -v.real)
                osc = [v for v in lam if v.imag > 1e-9][:1] or lam[:1]
                slow = max(v.real for v in lam)
                m = loop_margins(p, g)
                pole = f"{osc[0].real:+.3f} +- {abs(osc[0].imag):.3f}j, max Re {slow:+.3f}"
                lines.append(
                    f"| {preset} | {robot} | {load:g} | {pole} | {m['pm']:.1f} deg | "
                    f"{m['crossover']:.2f} | {m['gm_up']:+.1f} dB, {m['gm_down']:+.1f} dB |"
                )
    return "\n".join(lines)


CASCADE_VARIANTS: dict[str, Callable[[], Any]] = {
    'preset="tuned"': lambda: twmr.CascadeController(preset="tuned"),
    "Table II, feedforward, limit_reference": lambda: twmr.CascadeController(
        feedforward=True, limit_reference=True
    ),
    'preset="tuned", feedforward=False': lambda: twmr.CascadeController(
        preset="tuned", feedforward=False
    ),
    'preset="tuned", limit_reference=False': lambda: twmr.CascadeController(
        preset="tuned", limit_reference=False
    ),
}


def cascade_table(robot: str) -> str:
    saved = shs.CONTROLLERS
    shs.CONTROLLERS = CASCADE_VARIANTS
    try:
        return shs.table(robot)
    finally:
        shs.CONTROLLERS = saved


def cascade_loads_table(settle: float = 40.0) -> str:
    """The tuned cascade per robot and load, each run the shaped command's
    arrival plus ``settle`` s: the final distance from the command's final
    position (m), or the fall."""
    cols = [(robot, load) for robot in shs.ROBOTS for load in shs.LOADS]
    runs, keys = [], []
    for cname, cmd in shs.commands().items():
        final, t_end = shs._end(cmd)
        for robot, load in cols:
            p = twmr.RobotParams(**{**shs.ROBOTS[robot], "load_mass": load})
            c = twmr.CascadeController(preset="tuned")
            probe = twmr.simulate(twmr.Scenario(command=cmd, params=p, duration=1e-3), c)
            delay = probe.shaping["delay"] if probe.shaping else 0.0
            runs.append((twmr.Scenario(command=cmd, params=p, duration=t_end + delay + settle), c))
            keys.append((cname, robot, load, final))
    results = twmr.simulate_batch([r[0] for r in runs], [r[1] for r in runs])
    cells: dict[tuple[str, str, float], str] = {}
    for (cname, robot, load, final), r in zip(keys, results, strict=True):
        err = abs(float(r.state[-1, 0]) - final)
        cells[(cname, robot, load)] = "fell" if r.fallen else f"{err:.3f}"
    head = "| command | " + " | ".join(f"{r}, {load:g} kg" for r, load in cols) + " |"
    lines = [head, "|---" * (len(cols) + 1) + "|"]
    for cname in shs.commands():
        row = [cells[(cname, r, load)] for r, load in cols]
        lines.append(f"| {cname} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def _paper_cell(make: Callable[[], Any]) -> str:
    sc = twmr.scenarios.paper()
    r = twmr.simulate(sc, make())
    m = sls._summary(np.asarray(r.t), np.asarray(r.state), sc)
    if r.fallen:
        return f"fell at {r.fall_time:.3f} s"
    return f"{m['rms']:.4f} / {m['final']:.4f}"


def paper_cascade_table() -> str:
    rows = {"Table II (default)": lambda: twmr.CascadeController(), **CASCADE_VARIANTS}
    lines = ["| cascade | RMS / final error (m) |", "|---|---|"]
    for name, make in rows.items():
        lines.append(f"| {name} | {_paper_cell(make)} |")
    return "\n".join(lines)


BALANCED = 'reference="balanced" (former default)'
INVERSION = 'reference="inversion"'
LQR_DEFAULT = "LQR (default): inversion, robot sensing"
LQR: dict[str, Callable[[], Any]] = {
    BALANCED: lambda: twmr.LqrController(preset="ideal", slip_speed=0.3),
    INVERSION: lambda: twmr.LqrController(preset="ideal", reference="inversion", slip_speed=0.3),
    LQR_DEFAULT: lambda: twmr.LqrController(),
}
LQR_FRICTIONS = (2.0, 1.0, 0.6)


def _paper_data(make: Callable[[], Any]) -> dict[str, Any]:
    sc = twmr.scenarios.paper()
    r = twmr.simulate(sc, make())
    m = sls._summary(np.asarray(r.t), np.asarray(r.state), sc)
    return {"fell": float(r.fall_time) if r.fallen else None, "rms": m["rms"], "final": m["final"]}


def lqr_data() -> dict[tuple[str, str, float | None], dict[str, Any]]:
    """(row, physics, friction or None for ideal sensors) -> the cell's data."""
    out: dict[tuple[str, str, float | None], dict[str, Any]] = {}
    for name, make in LQR.items():
        out[(name, "twmr", None)] = _paper_data(make)
        for mu in LQR_FRICTIONS:
            out[(name, "twmr", mu)] = ts.cell_data(make, mu)
            out[(name, "mujoco", mu)] = ts.mujoco_data(make, mu)
    return out


def lqr_table(data: dict[tuple[str, str, float | None], dict[str, Any]] | None = None) -> str:
    data = lqr_data() if data is None else data
    head = "| LQR | physics | ideal sensors | " + " | ".join(
        f"odometry, friction {mu:g}" for mu in LQR_FRICTIONS
    )
    lines = [head + " |", "|---" * (3 + len(LQR_FRICTIONS)) + "|"]
    for name in LQR:
        ideal = ts.fmt_cell(data[(name, "twmr", None)])
        slip = [ts.fmt_cell(data[(name, "twmr", mu)]) for mu in LQR_FRICTIONS]
        lines.append(f"| {name} | twmr slip model | {ideal} | " + " | ".join(slip) + " |")
        muj = [ts.fmt_cell(data[(name, "mujoco", mu)]) for mu in LQR_FRICTIONS]
        lines.append(f"| {name} | MuJoCo | - | " + " | ".join(muj) + " |")
    return "\n".join(lines)


def _span(data: Any, name: str, physics: str, key: str) -> str:
    vs = [data[(name, physics, mu)] for mu in LQR_FRICTIONS]
    return ts._span([f"{v[key]:.4f}" for v in vs if v["fell"] is None])


def command_jumps(sc: twmr.Scenario) -> np.ndarray:
    """The times (s) at which the command's acceleration jumps."""
    t = np.arange(0.0, sc.duration, 1e-3)
    a = np.asarray(sc.command.sample(t)["d_ddot"], dtype=float)
    return t[1:][np.abs(np.diff(a)) > 1e-9]


def lag_values() -> dict[str, str]:
    """The balanced reference's error on the paper scenario (exact sensors):
    its peak within a second after each jump of ``d''^cmd`` and its median
    elsewhere; ``omega_0`` of the robot and the inversion's preview."""
    sc = twmr.scenarios.paper()
    r = twmr.simulate(sc, twmr.LqrController(preset="ideal"))
    t = np.asarray(r.t)
    e = np.abs(np.asarray(r.state)[:, 0] - np.asarray(sc.command.position(t), dtype=float))
    jumps = command_jumps(sc)
    near = np.zeros(len(t), dtype=bool)
    peaks = []
    for j in jumps:
        w = (t >= j) & (t < j + 1.0)
        near |= w
        peaks.append(f"{e[w].max():.2f}")
    a1, _, c = _model(sc.params)
    w0 = math.sqrt(a1 / c)
    return {
        "lqr_jumps": ", ".join(f"{j:.0f}" for j in jumps[:-1]) + f" and {jumps[-1]:.0f}",
        "lqr_jump_count": f"{len(jumps)}",
        "lqr_peaks": ts._span(peaks),
        "lqr_between": f"{np.median(e[~near]):.2f}",
        "omega_0": f"{w0:.1f}",
        "preview": f"{6.0 / w0:.1f}",
    }


def _lqr(_figures: Path | None) -> dict[str, str]:
    d = lqr_data()
    return {
        "lqr": lqr_table(d),
        "lqr_balanced_ideal": ts._rms(d[(BALANCED, "twmr", None)]),
        "lqr_balanced_rms": _span(d, BALANCED, "twmr", "rms"),
        "lqr_inversion_rms": _span(d, INVERSION, "twmr", "rms"),
        "lqr_balanced_mujoco_rms": _span(d, BALANCED, "mujoco", "rms"),
        "lqr_inversion_mujoco_rms": _span(d, INVERSION, "mujoco", "rms"),
        "lqr_inversion_final": _span(d, INVERSION, "twmr", "final"),
        "lqr_inversion_mujoco_final": _span(d, INVERSION, "mujoco", "final"),
        "lqr_default_rms": _span(d, LQR_DEFAULT, "twmr", "rms"),
        "lqr_default_mujoco_rms": _span(d, LQR_DEFAULT, "mujoco", "rms"),
        **lag_values(),
    }


def lqr_ticks(rounds: int = 5) -> dict[str, str]:
    """The median tick time (ns) of the LQR on the paper run with each
    reference, timed back to back (``twmr.baselines.tick_times``)."""
    sc = twmr.scenarios.paper()
    makers = {
        "balanced": lambda: twmr.LqrController(preset="ideal"),
        "inversion": lambda: twmr.LqrController(preset="ideal", reference="inversion"),
    }
    runs = {k: twmr.simulate(sc, m()) for k, m in makers.items()}
    samples: dict[str, list[np.ndarray]] = {k: [] for k in makers}
    for _ in range(rounds):
        for k, m in makers.items():
            samples[k].append(twmr.baselines.tick_times(m(), runs[k]))
    return {f"lqr_tick_{k}": f"{np.median(np.concatenate(v)):.0f}" for k, v in samples.items()}


PARTS = (
    _table("loop", loop_table, seconds=1),
    _table("cascade-paper", paper_cascade_table, seconds=1),
    *(
        _table(f"cascade-{slug(robot)}", lambda r=robot: cascade_table(r), seconds=8)
        for robot in shs.ROBOTS
    ),
    _table("cascade-loads", cascade_loads_table, seconds=15),
    Part("lqr", _lqr, ("lqr", "lqr_*", "!lqr_tick_*", "omega_0", "preview"), 60, ("mujoco",)),
    Part("lqr-ticks", lambda _f: lqr_ticks(), ("lqr_tick_*",), seconds=3, volatile=r"\d+"),
)
