"""Replay a log through a controller: :func:`replay`.

A fresh controller is reset to the log's command and reset state and then
ticked on the logged measurements at the logged times; what it commands sits
beside the torques the robot applied. The controllers are deterministic and
their tick depends only on the time and the measurement, so a log that twmr
wrote of its own closed loop (:meth:`twmr.SimResult.to_log`: it carries the
measured channels, the command and the reset state) replays bit-identically
with the same controller. Where the run clamped the torques afterwards (an
:class:`twmr.ActuatorLimit` event) the commanded torque differs from the
applied one, as it should.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr.commands import Command, Hold, Samples
from twmr.exceptions import ConfigError, InputError, InputTypeError
from twmr.log import IMU_CHANNELS, TORQUE, Log, as_log

F64 = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True, eq=False)
class Replay:
    """The torques a controller commands on a log, beside the logged ones.

    Attributes
    ----------
    t : ndarray (N,)
        Tick times (s).
    tau_logged, tau_replayed : ndarray (N, 3)
        The applied torques of the log and those the controller commands (N m).
    controller : str
        The controller's repr.
    command : Command
        The command it was reset to.
    """

    t: F64
    tau_logged: F64
    tau_replayed: F64
    controller: str
    command: Any

    @property
    def difference(self) -> F64:
        """``tau_replayed - tau_logged`` (N m)."""
        d: F64 = self.tau_replayed - self.tau_logged
        return d

    def identical(self) -> bool:
        """Whether every replayed torque equals the logged one bit for bit."""
        return bool(
            np.array_equal(self.tau_replayed.view(np.uint64), self.tau_logged.view(np.uint64))
        )

    def max_abs_difference(self) -> F64:
        """The largest ``|difference|`` per motor (N m)."""
        m: F64 = np.max(np.abs(self.difference), axis=0)
        return m

    def rms_difference(self) -> F64:
        """The RMS difference per motor (N m)."""
        r: F64 = np.sqrt(np.mean(self.difference**2, axis=0))
        return r

    def columns(self) -> dict[str, F64]:
        """``t``, the logged ``tau_*`` and the replayed ``tau_*_replay``."""
        out = {"t": self.t}
        for i, n in enumerate(TORQUE):
            out[n] = self.tau_logged[:, i]
            out[f"{n}_replay"] = self.tau_replayed[:, i]
        return out

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`columns` as CSV (full precision); returns the path."""
        p = Path(path)
        cols = self.columns()
        try:
            with p.open("w", encoding="utf-8", newline="") as f:
                f.write(",".join(cols) + "\n")
                np.savetxt(f, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g")
        except OSError as e:
            raise ConfigError(f"{p}: cannot write the replay: {e.strerror}") from None
        return p

    def __repr__(self) -> str:
        same = (
            "bit-identical"
            if self.identical()
            else (
                "max |difference| "
                + ", ".join(f"{v:.3g}" for v in self.max_abs_difference())
                + " N m"
            )
        )
        return f"Replay({len(self.t)} ticks, {self.controller}: {same})"


def _command_of(log: Log, command: Command | None) -> Command:
    if command is not None:
        return command
    c = log.command()
    if c is not None:
        return c
    if "d_cmd" in log.extra:
        # No command in the metadata: the logged d_cmd, linearly
        # interpolated (the preview then sees the samples, not the plan).
        t, d = log.t, log.extra["d_cmd"]
        return Samples(t=tuple((t - t[0]).tolist()), d=tuple(d.tolist()), interpolation="linear")
    return Hold()


def replay(
    log: Log | str | os.PathLike[str],
    controller: Any,
    *,
    command: Command | None = None,
    reset_state: npt.ArrayLike | None = None,
) -> Replay:
    """Feed a log's measurements through a fresh copy of ``controller``.

    Parameters
    ----------
    log : Log or path
        The log (read with :func:`twmr.read_log` if a path).
    controller : PfcController, CascadeController, LqrController or MpcController
        The controller to replay; a fresh one with its model and options is
        used, the object passed is left as it is. One built without a model
        believes the log's robot without its load when the log names one (a
        simulated log), as :func:`twmr.simulate` does.
    command : Command, optional
        The command to reset it to. Default: the log's (metadata), else its
        ``d_cmd`` column linearly interpolated, else :class:`twmr.Hold`.
    reset_state : array-like of 8, optional
        Default: the log's ``reset_state`` (metadata), else its first row.

    Returns
    -------
    Replay

    Raises
    ------
    twmr.exceptions.InputError
        A log whose period differs from the controller's.
    twmr.exceptions.InputTypeError
        ``controller`` is not a twmr controller.
    """
    from twmr.controllers import _Controller

    lg = as_log(log)
    if not isinstance(controller, _Controller):
        raise InputTypeError(
            f"`controller` must be a twmr controller, got {type(controller).__name__}"
        )
    # As in twmr.simulate: a controller given no model believes the robot of a
    # simulated log, without its load (a real robot's log names none: then
    # the controller's own belief, the reference robot, is used).
    robot = lg.robot()
    base = controller if robot is None else controller.for_robot(robot)
    fresh = type(base)(base.model, **base.options)
    ts = fresh.ts
    if not abs(lg.period - ts) <= 1e-9 * ts:
        raise InputError(
            f"the log's period {lg.period:g} s differs from the controller's {ts:g} s "
            "(give the controller ts=...)"
        )
    cmd = _command_of(lg, command)
    x0 = lg.reset_state() if reset_state is None else np.asarray(reset_state, dtype=float)
    if x0.shape != (8,):
        raise InputError(f"`reset_state` must have 8 entries, got shape {x0.shape}")
    fresh.reset(cmd, x0)
    out = np.empty_like(lg.tau)
    tick = fresh.tick
    if all(c in lg.extra for c in ("d_wheels", "d_wheels_dot", *IMU_CHANNELS)):
        # A controller that estimated its pitch: the encoders' channels and
        # the raw IMU, as the run handed them to the tick.
        enc = lg.state.copy()
        enc[:, 0] = lg.extra["d_wheels"]
        enc[:, 4] = lg.extra["d_wheels_dot"]
        enc[:, 2] = np.nan
        imu = np.column_stack([lg.extra[c] for c in IMU_CHANNELS])
        for k, t in enumerate(lg.t.tolist()):
            out[k] = tick(t, enc[k], imu[k])
    else:
        for k, (t, x) in enumerate(zip(lg.t.tolist(), lg.state, strict=True)):
            out[k] = tick(t, x)
    return Replay(t=lg.t, tau_logged=lg.tau, tau_replayed=out, controller=repr(fresh), command=cmd)
