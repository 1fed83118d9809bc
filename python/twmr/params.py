"""Robot parameters: :class:`RobotParams`.

Defaults are the reference robot of docs/model.md (section 4); the paper
publishes no numbers. Validation happens in the Rust core at construction, so
an invalid set raises :class:`twmr.exceptions.ParameterError` naming the field.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from twmr._checks import check_toml, read_text, user_path
from twmr._rust import core as _core
from twmr.exceptions import InputTypeError, TwmrError

_D: dict[str, Any] = _core.default_params()

Vec3 = tuple[float, float, float]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RobotParams:
    """Physical parameters of the two-wheeled robot with an arm (SI units).

    Construct with keywords; every field defaults to the reference robot.
    The paper's symbol (Table I) is given for each field.

    Parameters
    ----------
    gravity : float
        g, gravitational acceleration (m/s^2).
    wheel_radius : float
        R_w, wheel radius (m).
    tread : float
        L_t, distance between the wheels' contact points (m).
    wheel_mass : float
        m_w, mass of each wheel (kg).
    wheel_spin_inertia : float
        I_ws, spin inertia of each wheel about its axle (kg m^2).
    wheel_diametral_inertia : float
        I_wd, diametral inertia of each wheel (kg m^2).
    body_mass : float
        m_b, body mass (kg).
    body_com_height : float
        l_p, axle to body centre of gravity (m).
    body_inertia : tuple of 3 floats
        (I_bx, I_by, I_bz), body principal inertias at its CoG about the roll,
        pitch and yaw axes of the body (kg m^2).
    arm_joint_height : float
        L_p, axle to arm joint (m).
    arm_mass : float
        m_a, arm mass (kg).
    arm_com_length : float
        l_a, arm joint to arm CoG (m).
    arm_inertia : tuple of 3 floats
        (I_ax, I_ay, I_az), arm principal inertias at its CoG (kg m^2).
    load_mass : float
        m_l, load mass, a point mass on the arm (kg). Default 3 kg, the paper
        scenario's load.
    load_distance : float
        l_l, arm joint to load (m).
    wheel_gear_ratio : float
        n_w, wheel motor gear ratio.
    arm_gear_ratio : float
        n_a, arm motor gear ratio.
    wheel_rotor_inertia : float
        J_mw, wheel motor rotor inertia, motor side; n_w^2 J_mw at the wheel (kg m^2).
    arm_rotor_inertia : float
        J_ma, arm motor rotor inertia, motor side; n_a^2 J_ma at the joint (kg m^2).
    wheel_torque_limit : float
        tau_limit, wheel motor torque limit, motor side (N m; Table II: 1.25).
    arm_torque_limit : float
        Arm motor torque limit, motor side (N m).
    wheel_viscous_friction : float
        b_w, viscous friction at each wheel axle (N m s/rad).
    wheel_coulomb_friction : float
        c_w, Coulomb friction at each wheel axle (N m).
    arm_viscous_friction : float
        b_a, viscous friction at the arm joint (N m s/rad).
    arm_coulomb_friction : float
        c_a, Coulomb friction at the arm joint (N m).
    friction_smoothing_velocity : float
        omega_c: Coulomb friction is ``c * tanh(omega / omega_c)`` (rad/s), at
        least 1e-9. Not in the paper; a smooth sign keeps fixed-step
        integration accurate.
    allow_implausible : bool
        Skip the plausibility check (default False). Besides each field's
        range, the parameters must describe rigid bodies that can exist: the
        body's and the arm's principal inertias satisfy the triangle
        inequality (each at most the sum of the other two), and so does the
        wheel (``wheel_spin_inertia <= 2 * wheel_diametral_inertia``), whose
        spin inertia is also at most its mass at the rim
        (``wheel_mass * wheel_radius**2``). Set it to study such robots
        anyway; it is not a parameter (``to_dict`` leaves it out, ``==``
        ignores it) and scenario files take it in ``[robot]``.

    Raises
    ------
    twmr.exceptions.ParameterError
        A value is out of its physical range, or the set is implausible (the
        message names the field).
    twmr.exceptions.InputTypeError
        A value is not a number (or not three numbers for the inertias).

    Examples
    --------
    >>> import twmr
    >>> p = twmr.RobotParams(load_mass=0.0)
    >>> p.replace(load_mass=1.5).load_mass
    1.5
    """

    gravity: float = _D["gravity"]
    wheel_radius: float = _D["wheel_radius"]
    tread: float = _D["tread"]
    wheel_mass: float = _D["wheel_mass"]
    wheel_spin_inertia: float = _D["wheel_spin_inertia"]
    wheel_diametral_inertia: float = _D["wheel_diametral_inertia"]
    body_mass: float = _D["body_mass"]
    body_com_height: float = _D["body_com_height"]
    body_inertia: Vec3 = _D["body_inertia"]
    arm_joint_height: float = _D["arm_joint_height"]
    arm_mass: float = _D["arm_mass"]
    arm_com_length: float = _D["arm_com_length"]
    arm_inertia: Vec3 = _D["arm_inertia"]
    load_mass: float = _D["load_mass"]
    load_distance: float = _D["load_distance"]
    wheel_gear_ratio: float = _D["wheel_gear_ratio"]
    arm_gear_ratio: float = _D["arm_gear_ratio"]
    wheel_rotor_inertia: float = _D["wheel_rotor_inertia"]
    arm_rotor_inertia: float = _D["arm_rotor_inertia"]
    wheel_torque_limit: float = _D["wheel_torque_limit"]
    arm_torque_limit: float = _D["arm_torque_limit"]
    wheel_viscous_friction: float = _D["wheel_viscous_friction"]
    wheel_coulomb_friction: float = _D["wheel_coulomb_friction"]
    arm_viscous_friction: float = _D["arm_viscous_friction"]
    arm_coulomb_friction: float = _D["arm_coulomb_friction"]
    friction_smoothing_velocity: float = _D["friction_smoothing_velocity"]
    allow_implausible: bool = dataclasses.field(default=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        # The core validates every field and returns them normalised to floats
        # (and inertia triples to tuples), so what is stored is what it checked.
        for name, value in _core.validate_params(self).items():
            object.__setattr__(self, name, value)
        if not isinstance(self.allow_implausible, bool):
            raise _core.InputTypeError(
                "RobotParams `allow_implausible` must be True or False, "
                f"got {type(self.allow_implausible).__name__}"
            )
        if not self.allow_implausible:
            _core.check_physical(self)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain ``dict`` (inertias as tuples); without
        ``allow_implausible``, which is a check, not a parameter."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name != "allow_implausible"
        }

    def replace(self, **changes: Any) -> RobotParams:
        """A copy with some fields changed (validated again).

        Raises
        ------
        twmr.exceptions.ParameterError
            An unknown field name or an out-of-range value.
        """
        unknown = sorted(set(changes) - set(_D) - {"allow_implausible"})
        if unknown:
            raise _core.ParameterError(f"unknown parameter(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def to_toml(self) -> str:
        """TOML text with one ``name = value`` line per field (symbol and unit
        as comments). :meth:`from_toml` reads it back exactly."""
        text: str = _core.params_to_toml(self)
        return text

    @classmethod
    def from_toml(
        cls, source: str | os.PathLike[str], *, allow_implausible: bool = False
    ) -> RobotParams:
        """Read parameters from a TOML file or TOML text.

        Parameters
        ----------
        source : str or path-like
            A path (``os.PathLike``, or a ``str`` with no ``=`` and no newline)
            or the TOML text itself. Keys sit at the top level or under
            ``[robot]``; missing keys keep the reference robot's values.
        allow_implausible : bool
            As for the constructor: skip the plausibility check.

        Raises
        ------
        twmr.exceptions.ConfigError
            Unreadable file, TOML syntax error, unknown key or wrong type; the
            message names the file and the key.
        twmr.exceptions.ParameterError
            A value out of range.
        """
        if not isinstance(source, (str, os.PathLike)):
            raise InputTypeError(
                f"RobotParams.from_toml: expected a path or TOML text, got {type(source).__name__}"
            )
        if isinstance(source, os.PathLike) or ("=" not in source and "\n" not in source):
            path = user_path(source, "parameters")
            text = read_text(path, "parameters")
            check_toml(text, str(path))
            try:
                values = _core.params_from_toml(text)
                return cls(**values, allow_implausible=allow_implausible)
            except TwmrError as e:
                # Every mistake of a file names the file (and the key).
                raise type(e)(f"{path}: {e}") from None
        check_toml(source, "parameters")
        values = _core.params_from_toml(source)
        return cls(**values, allow_implausible=allow_implausible)

    @staticmethod
    def symbols() -> list[tuple[str, str, str]]:
        """``(name, paper symbol, unit)`` for every field."""
        return [(n, s, u) for n, s, u, _, _ in _core.param_fields()]
