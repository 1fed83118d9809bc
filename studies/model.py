"""The figures of the reference robot that docs/model.md quotes (section 4):
the force limit (37), ``a1`` (25) and ``b1`` (26) at the balanced posture
with the 3 kg load and the arm horizontal, the balanced lean, and the
inertias at ``theta_p = 0``, ``theta_a = 90 deg``; what the core computes.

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


PARTS = (Part("reference-robot", values, ("*",), seconds=1),)
