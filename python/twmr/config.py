"""Scenario files: a whole experiment in TOML.

:func:`load` reads a file into a :class:`ScenarioFile` (the
:class:`~twmr.Scenario`, the controller to use with its options, and the
robot the controller believes); ``twmr simulate FILE`` runs it. Every key is
checked: a mistake raises :class:`twmr.exceptions.ConfigError` with one line
that names the file, the field and what was expected, e.g.
``run.toml: command.accel: expected a number, got a string ("fast")``.

Every table is optional; what is left out keeps the default shown::

    name = "my experiment"        # a label for plots and reprs
    duration = 20.0               # s
    controller = "pfc"            # "pfc", "cascade", "lqr" or "mpc" (--controller overrides)
    initial_state = "balanced"    # "balanced" (at rest, arm horizontal), "upright", or 8 numbers

    [robot]                       # the real robot; fields of twmr.RobotParams (`twmr params`)
    file = "robot.toml"           # optional: start from a parameter file (relative to this file)
    body_mass = 10.0

    [load]                        # shorthand for robot.load_mass and robot.load_distance (not both)
    mass = 3.0                    # kg
    distance = 0.4                # m from the arm joint

    [model]                       # what the controller believes: by default the robot
    load_mass = 0.0               # above without its load; fields (and `file`) as in [robot]

    [command]                     # "hold", "step", "trapezoid", "waypoints", "csv", "path"
                                  # or "excitation"
    kind = "trapezoid"            # the paper's (50): start, accel, t_accel, t_cruise
    start = 1.0
    # kind = "step":      start, distance
    # kind = "waypoints": points = [[t, d], ...], interpolation = "pchip" | "spline" | "linear"
    #                     or [[t, d, phi], ...] with a yaw command phi (rad): turning
    # kind = "path":      points = [[x, y], ...] (m) or figure_eight = size (m), speed,
    #                     accel, start, dt, interpolation (Samples.from_path)
    # kind = "csv":       file = "command.csv", interpolation, time_column, position_column
    # kind = "excitation": the multi-sine for identification: duration (s), amplitude (m),
    #                     yaw_amplitude (rad), f_min, f_max (Hz), n_sines, ramp, start, seed

    [[events]]                    # any number of these
    kind = "push"                 # time (s), force (N), duration (s, 0.1), height (m, body CoG)
    time = 3.0
    force = 30.0
    [[events]]
    kind = "load"                 # the load becomes `mass` (kg) at `time` (s)
    time = 6.0
    mass = 0.0
    # kind = "sensor":   time, duration, fault = "freeze" | "nan" | "encoder_dropout"
    #                    | "imu_dropout" | "gyro_bias", bias (rad/s, for gyro_bias)
    # kind = "actuator": time, duration, factor (0.5: motors at half their limits)

    [controller]                  # or a table: the kind and the options every kind has
    kind = "pfc"                  # (sensing, traction, shaping, the monitor, observers, ts):
    slip_speed = 0.3              # given once, kept by --controller and sweeps
    [pfc]                         # the options of twmr.PfcController of its own, e.g.
    n_h = 2
    [cascade]                     # options of twmr.CascadeController, e.g.
    kpt = 0.5
    [lqr]                         # options of twmr.LqrController, e.g.
    q_position = 1000.0
    [mpc]                         # options of twmr.MpcController, e.g.
    horizon = 12

    [simulation]
    physics_dt = 0.00025          # s
    method = "rk4"                # or "semi_implicit_euler"
    fall_angle_deg = 75.0         # (or fall_angle in rad)

    [sensors]                     # the sensor model, off by default
    encoder_counts = 0            # per motor revolution (0: ideal)
    gyro_noise = 0.0              # rad/s
    pitch_noise = 0.0             # rad
    one_tick_delay = false
    seed = 1
    odometry = false              # d, phi_v from the wheel angles (slip corrupts them)
    gyro_bias = 0.0               # rad/s
    [sensors.imu]                 # present: an IMU instead of a measured pitch
    output = "raw"                # "raw": its gyro and accelerometer, the controller
                                  # estimates the pitch; "angle": the chip's own filter
    time_constant = 0.5           # s, the chip's complementary filter (output = "angle")
    accel_noise = 0.0             # m/s^2
    height = 0.0                  # m, accelerometer on the body axis

    [contact]                     # absent: the wheels roll without slip
    friction = 1.0                # tyre-floor friction coefficient (slip model)
    slip_velocity = 0.1           # m/s, regularization of the friction law

The examples under ``examples/`` show each feature.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import json
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import numpy as np

from twmr import _checks, kinds
from twmr._checks import read_text
from twmr.commands import INTERPOLATIONS, Command, Hold, Samples, Step, Trapezoid, lemniscate
from twmr.controllers import _Controller
from twmr.events import FAULTS, ActuatorLimit, Event, LoadChange, Push, SensorFault
from twmr.exceptions import ConfigError, TwmrError
from twmr.identification import excitation_command
from twmr.params import RobotParams
from twmr.result import SimResult
from twmr.scenario import METHODS, Scenario, to_toml_hook
from twmr.sensing import SENSOR_KEYS
from twmr.sensing import from_toml as sensing_from_toml
from twmr.sensing import to_toml as sensing_toml
from twmr.sim import simulate

_T = TypeVar("_T")
CONTROLLERS = kinds.NAMES
"""The controller kinds a file may name (:data:`twmr.kinds.KINDS`)."""
_ROBOT_FIELDS = [f.name for f in dataclasses.fields(RobotParams)]
_UPRIGHT = (0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0)


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({json.dumps(value)})"
    if isinstance(value, int) and abs(value) >= 10**30:
        return f"a number (an integer of {value.bit_length()} bits)"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _finite(x: Any) -> bool:
    """Whether the TOML value ``x`` is a finite number (not a bool, and an
    integer a float can hold)."""
    try:
        _checks.number("", "x", x)
    except TwmrError:
        return False
    return isinstance(x, (int, float))


class _Reader:
    """Reads one table, with the file and the table's path for messages."""

    def __init__(self, source: str, path: str, data: Any, *, files: bool = True) -> None:
        self.source = source
        self.path = path
        self.files = files
        if not isinstance(data, dict):
            self.fail(None, f"expected a table, got {_describe(data)}")
        self.data: dict[str, Any] = data

    def where(self, key: str | None) -> str:
        if key is None:
            return self.path or "(top level)"
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str | None, message: str) -> NoReturn:
        raise ConfigError(f"{self.source}: {self.where(key)}: {message}")

    def only(self, allowed: list[str] | tuple[str, ...]) -> None:
        for key in self.data:
            if key not in allowed:
                hint = difflib.get_close_matches(key, allowed, n=1)
                guess = f" (did you mean `{hint[0]}`?)" if hint else ""
                self.fail(key, f"unknown field{guess}; expected one of {', '.join(allowed)}")

    def has(self, key: str) -> bool:
        return key in self.data

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        minimum: float | None = None,
        positive: bool = False,
    ) -> float:
        if key not in self.data:
            if default is None:
                self.fail(key, "missing (expected a number)")
            return float(default)
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(key, f"expected a number, got {_describe(v)}")
        try:
            v = _checks.number("", key, v)
        except TwmrError as e:  # NaN, an infinity, an integer too large for a float
            self.fail(
                key, f"expected a finite number, got {v!r}" if isinstance(v, float) else str(e)
            )
        if positive and v <= 0:
            self.fail(key, f"expected a number > 0, got {v!r}")
        if minimum is not None and v < minimum:
            self.fail(key, f"expected a number >= {minimum:g}, got {v!r}")
        return v

    def _checked(self, key: str, default: Any, ok: Callable[[Any], bool], expected: str) -> Any:
        """The value of ``key`` (``default`` when it is missing), refused
        unless ``ok(value)``; ``expected`` names what is accepted."""
        if key not in self.data:
            return default
        v = self.data[key]
        if not ok(v):
            self.fail(key, f"expected {expected}, got {_describe(v)}")
        return v

    def integer(self, key: str, default: int, maximum: int = 2**64 - 1) -> int:
        def ok(v: Any) -> bool:
            return not isinstance(v, bool) and isinstance(v, int) and v >= 0

        v = self._checked(key, default, ok, "a whole number >= 0")
        try:
            return _checks.count("", key, v, maximum=maximum)
        except TwmrError as e:  # above `maximum`
            self.fail(key, str(e))

    def string(
        self, key: str, default: str | None = None, choices: tuple[str, ...] | None = None
    ) -> str:
        if key not in self.data:
            if default is None:
                expected = f"one of {', '.join(choices)}" if choices else "a string"
                self.fail(key, f"missing (expected {expected})")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            self.fail(key, f"expected a string, got {_describe(v)}")
        if choices is not None and v not in choices:
            self.fail(key, f"expected one of {', '.join(choices)}, got {json.dumps(v)}")
        return v

    def boolean(self, key: str, default: bool) -> bool:
        return bool(self._checked(key, default, lambda v: isinstance(v, bool), "true or false"))

    def table(self, key: str) -> _Reader:
        return _Reader(self.source, self.where(key), self.data.get(key, {}), files=self.files)

    def file(self, key: str, folder: Path) -> Path:
        """The file named by ``key``, relative to ``folder``; refused when
        this text may name no files (a result's stored scenario)."""
        if not self.files:
            self.fail(
                key,
                "names a file, and this scenario may name none (a saved result "
                "holds its command's samples and its robots inline)",
            )
        return folder / self.string(key)


