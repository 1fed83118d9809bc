"""Scenarios: the command, the robot, the initial state, events and settings.

:func:`twmr.scenarios.paper` builds the paper's experiment (section IV-B).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from twmr.exceptions import InputError
from twmr.faults import ActuatorLimit, SensorFault
from twmr.params import RobotParams


@dataclasses.dataclass(frozen=True, kw_only=True)
class Hold:
    """Stand still at ``d = 0``."""

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "hold"}


@dataclasses.dataclass(frozen=True, kw_only=True)
class Step:
    """A step of ``distance`` (m) at ``start`` (s)."""

    start: float = 0.0
    distance: float = 1.0

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "step", **dataclasses.asdict(self)}


@dataclasses.dataclass(frozen=True, kw_only=True)
class Trapezoid:
    """A trapezoidal velocity profile; the defaults are the paper's (50).

    Parameters
    ----------
    start : float
        When the motion starts (s); the command is 0 before it (a hold phase).
    accel : float
        Acceleration and deceleration (m/s^2); (50): 1.5.
    t_accel : float
        Duration of the acceleration and of the deceleration (s); (50): 5.
    t_cruise : float
        Duration of the cruise (s); (50): 5.
    """

    start: float = 0.0
    accel: float = 1.5
    t_accel: float = 5.0
    t_cruise: float = 5.0

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "trapezoid", **dataclasses.asdict(self)}

    def position(self, t: np.ndarray) -> np.ndarray:
        """``d^cmd(t)`` (m), vectorised (for plots)."""
        tau = np.clip(np.asarray(t, dtype=float) - self.start, 0.0, None)
        a, ta, tc = self.accel, self.t_accel, self.t_cruise
        v = a * ta
        d1 = 0.5 * a * np.minimum(tau, ta) ** 2
        d2 = v * np.clip(tau - ta, 0.0, tc)
        s = np.clip(tau - ta - tc, 0.0, ta)
        d3 = v * s - 0.5 * a * s**2
        return d1 + d2 + d3


Command = Hold | Step | Trapezoid


@dataclasses.dataclass(frozen=True, kw_only=True)
class Push:
    """A horizontal push on the body: ``force`` (N) for ``duration`` (s) at
    ``height`` (m along the body axis; ``None``: the body's centre of gravity).
    The impulse is ``force * duration`` (N s)."""

    time: float
    force: float
    duration: float = 0.1
    height: float | None = None

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        h = params.body_com_height if self.height is None else self.height
        return {
            "kind": "push",
            "time": self.time,
            "force": self.force,
            "duration": self.duration,
            "height": h,
        }


@dataclasses.dataclass(frozen=True, kw_only=True)
class LoadChange:
    """The load becomes ``mass`` (kg) at ``time`` (s); the controller is not told."""

    time: float
    mass: float

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return {"kind": "load", "time": self.time, "mass": self.mass}


Event = Push | LoadChange | SensorFault | ActuatorLimit


@dataclasses.dataclass(frozen=True, kw_only=True)
class Scenario:
    """A closed-loop experiment.

    Parameters
    ----------
    command : Hold, Step or Trapezoid
        The position command (the yaw command is 0, eq. 48).
    params : RobotParams
        The real robot, load included. The controller's belief is separate
        (its ``model``).
    duration : float
        Length of the run (s).
    initial_state : array-like of 8, optional
        State at t = 0 (default: balanced at rest with the arm horizontal,
        :meth:`twmr.Plant.equilibrium`).
    events : sequence of Push or LoadChange
        Pushes and load changes.
    physics_dt : float
        Physics substep (s), a whole fraction of the controller's period.
    method : str
        ``"rk4"`` or ``"semi_implicit_euler"``.
    fall_angle : float
        The run ends as fallen when ``|theta_p|`` exceeds this (rad).
    encoder_counts, gyro_noise, pitch_noise, one_tick_delay, sensor_seed
        The optional sensor model (off by default): encoder counts per motor
        revolution (0: ideal), gyro and pitch noise standard deviations
        (rad/s, rad), a one-tick measurement delay, and the noise seed.
    """

    command: Command = dataclasses.field(default_factory=Trapezoid)
    params: RobotParams = dataclasses.field(default_factory=RobotParams)
    duration: float = 20.0
    initial_state: Sequence[float] | np.ndarray | None = None
    events: Sequence[Event] = ()
    physics_dt: float = 2.5e-4
    method: str = "rk4"
    fall_angle: float = math.radians(75.0)
    encoder_counts: int = 0
    gyro_noise: float = 0.0
    pitch_noise: float = 0.0
    one_tick_delay: bool = False
    sensor_seed: int = 1
    name: str = "custom"

    def resolved_initial_state(self) -> np.ndarray:
        """The initial state, computing the balanced posture if none is given."""
        if self.initial_state is not None:
            x = np.asarray(self.initial_state, dtype=float)
            if x.shape != (8,):
                raise InputError(f"`initial_state` must have length 8, got shape {x.shape}")
            return x
        from twmr.plant import Plant

        x0, _ = Plant(self.params).equilibrium()
        return x0

    def to_dict(self) -> dict[str, Any]:
        """The form the Rust simulator reads."""
        return {
            "command": self.command.to_dict(),
            "params": self.params,
            "duration": self.duration,
            "initial_state": self.resolved_initial_state(),
            "events": [e.to_dict(self.params) for e in self.events],
            "physics_dt": self.physics_dt,
            "method": self.method,
            "fall_angle": self.fall_angle,
            "encoder_counts": self.encoder_counts,
            "gyro_noise": self.gyro_noise,
            "pitch_noise": self.pitch_noise,
            "one_tick_delay": self.one_tick_delay,
            "sensor_seed": self.sensor_seed,
        }

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)
