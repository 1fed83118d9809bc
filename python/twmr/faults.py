"""Fault events for scenarios: sensor faults and actuator saturation.

Add them to ``Scenario(events=...)`` next to :class:`twmr.Push` and
:class:`twmr.LoadChange`. The controller is never told; it sees only the
faulty measurements (or the weaker motors).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from twmr.params import RobotParams

FaultKind = Literal["freeze", "nan", "encoder_dropout", "gyro_bias"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class SensorFault:
    """A sensor fault from ``time`` for ``duration`` seconds.

    Parameters
    ----------
    fault : {"freeze", "nan", "encoder_dropout", "gyro_bias"}
        ``freeze``: every channel repeats the last measurement before the
        fault; ``nan``: every channel reads NaN; ``encoder_dropout``: ``d``,
        ``phi_v`` and ``theta_a`` hold their last value and their rates read
        zero; ``gyro_bias``: the pitch rate reads ``bias`` (rad/s) too high.
    """

    time: float
    duration: float
    fault: FaultKind = "freeze"
    bias: float = 0.0

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return {
            "kind": "sensor",
            "time": self.time,
            "duration": self.duration,
            "fault": self.fault,
            "bias": self.bias,
        }


@dataclasses.dataclass(frozen=True, kw_only=True)
class ActuatorLimit:
    """From ``time`` for ``duration`` seconds the motors deliver at most
    ``factor`` times their torque limits (0.5: saturation at half the limit)."""

    time: float
    duration: float
    factor: float = 0.5

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return {
            "kind": "actuator",
            "time": self.time,
            "duration": self.duration,
            "factor": self.factor,
        }
