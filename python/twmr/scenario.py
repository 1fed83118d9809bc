"""Scenarios: the command, the robot, the initial state, events and settings.

:func:`twmr.presets.paper` builds the paper's experiment (section IV-B);
:func:`twmr.config.load` reads a scenario from a TOML file. The commands are
in :mod:`twmr.commands`, the events in :mod:`twmr.events`.

Values are checked when a scenario is built: a bad one raises
:class:`twmr.exceptions.InputError` (or ``InputTypeError``) naming the field.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._checks import count as _count
from twmr._checks import number as _number
from twmr._hooks import Hook
from twmr.commands import Command, Hold, Samples, Step, Trapezoid
from twmr.events import ActuatorLimit, Event, LoadChange, Push, SensorFault
from twmr.exceptions import InputError, InputTypeError
from twmr.params import RobotParams
from twmr.sensing import DEFAULT_SLIP_VELOCITY, Imu
from twmr.sensing import check_scenario as check_sensing
from twmr.sensing import scenario_keys as sensing_keys

F64 = npt.NDArray[np.float64]


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


METHODS = ("rk4", "semi_implicit_euler")


@dataclasses.dataclass(frozen=True, kw_only=True)
class Scenario:
    """A closed-loop experiment.

    Parameters
    ----------
    command : Hold, Step, Trapezoid or Samples
        The position command (the yaw command is 0, eq. 48).
    params : RobotParams
        The real robot, load included. The controller's belief is separate
        (its ``model``).
    duration : float
        Length of the run (s).
    initial_state : array-like of 8, optional
        State at t = 0 (default: balanced at rest with the arm horizontal,
        :meth:`twmr.Plant.equilibrium`). Stored as a tuple.
    events : sequence of Push, LoadChange, SensorFault or ActuatorLimit
        Pushes, load changes and faults. Stored as a tuple. An event at or
        after ``duration`` never happens: it is kept, with a ``UserWarning``.
        Two load changes at one time warn too (the last one listed applies).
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
    odometry, gyro_bias, imu
        Wheel-encoder odometry for ``d`` and ``phi_v`` (slip corrupts it), a
        constant gyro bias (rad/s), and the pitch from an IMU estimate
        (a :class:`twmr.sensing.Imu`, or ``None``); see :mod:`twmr.sensing`.
    friction, slip_velocity
        ``None`` (default): the wheels roll without slip. A number: the
        tyre-floor friction coefficient of the slip contact model, with its
        regularization velocity (m/s); see :mod:`twmr.sensing`. On encoder
        odometry use ``slip_velocity=0.01`` with ``physics_dt=2.5e-5``: the
        encoders count the default's creep as travel (docs/mujoco.md).
    name : str
        A label for plots and reprs.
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
    odometry: bool = False
    gyro_bias: float = 0.0
    imu: Imu | None = None
    friction: float | None = None
    slip_velocity: float = DEFAULT_SLIP_VELOCITY

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise InputTypeError(
                f"Scenario `name` must be a string, got {type(self.name).__name__}"
            )
        try:
            self.name.encode("utf-8")
        except UnicodeEncodeError:
            # A lone surrogate: no file format (TOML, JSON in UTF-8) can keep it.
            raise InputError(
                "Scenario `name` must be valid Unicode text (no lone surrogates)"
            ) from None
        if not isinstance(self.command, (Hold, Step, Trapezoid, Samples)):
            raise InputTypeError(
                "Scenario `command` must be a Hold, Step, Trapezoid or Samples, "
                f"got {type(self.command).__name__}"
            )
        if not isinstance(self.params, RobotParams):
            raise InputTypeError(
                f"Scenario `params` must be a RobotParams, got {type(self.params).__name__}"
            )
        duration = _number("Scenario", "duration", self.duration)
        if duration <= 0:
            raise InputError(f"Scenario `duration` must be > 0 s, got {duration!r}")
        _set(self, "duration", duration)
        if self.initial_state is not None:
            x = np.asarray(self.initial_state)
            if x.dtype.kind not in "iuf":
                # Complex values would lose their imaginary part, strings be parsed.
                raise InputTypeError(
                    f"Scenario `initial_state` must be 8 real numbers, got dtype {x.dtype}"
                )
            x = x.astype(float)
            if x.shape != (8,):
                raise InputError(
                    f"Scenario `initial_state` must have length 8, got shape {x.shape}"
                )
            if not np.all(np.isfinite(x)):
                raise InputError("Scenario `initial_state` must be finite")
            _set(self, "initial_state", tuple(float(v) for v in x))
        events = tuple(self.events)
        for i, e in enumerate(events):
            if not isinstance(e, (Push, LoadChange, SensorFault, ActuatorLimit)):
                raise InputTypeError(
                    f"Scenario `events[{i}]` must be a Push, LoadChange, SensorFault or "
                    f"ActuatorLimit, got {type(e).__name__}"
                )
        _set(self, "events", events)
        times = [e.time for e in events if isinstance(e, LoadChange)]
        if len(set(times)) != len(times):
            # Never silent; the simulator applies them in order (a stable sort
            # by time), so the last one listed is the load from then on.
            twice = sorted({t for t in times if times.count(t) > 1})
            warnings.warn(
                f"Scenario: the load is given twice at {twice[0]:g} s (two LoadChange "
                "events at one time): the last one listed applies",
                UserWarning,
                stacklevel=3,
            )
        late = [f"{type(e).__name__} at {e.time:g} s" for e in events if e.time >= duration]
        if late:
            # Kept (a scenario may be lengthened later), but never silently.
            warnings.warn(
                f"Scenario: {len(late)} event(s) at or after the end of the run "
                f"(duration {duration:g} s) will not happen: {', '.join(late)}",
                UserWarning,
                stacklevel=3,
            )
        dt = _number("Scenario", "physics_dt", self.physics_dt)
        if dt <= 0:
            raise InputError(f"Scenario `physics_dt` must be > 0 s, got {dt!r}")
        _set(self, "physics_dt", dt)
        # `method` is checked by the core (an unknown name is a ConfigError).
        angle = _number("Scenario", "fall_angle", self.fall_angle)
        if not 0 < angle <= math.pi:
            raise InputError(f"Scenario `fall_angle` must be in (0, pi] rad, got {angle!r}")
        _set(self, "fall_angle", angle)
        for name in ("gyro_noise", "pitch_noise"):
            _set(self, name, _number("Scenario", name, getattr(self, name), minimum=0.0))
        # The sensor model's encoder counts are a u32, its seed a u64.
        for name, most in (("encoder_counts", 2**32 - 1), ("sensor_seed", 2**64 - 1)):
            _set(self, name, _count("Scenario", name, getattr(self, name), maximum=most))
        if not isinstance(self.one_tick_delay, (bool, np.bool_)):
            raise InputTypeError(
                f"Scenario `one_tick_delay` must be True or False, got {self.one_tick_delay!r}"
            )
        _set(self, "one_tick_delay", bool(self.one_tick_delay))
        check_sensing(self)

    def resolved_initial_state(self) -> F64:
        """The initial state, computing the balanced posture if none is given."""
        if self.initial_state is not None:
            return np.asarray(self.initial_state, dtype=float)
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
            **sensing_keys(self),
        }

    def to_toml(
        self, *, controller: str | None = None, options: dict[str, Any] | None = None
    ) -> str:
        """The scenario as a scenario file (:func:`twmr.config.dumps`);
        :func:`twmr.config.loads` reads it back to an equal ``Scenario``."""
        return to_toml_hook(self, controller=controller, options=options)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


# Scenario.to_toml's work is done by the scenario files' layer (see twmr._hooks).
to_toml_hook: Hook[..., str] = Hook("Scenario.to_toml", "twmr.config")