@dataclasses.dataclass(frozen=True)
class ScenarioFile:
    """A scenario file, read: what to run and with which controller.

    Attributes
    ----------
    scenario : Scenario
        The experiment.
    controller : str
        The file's choice, one of :data:`CONTROLLERS`.
    options : dict
        The controllers' own options by kind (``{"pfc": {...}, "mpc": {...}}``),
        from the ``[pfc]``, ``[mpc]``, ... tables.
    common : dict
        The options of the ``[controller]`` table, given to whichever kind
        runs: the options every kind has (sensing, traction, shaping, the
        monitor, ...; :data:`twmr.kinds.SHARED_OPTIONS`), and only those.
    model : RobotParams
        The robot the controller believes (default: the robot without its load).
    source : str
        Where it was read from.
    """

    scenario: Scenario
    controller: str = "pfc"
    options: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    model: RobotParams = dataclasses.field(default_factory=lambda: RobotParams(load_mass=0.0))
    source: str = "<string>"
    common: dict[str, Any] = dataclasses.field(default_factory=dict)

    def controller_options(self, kind: str | None = None) -> dict[str, Any]:
        """The options of the file's controller, or of ``kind``: the
        ``[controller]`` table's and the kind's own table's.

        Raises
        ------
        twmr.exceptions.ConfigError
            An option of ``[controller]`` that ``kind`` does not have (named).
        """
        kind = self.controller if kind is None else kind
        kinds.check_options(kind, self.common, f"{self.source}: controller.")
        return {**self.common, **self.options.get(kind, {})}

    def make_controller(self, kind: str | None = None) -> _Controller:
        """The controller of the file, or of ``kind`` (one of
        :data:`CONTROLLERS`) with the ``[controller]`` options and that
        kind's own from the file; it believes the file's model.

        Raises
        ------
        twmr.exceptions.ConfigError
            An option of ``[controller]`` that ``kind`` does not have (named).
        """
        kind = self.controller if kind is None else kind
        return kinds.get(kind).cls(self.model, **self.controller_options(kind))

    def run(self, kind: str | None = None) -> SimResult:
        """Simulate the scenario with :meth:`make_controller`'s controller."""
        return simulate(self.scenario, self.make_controller(kind))


