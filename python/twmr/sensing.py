"""Sensors as a robot has them, and wheels that can slip.

The scenario fields this module checks and hands to the Rust simulator
(:class:`twmr.Scenario` holds them; scenario files set them in ``[sensors]``
and ``[contact]``, see :mod:`twmr.config`):

- ``odometry``: ``d``, ``phi_v`` and their rates from the wheel angles
  relative to the body and the pitch (wheel-encoder odometry), so a wheel
  that slips corrupts them. With ``encoder_counts > 0`` this is always so.
- ``gyro_bias``: a constant pitch-rate gyro bias (rad/s).
- ``imu``: an :class:`Imu` instead of a measured pitch angle: its raw gyro
  and accelerometer channels, from which the controller estimates the pitch
  (the default), or the IMU chip's own angle.
- ``friction``: ``None`` (the default) for rolling without slip, the paper's
  model; a number ``mu`` for the slip contact model of
  ``twmr_core::slip`` (each wheel's spin free, regularized Coulomb traction
  ``|F| < mu N``, the normal load from the dynamics), with
  ``slip_velocity`` (m/s) its regularization.

:class:`Sensors` runs the same sensor model outside :func:`twmr.simulate`
(the MuJoCo check measures through it); :func:`twmr.sim.simulate_with_wheels`
also returns the slip model's wheel angles. See ``docs/mujoco.md``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._checks import number as _number
from twmr._rust import core as _core
from twmr.exceptions import InputError, InputTypeError
from twmr.params import RobotParams

F64 = npt.NDArray[np.float64]

DEFAULT_SLIP_VELOCITY = 0.1
"""The default regularization velocity of the slip model (m/s),
``twmr_core::slip::SlipContact::DEFAULT_SLIP_VELOCITY``."""


IMU_OUTPUTS = ("raw", "angle")
"""What an :class:`Imu` hands the controller (``twmr_core::sim::ImuOutput``)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Imu:
    """An IMU on the body: a pitch-rate gyro (the scenario's ``gyro_noise``
    and ``gyro_bias``) and a two-axis accelerometer.

    Parameters
    ----------
    output : {"raw", "angle"}
        ``"raw"`` (default): the controller is given the raw gyro and
        accelerometer channels and estimates the pitch itself, compensated for
        its own acceleration and with a gyro-bias state (its options
        ``attitude_time_constant``, ``gyro_bias_time_constant``,
        ``imu_height``, ...; ``twmr_core::attitude``). ``"angle"``: the pitch
        of the IMU chip's own filter, an uncompensated complementary filter
        ``est <- k (est + ts gyro) + (1 - k) tilt`` with ``k = T / (T + ts)``:
        an acceleration ``a`` tilts it by about ``-a / g`` and a gyro bias
        ``b`` leaves an error of about ``b T``.
    time_constant : float
        ``T`` (s) of the chip's filter, with ``output="angle"``: faster than
        it the integrated gyro dominates, slower the accelerometer.
    accel_noise : float
        Standard deviation of each accelerometer component (m/s^2).
    height : float
        Mounting height of the accelerometer on the body axis (m from the
        axle); it then also feels the body's swing.
    """

    time_constant: float = 0.5
    accel_noise: float = 0.0
    height: float = 0.0
    output: str = "raw"

    def __post_init__(self) -> None:
        tc = _number("Imu", "time_constant", self.time_constant)
        if tc <= 0:
            raise InputError(f"Imu `time_constant` must be > 0 s, got {tc!r}")
        object.__setattr__(self, "time_constant", tc)
        object.__setattr__(
            self, "accel_noise", _number("Imu", "accel_noise", self.accel_noise, minimum=0.0)
        )
        object.__setattr__(self, "height", _number("Imu", "height", self.height))
        if not isinstance(self.output, str):
            raise InputTypeError(f"Imu `output` must be a string, got {type(self.output).__name__}")
        if self.output not in IMU_OUTPUTS:
            raise InputError(
                f"Imu `output` must be one of {', '.join(IMU_OUTPUTS)}, got {self.output!r}"
            )

    def to_dict(self) -> dict[str, Any]:
        """The form the Rust simulator reads."""
        return {
            "time_constant": self.time_constant,
            "accel_noise": self.accel_noise,
            "height": self.height,
            "output": self.output,
        }


