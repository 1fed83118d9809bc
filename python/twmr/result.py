"""The result of a closed-loop run: :class:`SimResult`.

:func:`twmr.simulate` makes one; this module holds the data and what is
computed from it alone (:meth:`SimResult.metrics`, :meth:`SimResult.columns`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr import _core
from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams
from twmr.scenario import Scenario

F64 = npt.NDArray[np.float64]

COLUMNS: list[tuple[str, str]] = [
    ("t", "s"),
    ("d", "m"),
    ("phi_v", "rad"),
    ("theta_p", "rad"),
    ("theta_a", "rad"),
    ("d_dot", "m/s"),
    ("phi_v_dot", "rad/s"),
    ("theta_p_dot", "rad/s"),
    ("theta_a_dot", "rad/s"),
    ("x", "m"),
    ("y", "m"),
    ("tau_r", "N m"),
    ("tau_l", "N m"),
    ("tau_a", "N m"),
    ("tau_r_cmd", "N m"),
    ("tau_l_cmd", "N m"),
    ("tau_a_cmd", "N m"),
    ("d_cmd", "m"),
    ("theta_p_cmd", "rad"),
    ("f_d", "N"),
    ("u_pfc", "rad/s^2"),
    ("u_limited", "rad/s^2"),
    ("a1", "N m"),
    ("b1", "N m"),
    ("tau_s_dis", "N m"),
    ("load_estimate", "kg"),
]
"""The columns of :meth:`SimResult.columns` (``to_csv``, ``to_pandas``) and their units."""

_ARRAYS = (
    "t",
    "command",
    "state",
    "pose",
    "tau",
    "tau_command",
    "f_d",
    "u_pfc",
    "u_limited",
    "estimates",
    "load_estimate",
)
_FORMAT = 2
"""Version of :meth:`SimResult.save`'s files: 2 added ``tau_command``."""
_SHAPES = {
    "t": 0,
    "command": 2,
    "state": 8,
    "pose": 2,
    "tau": 3,
    "tau_command": 3,
    "f_d": 0,
    "u_pfc": 0,
    "u_limited": 0,
    "estimates": 3,
    "load_estimate": 0,
}
MAX_LOAD_BYTES = 4 * 10**9
"""The most bytes :meth:`SimResult.load` decompresses (a run of the longest
duration the simulator allows, ``twmr_core::sim::MAX_TICKS`` ticks, takes
about 2.2 GB); a file that declares more is refused before it is read."""
_MAX_META_BYTES = 64 * 2**20