def load(path: str | os.PathLike[str]) -> ScenarioFile:
    """Read a scenario file.

    Raises
    ------
    twmr.exceptions.ConfigError
        The file cannot be read, is not valid TOML, or a field is unknown,
        missing or out of range (one line: file, field, what was expected).
    """
    p = _checks.user_path(path, "the scenario file")
    text = read_text(p, "the scenario file")
    return loads(text, source=str(p), base_dir=p.parent)


load_scenario = load


def loads(
    text: str,
    *,
    source: str = "<string>",
    base_dir: str | os.PathLike[str] | None = None,
    files: bool = True,
) -> ScenarioFile:
    """Read a scenario from TOML text; relative file names (``robot.file``,
    ``command.file``) are relative to ``base_dir`` (default: the current
    folder). With ``files=False`` (an untrusted text, such as the scenario
    stored in a result) a file reference is an error and no file is read.
    See :func:`load`."""
    data = _checks.toml_loads(text, source)
    base = Path(base_dir) if base_dir is not None else Path()
    return _parse(_Reader(source, "", data, files=files), base)


_TOP = [
    "name",
    "duration",
    "controller",
    "initial_state",
    "robot",
    "load",
    "model",
    "command",
    "events",
    *CONTROLLERS,
    "simulation",
    "sensors",
    "contact",
]