def check_scenario(sc: Any) -> None:
    """Check and normalize the fields of this module on a
    :class:`twmr.Scenario` (called from its ``__post_init__``)."""
    if sc.friction is not None:
        mu = _number("Scenario", "friction", sc.friction, minimum=0.0)
        object.__setattr__(sc, "friction", mu)
    vs = _number("Scenario", "slip_velocity", sc.slip_velocity)
    if vs <= 0:
        raise InputError(f"Scenario `slip_velocity` must be > 0 m/s, got {vs!r}")
    object.__setattr__(sc, "slip_velocity", vs)
    object.__setattr__(sc, "gyro_bias", _number("Scenario", "gyro_bias", sc.gyro_bias))
    if not isinstance(sc.odometry, (bool, np.bool_)):
        raise InputTypeError(f"Scenario `odometry` must be True or False, got {sc.odometry!r}")
    object.__setattr__(sc, "odometry", bool(sc.odometry))
    if sc.imu is not None and not isinstance(sc.imu, Imu):
        raise InputTypeError(
            f"Scenario `imu` must be a twmr.sensing.Imu or None, got {type(sc.imu).__name__}"
        )


def sensor_meta(sc: Any) -> dict[str, Any]:
    """This module's entries of a log's sensor description
    (:func:`twmr.log.result_log`), only those not at their default, so that
    the logs of runs without them are unchanged."""
    out: dict[str, Any] = {}
    if sc.odometry:
        out["odometry"] = True
    if sc.gyro_bias != 0.0:
        out["gyro_bias"] = sc.gyro_bias
    if sc.imu is not None:
        out["imu"] = sc.imu.to_dict()
    if sc.friction is not None:
        out["friction"] = sc.friction
        out["slip_velocity"] = sc.slip_velocity
    return out


def scenario_keys(sc: Any) -> dict[str, Any]:
    """The keys of this module in ``Scenario.to_dict()``."""
    return {
        "friction": sc.friction,
        "slip_velocity": sc.slip_velocity,
        "odometry": sc.odometry,
        "gyro_bias": sc.gyro_bias,
        "imu": sc.imu.to_dict() if sc.imu is not None else None,
    }


class Sensors:
    """The simulator's sensor model of a scenario, one :meth:`measure` per
    controller tick (the same code as in :func:`twmr.simulate`).

    Parameters
    ----------
    scenario : twmr.Scenario
        Its sensor fields (``encoder_counts``, ``gyro_noise``, ...,
        ``odometry``, ``gyro_bias``, ``imu``) and its robot are used.
    """

    def __init__(self, scenario: Any) -> None:
        self._inner = _core.Sensor(scenario.to_dict())

    def read(
        self, state: npt.ArrayLike, wheels: npt.ArrayLike, ts: float
    ) -> tuple[F64, F64 | None]:
        """What the controller is given: the measured state (8), and with an
        :class:`Imu` of ``output="raw"`` its sample ``[gyro, accel_x,
        accel_z]`` (rad/s, m/s^2; else ``None``), in which case the state
        holds the encoders' channels (``twmr_core::control::Controller::
        tick_imu``: the wheels' travel relative to the body, the pitch NaN).

        Parameters
        ----------
        state : array-like of 8
            The true state (the axle's true motion).
        wheels : array-like of 4
            The true wheel angles relative to the body and their rates
            ``[alpha_r, alpha_l, alpha_r', alpha_l']`` (rad, rad/s).
        ts : float
            The controller's period (s).
        """
        m, imu = self._inner.read(state, wheels, ts)
        return np.asarray(m, dtype=float), None if imu is None else np.asarray(imu, dtype=float)


def slip_state(params: RobotParams, state: npt.ArrayLike) -> F64:
    """The slip model's state (12) of a rolling state (8): ``[d, phi_v,
    theta_p, theta_a, alpha_r, alpha_l]`` and their rates, the wheels turning
    as rolling asks."""
    return np.asarray(_core.slip_state(params, state), dtype=float)


