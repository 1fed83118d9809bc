"""The result of a closed-loop run: :class:`SimResult`.

:func:`twmr.simulate` makes one. This module holds the data and what is
computed from it alone (:meth:`SimResult.metrics`, :meth:`SimResult.columns`).
The methods that write, read, plot or animate a result are thin: their work is
done in the layers above (:mod:`twmr.result_io`, :mod:`twmr.log`,
:mod:`twmr.plotting`, :mod:`twmr.animation`), through the hooks declared at
the end of this module (see :mod:`twmr._hooks`).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._hooks import Hook
from twmr._rust import core as _core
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
    shaping : dict or None
        What command shaping did (``reason``: ``"feasible"``, ``"step"``,
        ``"acceleration"``, ``"speed"`` or ``"speed_jump"``; ``applied``;
        ``accel_limit`` (m/s^2) and ``speed_limit`` (m/s); the raw command's
        ``peak_accel`` and ``peak_speed``; ``delay``, how much later the shaped
        command arrives (s)). ``command`` holds the command as followed.
        ``None`` for results saved before shaping existed.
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
    shaping: dict[str, Any] | None = None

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
        per signal of :data:`COLUMNS`; ``df.attrs`` holds the metrics
        (:func:`twmr.result_io.to_pandas`).

        Raises
        ------
        ImportError
            pandas is missing (a dependency of twmr: ``pip install pandas``).
        """
        return to_pandas_hook(self)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the log as CSV: a header row of the names of :data:`COLUMNS`
        (SI units, angles in rad), then one row per tick at full precision;
        returns the path (:func:`twmr.result_io.to_csv`)."""
        return to_csv_hook(self, path)

    def to_log(self, path: str | os.PathLike[str], **options: Any) -> Path:
        """Write the run as a robot log (``docs/log_format.md``): what the
        controller measured, the applied torques, the command and the
        metadata :func:`twmr.replay` needs to repeat the run exactly. Options:
        ``truth`` (add the true state), ``raw`` (encoder counts and gyro).
        See :func:`twmr.log.write_log`."""
        return to_log_hook(self, path, **options)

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
        return plot_hook(self, signals, ax=ax, **kwargs)

    def plot_path(self, ax: Any = None, **kwargs: Any) -> Any:
        """Plot the planar path ``(x, y)`` of the axle centre against the
        command's (turning commands, :meth:`twmr.Samples.from_path`). Returns
        the matplotlib figure. See :func:`twmr.plotting.plot_path`."""
        return plot_path_hook(self, ax=ax, **kwargs)

    def animate(self, path: str | os.PathLike[str], *others: SimResult, **kwargs: Any) -> Path:
        """Write a GIF or MP4 of the run (and of ``others`` side by side):
        the robot from the side, its path from above when it turns. Returns
        the path. Options: :func:`twmr.animation.animate`."""
        return animate_hook([self, *others], path, **kwargs)

    # ------------------------------------------------------------ keep

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as a compressed ``.npz``: every array exactly, the scenario
        (as a scenario file, with the controller, its options and model), the
        metrics and the twmr version. :meth:`load` reads it back
        (:func:`twmr.result_io.save`)."""
        return save_hook(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a result written by :meth:`save` (:func:`twmr.result_io.load`).

        The file is treated as untrusted: its members, their declared sizes,
        dtypes and shapes and the stored metadata are checked before anything
        large is read, and at most :data:`twmr.result_io.MAX_LOAD_BYTES` are
        decompressed.

        Raises
        ------
        twmr.exceptions.ConfigError
            Not a file that :meth:`save` wrote, unreadable, corrupt, or too
            large; no other exception escapes for a bad file.
        """
        return load_hook(cls, path)


# The methods whose work is done in a higher layer (see twmr._hooks).
save_hook: Hook[[SimResult, str | os.PathLike[str]], Path] = Hook(
    "SimResult.save", "twmr.result_io"
)
load_hook: Hook[[type[SimResult], str | os.PathLike[str]], SimResult] = Hook(
    "SimResult.load", "twmr.result_io"
)
to_csv_hook: Hook[[SimResult, str | os.PathLike[str]], Path] = Hook(
    "SimResult.to_csv", "twmr.result_io"
)
to_pandas_hook: Hook[[SimResult], Any] = Hook("SimResult.to_pandas", "twmr.result_io")
to_log_hook: Hook[..., Path] = Hook("SimResult.to_log", "twmr.log")
plot_hook: Hook[..., Any] = Hook("SimResult.plot", "twmr.plotting")
plot_path_hook: Hook[..., Any] = Hook("SimResult.plot_path", "twmr.plotting")
animate_hook: Hook[..., Path] = Hook("SimResult.animate", "twmr.animation")