def _parse(top: _Reader, base: Path) -> ScenarioFile:
    top.only(_TOP)
    robot = _params(top.table("robot"), RobotParams(), base)
    load_t = top.table("load")
    load_t.only(["mass", "distance"])
    changes = {}
    robot_t = top.table("robot")
    for key, field in (("mass", "load_mass"), ("distance", "load_distance")):
        if load_t.has(key) and robot_t.has(field):
            # Given twice: refuse rather than silently let one win.
            load_t.fail(key, f"the load is given twice: here and as robot.{field}; keep one")
    if load_t.has("mass"):
        changes["load_mass"] = load_t.number("mass", minimum=0.0)
    if load_t.has("distance"):
        changes["load_distance"] = load_t.number("distance")
    if changes:
        robot = _wrap(top.source, "load", lambda: robot.replace(**changes))
    model = _params(top.table("model"), robot.replace(load_mass=0.0), base)

    initial: tuple[float, ...] | None = None
    if top.has("initial_state"):
        v = top.data["initial_state"]
        if v == "balanced":
            initial = None
        elif v == "upright":
            initial = _UPRIGHT
        elif isinstance(v, list) and len(v) == 8:
            values = []
            for i, x in enumerate(v):
                if not _finite(x):
                    top.fail(f"initial_state[{i}]", f"expected a finite number, got {_describe(x)}")
                values.append(float(x))
            initial = tuple(values)
        else:
            top.fail(
                "initial_state",
                f'expected "balanced", "upright" or an array of 8 numbers, got {_describe(v)}',
            )

    command = _command(top.table("command"), base)
    events = _events(top)

    sim = top.table("simulation")
    sim.only(["physics_dt", "method", "fall_angle_deg", "fall_angle"])
    if sim.has("fall_angle_deg") and sim.has("fall_angle"):
        sim.fail("fall_angle", "give fall_angle_deg or fall_angle (rad), not both")
    if sim.has("fall_angle"):
        fall = sim.number("fall_angle", positive=True)
        if fall > math.pi:
            sim.fail("fall_angle", f"expected an angle in (0, pi] rad, got {fall!r}")
    else:
        deg = sim.number("fall_angle_deg", 75.0, positive=True)
        if deg > 180:
            sim.fail("fall_angle_deg", f"expected an angle in (0, 180] deg, got {deg!r}")
        fall = math.radians(deg)
    sensors = top.table("sensors")
    sensors.only(
        ["encoder_counts", "gyro_noise", "pitch_noise", "one_tick_delay", "seed", *SENSOR_KEYS]
    )
    sensing = sensing_from_toml(sensors, top.table("contact"))

    scenario = _wrap(
        top.source,
        None,
        lambda: Scenario(
            command=command,
            params=robot,
            duration=top.number("duration", 20.0, positive=True),
            initial_state=initial,
            events=events,
            physics_dt=sim.number("physics_dt", 2.5e-4, positive=True),
            method=sim.string("method", "rk4", METHODS),
            fall_angle=fall,
            encoder_counts=sensors.integer("encoder_counts", 0),
            gyro_noise=sensors.number("gyro_noise", 0.0, minimum=0.0),
            pitch_noise=sensors.number("pitch_noise", 0.0, minimum=0.0),
            one_tick_delay=sensors.boolean("one_tick_delay", False),
            sensor_seed=sensors.integer("seed", 1),
            name=top.string("name", "custom"),
            **sensing,
        ),
    )
    if scenario.initial_state is None:
        # The balanced posture must exist for this robot and load.
        _wrap(top.source, "initial_state", scenario.resolved_initial_state)

    controller, common = _controller_table(top)
    options: dict[str, dict[str, Any]] = {}
    for kind in CONTROLLERS:
        t = top.table(kind)
        for key in t.data:
            if key in kinds.SHARED_OPTIONS:
                t.fail(
                    key,
                    "an option every controller kind has: give it once, in [controller], "
                    "so that switching kind keeps it",
                )
        options[kind] = dict(t.data)
        if t.data or kind == controller:
            _check_options(t, kind, model, common)
    return ScenarioFile(
        scenario=scenario,
        controller=controller,
        options=options,
        model=model,
        source=top.source,
        common=common,
    )


