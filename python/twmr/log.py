"""Robot logs: a documented file format, :func:`read_log` and :func:`write_log`.

A log is one row per controller tick with the columns of :data:`REQUIRED`
(SI units, angles in rad, torques on the motor side, the state names of the
README), optionally followed by the command (``d_cmd``, ``theta_p_cmd``), raw
sensor channels (:data:`RAW_CHANNELS`, with a sensor description) and, for
simulated logs, the true state (``true_d`` ... ``true_theta_a_dot``), and an
external position reference ``ref_d`` (motion capture; it calibrates the
effective wheel radius, :func:`twmr.identification.calibrate_wheel_radius`).

The state columns hold what the controller **measured** (after the sensors),
which is all a real robot knows; ``tau_*`` the torques applied during the
tick. Metadata (the sensor description, the command, the state the controller
was reset to, the controller, the robot for simulated logs) is one JSON
object: in a CSV file a comment line ``# twmr-log: {...}`` before the header,
in a Parquet file the schema metadata key ``twmr-log``. A CSV without it (any
robot's) is valid: replay and identification then ask for what they need.

The format is documented in ``docs/log_format.md``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np
import numpy.typing as npt

from twmr import kinds
from twmr._checks import number, open_regular, user_path
from twmr._rust import core as _core
from twmr.commands import Command, Hold, Samples, Step, Trapezoid
from twmr.exceptions import ConfigError, InputError, InputTypeError, TwmrError
from twmr.params import RobotParams
from twmr.result import to_log_hook
from twmr.sensing import sensor_meta

if TYPE_CHECKING:
    from twmr.result import SimResult

F64 = npt.NDArray[np.float64]

FORMAT = 1
"""Version of the log format (the ``format`` key of the metadata)."""

STATE = (
    "d",
    "phi_v",
    "theta_p",
    "theta_a",
    "d_dot",
    "phi_v_dot",
    "theta_p_dot",
    "theta_a_dot",
)
TORQUE = ("tau_r", "tau_l", "tau_a")
REQUIRED: tuple[str, ...] = ("t", *STATE, *TORQUE)
"""The columns every log has, in this order: ``t`` (s), the measured state
(m, rad, m/s, rad/s), the applied motor torques (N m, motor side)."""

UNITS: dict[str, str] = {
    "t": "s",
    "d": "m",
    "phi_v": "rad",
    "theta_p": "rad",
    "theta_a": "rad",
    "d_dot": "m/s",
    "phi_v_dot": "rad/s",
    "theta_p_dot": "rad/s",
    "theta_a_dot": "rad/s",
    "tau_r": "N m",
    "tau_l": "N m",
    "tau_a": "N m",
    "d_cmd": "m",
    "theta_p_cmd": "rad",
    "enc_r": "counts",
    "enc_l": "counts",
    "enc_a": "counts",
    "gyro_pitch": "rad/s",
    "accel_x": "m/s^2",
    "accel_z": "m/s^2",
    "d_wheels": "m",
    "d_wheels_dot": "m/s",
    "ref_d": "m",
}
"""Units of the named columns (``true_*`` columns: those of the state)."""

RAW_CHANNELS: dict[str, str] = {
    "enc_r": "right wheel motor encoder: wheel angle relative to the body times the "
    "gear ratio, in counts (encoder_counts per motor revolution)",
    "enc_l": "left wheel motor encoder, as enc_r",
    "enc_a": "arm motor encoder: theta_a times the arm gear ratio, in counts",
    "gyro_pitch": "pitch-rate gyro (rad/s), noise gyro_noise",
    "accel_x": "accelerometer on the body: specific force along the body's forward axis "
    "(m/s^2; -g sin theta_p at rest)",
    "accel_z": "accelerometer: specific force along the body axis, up from the axle "
    "(m/s^2; g cos theta_p at rest)",
    "d_wheels": "the wheels' travel relative to the body, R_w (alpha_r + alpha_l) / 2 (m): "
    "the encoders' odometry before the pitch is added (eq. 1)",
    "d_wheels_dot": "its rate (m/s)",
}
"""Optional raw channels and what they measure (the sensor description in the
metadata gives ``encoder_counts``, the gear ratios and the noise levels)."""

IMU_CHANNELS = ("gyro_pitch", "accel_x", "accel_z")
"""The raw IMU channels a log of a controller that estimated its pitch has
(with ``d_wheels``, ``d_wheels_dot``): :func:`twmr.replay` hands them to the
tick as the run did."""

MAX_ROWS = 20_000_000
"""Logs longer than this (5.5 h at 1 kHz) are refused before they are read."""
MAX_TIME = 1e12
"""The largest ``|t|`` of a log (s; 31,700 years, so Unix times pass): beyond
it a time is not seconds, and the filters' powers of the period overflow."""
MAX_COLUMNS = 10_000
"""Logs with more columns than this are refused (twmr's own have about 25)."""
MAX_LINE = 64 * 2**20
"""The longest comment, metadata or header line of a CSV log (characters)."""
_MAX_BYTES = MAX_ROWS * 600

