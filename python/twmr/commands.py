"""Commands: what the robot is asked to do.

The position command ``d^cmd`` (the yaw command is 0, eq. 48, except for
turning samples): :class:`Hold`, :class:`Step`, :class:`Trapezoid` (the
paper's (50)) and :class:`Samples` (waypoints or a recorded trajectory,
interpolated in the Rust core; with an optional yaw profile ``phi``, built
from a planar path by :meth:`Samples.from_path`, see ``docs/turning.md``).
Every command can be evaluated with :meth:`~Trapezoid.sample`, exactly as
the controllers see it; :func:`command_path` integrates it to the planar path
it asks for.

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

from twmr._checks import number as _number
from twmr._checks import read_text
from twmr._rust import core as _core
from twmr.exceptions import ConfigError, InputError, InputTypeError

F64 = npt.NDArray[np.float64]


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


MAX_SAMPLES = 10_000_000
"""The most samples a command built here may have (:meth:`Samples.from_path`,
:func:`lemniscate`): a larger request is refused before any array is made."""


class _Command:
    """What every command has: ``to_dict`` for the core and ``sample``."""

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - overridden
        raise NotImplementedError

    def sample(self, t: npt.ArrayLike) -> dict[str, F64]:
        """The command at times ``t`` (s), as the controllers see it: arrays
        ``d`` (m), ``d_dot`` (m/s), ``d_ddot`` (m/s^2), ``phi`` (rad) and
        ``phi_dot`` (rad/s)."""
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
    phi : sequence of float, optional
        A yaw profile ``phi_v^cmd(t[i])`` (rad), interpolated the same way:
        the yaw PD (48) tracks it and its derivative (turning). ``None``
        (default): the paper's zero yaw command.
    """

    t: tuple[float, ...]
    d: tuple[float, ...]
    interpolation: str = "pchip"
    phi: tuple[float, ...] | None = None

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
        if self.phi is not None:
            phi = self._floats("phi", self.phi)
            if len(phi) != len(t):
                raise InputError(
                    f"Samples `t` and `phi` differ in length ({len(t)} and {len(phi)})"
                )
            _set(self, "phi", phi)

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
        """From waypoints ``[(t0, d0), (t1, d1), ...]``, or with a yaw
        ``[(t0, d0, phi0), ...]`` (s, m, rad; every waypoint the same size)."""
        pts = [tuple(p) for p in points]
        size = len(pts[0]) if pts else 2
        for i, p in enumerate(pts):
            if len(p) not in (2, 3) or len(p) != size:
                raise InputError(
                    f"waypoint {i} must be a pair (t, d) or a triple (t, d, phi) like "
                    f"waypoint 0, got {len(p)} values"
                )
        return cls(
            t=tuple(p[0] for p in pts),
            d=tuple(p[1] for p in pts),
            interpolation=interpolation,
            phi=tuple(p[2] for p in pts) if size == 3 else None,
        )

    @classmethod
    def from_path(
        cls,
        waypoints: Iterable[Sequence[float]],
        *,
        speed: float = 1.0,
        accel: float = 0.5,
        start: float = 1.0,
        dt: float = 0.05,
        interpolation: str = "spline",
    ) -> Samples:
        """A turning command along the planar path through ``waypoints``
        ``[(x0, y0), (x1, y1), ...]`` (m).

        The path is a cubic Hermite curve through the waypoints (chord-length
        Catmull-Rom: tangents by finite differences, wrapping around if the
        last waypoint repeats the first), so corners are rounded. It is moved
        so that it starts at the robot's initial pose (the origin, heading
        along +x). The robot travels it with a trapezoidal speed
        profile (``accel`` m/s^2 up to ``speed`` m/s and down to rest at the
        end) after standing still until ``start`` (s). The command is sampled
        every ``dt`` (s): the arc length ``d(t)`` and the heading ``phi(t)`` of
        the path's tangent (unwrapped), interpolated by ``interpolation``.
        :func:`command_path` gives the planar path back from the command.
        """
        speed = _number("from_path", "speed", speed, minimum=0.0)
        accel = _number("from_path", "accel", accel, minimum=0.0)
        start = _number("from_path", "start", start, minimum=0.0)
        dt = _number("from_path", "dt", dt, minimum=0.0)
        if not (speed > 0 and accel > 0 and dt > 0):
            raise InputError("from_path needs speed, accel and dt > 0")
        pts = np.asarray([tuple(p) for p in waypoints], dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise InputError("from_path needs at least 2 waypoints (x, y)")
        if not np.all(np.isfinite(pts)):
            raise InputError("from_path waypoints must be finite")
        chord = np.hypot(*np.diff(pts, axis=0).T)
        if np.any(chord <= 0):
            raise InputError("from_path waypoints must differ from their neighbours")
        closed = len(pts) > 3 and np.allclose(pts[0], pts[-1])
        if closed:
            pts[-1] = pts[0]
        # Cubic Hermite through the waypoints with finite-difference tangents
        # (Catmull-Rom by chord length): the tangent, hence the heading, is
        # continuous. Dense arc length and tangent heading along it.
        tangent = np.empty_like(pts)
        tangent[1:-1] = (pts[2:] - pts[:-2]) / (chord[1:] + chord[:-1])[:, None]
        if closed:
            tangent[0] = tangent[-1] = (pts[1] - pts[-2]) / (chord[0] + chord[-1])
        else:
            tangent[0] = (pts[1] - pts[0]) / chord[0]
            tangent[-1] = (pts[-1] - pts[-2]) / chord[-1]
        per = max(50, 4000 // len(chord))
        x = np.linspace(0.0, 1.0, per, endpoint=False)
        du = np.concatenate(
            [
                (6 * x * x - 6 * x)[:, None] * (pts[i] - pts[i + 1]) / chord[i]
                + (3 * x * x - 4 * x + 1)[:, None] * tangent[i]
                + (3 * x * x - 2 * x)[:, None] * tangent[i + 1]
                for i in range(len(chord))
            ]
            + [tangent[-1:]]
        )
        uu = np.concatenate(
            [c0 + x * h for c0, h in zip(np.cumsum(chord) - chord, chord, strict=True)]
            + [[float(np.sum(chord))]]
        )
        ds = np.hypot(du[:, 0], du[:, 1])
        s = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(uu))])
        heading = np.unwrap(np.arctan2(du[:, 1], du[:, 0]))
        heading = heading - heading[0]
        length = float(s[-1])
        # Trapezoidal speed profile over the length (triangular if short).
        t_acc = min(speed / accel, math.sqrt(length / accel))
        v_max = accel * t_acc
        t_cruise = (length - accel * t_acc**2) / v_max
        total = 2 * t_acc + t_cruise
        n_f = total / dt + 1
        if not n_f <= MAX_SAMPLES:
            raise InputError(
                f"from_path `dt` = {dt!r} s asks for {n_f:.3g} samples over {total:.4g} s, "
                f"more than the limit of {MAX_SAMPLES:.0e} (twmr.commands.MAX_SAMPLES); "
                "use a larger dt"
            )
        n = max(2, math.ceil(total / dt) + 1)
        tau = np.linspace(0.0, total, n)
        d = np.where(
            tau <= t_acc,
            0.5 * accel * tau**2,
            np.where(
                tau <= t_acc + t_cruise,
                0.5 * accel * t_acc**2 + v_max * (tau - t_acc),
                length - 0.5 * accel * np.maximum(total - tau, 0.0) ** 2,
            ),
        )
        d = np.clip(d, 0.0, length)
        phi = np.interp(d, s, heading)
        return cls(
            t=tuple((tau + start).tolist()),
            d=tuple(d.tolist()),
            phi=tuple(phi.tolist()),
            interpolation=interpolation,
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
        # utf-8-sig: a byte-order mark (spreadsheet exports) is not part of
        # the first cell.
        text = read_text(path, "the command samples", "utf-8-sig")
        # `#` starts a comment, on a line of its own or after the values.
        lines = [line.split("#", 1)[0] for line in text.splitlines()]
        rows = [
            (n, r)
            for n, r in enumerate(csv.reader(lines), start=1)
            if r and any(c.strip() for c in r)
        ]
        if not rows:
            raise ConfigError(f"{path}: no samples")
        header: list[str] | None = None

        def is_number(c: str) -> bool:
            try:
                float(c)
            except ValueError:
                return False
            return True

        first = [is_number(c) for c in rows[0][1]]
        if not any(first):
            # A header row names the columns; a row that is partly numbers is
            # a malformed sample, reported below rather than taken as names.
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
        out: dict[str, Any] = {
            "kind": "samples",
            "t": list(self.t),
            "d": list(self.d),
            "interpolation": self.interpolation,
        }
        if self.phi is not None:
            out["phi"] = list(self.phi)
        return out

    def __repr__(self) -> str:
        return (
            f"Samples({len(self.t)} samples, t {self.t[0]:g} to {self.t[-1]:g} s, "
            f"interpolation={self.interpolation!r}{', with yaw' if self.phi else ''})"
        )


Command = Hold | Step | Trapezoid | Samples


def lemniscate(size: float = 4.0, n: int = 33) -> list[tuple[float, float]]:
    """Waypoints ``(x, y)`` (m) of a figure-eight (the lemniscate of Gerono,
    ``x = a sin u``, ``y = a sin u cos u``, ``a = size / 2``) through the
    origin, closed (the last point is the first), for
    :meth:`Samples.from_path`."""
    a = 0.5 * _number("lemniscate", "size", size, minimum=0.0)
    count = _number("lemniscate", "n", n, minimum=0.0)
    if count > MAX_SAMPLES:
        raise InputError(
            f"lemniscate `n` = {n!r} is more than the limit of {MAX_SAMPLES:.0e} points "
            "(twmr.commands.MAX_SAMPLES)"
        )
    u = np.linspace(0.0, 2 * math.pi, max(int(count), 9))
    pts = [(float(a * math.sin(x)), float(a * math.sin(x) * math.cos(x))) for x in u]
    pts[-1] = pts[0]
    return pts


def command_path(command: Command, t: npt.ArrayLike) -> F64:
    """The planar path ``(x, y)`` (m, shape ``(len(t), 2)``) that the
    command asks for at the times ``t`` (s, increasing, from 0): the
    integral of ``d'^cmd (cos phi^cmd, sin phi^cmd)`` from the origin
    (trapezoidal rule), as the robot's pose is integrated."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    c = command.sample(t)
    vx = c["d_dot"] * np.cos(c["phi"])
    vy = c["d_dot"] * np.sin(c["phi"])
    h = np.diff(t)
    x = np.concatenate([[0.0], np.cumsum(0.5 * h * (vx[1:] + vx[:-1]))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * h * (vy[1:] + vy[:-1]))])
    return np.column_stack([x, y])