def _controller_table(top: _Reader) -> tuple[str, dict[str, Any]]:
    """The kind and the common options: ``controller = "pfc"``, or a
    ``[controller]`` table with ``kind`` and the options for whichever kind
    runs."""
    v = top.data.get("controller")
    if v is None or isinstance(v, str):
        return top.string("controller", "pfc", CONTROLLERS), {}
    t = top.table("controller")
    kind = t.string("kind", "pfc", CONTROLLERS)
    common = {k: x for k, x in t.data.items() if k != "kind"}
    for key in common:
        if key in kinds.SHARED_OPTIONS:
            continue
        others = [k for k in CONTROLLERS if key in kinds.options_of(k)]
        if others:
            t.fail(
                key,
                f"an option of {', '.join(others)} only: give it in [{others[0]}] "
                "([controller] holds the options every kind has, kept when switching kind)",
            )
        kinds.check_options(kind, {key: None}, f"{t.source}: controller.")
    return kind, common


def _wrap(source: str, where: str | None, make: Callable[[], _T]) -> _T:
    """Call ``make``; a twmr error becomes a ConfigError naming file and field."""
    try:
        return make()
    except ConfigError:
        raise
    except TwmrError as e:
        prefix = f"{source}: {where}: " if where else f"{source}: "
        raise ConfigError(prefix + str(e)) from None


def _params(t: _Reader, base: RobotParams, folder: Path) -> RobotParams:
    t.only(["file", *_ROBOT_FIELDS])
    if t.has("file"):
        f = t.file("file", folder)
        # allow_implausible applies to the file's robot too: the table's, else
        # the base's ([model] starts from the [robot]).
        allow = t.boolean("allow_implausible", base.allow_implausible)
        try:
            base = RobotParams.from_toml(f, allow_implausible=allow)
        except ConfigError:
            raise  # names the file already
        except TwmrError as e:
            raise ConfigError(str(e)) from None  # from_toml names the file
    values = {k: v for k, v in t.data.items() if k != "file"}
    for k, v in values.items():
        # Try each field alone first, so that the message names it; the
        # plausibility check relates fields, so it waits for the whole set.
        alone = {k: v} if k == "allow_implausible" else {"allow_implausible": True, k: v}
        _wrap(t.source, t.where(k), functools.partial(base.replace, **alone))
    return _wrap(t.source, t.where(None), functools.partial(base.replace, **values))


_COMMAND_FIELDS: dict[str, list[str]] = {
    "hold": [],
    "step": ["start", "distance"],
    "trapezoid": ["start", "accel", "t_accel", "t_cruise"],
    "waypoints": ["points", "interpolation"],
    "csv": ["file", "interpolation", "time_column", "position_column"],
    "path": ["points", "figure_eight", "speed", "accel", "start", "dt", "interpolation"],
    "excitation": [
        "duration",
        "amplitude",
        "yaw_amplitude",
        "f_min",
        "f_max",
        "n_sines",
        "ramp",
        "start",
        "seed",
    ],
}


