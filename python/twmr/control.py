"""Controllers and the closed-loop simulator.

:class:`PfcController` is the paper's proposed method (Fig. 2), and
:class:`CascadeController` the conventional cascade PI/PD (Fig. 6). Both can be
stepped from Python (:meth:`~PfcController.reset`, :meth:`~PfcController.tick`)
against any plant, or run by :func:`simulate` entirely in Rust.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr import _core
from twmr.params import RobotParams
from twmr.scenario import Command, Scenario

F64 = npt.NDArray[np.float64]


def _default_model() -> RobotParams:
    # What the controller believes a priori: the reference robot without the
    # load (the load is what the observers must find).
    return RobotParams(load_mass=0.0)


class _Controller(_core.Controller):
    _kind = ""
    _model: RobotParams
    _options: dict[str, Any]

    def __new__(cls, model: RobotParams | None = None, **options: Any) -> _Controller:
        model = _default_model() if model is None else model
        obj = super().__new__(cls, cls._kind, model, options)
        obj._model = model
        obj._options = dict(options)
        return obj

    def __init__(self, model: RobotParams | None = None, **options: Any) -> None:
        pass

    @property
    def model(self) -> RobotParams:
        """The robot the controller believes (a priori)."""
        return self._model

    @property
    def options(self) -> dict[str, Any]:
        """The options given at construction (the rest are defaults)."""
        return dict(self._options)

    def reset(  # type: ignore[override]
        self, command: Command, initial_state: npt.ArrayLike | None = None
    ) -> None:
        """Start following ``command`` from ``initial_state`` (default: balanced
        at rest for the controller's model)."""
        if initial_state is None:
            from twmr.plant import Plant

            initial_state, _ = Plant(self._model).equilibrium()
        super().reset(command.to_dict(), initial_state)

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self._options.items())
        return f"{type(self).__name__}({opts})"


class PfcController(_Controller):
    """The proposed method: SPADO + PFC + torque constraint conditions + RTOB,
    with the arm (47) and yaw (48) DOB + PD.

    Parameters
    ----------
    model : RobotParams, optional
        The robot the controller believes. Default: the reference robot with
        ``load_mass=0`` (the load is left for the observers to find).
    preset : {"default", "paper"}
        ``"paper"``: the method exactly as printed (n_h = 3, no preview, no
        E_M in (32), B3 of (45), condition (40), RTOB into the model every
        tick). Options given with it override it.
    n_h, n_b, t_clrt : int, int, float
        Coincidence points (30), basis functions (27), closed-loop response
        time (29) (s). Default 2, 3, 0.4.
    rounding : {"round", "floor", "ceil"}
        How the non-integer coincidence points (30) become ticks.
    preview : bool
        Use the future command at the coincidence points in (28) (default) or
        the current one as (32) does.
    affine : bool
        Include E_M (24) in the prediction (default) or drop it as (32) does.
    output_weights : (float, float)
        Weights of the position and pitch errors in (31).
    constraint : {"saturate", "paper_40", "relay_51"}
        Torque constraint conditions (38)-(40), (51).
    b3 : {"linearized", "paper_45"}
        B3 of the internal model: the linearized robot's ratio (default) or (45).
    load_estimation : {"latch_at_start", "continuous", "off"}
        How the RTOB's estimates (43)-(44) reach the model; with
        ``"continuous"``, ``load_update_period`` (ticks) and ``update_inertias``.
    load_from_initial_posture : bool
        Read the load from the balanced posture at reset.
    ts, spado_cutoff, rtob_cutoff_pitch, rtob_cutoff_arm, a1_guard
        Sampling period (s), observer cut-offs (rad/s), the guard of (43) on
        ``|sin theta_p|``.
    rtob_coriolis, rtob_friction, rtob_inertia_rate : bool
        RTOB model terms of (41)-(42): Coriolis, friction, and the rate of the
        inertia matrix ``(M' q')_i``, which makes the RTOB an exact momentum
        observer (default on; ``False`` gives (41)-(42) as printed, which is
        exact only for a constant ``M``).
    spado_m_n11, spado_m_n31, spado_m_n33 : float
        SPADO's nominal inertias (12), (16)-(17) given explicitly (default: the
        a priori model's at the nominal posture).
    realign : bool
        Realign the internal model to the measured state each tick (default) or
        run it independently (18).
    arm_kp, arm_kd, arm_cutoff, yaw_kp, yaw_kd, yaw_cutoff
        The DOB + PD loops (Table II).
    nominal_theta_p, nominal_theta_a
        Posture of the nominal inertias (12) (rad; default 0 and pi/2).

    Raises
    ------
    twmr.exceptions.ConfigError
        An unknown option or option value, or a PFC design without gains.
    """

    _kind = "pfc"

    @classmethod
    def paper(cls, model: RobotParams | None = None, **options: Any) -> PfcController:
        """The controller exactly as printed (see ``preset="paper"``)."""
        return cls(model, preset="paper", **options)

    def gains(self) -> dict[str, Any]:
        """The PFC gains in use: ``kx``, ``ky``, ``g``, ``u_aff``,
        ``coincidence_points``, ``alpha``, and the internal model ``a``, ``b``."""
        g = self.pfc_gains()
        assert g is not None
        return g


class CascadeController(_Controller):
    """The conventional method: cascade PI/PD with phase lead and SPADO (Fig. 6).

    Parameters
    ----------
    model : RobotParams, optional
        As for :class:`PfcController`.
    kpp, kdp, kpt, kit : float
        Table II gains: pitch PD (100 /s^2, 20 /s), position PI (0.5 /s^2, 0.065).
    lead_alpha, lead_t1 : float
        Phase lead ``(1 + alpha T1 s) / (1 + T1 s)``: 2.04 and 1.75 s.
    **options
        The shared options of :class:`PfcController` (observers, arm and yaw
        loops, load estimation).
    """

    _kind = "cascade"


@dataclasses.dataclass(frozen=True)
class SimResult:
    """The log of one closed-loop run, one row per controller tick.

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
        Applied motor torques (N m).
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
    """

    t: F64
    command: F64
    state: F64
    pose: F64
    tau: F64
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


def simulate(scenario: Scenario, controller: _Controller) -> SimResult:
    """Run ``scenario`` in closed loop with (a copy of) ``controller``.

    The whole run is in Rust with the GIL released: the plant at
    ``scenario.physics_dt`` (RK4 by default), the controller at its period
    with zero-order hold, logging every tick. The controller object you pass
    is not changed.

    Raises
    ------
    twmr.exceptions.InputError, twmr.exceptions.ConfigError
        An invalid scenario (the message names the field).
    """
    return _result(_core.simulate(scenario.to_dict(), controller), scenario, controller)


def _result(out: dict[str, Any], scenario: Scenario, controller: Any) -> SimResult:
    """A :class:`SimResult` from the simulator's dict of arrays."""
    return SimResult(
        t=out["t"],
        command=out["command"],
        state=out["state"],
        pose=out["pose"],
        tau=out["tau"],
        f_d=out["f_d"],
        u_pfc=out["u_pfc"],
        u_limited=out["u_limited"],
        estimates=out["estimates"],
        load_estimate=out["load_estimate"],
        fallen=bool(out["fallen"]),
        fall_time=out["fall_time"],
        status=dict(out["status"]),
        f_limit=float(out["f_limit"]),
        scenario=scenario,
        controller=repr(controller),
    )
