"""The controller facades: :class:`PfcController` and :class:`CascadeController`.

:class:`PfcController` is the paper's proposed method (Fig. 2), and
:class:`CascadeController` the conventional cascade PI/PD (Fig. 6); the
stronger baselines are in :mod:`twmr.baselines` and every kind is registered
once in :mod:`twmr.kinds`. A controller can be stepped from Python
(:meth:`~PfcController.reset`, :meth:`~PfcController.tick`) against any
plant, or run by :func:`twmr.simulate` entirely in Rust.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._rust import core as _core
from twmr.commands import Command
from twmr.exceptions import InputTypeError
from twmr.params import RobotParams


def _plain(v: Any) -> Any:
    """An option value in its canonical form: numpy scalars as Python scalars,
    arrays, lists and tuples as tuples, mappings with plain values."""
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.ndarray) and v.ndim == 0:
        return _plain(v.item())  # a 0-d array: its value (the binding checks its kind)
    if isinstance(v, np.ndarray):
        return tuple(_plain(x) for x in v.tolist())
    if isinstance(v, (list, tuple)):
        return tuple(_plain(x) for x in v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def _default_model() -> RobotParams:
    # What the controller believes a priori: the reference robot without the
    # load (the load is what the observers must find).
    return RobotParams(load_mass=0.0)


class _Controller(_core.Controller):
    _kind = ""
    _model: RobotParams
    _options: dict[str, Any]
    _explicit_model: bool

    def __new__(cls, model: RobotParams | None = None, **options: Any) -> _Controller:
        explicit = model is not None
        if explicit and not isinstance(model, RobotParams):
            raise InputTypeError(
                f"{cls.__name__} `model` must be a twmr.RobotParams, got {type(model).__name__}"
                + (" (RobotParams(**d) makes one of a dict)" if isinstance(model, dict) else "")
            )
        model = _default_model() if model is None else model
        options = {k: _plain(v) for k, v in options.items()}
        obj = super().__new__(cls, cls._kind, model, options)
        obj._model = model
        obj._options = options
        obj._explicit_model = explicit
        return obj

    def __init__(self, model: RobotParams | None = None, **options: Any) -> None:
        pass

    @property
    def model(self) -> RobotParams:
        """The robot the controller believes (a priori)."""
        return self._model

    @property
    def options(self) -> dict[str, Any]:
        """The options given at construction (the rest are defaults), as plain
        Python values: numpy scalars become ``float``/``int``/``bool`` and
        sequences tuples, so they print, save and compare as given."""
        return dict(self._options)

    def reset(  # type: ignore[override]
        self, command: Command, initial_state: npt.ArrayLike | None = None
    ) -> None:
        """Start following ``command`` from ``initial_state`` (default: balanced
        at rest for the controller's model)."""
        if not isinstance(command, Command):
            raise InputTypeError(
                "`command` must be a twmr command (Hold, Step, Trapezoid, Samples), got "
                f"{type(command).__name__}"
            )
        if initial_state is None:
            from twmr.plant import Plant

            initial_state, _ = Plant(self._model).equilibrium()
        super().reset(command.to_dict(), initial_state)

    @property
    def explicit_model(self) -> bool:
        """Whether the controller was given its model. One that was not
        believes the reference robot without its load when stepped by hand,
        and the scenario's robot without its load in :func:`simulate`."""
        return self._explicit_model

    def for_robot(self, params: RobotParams) -> _Controller:
        """The controller :func:`simulate` runs on a scenario of the robot
        ``params``: this one if its model was given, else a copy with the
        same options believing ``params`` without its load (the load is what
        the observers find)."""
        if self._explicit_model:
            return self
        return type(self)(params.replace(load_mass=0.0), **self._options)

    def __repr__(self) -> str:
        parts = [f"{k}={v!r}" for k, v in self._options.items()]
        default = _default_model().to_dict()
        belief = {k: v for k, v in self._model.to_dict().items() if v != default[k]}
        if belief:
            # The belief is part of what the controller is: show where it
            # differs from the reference robot without its load.
            fields = ", ".join(f"{k}={v!r}" for k, v in {"load_mass": 0.0, **belief}.items())
            parts.append(f"model=RobotParams({fields})")
        return f"{type(self).__name__}({', '.join(parts)})"


class PfcController(_Controller):
    """The proposed method: SPADO + PFC + torque constraint conditions + RTOB,
    with the arm (47) and yaw (48) DOB + PD.

    Parameters
    ----------
    model : RobotParams, optional
        The robot the controller believes. Default: the reference robot with
        ``load_mass=0`` (the load is left for the observers to find).
    preset : {"default", "paper", "offset_free", "ideal"}
        ``"default"``: the robot-ready defaults (``docs/defaults.md``, the
        study that chose them): the offset-free design (integral action by the
        disturbance state, ``t_clrt=0.6``) with slip detection and traction
        control (``slip_speed=0.3``, ``slip_traction=0.3``) and the fused
        speed on the force model
        (``speed_estimate="fused"``, ``acceleration_model="force"``), which
        keep it balancing and tracking on encoder odometry, quantized encoders,
        a noisy biased gyro or its raw IMU, and a slipping floor.
        ``"paper"``: the method exactly as printed, every term beyond the
        paper off: n_h = 3, n_B = 3, T_CLRT = 0.2 s, no preview and no E_M in
        (32), E_M with the printed sign of (24), B3 of (45) without margin,
        condition (40), the RTOB (41)-(42) without the inertia-rate term and
        (43) unguarded (``a1_guard=0``), a1 and b1 into the model every tick
        (43)-(44), no load read from the initial posture, the printed
        ``-b1/a1`` of (49) and the printed observer gain ``g``. Kept, because
        the paper is silent: the realigned internal model and the safety
        guards of the load estimate (see ``load_estimation``).
        ``"offset_free"``: the default's design with the sensing options for
        exact measurements (no slip detection, the encoders' speed).
        ``"ideal"``: the defaults before the robot-ready ones, for exact
        measurements: no integral action, ``t_clrt=0.4``; the PFC of the paper
        reproduction (Figs. 7-10, ``docs/reproduction.md``). Options given
        with a preset override it.
    n_h, n_b, t_clrt : int, int, float
        Coincidence points (30), basis functions (27), closed-loop response
        time (29) (s). Default 2, 3, 0.6 (0.4 with ``preset="ideal"``).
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
    e_m_sign : {"consistent", "paper_24"}
        The sign of b1 in E_M (24): ``-Ts b1/den`` (default; the balanced lean
        ``b1/a1`` is then an equilibrium of the model) or the printed
        ``+Ts b1/den``. Acts where E_M does, i.e. with ``affine`` on.
    offset_free : {"off", "disturbance", "disturbance_at_rest", "position_integral"}
        Integral action, not in the paper. ``"off"``: none, as in the paper
        (``preset="ideal"``). ``"disturbance"`` (default): the one-step
        prediction error of the
        internal model's ``d_dot`` row, filtered with ``offset_time_constant``
        (s, default 2), is added to E_M (24) in the prediction and moves the
        pitch command (49) to the lean at which the corrected model is at
        rest, so a wrong model leaves no steady position error.
        ``"disturbance_at_rest"``: updated only while the command is at rest;
        ``"position_integral"``: the same state integrated from the position
        error (both worse on the robustness map, ``docs/comparison.md``).
    offset_time_constant : float
        Time constant of ``offset_free`` (s, > 0).
    pitch_command : {"balanced", "paper_49"}
        The pitch command (49): ``den/a1 d''cmd + b1/a1`` (default, the lean
        that balances the load) or the printed ``- b1/a1``.
    observer_gain : {"exact", "printed"}
        The rate gain of every observer (SPADO (17), RTOB (41)-(42), the DOBs
        of (47)-(48)): ``(1 - exp(-g Ts))/Ts`` (default, exact for a held
        input) or the printed cut-off ``g`` (a bias of about ``g Ts/2`` of the
        inertial force while accelerating).
    load_estimation : {"latch_at_start", "continuous", "off"}
        How the RTOB's estimates (43)-(44) reach the model; with
        ``"continuous"``, ``load_update_period`` (ticks) and ``update_inertias``.
        Guards, not in the paper: with ``"continuous"`` an RTOB update is
        accepted only when its a1 is finite and > 0 (a1 (25) is positive for
        every robot, and (21), (49) divide by it); every load belief is
        clamped to 0-100 kg (a transient of (44) can imply any mass); and b1
        enters the model at the horizontal arm, ``psi = pi/2`` (the posture
        the arm loop (47) holds), not at the measured arm angle.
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
    acceleration_bias_time_constant
        An acceleration-bias state of the speed estimate (s; default 0.2,
        ``inf`` for none): a constant error of the acceleration model (wheel
        friction the model does not know) leaves no speed bias.
    slip_speed, speed_estimate, acceleration_model, traction_limit
        Sensing and traction, not in the paper (``docs/faults.md``): slip
        detection's speed gap (m/s; default 0.3, ``inf`` for none), where
        ``d'`` comes from (``"fused"``, default: the encoders' speed below
        ``1/slip_time_constant``, the model's acceleration integrated above
        it; ``"encoders"``: as measured), the model of the axle's acceleration
        the monitor integrates (``"force"``, default: the ``d`` row with the
        applied force and the believed axle friction, unbiased by an unknown
        load at rest; ``"balance"``: the linearized balance, the
        exact-measurement presets'), and a traction
        bound ``mu_hat`` on the force
        limit (37) (default ``inf``: none).
    slip_force_factor, slip_traction, slip_time_constant, max_slip_time, slip_onset_time
        Traction control while a slip lasts: the factor on the wheel force
        (0.5), a bound on it by a friction coefficient times the believed
        weight (``slip_traction``, default 0.3 for the PFC and 0.5 for the LQR
        and the MPC, ``inf``: the factor alone), the
        time constant of the speed estimate's pull to the encoders (s, default
        0.1; 0.2 with ``preset="ideal"``), the
        longest slip (s), and the onset rule's time constant (s).
    pitch_rate_time_constant
        The fused pitch rate the law acts on (s, >= 0): the gyro below
        ``1/T``, the last tick's pitch acceleration integrated above it (no
        lag); 0 (the default of the PFC, the cascade and the LQR; the MPC's is
        0.01 s): the gyro as measured.
    attitude_time_constant, gyro_bias_time_constant, attitude_compensation
        The attitude estimator of a tick given raw IMU channels
        (``tick(t, encoders, imu)``, or a scenario's ``[sensors.imu]``):
        the complementary filter's crossover (s, default 2), its gyro-bias
        state's time constant (s, default 5; ``inf``: none), and whether the
        accelerometer is compensated for the robot's own acceleration
        (default on).
    accel_time_constant, imu_height
        The time constant of that acceleration estimate's derivatives (s,
        default 0.02) and the accelerometer's height along the body axis (m,
        default 0).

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
    preset : {"paper", "tuned"}
        ``"paper"`` (the default): Fig. 6 with Table II as printed; its
        position loop has no phase margin on this robot model and
        limit-cycles. ``"tuned"``: the same structure with gains designed for
        the model (phase margin 42 deg), ``feedforward`` and
        ``limit_reference`` on (docs/shaping.md, "The cascade"). Applied
        first: options given with it override it.
    kpp, kdp, kpt, kit : float
        Table II gains: pitch PD (100 /s^2, 20 /s), position PI (0.5 /s^2, 0.065).
    lead_alpha, lead_t1 : float
        Phase lead ``(1 + alpha T1 s) / (1 + T1 s)``: 2.04 and 1.75 s.
    limit_reference : bool
        Clamp ``d''^ref`` to shaping's acceleration limit and hold the
        integral while clamped (default off).
    feedforward : bool
        Add the command's ``d''^cmd`` to ``d''^ref`` (default off; not in
        the paper).
    **options
        The shared options of :class:`PfcController` (observers, arm and yaw
        loops, load estimation).
    """

    _kind = "cascade"
