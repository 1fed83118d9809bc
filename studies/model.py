"""The reference robot of docs/model.md (section 4): its parameters by their
Python and TOML names with the paper's symbols, defaults and units, and the
figures the text quotes: the force limit (37), ``a1`` (25) and ``b1`` (26) at
the balanced posture with the 3 kg load and the arm horizontal, the balanced
lean, and the inertias at ``theta_p = 0``, ``theta_a = 90 deg``; what the
core computes.

    python -m studies --write model
"""

from __future__ import annotations

import math
from pathlib import Path

import twmr
from studies import Part


def values(_figures: Path | None = None) -> dict[str, str]:
    p = twmr.RobotParams()
    plant = twmr.Plant(p)
    x, _ = plant.equilibrium()
    m = plant.mass_matrix([0.0, 0.0, 0.0, math.pi / 2])
    return {
        "f_limit": f"{2 * p.wheel_gear_ratio * p.wheel_torque_limit / p.wheel_radius:.0f}",
        "a1": f"{plant.a1:.2f}",
        "b1": f"{plant.b1(x[2], x[3]):.2f}",
        "lean": f"{math.degrees(x[2]):.1f}",
        "m11": f"{m[0, 0]:.1f}",
        "m13": f"{m[0, 2]:.1f}",
        "m33": f"{m[2, 2]:.3f}",
        "m44": f"{m[3, 3]:.2f}",
    }


def parameter_table() -> str:
    """``RobotParams`` field by field: name, symbol, default, unit."""
    defaults = twmr.RobotParams().to_dict()

    def shown(v: object) -> str:
        if isinstance(v, (tuple, list)):
            return ", ".join(f"{x:g}" for x in v)
        return f"{v:g}"

    rows = ["| Python / TOML name | symbol | default | unit |", "| --- | --- | --- | --- |"]
    for name, symbol, unit in twmr.RobotParams.symbols():
        rows.append(f"| `{name}` | {symbol} | {shown(defaults[name])} | {unit} |")
    return "\n".join(rows)


PARTS = (
    Part("reference-robot", values, ("*", "!parameters"), seconds=1),
    Part("parameters", lambda _f: {"parameters": parameter_table()}, ("parameters",), seconds=1),
)
