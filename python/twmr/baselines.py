"""Stronger baselines than the paper's cascade PI/PD.

Both use the PFC's own pitch-translation model (the internal model (21)-(24)
in continuous time, extended by the integral of the position error), the same
SPADO turning the pitch acceleration into ``f_d`` (16), the same load
estimation, the same ``f_d`` limit (37) and the same arm and yaw loops, so a
comparison with :class:`~twmr.PfcController` differs only in the law that
computes the pitch acceleration:

- :class:`LqrController`: discrete LQR (Riccati equation at the controller
  period) with integral action; the input saturated to the force limit, the
  integral frozen while saturated.
- :class:`MpcController`: the same cost over a finite horizon of blocks with
  the force limit as a hard constraint and the command previewed, a condensed
  box-constrained QP solved at every tick by twmr's dense active-set solver
  (allocation-free; Clarabel as ``solver="clarabel"``); the terminal cost is
  the Riccati solution.

See ``docs/comparison.md`` for the measured comparison.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from twmr._rust import core as _core
from twmr.controllers import _Controller
from twmr.exceptions import InputError
from twmr.result import SimResult

__all__ = ["LqrController", "MpcController", "tick_times"]


class LqrController(_Controller):
    """Discrete LQR with integral action and SPADO.

    The law is ``u = -K e`` on ``e = [d - d^cmd, theta_p - theta_p^cmd,
    d' - d'^cmd, theta_p', z]`` (``theta_p^cmd`` of (49), ``z`` the integral of
    the position error), ``u`` the pitch acceleration (rad/s^2).

    Parameters
    ----------
    model : RobotParams, optional
        As for :class:`~twmr.PfcController` (default: the reference robot
        without the load).
    q_position, q_pitch, q_velocity, q_pitch_rate, q_integral, r : float
        The per-tick cost ``e' diag(q) e + r u^2``. Default 1000, 10, 10, 1, 100,
        0.01.
    b3, b3_scale : str, float
        ``B3`` of the model, as for the PFC; default ``"linearized"`` and 1.
    preset : {"default", "ideal"}
        ``"default"``: the robot-ready defaults (``docs/defaults.md``): the
        inversion reference with the sensing options of
        :class:`~twmr.PfcController`'s default (slip detection, the fused
        speed on the force model), but ``slip_traction=0.5``. ``"ideal"``: the
        defaults before them, for
        exact measurements (the balanced reference, no slip detection, the
        encoders' speed). Options given with a preset override it.
    reference : {"balanced", "inversion"}
        The state reference: ``"balanced"`` as above with ``u^ref = 0``;
        ``"inversion"`` (default) the model's stable inversion of the
        command previewed over ``6 / omega_0`` (``theta_p^ref`` the lean (49)
        smoothed by ``(omega_0/2) exp(-omega_0 |s|)``, with its rate and
        ``u^ref = theta_p''^ref``; docs/faults.md, "The LQR's reference").
    **options
        The shared options of :class:`~twmr.PfcController` (observers, arm and
        yaw loops, load estimation, ``ts``).
    """

    _kind = "lqr"

    def design(self) -> dict[str, Any]:
        """The gain ``k``, the Riccati solution ``riccati`` and the discrete
        model ``a`` (5x5), ``b``, ``e``, ``dt`` it was designed for."""
        d = self.baseline_design()
        assert d is not None
        return d

    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of ``A - B K`` on its own model (per tick)."""
        d = self.design()
        return np.linalg.eigvals(d["a"] - np.outer(d["b"], d["k"]))


class MpcController(_Controller):
    """Constrained linear MPC with integral action and SPADO (box-constrained QP).

    Parameters
    ----------
    model : RobotParams, optional
        As for :class:`~twmr.PfcController`.
    preset : {"default", "ideal"}
        ``"default"``: the robot-ready defaults (``docs/defaults.md``), with
        the sensing options of :class:`~twmr.PfcController`'s default (but
        ``slip_traction=0.5``) and the
        fused pitch rate ``pitch_rate_time_constant=0.01`` (the gyro below
        100 rad/s, the MPC's own pitch acceleration integrated above it: its
        torque noise on a robot's sensors about a sixth).
        ``"ideal"``: the defaults before them, for exact measurements.
    horizon, block : int
        Blocks in the horizon (the QP's variables) and ticks per block: the
        input is held for a block. Default 12 blocks of 40 ticks (0.48 s).
    q_position, q_pitch, q_velocity, q_pitch_rate, q_integral, r : float
        The LQR's per-tick cost (scaled by ``block`` per block); the terminal
        cost is the blocked model's Riccati solution.
    solver : str
        ``"active_set"`` (default): twmr's dense active-set QP solver, the
        unconstrained step first, warm-started, allocation-free;
        ``"clarabel"``: Clarabel (interior point), the same QP, about 100
        times slower.
    max_iter : int
        Iterations per solve (default 50): active-set iterations, or
        Clarabel's interior-point iterations. A failed solve falls back to
        the LQR law (counted in ``design()["solver_failures"]``).
    b3, b3_scale, **options
        As for :class:`LqrController`.
    """

    _kind = "mpc"

    def design(self) -> dict[str, Any]:
        """The blocked prediction model (``a``, ``b``, ``e``, ``dt``),
        ``horizon``, ``block``, ``solver_failures`` since reset and
        ``last_iterations``."""
        d = self.baseline_design()
        assert d is not None
        return d


def tick_times(controller: _Controller, result: SimResult) -> np.ndarray:
    """Wall-clock time (ns) of each tick of ``controller`` replaying the run
    ``result`` (its measured states and times; the controller is
    deterministic, so it repeats the run's computations exactly). Timed in
    Rust around ``Controller::tick``, without the Python call overhead.

    Raises
    ------
    twmr.exceptions.InputError
        ``result`` has no ticks.
    """
    if len(result.t) == 0:
        raise InputError("`result` has no ticks")
    states = np.ascontiguousarray(result.state, dtype=np.float64)
    t = np.ascontiguousarray(result.t, dtype=np.float64)
    return _core.time_ticks(controller, result.scenario.command.to_dict(), t, states)
