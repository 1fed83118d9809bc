"""Any command on any robot: the tables of docs/shaping.md.

Steps of 0.2-10 m, trapezoids of 3-100 m/s^2 (1 s phases) and random waypoint
sets, on the reference robot and on a robot with a 25 kg body, each
carrying 0, 2.5 or 5 kg that its controller does not know (it reads the load
from the initial posture, as by default). Every controller with command
shaping on (the default); the cascade also with its `limit_reference` option.
Each run lasts until the shaped command has arrived, plus 20 s to settle; a
cell gives the falls out of the 3 loads and the largest final distance from
the command's final position (m).

    python -m studies --write shaping   # rewrite both tables (--check: compare)

``tests/test_shaping.py`` reruns the 25 kg robot's table and compares it as
text.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import twmr
from studies import slug
from studies import table as _table

ROBOTS: dict[str, dict[str, Any]] = {
    "reference": {},
    "25 kg body": {
        "body_mass": 25.0,
        "body_inertia": (0.75, 0.75, 0.12),
    },
}
LOADS = (0.0, 2.5, 5.0)
# Time after the shaped command arrives (s).
SETTLE = 20.0
CONTROLLERS: dict[str, Callable[[], Any]] = {
    "PFC": lambda: twmr.PfcController(),
    "LQR": lambda: twmr.LqrController(),
    "MPC": lambda: twmr.MpcController(),
    "cascade": lambda: twmr.CascadeController(),
    "cascade, limit_reference": lambda: twmr.CascadeController(limit_reference=True),
}


def waypoints(seed: int) -> twmr.Samples:
    """Six random waypoints, one a second from t = 1 s, each within 2 m of
    the last (pchip: at rest at both ends)."""
    rng = np.random.default_rng(seed)
    d = np.concatenate([[0.0], np.cumsum(rng.uniform(-2.0, 2.0, 5))])
    t = 1.0 + np.arange(len(d), dtype=float)
    return twmr.Samples(t=tuple(t.tolist()), d=tuple(d.tolist()), interpolation="pchip")


def commands() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for dist in (0.2, 0.5, 1.0, 2.0, 5.0, 10.0):
        out[f"step {dist:g} m"] = twmr.Step(start=1.0, distance=dist)
    for a in (3.0, 10.0, 100.0):
        trapezoid = twmr.Trapezoid(start=1.0, accel=a, t_accel=1.0, t_cruise=1.0)
        out[f"trapezoid {a:g} m/s^2"] = trapezoid
    for seed in (1, 2, 3):
        out[f"waypoints #{seed}"] = waypoints(seed)
    return out


def _end(command: Any) -> tuple[float, float]:
    """The raw command's final position (m) and the time it gets there (s)."""
    if isinstance(command, twmr.Step):
        return command.distance, command.start
    if isinstance(command, twmr.Trapezoid):
        ta, tc = command.t_accel, command.t_cruise
        return command.accel * ta * (ta + tc), command.start + 2 * ta + tc
    return command.d[-1], command.t[-1]


def cases(robot: str) -> list[tuple[str, str, twmr.Scenario, Any, float]]:
    """(command, controller, scenario, controller object, final position)."""
    out = []
    for cname, cmd in commands().items():
        final, t_end = _end(cmd)
        for load in LOADS:
            p = twmr.RobotParams(**{**ROBOTS[robot], "load_mass": load})
            for kname, make in CONTROLLERS.items():
                c = make()
                # One tick reports what shaping will do (the delay).
                probe = twmr.simulate(twmr.Scenario(command=cmd, params=p, duration=1e-3), c)
                delay = probe.shaping["delay"] if probe.shaping else 0.0
                sc = twmr.Scenario(command=cmd, params=p, duration=t_end + delay + SETTLE)
                out.append((cname, kname, sc, c, final))
    return out


def table(robot: str) -> str:
    runs = cases(robot)
    results = twmr.simulate_batch([r[2] for r in runs], [r[3] for r in runs])
    cells: dict[tuple[str, str], list[tuple[bool, float]]] = {}
    for (cname, kname, _, _, final), r in zip(runs, results, strict=True):
        err = abs(float(r.state[-1, 0]) - final)
        cells.setdefault((cname, kname), []).append((r.fallen, err))
    head = "| command | " + " | ".join(CONTROLLERS) + " |"
    lines = [head, "|---" * (len(CONTROLLERS) + 1) + "|"]
    for cname in commands():
        row = [cname]
        for kname in CONTROLLERS:
            v = cells[(cname, kname)]
            falls = sum(f for f, _ in v)
            worst = max(e for f, e in v if not f) if falls < len(v) else float("nan")
            row.append(f"{falls}/{len(v)} fell, {worst:.3f}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


PARTS = tuple(
    _table(slug(robot), lambda r=robot: table(r), seconds=10, about=f"the {robot} robot")
    for robot in ROBOTS
)