def _path(t: _Reader) -> Samples:
    """``kind = "path"``: :meth:`Samples.from_path` through ``points``
    ``[[x, y], ...]`` or along a figure-eight of ``figure_eight`` m."""
    if t.has("points") == t.has("figure_eight"):
        t.fail(None, "a path needs either `points` ([[x, y], ...]) or `figure_eight` (a size, m)")
    if t.has("figure_eight"):
        points: Any = lemniscate(t.number("figure_eight", positive=True))
    else:
        points = t.data["points"]
        ok = isinstance(points, list) and len(points) >= 2
        for i, p in enumerate(points if ok else []):
            good = isinstance(p, list) and len(p) == 2 and all(_finite(x) for x in p)
            if not good:
                t.fail(f"points[{i}]", f"expected a pair [x, y] of finite numbers, got {p!r}")
        if not ok:
            t.fail("points", f"expected at least 2 [x, y] pairs, got {_describe(points)}")
    speed = t.number("speed", 1.0, positive=True)
    accel = t.number("accel", 0.5, positive=True)
    start = t.number("start", 1.0, minimum=0.0)
    dt = t.number("dt", 0.05, positive=True)
    interpolation = t.string("interpolation", "spline", INTERPOLATIONS)
    return _wrap(
        t.source,
        t.where("points" if t.has("points") else "figure_eight"),
        lambda: Samples.from_path(
            points, speed=speed, accel=accel, start=start, dt=dt, interpolation=interpolation
        ),
    )


def _command(t: _Reader, folder: Path) -> Command:
    if not t.data:
        return Trapezoid()
    kind = t.string("kind", None, tuple(_COMMAND_FIELDS))
    t.only(["kind", *_COMMAND_FIELDS[kind]])
    if kind == "hold":
        return Hold()
    if kind == "step":
        return Step(start=t.number("start", 0.0, minimum=0.0), distance=t.number("distance", 1.0))
    if kind == "trapezoid":
        return Trapezoid(
            start=t.number("start", 0.0, minimum=0.0),
            accel=t.number("accel", 1.5),
            t_accel=t.number("t_accel", 5.0, minimum=0.0),
            t_cruise=t.number("t_cruise", 5.0, minimum=0.0),
        )
    if kind == "path":
        return _path(t)
    if kind == "excitation":  # identification (docs/identification.md)
        kw = {
            k: t.number(k, positive=True)
            for k in ("amplitude", "yaw_amplitude", "f_min", "f_max", "ramp")
            if t.has(k)
        }
        return _wrap(
            t.source,
            t.where(None),
            lambda: excitation_command(
                t.number("duration", 30.0, positive=True),
                **kw,
                start=t.number("start", 1.0),
                n_sines=t.integer("n_sines", 8),
                seed=t.integer("seed", 0),
            ),
        )
    interpolation = t.string("interpolation", "pchip", INTERPOLATIONS)
    if kind == "waypoints":
        if not t.has("points"):
            t.fail("points", "missing (expected an array of [t, d] pairs)")
        points = t.data["points"]
        if not isinstance(points, list) or len(points) < 2:
            t.fail(
                "points", f"expected an array of at least 2 [t, d] pairs, got {_describe(points)}"
            )
        ts, ds, phis = [], [], []
        size = len(points[0]) if isinstance(points[0], list) else 2
        for i, p in enumerate(points):
            ok = isinstance(p, list) and len(p) == size and size in (2, 3)
            if not ok or not all(_finite(x) for x in p):
                t.fail(
                    f"points[{i}]",
                    f"expected a pair [t, d] of finite numbers, got {p!r} "
                    "(or a triple [t, d, phi] in every point, for a yaw command)",
                )
            ts.append(float(p[0]))
            ds.append(float(p[1]))
            if size == 3:
                phis.append(float(p[2]))
        return _wrap(
            t.source,
            t.where("points"),
            lambda: Samples(
                t=tuple(ts),
                d=tuple(ds),
                interpolation=interpolation,
                phi=tuple(phis) if size == 3 else None,
            ),
        )
    # csv
    columns = {}
    for key, default in (("time_column", 0), ("position_column", 1)):
        v = t.data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, str)) or (isinstance(v, int) and v < 0):
            t.fail(key, f"expected a column name or index >= 0, got {_describe(v)}")
        columns[key] = v
    f = t.file("file", folder)
    return Samples.from_csv(f, interpolation=interpolation, **columns)