_META_KEY = "twmr-log"


def _command_from_dict(d: dict[str, Any]) -> Command:
    """The command of a ``Command.to_dict()`` (as stored in the metadata)."""
    kind = d.get("kind")
    args = {k: v for k, v in d.items() if k != "kind"}
    try:
        if kind == "hold":
            return Hold()
        if kind == "step":
            return Step(**args)
        if kind == "trapezoid":
            return Trapezoid(**args)
        if kind == "samples":
            phi = args.get("phi")
            return Samples(
                t=tuple(args["t"]),
                d=tuple(args["d"]),
                interpolation=args.get("interpolation", "pchip"),
                phi=None if phi is None else tuple(phi),
            )
    except (TypeError, KeyError) as e:
        raise ConfigError(f"log metadata: bad {kind!r} command: {e}") from None
    raise ConfigError(f"log metadata: unknown command kind {str(kind)[:40]!r}")


@dataclasses.dataclass(frozen=True, eq=False)
class Log:
    """A robot log: what the controller measured and the torques applied.

    Attributes
    ----------
    t : ndarray (N,)
        Tick times (s), strictly increasing.
    state : ndarray (N, 8)
        Measured ``[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']``.
    tau : ndarray (N, 3)
        Applied motor torques ``[tau_r, tau_l, tau_a]`` (N m, motor side).
    extra : dict of str to ndarray (N,)
        The optional columns present (command, raw channels, ``true_*``).
    meta : dict
        The metadata (see the module docstring): ``sensor``, ``command``,
        ``reset_state``, ``controller``, ``robot``, ``source``.
    """

    t: F64
    state: F64
    tau: F64
    extra: dict[str, F64] = dataclasses.field(default_factory=dict)
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t, dtype=float)
        state = np.ascontiguousarray(self.state, dtype=float)
        tau = np.ascontiguousarray(self.tau, dtype=float)
        n = len(t)
        if t.ndim != 1 or state.shape != (n, 8) or tau.shape != (n, 3):
            raise InputError(
                f"Log shapes must be t (N,), state (N, 8), tau (N, 3); got {t.shape}, "
                f"{state.shape}, {tau.shape}"
            )
        extra = {k: np.ascontiguousarray(v, dtype=float) for k, v in self.extra.items()}
        for k, v in extra.items():
            if v.shape != (n,):
                raise InputError(f"Log column {k!r} has shape {v.shape}, expected ({n},)")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "state", state)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "extra", extra)
        # Through JSON, so that what is kept is what a file keeps (tuples
        # become lists) and a log compares equal to its file read back.
        try:
            meta = json.loads(json.dumps(dict(self.meta)))
        except (TypeError, ValueError, RecursionError) as e:
            raise InputError(f"Log metadata must be JSON-serialisable: {e}") from None
        if not isinstance(meta, dict):
            raise InputTypeError("Log metadata must be a dict")
        _check_meta(meta, "Log")
        object.__setattr__(self, "meta", meta)

    def __len__(self) -> int:
        return len(self.t)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Log):
            return NotImplemented
        return (
            np.array_equal(self.t, other.t)
            and np.array_equal(self.state, other.state, equal_nan=True)
            and np.array_equal(self.tau, other.tau, equal_nan=True)
            and self.extra.keys() == other.extra.keys()
            and all(
                np.array_equal(v, other.extra[k], equal_nan=True) for k, v in self.extra.items()
            )
            and self.meta == other.meta
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        dur = self.t[-1] - self.t[0] if len(self.t) else 0.0
        return (
            f"Log({len(self.t)} rows, {dur:g} s, period {self.period:g} s, "
            f"extra columns: {', '.join(self.extra) or 'none'})"
        )

    @property
    def period(self) -> float:
        """The median sampling period (s)."""
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else float("nan")

    def columns(self) -> dict[str, F64]:
        """All columns by name: :data:`REQUIRED` first, then :attr:`extra`."""
        out = {"t": self.t}
        out.update({n: self.state[:, i] for i, n in enumerate(STATE)})
        out.update({n: self.tau[:, i] for i, n in enumerate(TORQUE)})
        out.update(self.extra)
        return out

    def command(self) -> Command | None:
        """The command the robot followed, from the metadata (``None`` if the
        log does not say)."""
        c = self.meta.get("command")
        return None if c is None else _command_from_dict(c)

    def reset_state(self) -> F64:
        """The state the controller was reset to: the metadata's
        ``reset_state``, else the first measured row."""
        x = self.meta.get("reset_state")
        return np.asarray(self.state[0] if x is None else x, dtype=float)

    def robot(self) -> RobotParams | None:
        """The true robot of a simulated log (metadata ``robot``), else ``None``."""
        r = self.meta.get("robot")
        if r is None:
            return None
        # The robot that was simulated: valid then, whatever the
        # plausibility check says of it.
        try:
            return RobotParams(**{**r, "allow_implausible": True})
        except TwmrError as e:
            raise ConfigError(f"log metadata `robot`: {e}") from None

    def true_state(self) -> F64 | None:
        """The ``true_*`` columns of a simulated log as (N, 8), else ``None``."""
        names = [f"true_{n}" for n in STATE]
        if not all(n in self.extra for n in names):
            return None
        return np.column_stack([self.extra[n] for n in names])

    def slice(self, start: float, stop: float) -> Log:
        """The rows with ``start <= t < stop`` (s)."""
        m = (self.t >= start) & (self.t < stop)
        return Log(
            t=self.t[m],
            state=self.state[m],
            tau=self.tau[m],
            extra={k: v[m] for k, v in self.extra.items()},
            meta=self.meta,
        )

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the log: Parquet if ``path`` ends in ``.parquet`` (needs
        pyarrow), else CSV (full precision, ``%.17g``). Returns the path."""
        p = Path(path)
        cols = self.columns()
        meta = {"format": FORMAT, **self.meta}
        if p.suffix == ".parquet":
            pa, pq = _pyarrow(p)
            table = pa.table({k: pa.array(v) for k, v in cols.items()})
            table = table.replace_schema_metadata({_META_KEY: json.dumps(meta)})
            try:
                pq.write_table(table, p)
            except OSError as e:
                raise ConfigError(f"{p}: cannot write the log: {e}") from None
            return p
        table = np.column_stack(list(cols.values()))
        try:
            with p.open("w", encoding="utf-8", newline="") as f:
                f.write(f"# {_META_KEY}: {json.dumps(meta)}\n")
                f.write(",".join(cols) + "\n")
                np.savetxt(f, table, delimiter=",", fmt="%.17g")
        except OSError as e:
            raise ConfigError(f"{p}: cannot write the log: {e.strerror}") from None
        return p


def _pyarrow(path: Path) -> tuple[Any, Any]:
    try:
        import pyarrow as pa  # type: ignore[import-untyped, import-not-found, unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-untyped, import-not-found, unused-ignore]
    except ImportError:
        raise ImportError(
            f"{path}: Parquet logs need pyarrow, which the plain install does not bring: "
            'pip install ".[sweep]" (or pyarrow), or use a .csv log'
        ) from None
    return pa, pq


def validate(
    log: Log, *, source: str = "log", max_gap: float = 1.5, allow_nan: bool = False
) -> Log:
    """Check a log: time strictly increasing and within ``+-MAX_TIME``, no
    gap longer than ``max_gap`` median periods, every required column finite
    (unless ``allow_nan``).

    Raises
    ------
    twmr.exceptions.InputError
        The first problem, naming the column and the row (row 1 is the first
        data row).
    """
    t = log.t
    if len(t) < 2:
        raise InputError(f"{source}: a log needs at least 2 rows, got {len(t)}")
    far = np.flatnonzero(np.abs(t) > MAX_TIME)
    if far.size:
        raise InputError(
            f"{source}: column 't' is {t[far[0]]:g} s at row {far[0] + 1}, beyond +-{MAX_TIME:g} s "
            "(twmr.log.MAX_TIME: times are seconds)"
        )
    if not allow_nan:
        for name, col in log.columns().items():
            if name not in REQUIRED:
                continue
            bad = np.flatnonzero(~np.isfinite(col))
            if bad.size:
                raise InputError(
                    f"{source}: column {name!r} is not finite ({col[bad[0]]!r}) at row "
                    f"{bad[0] + 1} (t = {t[bad[0]] if name != 't' else float('nan'):g} s); "
                    f"{bad.size} such rows"
                )
    dt = np.diff(t)
    back = np.flatnonzero(~(dt > 0))
    if back.size:
        i = int(back[0]) + 1
        raise InputError(
            f"{source}: time must increase strictly: row {i + 1} has t = {t[i]!r} s after "
            f"t = {t[i - 1]!r} s"
        )
    period = float(np.median(dt))
    gaps = np.flatnonzero(dt > max_gap * period)
    if gaps.size:
        i = int(gaps[0])
        raise InputError(
            f"{source}: a gap of {dt[i]:g} s between t = {t[i]:g} s and {t[i + 1]:g} s "
            f"(rows {i + 1} and {i + 2}), more than {max_gap:g} times the period "
            f"{period:g} s; {gaps.size} such gaps (split the log, or pass max_gap)"
        )
    return log


def _from_columns(cols: dict[str, F64], meta: dict[str, Any], source: str) -> Log:
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise InputError(
            f"{source}: missing column(s) {', '.join(missing)}; a log needs "
            f"{', '.join(REQUIRED)} (see docs/log_format.md)"
        )
    fmt = meta.pop("format", FORMAT)
    if fmt != FORMAT:
        raise ConfigError(f"{source}: log format {fmt!r}, this twmr reads {FORMAT}")
    return Log(
        t=cols["t"],
        state=np.column_stack([cols[n] for n in STATE]),
        tau=np.column_stack([cols[n] for n in TORQUE]),
        extra={k: v for k, v in cols.items() if k not in REQUIRED},
        meta=meta,
    )


def read_log(path: str | os.PathLike[str], *, max_gap: float = 1.5, allow_nan: bool = False) -> Log:
    """Read and validate a log file (CSV, or Parquet by its ``.parquet`` suffix).

    Parameters
    ----------
    path : path-like
        The file. CSV: comment lines starting with ``#`` (the metadata line
        ``# twmr-log: {...}`` among them), one header row, then numbers.
    max_gap : float
        The longest interval between rows allowed, in median periods.
    allow_nan : bool
        Accept non-finite values in the required columns.

    Raises
    ------
    twmr.exceptions.ConfigError
        Unreadable file, no header, a value that is not a number, bad metadata.
    twmr.exceptions.InputError
        Missing columns, non-monotonic time, a gap, a non-finite value (the
        message names the column and the row), or a log over :data:`MAX_ROWS`.
    """
    p = user_path(path, "the log")
    src = str(p)
    if p.suffix == ".parquet":
        _, pq = _pyarrow(p)
        # A regular file only, as for CSV (pyarrow would block on a FIFO).
        with open_regular(p, "the log") as raw_file:
            try:
                pf = pq.ParquetFile(raw_file)
            except (OSError, ValueError) as e:
                raise ConfigError(f"{src}: cannot read the log: {e}") from None
            n = pf.metadata.num_rows
            if n > MAX_ROWS:
                raise InputError(f"{src}: {n} rows, more than the {MAX_ROWS} twmr reads")
            table = pf.read()
        raw = (table.schema.metadata or {}).get(_META_KEY.encode())
        meta = _parse_meta(raw.decode() if raw else None, src)
        cols = {
            name: np.asarray(table.column(name).to_numpy(), dtype=float)
            for name in table.column_names
        }
        return validate(
            _from_columns(cols, meta, src), source=src, max_gap=max_gap, allow_nan=allow_nan
        )
    # A regular file only (a FIFO would block, /dev/zero never end), read
    # through a counter that stops at the limit even where the file's size
    # says 0 (/proc).
    raw_file = open_regular(p, "the log")
    size = os.fstat(raw_file.fileno()).st_size
    # About 25 columns of up to 24 characters: refuse before reading.
    if size > _MAX_BYTES:
        raw_file.close()
        raise InputError(f"{src}: {size} bytes, more than twmr reads ({MAX_ROWS} rows)")
    f = io.TextIOWrapper(io.BufferedReader(_Bounded(raw_file, _MAX_BYTES, src)), encoding="utf-8")
    with f:
        meta_text: str | None = None
        header: list[str] | None = None
        line_no = 0
        try:
            while line := f.readline(MAX_LINE + 1):
                line_no += 1
                if len(line) > MAX_LINE:
                    raise ConfigError(
                        f"{src}: line {line_no} is longer than {MAX_LINE} characters "
                        "(twmr.log.MAX_LINE)"
                    )
                s = line.strip()
                if not s:
                    continue
                if s.startswith("#"):
                    body = s[1:].strip()
                    if body.startswith(_META_KEY + ":"):
                        meta_text = body[len(_META_KEY) + 1 :]
                    continue
                header = [c.strip() for c in s.split(",")]
                break
        except UnicodeDecodeError:
            # Found by fuzzing (fuzz/python/fuzz_parsers.py log_csv).
            raise ConfigError(f"{src}: cannot read the log: not UTF-8 text") from None
        if header is None:
            raise ConfigError(f"{src}: no header row (expected {', '.join(REQUIRED)})")
        if len(header) > MAX_COLUMNS:
            raise InputError(
                f"{src}: {len(header)} columns, more than the {MAX_COLUMNS} twmr reads "
                "(twmr.log.MAX_COLUMNS)"
            )
        meta = _parse_meta(meta_text, src)
        if "" in header:
            raise ConfigError(
                f"{src}: column {header.index('') + 1} of the header (line {line_no}) has no name"
            )
        seen: set[str] = set()
        dup = sorted({c for c in header if c in seen or seen.add(c)})  # type: ignore[func-returns-value]
        if dup:
            raise ConfigError(f"{src}: repeated column(s) {', '.join(dup)}")
        missing = [c for c in REQUIRED if c not in header]
        if missing:
            raise InputError(
                f"{src}: missing column(s) {', '.join(missing)}; a log needs "
                f"{', '.join(REQUIRED)} (see docs/log_format.md)"
            )
        try:
            data = np.loadtxt(f, delimiter=",", comments="#", ndmin=2, dtype=float)
        except ConfigError:
            raise  # the file grew past the limit while read
        except ValueError as e:
            raise ConfigError(
                f"{src}: a value is not a number (after line {line_no}): {e}"
            ) from None
    if data.size == 0:
        data = np.zeros((0, len(header)))
    if data.shape[1] != len(header):
        raise ConfigError(
            f"{src}: {data.shape[1]} values per row but {len(header)} columns in the header"
        )
    cols = {name: data[:, i] for i, name in enumerate(header)}
    return validate(
        _from_columns(cols, meta, src), source=src, max_gap=max_gap, allow_nan=allow_nan
    )


class _Bounded(io.RawIOBase):
    """A binary file read through a count: more than ``limit`` bytes is a
    :class:`~twmr.exceptions.ConfigError` (a file may grow, or declare a size
    of 0)."""

    def __init__(self, f: BinaryIO, limit: int, src: str) -> None:
        self._f, self._left, self._src = f, limit, src

    def readable(self) -> bool:
        return True

    def readinto(self, b: Any) -> int:
        n = self._f.readinto(b)  # type: ignore[attr-defined]
        self._left -= n
        if self._left < 0:
            raise ConfigError(f"{self._src}: more than {_MAX_BYTES} bytes, more than twmr reads")
        return int(n)

    def close(self) -> None:
        self._f.close()
        super().close()


# The metadata fields twmr reads back, and the JSON type each must have
# (None: may be null).
_META_TYPES: dict[str, tuple[type, ...]] = {
    "command": (dict, type(None)),
    "reset_state": (list, type(None)),
    "robot": (dict, type(None)),
    "controller": (dict, type(None)),
    "sensor": (dict, type(None)),
}
_CONTROLLER_TYPES: dict[str, tuple[type, ...]] = {
    "kind": (str, type(None)),
    "options": (dict, type(None)),
    "model": (dict, type(None)),
}


def _parse_meta(text: str | None, src: str) -> dict[str, Any]:
    if text is None:
        return {}
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{src}: the {_META_KEY} metadata is not JSON: {e}") from None
    except (ValueError, RecursionError):
        # An integer of more than 4300 digits, or nesting deeper than
        # Python's recursion limit.
        raise ConfigError(
            f"{src}: the {_META_KEY} metadata is not JSON twmr reads (nested too deeply, "
            "or an integer too long)"
        ) from None
    if not isinstance(meta, dict):
        raise ConfigError(f"{src}: the {_META_KEY} metadata must be a JSON object")
    _check_meta(meta, src)
    return meta


def _check_meta(meta: dict[str, Any], src: str) -> None:
    """Refuse metadata whose fields that twmr reads back have the wrong JSON
    type (``ConfigError`` naming the field)."""
    tables = [("", meta, _META_TYPES)]
    if isinstance(meta.get("controller"), dict):
        tables.append(("controller.", meta["controller"], _CONTROLLER_TYPES))
    for prefix, table, types in tables:
        for key, kinds_ in types.items():
            if key in table and not isinstance(table[key], kinds_):
                raise ConfigError(
                    f"{src}: the {_META_KEY} metadata `{prefix}{key}` must be "
                    f"{_JSON_NAMES[kinds_[0]]}, got {_JSON_NAMES.get(type(table[key]), 'a value')}"
                )
    x = meta.get("reset_state")
    if x is not None:
        try:
            if len(x) != 8:
                raise InputError(f"8 numbers, got {len(x)}")
            for i, v in enumerate(x):
                number("", f"reset_state[{i}]", v)
        except TwmrError as e:
            raise ConfigError(f"{src}: the {_META_KEY} metadata `reset_state`: {e}") from None


_JSON_NAMES: dict[type, str] = {
    dict: "an object",
    list: "an array",
    str: "a string",
    int: "a number",
    float: "a number",
    bool: "true or false",
    type(None): "null",
}


# ------------------------------------------------------------------ from a run


def _controller_of(result: SimResult) -> Any:
    """A fresh controller like the one that made ``result``."""
    kind = kinds.KINDS.get(result.controller_kind)
    if kind is None:
        raise InputError(
            f"cannot rebuild the controller of this result (kind {result.controller_kind!r})"
        )
    return kind.cls(result.controller_model, **result.controller_options)


def _ideal_sensing(result: SimResult) -> bool:
    from twmr.events import SensorFault

    sc = result.scenario
    return (
        sc.encoder_counts == 0
        and sc.gyro_noise == 0.0
        and sc.pitch_noise == 0.0
        and not sc.one_tick_delay
        and not sc.odometry
        and sc.gyro_bias == 0.0
        and sc.imu is None
        and not any(isinstance(e, SensorFault) for e in sc.events)
    )


def measured_states(result: SimResult) -> F64:
    """What the controller of ``result`` measured at each tick (see
    :func:`run_channels`)."""
    measured: F64 = run_channels(result)["measured"]
    return measured


def run_channels(result: SimResult) -> dict[str, Any]:
    """What the controller of ``result`` was given at each tick:
    ``measured`` (n x 8), and with a raw IMU (``Imu(output="raw")``)
    ``imu`` (n x 3: gyro, accel_x, accel_z) and ``attitude`` (n x 2: the
    estimator's pitch and gyro bias), else ``None``.

    With ideal sensing (no sensor model, no sensor fault) ``measured`` is the
    true state. Otherwise the run is repeated (it is deterministic, the noise
    seeded) to read what the simulator gave the controller; the repeat is
    checked to reproduce the logged true states exactly.
    """
    if _ideal_sensing(result):
        return {"measured": result.state.copy(), "imu": None, "attitude": None}
    out = _core.simulate(result.scenario.to_dict(), _controller_of(result))
    if not (np.array_equal(out["state"], result.state) and np.array_equal(out["tau"], result.tau)):
        raise InputError(
            "the run does not repeat (was it made by another twmr version?): cannot "
            "recover the measured channels"
        )
    return {"measured": out["measured"], "imu": out["imu"], "attitude": out["attitude"]}


def _round_half_away(x: F64) -> F64:
    # Rust's f64::round: halves away from zero (numpy's rounds to even).
    r = np.trunc(x)
    return r + np.where(np.abs(x - r) >= 0.5, np.sign(x), 0.0)


def write_log(
    result: SimResult, path: str | os.PathLike[str], *, truth: bool = False, raw: bool = True
) -> Path:
    """Write the log of a simulated run (see :meth:`twmr.SimResult.to_log`)."""
    return result_log(result, truth=truth, raw=raw).write(path)


def result_log(result: SimResult, *, truth: bool = False, raw: bool = True) -> Log:
    """The :class:`Log` of a simulated run: the measured state, the applied
    torques, the command, and with ``raw`` the encoder counts and the gyro;
    with ``truth`` the true state as ``true_*`` columns. The metadata holds
    the sensor description, the command, the reset state (the true initial
    state), the controller and the robot, so that :func:`twmr.replay`
    repeats the run's torques exactly."""
    sc = result.scenario
    p = sc.params
    channels = run_channels(result)
    measured = channels["measured"]
    imu = channels["imu"]
    extra: dict[str, F64] = {
        "d_cmd": result.command[:, 0].copy(),
        "theta_p_cmd": result.command[:, 1].copy(),
    }
    if raw:
        x = result.state
        r, tread = p.wheel_radius, p.tread
        # The counts the encoders gave (the sensor model of the simulator,
        # twmr-core sim.rs): wheel angles relative to the body, arm angle.
        wr = (x[:, 0] + 0.5 * tread * x[:, 1]) / r - x[:, 2]
        wl = (x[:, 0] - 0.5 * tread * x[:, 1]) / r - x[:, 2]
        if sc.encoder_counts > 0 and sc.friction is not None:
            # Slipping wheels: their angles are not the rolling ones.
            wheels = _core.simulate(sc.to_dict(), _controller_of(result))["wheels"]
            wr, wl = wheels[:, 0], wheels[:, 1]
        if sc.encoder_counts > 0:
            sw = 2 * math.pi / (sc.encoder_counts * p.wheel_gear_ratio)
            sa = 2 * math.pi / (sc.encoder_counts * p.arm_gear_ratio)
            extra["enc_r"] = _round_half_away(wr / sw)
            extra["enc_l"] = _round_half_away(wl / sw)
            extra["enc_a"] = _round_half_away(x[:, 3] / sa)
        extra["gyro_pitch"] = measured[:, 6].copy()
    if imu is not None:
        # The controller estimated its pitch from the raw IMU: the state
        # columns hold what its estimator made of the channels (its pitch
        # estimate, the gyro less its bias estimate, the odometry with that
        # pitch added, eq. 1: before the monitor's slip correction and the
        # fused speed), and the raw channels as handed to the tick, for
        # replay.
        theta, bias = channels["attitude"][:, 0], channels["attitude"][:, 1]
        r = result.controller_model.wheel_radius if result.controller_model else p.wheel_radius
        extra["d_wheels"] = measured[:, 0].copy()
        extra["d_wheels_dot"] = measured[:, 4].copy()
        for i, name in enumerate(IMU_CHANNELS):
            extra[name] = imu[:, i].copy()
        rate = imu[:, 0] - bias
        measured = measured.copy()
        measured[:, 0] = extra["d_wheels"] + r * theta
        measured[:, 4] = extra["d_wheels_dot"] + r * rate
        measured[:, 2] = theta
        measured[:, 6] = rate
    if truth:
        for i, n in enumerate(STATE):
            extra[f"true_{n}"] = result.state[:, i].copy()
    meta: dict[str, Any] = {
        "source": f"twmr {result.version} simulation: {sc.name}",
        "sensor": {
            "encoder_counts": sc.encoder_counts,
            "wheel_radius": p.wheel_radius,
            "tread": p.tread,
            "wheel_gear_ratio": p.wheel_gear_ratio,
            "arm_gear_ratio": p.arm_gear_ratio,
            "gyro_noise": sc.gyro_noise,
            "pitch_noise": sc.pitch_noise,
            "one_tick_delay": sc.one_tick_delay,
            **sensor_meta(sc),
            "channels": {k: v for k, v in RAW_CHANNELS.items() if k in extra},
        },
        "command": sc.command.to_dict(),
        "reset_state": [float(v) for v in result.state[0]] if len(result.state) else None,
        "controller": {
            "kind": result.controller_kind,
            "options": result.controller_options,
            "model": None if result.controller_model is None else result.controller_model.to_dict(),
        },
        "robot": p.to_dict(),
        "fallen": result.fallen,
    }
    return Log(t=result.t, state=measured, tau=result.tau, extra=extra, meta=meta)


def as_log(log: Log | str | os.PathLike[str]) -> Log:
    """A :class:`Log` from a log or a path (read with :func:`read_log`)."""
    if isinstance(log, Log):
        return log
    if isinstance(log, (str, os.PathLike)):
        return read_log(log)
    raise InputTypeError(f"expected a twmr Log or a path, got {type(log).__name__}")


# The work of SimResult's method (see twmr._hooks).
to_log_hook.implement(write_log)
