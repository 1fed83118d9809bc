"""Scenarios: the command, the robot, the initial state, events and settings.

:func:`twmr.scenarios.paper` builds the paper's experiment (section IV-B);
:func:`twmr.config.load` reads a scenario from a TOML file.

Commands (the position command ``d^cmd``; the yaw command is 0, eq. 48):
:class:`Hold`, :class:`Step`, :class:`Trapezoid` (the paper's (50)) and
:class:`Samples` (waypoints or a recorded trajectory, interpolated in the
Rust core). Every command can be evaluated with :meth:`~Trapezoid.sample`,
exactly as the controllers see it. Events: :class:`Push`, :class:`LoadChange`.

Values are checked when an object is built: a bad one raises
:class:`twmr.exceptions.InputError` (or ``InputTypeError``) naming the field.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr import _core
from twmr.exceptions import ConfigError, InputError, InputTypeError
from twmr.faults import ActuatorLimit, SensorFault
from twmr.params import RobotParams

F64 = npt.NDArray[np.float64]


def _number(owner: str, name: str, value: Any, *, minimum: float | None = None) -> float:
    """``value`` as a finite float, or an error naming ``owner.name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputTypeError(f"{owner} `{name}` must be a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{owner} `{name}` must be finite, got {v!r}")
    if minimum is not None and v < minimum:
        raise InputError(f"{owner} `{name}` must be >= {minimum:g}, got {v!r}")
    return v


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


class _Command:
    """What every command has: ``to_dict`` for the core and ``sample``."""

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - overridden
        raise NotImplementedError

    def sample(self, t: npt.ArrayLike) -> dict[str, F64]:
        """The command at times ``t`` (s), as the controllers see it: arrays
        ``d`` (m), ``d_dot`` (m/s) and ``d_ddot`` (m/s^2)."""
        return _core.sample_command(self.to_dict(), np.atleast_1d(np.asarray(t, dtype=float)))

    def position(self, t: npt.ArrayLike) -> F64:
        """``d^cmd(t)`` (m), vectorised."""
        return self.sample(t)["d"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class Hold(_Command):
    """Stand still at ``d = 0``."""

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "hold"}


@dataclasses.dataclass(frozen=True, kw_only=True)
class Step(_Command):
    """A step of ``distance`` (m) at ``start`` (s)."""

    start: float = 0.0
    distance: float = 1.0

    def __post_init__(self) -> None:
        _set(self, "start", _number("Step", "start", self.start, minimum=0.0))
        _set(self, "distance", _number("Step", "distance", self.distance))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "step", **dataclasses.asdict(self)}


@dataclasses.dataclass(frozen=True, kw_only=True)
class Trapezoid(_Command):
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

    def __post_init__(self) -> None:
        _set(self, "start", _number("Trapezoid", "start", self.start, minimum=0.0))
        _set(self, "accel", _number("Trapezoid", "accel", self.accel))
        _set(self, "t_accel", _number("Trapezoid", "t_accel", self.t_accel, minimum=0.0))
        _set(self, "t_cruise", _number("Trapezoid", "t_cruise", self.t_cruise, minimum=0.0))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "trapezoid", **dataclasses.asdict(self)}


INTERPOLATIONS = ("linear", "pchip", "spline")