def slip_rollout(
    params: RobotParams,
    state: npt.ArrayLike,
    tau: npt.ArrayLike,
    dt: float,
    n_steps: int,
    *,
    friction: float,
    slip_velocity: float = DEFAULT_SLIP_VELOCITY,
    method: str = "rk4",
) -> F64:
    """Integrate the slip model with constant motor torques ``tau``; the
    states ``(n_steps + 1, 12)`` from the slip state ``state``."""
    return np.asarray(
        _core.slip_rollout(
            params,
            friction,
            state,
            tau,
            dt,
            n_steps,
            slip_velocity=slip_velocity,
            method=method,
        ),
        dtype=float,
    )


def rolling_wheels(params: RobotParams, state: npt.ArrayLike) -> F64:
    """The wheel angles relative to the body and their rates ``[alpha_r,
    alpha_l, alpha_r', alpha_l']`` of a rolling state (eq. 1-2),
    ``twmr_core::sim::rolling_wheels``."""
    x = np.asarray(state, dtype=float)
    r, h = params.wheel_radius, 0.5 * params.tread
    return np.array(
        [
            (x[0] + h * x[1]) / r - x[2],
            (x[0] - h * x[1]) / r - x[2],
            (x[4] + h * x[5]) / r - x[6],
            (x[4] - h * x[5]) / r - x[6],
        ]
    )


def slip_velocities(params: RobotParams, xs: npt.ArrayLike) -> F64:
    """Slip velocity of each contact point (m/s, right and left; n x 2) of
    slip states ``xs`` (n x 12): ``d' +/- (L_t / 2) phi_v' - R_w (alpha' +
    theta_p')``."""
    x = np.atleast_2d(np.asarray(xs, dtype=float))
    r, h = params.wheel_radius, 0.5 * params.tread
    sr = x[:, 6] + h * x[:, 7] - r * (x[:, 10] + x[:, 8])
    sl = x[:, 6] - h * x[:, 7] - r * (x[:, 11] + x[:, 8])
    return np.stack([sr, sl], axis=1)


SENSOR_KEYS = ("odometry", "gyro_bias", "imu")
"""The keys of this module in a scenario file's ``[sensors]`` table."""
IMU_KEYS = ("time_constant", "accel_noise", "height", "output")
CONTACT_KEYS = ("friction", "slip_velocity")
"""The keys of a scenario file's ``[contact]`` table."""


def from_toml(sensors: Any, contact: Any) -> dict[str, Any]:
    """The :class:`twmr.Scenario` fields of this module from a scenario
    file's ``[sensors]`` and ``[contact]`` readers (:mod:`twmr.config`):
    ``odometry``, ``gyro_bias``, a ``[sensors.imu]`` table (present: the
    pitch from an IMU), ``[contact] friction`` (absent: rolling contact)
    and ``slip_velocity``."""
    contact.only(list(CONTACT_KEYS))
    out: dict[str, Any] = {
        "odometry": sensors.boolean("odometry", False),
        "gyro_bias": sensors.number("gyro_bias", 0.0),
        "slip_velocity": contact.number("slip_velocity", DEFAULT_SLIP_VELOCITY, positive=True),
    }
    if contact.has("friction"):
        out["friction"] = contact.number("friction", minimum=0.0)
    if sensors.has("imu"):
        imu = sensors.table("imu")
        imu.only(list(IMU_KEYS))
        out["imu"] = Imu(
            time_constant=imu.number("time_constant", 0.5, positive=True),
            accel_noise=imu.number("accel_noise", 0.0, minimum=0.0),
            height=imu.number("height", 0.0),
            output=imu.string("output", "raw", IMU_OUTPUTS),
        )
    return out


def to_toml(sc: Any) -> tuple[dict[str, Any], dict[str, Any] | None, dict[str, Any] | None]:
    """The ``[sensors]`` keys, the ``[sensors.imu]`` table (or ``None``) and
    the ``[contact]`` table (or ``None`` for rolling contact) of a
    scenario, for :func:`twmr.config.dumps`."""
    sensors = {"odometry": sc.odometry, "gyro_bias": sc.gyro_bias}
    imu = sc.imu.to_dict() if sc.imu is not None else None
    contact = None
    if sc.friction is not None:
        contact = {"friction": sc.friction, "slip_velocity": sc.slip_velocity}
    return sensors, imu, contact
