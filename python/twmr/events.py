"""Events of a scenario: pushes, load changes, sensor faults and actuator saturation.

Add them to ``Scenario(events=...)``. The controller is never told; it feels
the push, carries the changed load, sees only the faulty measurements (or
has the weaker motors).

Values are checked when an event is built: a bad one raises
:class:`twmr.exceptions.InputError` (or ``InputTypeError``) naming the field.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from twmr._checks import number
from twmr.exceptions import InputError, InputTypeError
from twmr.params import RobotParams

FAULTS = ("freeze", "nan", "encoder_dropout", "imu_dropout", "gyro_bias")

FaultKind = Literal["freeze", "nan", "encoder_dropout", "imu_dropout", "gyro_bias"]


def _as_dict(kind: str, event: Any, **resolved: Any) -> dict[str, Any]:
    """The dict of an event for the Rust core: its ``kind``, then its fields
    in their order, ``resolved`` values in place of some."""
    fields = {f.name: getattr(event, f.name) for f in dataclasses.fields(event)}
    return {"kind": kind, **fields, **resolved}


@dataclasses.dataclass(frozen=True, kw_only=True)
class SensorFault:
    """A sensor fault from ``time`` for ``duration`` seconds.

    Parameters
    ----------
    fault : {"freeze", "nan", "encoder_dropout", "imu_dropout", "gyro_bias"}
        ``freeze``: every channel repeats the last measurement before the
        fault; ``nan``: every channel reads NaN; ``encoder_dropout``: ``d``,
        ``phi_v`` and ``theta_a`` hold their last value and their rates read
        zero; ``imu_dropout``: ``theta_p`` and its rate hold their last value;
        ``gyro_bias``: the pitch rate reads ``bias`` (rad/s) too high.
    """

    time: float
    duration: float
    fault: FaultKind = "freeze"
    bias: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", number("SensorFault", "time", self.time, minimum=0.0))
        object.__setattr__(
            self, "duration", number("SensorFault", "duration", self.duration, minimum=0.0)
        )
        if not isinstance(self.fault, str):
            raise InputTypeError(
                f"SensorFault `fault` must be a string, got {type(self.fault).__name__}"
            )
        if self.fault not in FAULTS:
            raise InputError(
                f"SensorFault `fault` must be one of {', '.join(FAULTS)}, got {self.fault!r}"
            )
        bias = number("SensorFault", "bias", self.bias)
        if bias != 0.0 and self.fault != "gyro_bias":
            raise InputError(
                f"SensorFault `bias` is only for fault='gyro_bias', got bias={bias!r} "
                f"with fault={self.fault!r}"
            )
        object.__setattr__(self, "bias", bias)

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return _as_dict("sensor", self)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ActuatorLimit:
    """From ``time`` for ``duration`` seconds the motors deliver at most
    ``factor`` times their torque limits (0.5: saturation at half the limit)."""

    time: float
    duration: float
    factor: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", number("ActuatorLimit", "time", self.time, minimum=0.0))
        object.__setattr__(
            self, "duration", number("ActuatorLimit", "duration", self.duration, minimum=0.0)
        )
        factor = number("ActuatorLimit", "factor", self.factor, minimum=0.0)
        if factor > 1.0:
            raise InputError(f"ActuatorLimit `factor` must be in [0, 1], got {factor!r}")
        object.__setattr__(self, "factor", factor)

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return _as_dict("actuator", self)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Push:
    """A horizontal push on the body: ``force`` (N) for ``duration`` (s) at
    ``height`` (m along the body axis; ``None``: the body's centre of gravity).
    The impulse is ``force * duration`` (N s)."""

    time: float
    force: float
    duration: float = 0.1
    height: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", number("Push", "time", self.time, minimum=0.0))
        object.__setattr__(self, "force", number("Push", "force", self.force))
        object.__setattr__(self, "duration", number("Push", "duration", self.duration, minimum=0.0))
        if self.height is not None:
            object.__setattr__(self, "height", number("Push", "height", self.height))

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        h = params.body_com_height if self.height is None else self.height
        return _as_dict("push", self, height=h)


@dataclasses.dataclass(frozen=True, kw_only=True)
class LoadChange:
    """The load becomes ``mass`` (kg) at ``time`` (s); the controller is not told."""

    time: float
    mass: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", number("LoadChange", "time", self.time, minimum=0.0))
        object.__setattr__(self, "mass", number("LoadChange", "mass", self.mass, minimum=0.0))

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return _as_dict("load", self)


Event = Push | LoadChange | SensorFault | ActuatorLimit