def _events(top: _Reader) -> tuple[Event, ...]:
    raw = top.data.get("events", [])
    if not isinstance(raw, list):
        top.fail("events", "expected [[events]] tables")
    out: list[Event] = []
    for i, e in enumerate(raw):
        t = _Reader(top.source, f"events[{i}]", e)
        kind = t.string("kind", None, ("push", "load", "sensor", "actuator"))
        if kind == "sensor":
            t.only(["kind", "time", "duration", "fault", "bias"])
            fault = t.string("fault", None, FAULTS)
            out.append(
                SensorFault(
                    time=t.number("time", minimum=0.0),
                    duration=t.number("duration", minimum=0.0),
                    fault=fault,  # type: ignore[arg-type]
                    bias=t.number("bias", 0.0),
                )
            )
        elif kind == "actuator":
            t.only(["kind", "time", "duration", "factor"])
            out.append(
                ActuatorLimit(
                    time=t.number("time", minimum=0.0),
                    duration=t.number("duration", minimum=0.0),
                    factor=t.number("factor", 0.5, minimum=0.0),
                )
            )
        elif kind == "push":
            t.only(["kind", "time", "force", "duration", "height"])
            out.append(
                Push(
                    time=t.number("time", minimum=0.0),
                    force=t.number("force"),
                    duration=t.number("duration", 0.1, minimum=0.0),
                    height=t.number("height") if t.has("height") else None,
                )
            )
        else:
            t.only(["kind", "time", "mass"])
            out.append(
                LoadChange(time=t.number("time", minimum=0.0), mass=t.number("mass", minimum=0.0))
            )
    return tuple(out)


def _check_options(t: _Reader, kind: str, model: RobotParams, common: dict[str, Any]) -> None:
    cls = kinds.get(kind).cls
    kinds.check_options(kind, common, f"{t.source}: controller.")
    try:
        cls(model, **{**common, **t.data})
        return
    except TwmrError as whole:
        error = whole
    # Find the option to blame: each alone (with the options it depends on).
    both = {**common, **t.data}
    context: dict[str, Any] = {k: both[k] for k in ("preset", "load_estimation") if k in both}
    controller = _Reader(t.source, "controller", common)
    for reader in (controller, t):
        for key, value in reader.data.items():
            try:
                cls(model, **{**context, key: value})
            except TwmrError as e:
                reader.fail(key, str(e))
    t.fail(None, str(error))


# ---------------------------------------------------------------- writing


def _toml_string(v: str) -> str:
    """A TOML basic string: ``"`` and ``\\`` escaped, control characters as
    ``\\uXXXX``, every other character (any Unicode, emoji included) as is.
    (``json.dumps`` would write non-BMP characters as surrogate pairs, which
    TOML refuses.)"""
    out = []
    for ch in v:
        if ch in ('"', "\\"):
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        elif 0xD800 <= ord(ch) <= 0xDFFF:
            raise ConfigError(f"cannot write a lone surrogate (U+{ord(ch):04X}) to TOML")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return "nan" if math.isnan(v) else repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, np.ndarray):
        return _toml_value(v.tolist())
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ConfigError(f"cannot write {type(v).__name__} to TOML")


def _table(name: str, values: Mapping[str, Any], *, array: bool = False) -> str:
    head = f"[[{name}]]" if array else f"[{name}]"
    return head + "\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in values.items())