@dataclasses.dataclass(frozen=True, eq=False)
class SimResult:
    """The log of one closed-loop run, one row per controller tick.

    ``print(result)`` shows the headline metrics; :meth:`metrics` gives them
    all, :meth:`plot` draws the run, :meth:`to_pandas` / :meth:`to_csv`
    export it, :meth:`save` and :meth:`load` keep it (npz, with the
    scenario and the package version). Two results are ``==`` when every
    array and field is identical.

    Attributes
    ----------
    t : ndarray (N,)
        Tick times (s).
    command : ndarray (N, 2)
        ``d^cmd`` (m) and ``theta_p^cmd`` (rad).
    state : ndarray (N, 8)
        True states at the start of each tick.
    pose : ndarray (N, 2)
        Planar position of the axle centre (m).
    tau : ndarray (N, 3)
        Applied motor torques (N m): the commanded ones clamped to the true
        robot's motor limits (``scenario.params``), and to the reduced limits
        of an active :class:`twmr.ActuatorLimit`.
    tau_command : ndarray (N, 3)
        Motor torques the controller commanded (N m). Results saved by twmr
        before it logged them (format 1) load with NaN here.
    f_d, u_pfc, u_limited : ndarray (N,)
        Translational force (N), PFC input before and after the constraints
        (rad/s^2).
    estimates : ndarray (N, 3)
        ``a1``, ``b1`` (N m) in the model and SPADO's ``tau_s^dis`` (N m).
    load_estimate : ndarray (N,)
        The load mass the controller believes (kg).
    fallen : bool
        Whether ``|theta_p|`` exceeded the scenario's fall angle.
    fall_time : float or None
        When (s).
    status : dict
        The controller's latched faults.
    f_limit : float
        ``f_d^limit`` (N), eq. (37).
    scenario : Scenario
        What was run.
    controller : str
        The controller's repr.
    controller_kind : str
        ``"pfc"`` or ``"cascade"``.
    controller_options : dict
        The options the controller was given.
    controller_model : RobotParams or None
        The robot the controller believed.
    version : str
        The twmr version that made the run.
    """

    t: F64
    command: F64
    state: F64
    pose: F64
    tau: F64
    tau_command: F64
    f_d: F64
    u_pfc: F64
    u_limited: F64
    estimates: F64
    load_estimate: F64
    fallen: bool
    fall_time: float | None
    status: dict[str, bool]
    f_limit: float
    scenario: Scenario
    controller: str
    controller_kind: str = ""
    controller_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    controller_model: RobotParams | None = None
    version: str = _core.__version__

    def metrics(self) -> dict[str, float]:
        """Headline figures of the run.

        ``rms_position_error``, ``max_position_error`` and
        ``final_position_error`` (m) compare ``d`` with ``d^cmd`` over the
        whole run (until a fall); ``pitch_min_deg``/``pitch_max_deg``;
        ``max_abs_wheel_torque`` (N m); ``saturation_fraction``, the share of
        ticks with ``|f_d|`` at its limit; ``fallen`` (0 or 1) and ``fall_time``
        (s, NaN if it did not fall).
        """
        err = self.state[:, 0] - self.command[:, 0]
        pitch = np.degrees(self.state[:, 2])
        sat = np.abs(self.f_d) >= self.f_limit * (1 - 1e-9)
        return {
            "rms_position_error": float(np.sqrt(np.mean(err**2))),
            "max_position_error": float(np.max(np.abs(err))),
            "final_position_error": float(abs(err[-1])),
            "pitch_min_deg": float(pitch.min()),
            "pitch_max_deg": float(pitch.max()),
            "max_abs_wheel_torque": float(np.max(np.abs(self.tau[:, :2]))),
            "saturation_fraction": float(np.mean(sat)),
            "fallen": float(self.fallen),
            "fall_time": float("nan") if self.fall_time is None else float(self.fall_time),
        }

    def __repr__(self) -> str:
        m = self.metrics()
        fell = f", fell at {self.fall_time:.3f} s" if self.fallen else ""
        return (
            f"SimResult({self.scenario.name}, {self.controller}: {len(self.t)} ticks, "
            f"rms error {m['rms_position_error']:.4f} m, final {m['final_position_error']:.4f} m, "
            f"pitch {m['pitch_min_deg']:.1f} to {m['pitch_max_deg']:.1f} deg{fell})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimResult):
            return NotImplemented
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name in _ARRAYS:
                if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------ export

    def columns(self) -> dict[str, F64]:
        """The log as named 1-D columns (names and units in :data:`COLUMNS`)."""
        blocks = [
            self.t[:, None],
            self.state,
            self.pose,
            self.tau,
            self.tau_command,
            self.command,
            self.f_d[:, None],
            self.u_pfc[:, None],
            self.u_limited[:, None],
            self.estimates,
            self.load_estimate[:, None],
        ]
        table = np.hstack(blocks)
        return {name: table[:, i] for i, (name, _) in enumerate(COLUMNS)}

    def to_pandas(self) -> Any:
        """The log as a ``pandas.DataFrame`` indexed by ``t`` (s), one column
        per signal of :data:`COLUMNS`; ``df.attrs`` holds the metrics.

        Raises
        ------
        ImportError
            pandas is missing (a dependency of twmr: ``pip install pandas``).
        """
        try:
            import pandas as pd  # type: ignore[import-untyped, import-not-found, unused-ignore]
        except ImportError:
            raise ImportError(
                "SimResult.to_pandas needs pandas (a dependency of twmr, missing here): "
                "pip install pandas"
            ) from None
        cols = self.columns()
        t = cols.pop("t")
        df = pd.DataFrame(cols, index=pd.Index(t, name="t"))
        df.attrs.update(self.metrics())
        return df

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the log as CSV: a header row of the names of :data:`COLUMNS`
        (SI units, angles in rad), then one row per tick at full precision;
        returns the path."""
        p = Path(path)
        cols = self.columns()
        table = np.column_stack(list(cols.values()))
        try:
            with p.open("w", encoding="utf-8", newline="") as f:
                f.write(",".join(cols) + "\n")
                np.savetxt(f, table, delimiter=",", fmt="%.17g")
        except OSError as e:
            raise ConfigError(f"{p}: cannot write the CSV: {e.strerror}") from None
        return p

    def to_log(self, path: str | os.PathLike[str], **options: Any) -> Path:
        """Write the run as a robot log (``docs/log_format.md``): what the
        controller measured, the applied torques, the command and the
        metadata :func:`twmr.replay` needs to repeat the run exactly. Options:
        ``truth`` (add the true state), ``raw`` (encoder counts and gyro).
        See :func:`twmr.log.write_log`."""
        from twmr import log

        return log.write_log(self, path, **options)

    def plot(
        self,
        ax: Any = None,
        signals: str | Sequence[str] = ("position", "pitch", "force"),
        **kwargs: Any,
    ) -> Any:
        """Plot the run: one panel per signal (see :data:`twmr.plotting.SIGNALS`),
        with the command and the limits. With ``ax`` (one axes per signal)
        draw there. Returns the matplotlib figure. More options:
        :func:`twmr.plotting.plot`."""
        from twmr import plotting

        return plotting.plot(self, signals, ax=ax, **kwargs)

    def plot_path(self, ax: Any = None, **kwargs: Any) -> Any:
        """Plot the planar path ``(x, y)`` of the axle centre against the
        command's (turning commands, :meth:`twmr.Samples.from_path`). Returns
        the matplotlib figure. See :func:`twmr.plotting.plot_path`."""
        from twmr import plotting

        return plotting.plot_path(self, ax=ax, **kwargs)

    def animate(self, path: str | os.PathLike[str], *others: SimResult, **kwargs: Any) -> Path:
        """Write a GIF or MP4 of the run (and of ``others`` side by side):
        the robot from the side, its path from above when it turns. Returns
        the path. Options: :func:`twmr.animation.animate`."""
        from twmr import animation

        return animation.animate([self, *others], path, **kwargs)

    # ------------------------------------------------------------ keep

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as a compressed ``.npz``: every array exactly, the scenario
        (as a scenario file, with the controller, its options and model), the
        metrics and the twmr version. :meth:`load` reads it back."""
        from twmr import config

        p = Path(path)
        model = self.controller_model
        meta = {
            "format": _FORMAT,
            "twmr_version": self.version,
            "fallen": self.fallen,
            "fall_time": self.fall_time,
            "status": self.status,
            "f_limit": self.f_limit,
            "controller": self.controller,
            "controller_kind": self.controller_kind,
            "controller_options": self.controller_options,
            "controller_model": None
            if model is None
            else {**model.to_dict(), "allow_implausible": model.allow_implausible},
            "metrics": self.metrics(),
            "scenario": config.dumps(
                self.scenario,
                controller=self.controller_kind or None,
                options={self.controller_kind: self.controller_options}
                if self.controller_kind
                else None,
                model=model,
            ),
        }
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        try:
            with p.open("wb") as f:
                np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
        except OSError as e:
            raise ConfigError(f"{p}: cannot write the result: {e.strerror}") from None
        return p

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a result written by :meth:`save`.

        The file is treated as untrusted: its members, their declared sizes,
        dtypes and shapes and the stored metadata are checked before anything
        large is read, and at most :data:`MAX_LOAD_BYTES` are decompressed.

        Raises
        ------
        twmr.exceptions.ConfigError
            Not a file that :meth:`save` wrote, unreadable, corrupt, or too
            large; no other exception escapes for a bad file.
        """
        p = Path(path)
        try:
            return cls._load(p)
        except ConfigError:
            raise
        except Exception as e:
            # An untrusted file: whatever it makes the readers raise (zlib,
            # numpy's header parser, MemoryError, ...) is a bad file.
            raise ConfigError(f"{p}: not a valid twmr result ({type(e).__name__}: {e})") from None

    @classmethod
    def _load(cls, p: Path) -> SimResult:
        from twmr import config
        from twmr.controllers import _plain

        def bad(why: str) -> ConfigError:
            return ConfigError(f"{p}: {why}")

        try:
            zf = zipfile.ZipFile(p)
        except OSError as e:
            raise bad(f"cannot read the result: {e.strerror or e}") from None
        except (zipfile.BadZipFile, ValueError):
            raise bad("cannot read the result: not an npz file") from None
        with zf:
            infos = {i.filename: i for i in zf.infolist()}
            names = {n[:-4] for n in infos if n.endswith(".npy")}
            if set(infos) != {n + ".npy" for n in names} or "meta" not in names:
                raise bad("not a twmr result (SimResult.save writes those)")
            total = sum(i.file_size for i in infos.values())
            if total > MAX_LOAD_BYTES or infos["meta.npy"].file_size > _MAX_META_BYTES:
                raise bad(
                    f"the result would take {total:.3g} bytes, more than the limit of "
                    f"{MAX_LOAD_BYTES:.3g} (twmr.result.MAX_LOAD_BYTES)"
                )

            def read(name: str) -> Any:
                try:
                    with zf.open(name + ".npy") as f:
                        return np.lib.format.read_array(f, allow_pickle=False)
                except Exception as e:
                    raise bad(f"member {name!r} is corrupt ({type(e).__name__}: {e})") from None

            meta_arr = read("meta")
            if meta_arr.shape != () or meta_arr.dtype.kind != "U":
                raise bad("not a twmr result (no metadata)")
            try:
                meta = json.loads(str(meta_arr))
            except (ValueError, RecursionError):
                raise bad("the stored metadata is not valid JSON") from None
            if not isinstance(meta, dict):
                raise bad("the stored metadata is not a table")
            fmt = meta.get("format")
            if fmt not in (1, _FORMAT):
                raise bad(f"result format {fmt!r}, expected {_FORMAT}")
            expected = set(_ARRAYS) | {"meta"}
            if fmt == 1:
                expected.discard("tau_command")
            if names != expected:
                raise bad(
                    "not a twmr result: members "
                    f"{', '.join(sorted(names ^ expected))} differ from SimResult.save's"
                )
            arrays: dict[str, Any] = {}
            n: int | None = None
            for name, cols in _SHAPES.items():
                if name not in names:
                    continue
                a = read(name)
                if a.dtype != np.float64:
                    raise bad(f"array {name!r} has dtype {a.dtype}, expected float64")
                if n is None:
                    n = len(a) if a.ndim == 1 else -1
                want = (n,) if cols == 0 else (n, cols)
                if a.shape != want:
                    raise bad(f"array {name!r} has shape {a.shape}, expected {want}")
                arrays[name] = a
            if n is None or n < 1:
                raise bad("the result has no ticks")
            if "tau_command" not in arrays:
                arrays["tau_command"] = np.full((n, 3), np.nan)

        def field(key: str, kinds: type | tuple[type, ...]) -> Any:
            if key not in meta or not isinstance(meta[key], kinds):
                raise bad(f"stored metadata `{key}` is missing or of the wrong type")
            return meta[key]

        field("fallen", bool)
        fall_time = meta.get("fall_time")
        if fall_time is not None and not isinstance(fall_time, (int, float)):
            raise bad("stored metadata `fall_time` is of the wrong type")
        status = field("status", dict)
        if not all(isinstance(k, str) and isinstance(v, bool) for k, v in status.items()):
            raise bad("stored metadata `status` is of the wrong type")
        field("f_limit", (int, float))
        for key in ("controller", "controller_kind", "twmr_version", "scenario"):
            field(key, str)
        field("controller_options", dict)
        model = meta.get("controller_model")
        if model is not None and not isinstance(model, dict):
            raise bad("stored metadata `controller_model` is of the wrong type")
        stored = config.loads(meta["scenario"], source=f"{p} (stored scenario)")
        try:
            controller_model = None if model is None else RobotParams(**model)
        except TwmrError as e:
            raise bad(f"stored controller model: {e}") from None
        return cls(
            **arrays,
            fallen=bool(meta["fallen"]),
            fall_time=None if fall_time is None else float(fall_time),
            status=dict(status),
            f_limit=float(meta["f_limit"]),
            scenario=stored.scenario,
            controller=meta["controller"],
            controller_kind=meta["controller_kind"],
            controller_options={k: _plain(v) for k, v in meta["controller_options"].items()},
            controller_model=controller_model,
            version=meta["twmr_version"],
        )