@dataclasses.dataclass(frozen=True, kw_only=True)
class Samples(_Command):
    """A command through samples ``(t[i], d[i])`` (s, m): waypoints or a
    recorded trajectory, interpolated by the Rust core.

    Before the first sample the command is ``d[0]``, after the last ``d[-1]``,
    both at rest. Build one from points with :meth:`from_points` or from a CSV
    file with :meth:`from_csv`.

    Parameters
    ----------
    t, d : sequences of float
        Sample times (s; ``t[0] >= 0``, strictly increasing) and positions (m);
        at least 2 samples.
    interpolation : {"pchip", "spline", "linear"}
        ``"pchip"`` (default): monotone cubic, no overshoot between samples (a
        repeated value is a standstill), ``d'`` continuous, and at rest at the
        first and last sample. ``"spline"``: cubic spline, ``d''`` continuous
        too (it may overshoot between sparse waypoints), at rest at both ends.
        ``"linear"``: straight lines; ``d''`` is 0, so the pitch command (49)
        gets no acceleration feedforward.
    """

    t: tuple[float, ...]
    d: tuple[float, ...]
    interpolation: str = "pchip"

    def __post_init__(self) -> None:
        t = self._floats("t", self.t)
        d = self._floats("d", self.d)
        if len(t) != len(d):
            raise InputError(f"Samples `t` and `d` differ in length ({len(t)} and {len(d)})")
        if len(t) < 2:
            raise InputError(f"Samples need at least 2 samples, got {len(t)}")
        if t[0] < 0:
            raise InputError(f"Samples `t[0]` must be >= 0 s, got {t[0]!r}")
        for i in range(1, len(t)):
            if not t[i] > t[i - 1]:
                raise InputError(
                    f"Samples `t` must increase strictly: t[{i}] = {t[i]!r} "
                    f"after t[{i - 1}] = {t[i - 1]!r}"
                )
        if self.interpolation not in INTERPOLATIONS:
            raise InputError(
                f"Samples `interpolation` must be one of {', '.join(INTERPOLATIONS)}, "
                f"got {self.interpolation!r}"
            )
        _set(self, "t", t)
        _set(self, "d", d)

    @staticmethod
    def _floats(name: str, values: Any) -> tuple[float, ...]:
        if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
            raise InputTypeError(
                f"Samples `{name}` must be a sequence of numbers, got {type(values).__name__}"
            )
        out = []
        for i, v in enumerate(values):
            out.append(_number("Samples", f"{name}[{i}]", v))
        return tuple(out)

    @classmethod
    def from_points(
        cls, points: Iterable[Sequence[float]], *, interpolation: str = "pchip"
    ) -> Samples:
        """From waypoints ``[(t0, d0), (t1, d1), ...]``."""
        pts = [tuple(p) for p in points]
        for i, p in enumerate(pts):
            if len(p) != 2:
                raise InputError(f"waypoint {i} must be a pair (t, d), got {len(p)} values")
        return cls(
            t=tuple(p[0] for p in pts), d=tuple(p[1] for p in pts), interpolation=interpolation
        )

    @classmethod
    def from_csv(
        cls,
        path: str | os.PathLike[str],
        *,
        interpolation: str = "pchip",
        time_column: str | int = 0,
        position_column: str | int = 1,
    ) -> Samples:
        """From a CSV file of samples: one row per sample, comma separated,
        with an optional header row; the columns are chosen by header name or
        index (default: the first two, time in s and position in m). Lines
        starting with ``#`` are skipped.

        Raises
        ------
        twmr.exceptions.ConfigError
            Unreadable file, a missing column or a value that is not a number;
            the message names the file and the line.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ConfigError(f"{path}: cannot read the command samples: {e.strerror}") from None
        rows = [
            (n, r)
            for n, r in enumerate(csv.reader(text.splitlines()), start=1)
            if r and not r[0].lstrip().startswith("#")
        ]
        if not rows:
            raise ConfigError(f"{path}: no samples")
        header: list[str] | None = None
        try:
            [float(c) for c in rows[0][1][:2]]
        except ValueError:
            header = [c.strip() for c in rows[0][1]]
            rows = rows[1:]

        def column(which: str | int, what: str) -> int:
            if isinstance(which, int):
                return which
            if header is None or which not in header:
                shown = ", ".join(header) if header else "none (no header row)"
                raise ConfigError(f"{path}: no column {which!r} for the {what}; columns: {shown}")
            return header.index(which)

        it, id_ = column(time_column, "time"), column(position_column, "position")
        t, d = [], []
        for n, r in rows:
            try:
                t.append(float(r[it]))
                d.append(float(r[id_]))
            except (ValueError, IndexError):
                raise ConfigError(
                    f"{path}: line {n}: expected numbers in columns {it + 1} and {id_ + 1}, "
                    f"got {','.join(r)!r}"
                ) from None
        try:
            return cls(t=tuple(t), d=tuple(d), interpolation=interpolation)
        except InputError as e:
            raise ConfigError(f"{path}: {e}") from None

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "samples",
            "t": list(self.t),
            "d": list(self.d),
            "interpolation": self.interpolation,
        }

    def __repr__(self) -> str:
        return (
            f"Samples({len(self.t)} samples, t {self.t[0]:g} to {self.t[-1]:g} s, "
            f"interpolation={self.interpolation!r})"
        )


Command = Hold | Step | Trapezoid | Samples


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
        _set(self, "time", _number("Push", "time", self.time, minimum=0.0))
        _set(self, "force", _number("Push", "force", self.force))
        _set(self, "duration", _number("Push", "duration", self.duration, minimum=0.0))
        if self.height is not None:
            _set(self, "height", _number("Push", "height", self.height))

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

    def __post_init__(self) -> None:
        _set(self, "time", _number("LoadChange", "time", self.time, minimum=0.0))
        _set(self, "mass", _number("LoadChange", "mass", self.mass, minimum=0.0))

    def to_dict(self, params: RobotParams) -> dict[str, Any]:
        return {"kind": "load", "time": self.time, "mass": self.mass}


Event = Push | LoadChange | SensorFault | ActuatorLimit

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
    events : sequence of Push or LoadChange
        Pushes and load changes. Stored as a tuple.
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

    def __post_init__(self) -> None:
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
            x = np.asarray(self.initial_state, dtype=float)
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
        for name in ("encoder_counts", "sensor_seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise InputError(f"Scenario `{name}` must be a whole number >= 0, got {v!r}")
            _set(self, name, int(v))
        if not isinstance(self.one_tick_delay, (bool, np.bool_)):
            raise InputTypeError(
                f"Scenario `one_tick_delay` must be True or False, got {self.one_tick_delay!r}"
            )
        _set(self, "one_tick_delay", bool(self.one_tick_delay))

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
        }

    def to_toml(
        self, *, controller: str | None = None, options: dict[str, Any] | None = None
    ) -> str:
        """The scenario as a scenario file (see :mod:`twmr.config`);
        :func:`twmr.config.loads` reads it back to an equal ``Scenario``."""
        from twmr import config

        return config.dumps(self, controller=controller, options=options)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)