def _diff(p: RobotParams, base: RobotParams) -> dict[str, Any]:
    a, b = p.to_dict(), base.to_dict()
    return {k: a[k] for k in a if a[k] != b[k]}


def dumps(
    scenario: Scenario,
    *,
    controller: str | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    model: RobotParams | None = None,
) -> str:
    """A scenario file for ``scenario`` (and optionally the controller kind,
    the options by kind, and the controller's model); :func:`loads` reads it
    back to an equal :class:`Scenario`. A :class:`~twmr.commands.Samples`
    command is written inline as waypoints."""
    s = scenario
    parts = ["# twmr scenario file (see twmr.config)\n"]
    top: dict[str, Any] = {"name": s.name, "duration": s.duration}
    # The options every kind has go to [controller], with the kind: the
    # file's kind's (another kind's table keeps only its own options).
    own = (options or {}).get(controller or "pfc", {})
    common = {k: v for k, v in own.items() if k in kinds.SHARED_OPTIONS}
    if controller is not None and not common:
        top["controller"] = controller
    top["initial_state"] = "balanced" if s.initial_state is None else list(s.initial_state)
    parts.append("".join(f"{k} = {_toml_value(v)}\n" for k, v in top.items()))
    robot = _diff(s.params, RobotParams())
    if s.params.allow_implausible:
        robot["allow_implausible"] = True
    if robot:
        parts.append(_table("robot", robot))
    if model is not None:
        m = _diff(model, s.params.replace(load_mass=0.0))
        if model.allow_implausible:
            m["allow_implausible"] = True
        if m:
            parts.append(_table("model", m))
    c = s.command
    cmd: dict[str, Any]
    if isinstance(c, Samples):
        cmd = {
            "kind": "waypoints",
            "interpolation": c.interpolation,
            "points": [[a, b] for a, b in zip(c.t, c.d, strict=True)]
            if c.phi is None
            else [[a, b, f] for a, b, f in zip(c.t, c.d, c.phi, strict=True)],
        }
    else:
        cmd = c.to_dict()
    parts.append(_table("command", cmd))
    for e in s.events:
        if isinstance(e, Push):
            ev: dict[str, Any] = {
                "kind": "push",
                "time": e.time,
                "force": e.force,
                "duration": e.duration,
            }
            if e.height is not None:
                ev["height"] = e.height
        elif isinstance(e, LoadChange):
            ev = {"kind": "load", "time": e.time, "mass": e.mass}
        elif isinstance(e, SensorFault):
            ev = {"kind": "sensor", "time": e.time, "duration": e.duration, "fault": e.fault}
            if e.fault == "gyro_bias":
                ev["bias"] = e.bias
        else:
            ev = {"kind": "actuator", "time": e.time, "duration": e.duration, "factor": e.factor}
        parts.append(_table("events", ev, array=True))
    sim: dict[str, Any] = {"physics_dt": s.physics_dt, "method": s.method}
    deg = math.degrees(s.fall_angle)
    if math.radians(deg) == s.fall_angle:
        sim["fall_angle_deg"] = deg
    else:
        sim["fall_angle"] = s.fall_angle
    parts.append(_table("simulation", sim))
    parts.append(
        _table(
            "sensors",
            {
                "encoder_counts": s.encoder_counts,
                "gyro_noise": s.gyro_noise,
                "pitch_noise": s.pitch_noise,
                "one_tick_delay": s.one_tick_delay,
                "seed": s.sensor_seed,
                **sensing_toml(s)[0],
            },
        )
    )
    _, imu, contact = sensing_toml(s)
    if imu is not None:
        parts.append(_table("sensors.imu", imu))
    if contact is not None:
        parts.append(_table("contact", contact))
    if common:
        parts.append(_table("controller", {"kind": controller or "pfc", **common}))
    for kind, opts in (options or {}).items():
        own = {k: v for k, v in opts.items() if k not in kinds.SHARED_OPTIONS}
        if own:
            parts.append(_table(kind, own))
    return "\n".join(parts)


# The work of Scenario.to_toml (see twmr._hooks).
to_toml_hook.implement(dumps)
