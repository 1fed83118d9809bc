"""Parameter identification from a log: :func:`identify`, the regressor, the
prior, the excitation experiment and the wheel-radius calibration.

The equation of motion ``M(q) q'' + C(q, q') + G(q) - F(q') = E tau``
(eq. 5-10, ``F`` the friction) is linear in 15 **base parameters**
(:data:`BASE`): the combinations of masses, lengths and inertias the model
actually contains, and the four friction coefficients::

    Y(q, q', q'') theta = E tau

:func:`regressor` is ``Y``, derived by hand from the plant's terms (twmr-core
``plant.rs``) and checked against the plant (``tests/test_identification.py``
to 1e-12 at random states and robots); :func:`base_parameters` maps a
:class:`~twmr.RobotParams` to ``theta``.

:func:`identify` builds a weighted least-squares problem from the filtered
equation of motion: the accelerations a Savitzky-Golay filter estimates from
the logged positions (see :func:`savgol`), the torques through the same
kernel (:func:`zoh_kernel`), and the velocity terms and friction along a
velocity that restores the torque chatter's ripple the filter averages away
(``_Filtered.fine_state``). Its estimate is then the **physical** robot
nearest the least squares and a :class:`Prior` (each field's deviation from
the prior over its stated uncertainty): a convex program over the links'
standard parameters with their pseudo-inertias positive semidefinite
(``_Physical``), so that the robot found is always a plausible
``RobotParams``, and the directions the log cannot see are the prior's. It
reports the standard errors, each parameter group's condition number, the
directions the log does not identify, one line per warning with the detail
in :meth:`Identification.report`. :func:`experiment_information` says the
same of an experiment before it is recorded, from a simulation of the
prior; :func:`calibrate_wheel_radius` finds the effective wheel radius from
an external position reference. The method and the measured accuracy are in
``docs/identification.md``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._checks import count as _count
from twmr._checks import number as _number
from twmr._checks import read_text, toml_loads, user_path
from twmr.commands import MAX_SAMPLES, Samples
from twmr.controllers import PfcController
from twmr.exceptions import ConfigError, InputError, InputTypeError, NumericalError, TwmrError
from twmr.log import Log, as_log, result_log
from twmr.params import RobotParams
from twmr.scenario import Scenario
from twmr.sim import simulate

F64 = npt.NDArray[np.float64]

BASE: tuple[str, ...] = (
    "m11",
    "A",
    "B",
    "BL",
    "m13c",
    "m33c",
    "m34c",
    "m44",
    "m22c",
    "p22",
    "q22",
    "b_w",
    "c_w",
    "b_a",
    "c_a",
)
"""The base parameters, in the order of the regressor's columns."""

BASE_DOC: dict[str, tuple[str, str]] = {
    "m11": ("m_t + 2 (I_ws + n_w^2 J_mw) / R_w^2, m_t = m_b + m_a + m_l + 2 m_w", "kg"),
    "A": ("m_b l_p + (m_a + m_l) L_p (a1 = A g, eq. 25)", "kg m"),
    "B": ("m_a l_a + m_l l_l (b1 = -B g sin psi, eq. 26)", "kg m"),
    "BL": ("B L_p", "kg m^2"),
    "m13c": ("-2 n_w^2 J_mw / R_w", "kg m"),
    "m33c": (
        "I_by + I_ay + m_b l_p^2 + (m_a + m_l) L_p^2 + m_a l_a^2 + m_l l_l^2 + 2 n_w^2 J_mw",
        "kg m^2",
    ),
    "m34c": ("I_ay + m_a l_a^2 + m_l l_l^2", "kg m^2"),
    "m44": ("I_ay + m_a l_a^2 + m_l l_l^2 + n_a^2 J_ma", "kg m^2"),
    "m22c": ("2 I_wd + L_t^2 (m_w / 2 + (I_ws + n_w^2 J_mw) / (2 R_w^2)) + I_bz + I_az", "kg m^2"),
    "p22": ("I_bx - I_bz + m_b l_p^2 + (m_a + m_l) L_p^2", "kg m^2"),
    "q22": ("I_ax - I_az + m_a l_a^2 + m_l l_l^2", "kg m^2"),
    "b_w": ("wheel viscous friction", "N m s/rad"),
    "c_w": ("wheel Coulomb friction", "N m"),
    "b_a": ("arm viscous friction", "N m s/rad"),
    "c_a": ("arm Coulomb friction", "N m"),
}
"""What each base parameter is (in the symbols of the README) and its unit."""

GEOMETRY: tuple[str, ...] = (
    "gravity",
    "wheel_radius",
    "tread",
    "wheel_gear_ratio",
    "arm_gear_ratio",
    "wheel_torque_limit",
    "arm_torque_limit",
    "friction_smoothing_velocity",
)
"""Fields taken from the prior as they are: the kinematics, the gear ratios
and the limits (a ruler and the data sheets give them; the dynamics scale
with them, so a log cannot tell them from the inertial parameters)."""

# The RobotParams field that absorbs each base parameter when a robot is
# built from them (field, index into a vector field or None).
FREE: dict[str, tuple[str, int | None]] = {
    "m11": ("body_mass", None),
    "A": ("body_com_height", None),
    "B": ("load_mass", None),
    "BL": ("arm_joint_height", None),
    "m13c": ("wheel_rotor_inertia", None),
    "m33c": ("body_inertia", 1),
    "m34c": ("arm_inertia", 1),
    "m44": ("arm_rotor_inertia", None),
    "m22c": ("body_inertia", 2),
    "p22": ("body_inertia", 0),
    "q22": ("arm_inertia", 0),
    "b_w": ("wheel_viscous_friction", None),
    "c_w": ("wheel_coulomb_friction", None),
    "b_a": ("arm_viscous_friction", None),
    "c_a": ("arm_coulomb_friction", None),
}


def base_parameters(params: RobotParams) -> F64:
    """The base parameters :data:`BASE` of a robot (the model's ``Consts``)."""
    out: F64 = _theta_rows(_field_vector(params)[None], _geo(params))[0] + 0.0  # no -0
    return out


def input_torques(params: RobotParams, tau: npt.ArrayLike) -> F64:
    """``E tau`` (eq. 9) for motor torques ``tau`` of shape (N, 3): (N, 4)."""
    t = np.atleast_2d(np.asarray(tau, dtype=float))
    n, r, h, na = (
        params.wheel_gear_ratio,
        params.wheel_radius,
        0.5 * params.tread,
        params.arm_gear_ratio,
    )
    s = t[:, 0] + t[:, 1]
    return np.column_stack([n / r * s, h * n / r * (t[:, 0] - t[:, 1]), -n * s, na * t[:, 2]])


def regressor(params: RobotParams, q: npt.ArrayLike, qd: npt.ArrayLike, qdd: npt.ArrayLike) -> F64:
    """The regressor ``Y`` at N samples: shape (N, 4, 15), with
    ``Y @ base_parameters(p) = M q'' + C + G - F`` for every robot with the
    geometry (:data:`GEOMETRY`) of ``params``.

    ``q``, ``qd``, ``qdd``: arrays (N, 4) (or (4,)) of ``[d, phi_v, theta_p,
    theta_a]`` and their derivatives. Rows: the d, yaw, pitch and arm
    equations; columns: :data:`BASE`.
    """
    q, qd, qdd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, qd, qdd))
    if q.shape[1:] != (4,) or qd.shape != q.shape or qdd.shape != q.shape:
        raise InputError(f"q, qd, qdd must be (N, 4), got {q.shape}, {qd.shape}, {qdd.shape}")
    g, r, h = params.gravity, params.wheel_radius, 0.5 * params.tread
    inv_wc = 1.0 / params.friction_smoothing_velocity
    tp, ta = q[:, 2], q[:, 3]
    v, wf, wp, wa = qd.T
    ad, af, ap, aa = qdd.T
    sp, cp, sa, ca = np.sin(tp), np.cos(tp), np.sin(ta), np.cos(ta)
    spsi, cpsi = np.sin(tp + ta), np.cos(tp + ta)
    s_tp_psi = np.sin(2 * tp + ta)
    wpsi = wp + wa
    # Wheel spin relative to the body (right, left) and the Coulomb signs.
    w_fwd, w_turn = v / r - wp, wf * h / r
    wr, wl = w_fwd + w_turn, w_fwd - w_turn
    tr, tl, tarm = np.tanh(wr * inv_wc), np.tanh(wl * inv_wc), np.tanh(wa * inv_wc)
    n = len(q)
    y = np.zeros((n, 4, len(BASE)))
    c = {k: i for i, k in enumerate(BASE)}
    # Row 1 (d): m11 d'' + m13 tp'' + m14 ta'' + C1 - F1 = E1 tau.
    y[:, 0, c["m11"]] = ad
    y[:, 0, c["A"]] = cp * ap - sp * wp**2 - sp * wf**2
    y[:, 0, c["B"]] = cpsi * (ap + aa) - spsi * wpsi**2 - spsi * wf**2
    y[:, 0, c["m13c"]] = ap
    y[:, 0, c["b_w"]] = (wr + wl) / r
    y[:, 0, c["c_w"]] = (tr + tl) / r
    # Row 2 (yaw): m22 phi'' + C2 - F2 = E2 tau.
    y[:, 1, c["m22c"]] = af
    y[:, 1, c["p22"]] = sp**2 * af + 2 * sp * cp * wp * wf
    y[:, 1, c["q22"]] = spsi**2 * af + 2 * spsi * cpsi * wpsi * wf
    y[:, 1, c["BL"]] = 2 * sp * spsi * af + (2 * s_tp_psi * wp + 2 * sp * cpsi * wa) * wf
    y[:, 1, c["A"]] = sp * v * wf
    y[:, 1, c["B"]] = spsi * v * wf
    y[:, 1, c["b_w"]] = h / r * (wr - wl)
    y[:, 1, c["c_w"]] = h / r * (tr - tl)
    # Row 3 (pitch): m13 d'' + m33 tp'' + m34 ta'' + C3 + G3 - F3 = E3 tau.
    y[:, 2, c["A"]] = cp * ad - g * sp
    y[:, 2, c["B"]] = cpsi * ad - g * spsi
    y[:, 2, c["m13c"]] = ad
    y[:, 2, c["m33c"]] = ap
    y[:, 2, c["m34c"]] = aa
    y[:, 2, c["BL"]] = 2 * ca * ap + ca * aa - sa * (2 * wp * wa + wa**2) - s_tp_psi * wf**2
    y[:, 2, c["p22"]] = -sp * cp * wf**2
    y[:, 2, c["q22"]] = -spsi * cpsi * wf**2
    y[:, 2, c["b_w"]] = -(wr + wl)
    y[:, 2, c["c_w"]] = -(tr + tl)
    # Row 4 (arm): m14 d'' + m34 tp'' + m44 ta'' + C4 + G4 - F4 = E4 tau.
    y[:, 3, c["B"]] = cpsi * ad - g * spsi
    y[:, 3, c["m34c"]] = ap
    y[:, 3, c["m44"]] = aa
    y[:, 3, c["BL"]] = ca * ap + sa * wp**2 - sp * cpsi * wf**2
    y[:, 3, c["q22"]] = -spsi * cpsi * wf**2
    y[:, 3, c["b_a"]] = wa
    y[:, 3, c["c_a"]] = tarm
    return y


# ------------------------------------------------------------------ filter


def savgol_coefficients(window: int, order: int, deriv: int, dt: float) -> F64:
    """Savitzky-Golay convolution weights: the ``deriv``-th derivative at the
    centre of a least-squares polynomial of ``order`` fitted over ``window``
    samples ``dt`` apart (``window`` odd)."""
    if window % 2 != 1 or window <= order:
        raise InputError(f"the filter window must be odd and > order, got {window}, {order}")
    half = window // 2
    x = np.arange(-half, half + 1, dtype=float)
    v = np.vander(x, order + 1, increasing=True)
    coef: F64 = np.linalg.pinv(v)[deriv] * math.factorial(deriv) / dt**deriv
    return coef


def savgol(y: npt.ArrayLike, window: int, order: int, deriv: int, dt: float) -> F64:
    """Savitzky-Golay filter of the columns of ``y`` (N, k), valid part only:
    returns (N - window + 1, k), row ``i`` at sample ``i + window // 2``."""
    a = np.asarray(y, dtype=float)
    a2 = a[:, None] if a.ndim == 1 else a
    coef = savgol_coefficients(window, order, deriv, dt)
    n = len(a2) - window + 1
    if n < 1:
        raise InputError(f"the log ({len(a2)} rows) is shorter than the filter window {window}")
    # A sliding dot product; the kernel is reversed for np.convolve semantics.
    out = np.column_stack(
        [np.convolve(a2[:, j], coef[::-1], mode="valid") for j in range(a2.shape[1])]
    )
    return out[:, 0] if a.ndim == 1 else out


def zoh_kernel(window: int, order: int, dt: float) -> F64:
    """The weights ``w`` (``window - 1``) with which the Savitzky-Golay
    second derivative of positions sampled at ``t_0 .. t_{W-1}`` equals
    ``sum_k w_k a_k`` when the acceleration is ``a_k`` over each tick
    ``[t_k, t_{k+1})`` (a zero-order-hold torque on a linear system).

    With ``x(t_j) = x_0 + v_0 (t_j - t_0) + int (t_j - s)_+ a(s) ds`` and the
    filter annihilating constants and ramps, ``sum_j c_j x(t_j) =
    int K(s) a(s) ds`` with ``K(s) = sum_j c_j (t_j - s)_+``; over tick ``k``
    that integrates to ``dt^2 sum_{j > k} c_j (j - k - 1/2)``. The weights
    sum to 1 (the filter is exact for a constant acceleration). Row ``i`` of
    a ``np.convolve(..., "valid")`` with the reversed kernel over
    ``tau[:-1]`` is aligned with the filtered sample ``i + window // 2``.
    """
    c = savgol_coefficients(window, order, 2, dt)
    j = np.arange(window)
    w = np.array([dt * dt * np.sum(c[k + 1 :] * (j[k + 1 :] - k - 0.5)) for k in range(window - 1)])
    return w


# ------------------------------------------------------------------ prior


FIELDS: tuple[str, ...] = (
    "wheel_mass",
    "wheel_spin_inertia",
    "wheel_diametral_inertia",
    "body_mass",
    "body_com_height",
    "body_inertia[0]",
    "body_inertia[1]",
    "body_inertia[2]",
    "arm_joint_height",
    "arm_mass",
    "arm_com_length",
    "arm_inertia[0]",
    "arm_inertia[1]",
    "arm_inertia[2]",
    "load_mass",
    "load_distance",
    "wheel_rotor_inertia",
    "arm_rotor_inertia",
    "wheel_viscous_friction",
    "wheel_coulomb_friction",
    "arm_viscous_friction",
    "arm_coulomb_friction",
)
"""The RobotParams fields :func:`identify` estimates (all but
:data:`GEOMETRY`), in the order of its physical parameter vector."""

ABSOLUTE: frozenset[str] = frozenset(
    {
        "load_mass",
        "wheel_rotor_inertia",
        "arm_rotor_inertia",
        "wheel_viscous_friction",
        "wheel_coulomb_friction",
        "arm_viscous_friction",
        "arm_coulomb_friction",
    }
)
"""Fields that may be 0, whose uncertainty is an absolute standard deviation
in the field's unit; the others are positive, with a relative one."""

DEFAULT_UNCERTAINTY: dict[str, float] = {
    "wheel_mass": 1.0,
    "wheel_spin_inertia": 1.0,
    "wheel_diametral_inertia": 1.0,
    "body_mass": 1.0,
    "body_com_height": 0.7,
    "body_inertia": 1.0,
    "arm_joint_height": 0.7,
    "arm_mass": 1.0,
    "arm_com_length": 0.7,
    "arm_inertia": 1.0,
    "load_mass": 3.0,
    "load_distance": 0.7,
    "wheel_rotor_inertia": 1e-4,
    "arm_rotor_inertia": 1e-4,
    "wheel_viscous_friction": 0.1,
    "wheel_coulomb_friction": 0.1,
    "arm_viscous_friction": 0.1,
    "arm_coulomb_friction": 0.1,
    "total_mass": 0.02,
}
"""The default prior's standard deviations: of the logarithm of the positive
fields (1.0: within a factor of e = 2.7 at one standard deviation, 0.7 a
factor of 2; 0.05 is 5 %), in the unit of the fields of :data:`ABSOLUTE`
(kg, kg m^2 on the motor side, N m s/rad, N m), and of the logarithm of a
measured total mass (:attr:`Prior.total_mass`)."""


def _field_vector(params: Any) -> F64:
    """The values of :data:`FIELDS` of a robot (or of anything with its
    attributes)."""
    return np.array(
        [
            float(getattr(params, n[:-3])[int(n[-2])] if "[" in n else getattr(params, n))
            for n in FIELDS
        ]
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class Prior:
    """What is known of the robot before the log: a guess and how sure it is.

    :func:`identify` finds the physical robot that best explains the log
    *and* this prior (a regularized least squares: the prior's terms weighted
    by their stated uncertainty). Where the log is informative the prior
    hardly matters; along the directions the log cannot see, the prior
    decides.

    Parameters
    ----------
    robot : RobotParams
        The guess (default: the reference robot): a CAD model's parameters,
        measured masses and lengths, or a rough idea. Its fields
        :data:`GEOMETRY` in ``geometry`` are taken as they are.
    uncertainty : mapping of str to float
        Standard deviations that replace :data:`DEFAULT_UNCERTAINTY` (keys:
        field names without an index, and ``total_mass``): relative for the
        positive fields (of the logarithm: 0.05 is 5 %), absolute for the
        fields of :data:`ABSOLUTE`. 0: known exactly.
    default_uncertainty : float, optional
        The relative standard deviation of every positive field not in
        ``uncertainty`` (e.g. 0.1 for a CAD model within about 10 %);
        default :data:`DEFAULT_UNCERTAINTY`'s.
    total_mass : float, optional
        The robot's measured total mass (kg: body, arm, load and both
        wheels), with the uncertainty ``uncertainty["total_mass"]`` (2 %).
    geometry : frozenset of str
        The fields of :data:`GEOMETRY` whose value in ``robot`` is measured.
        The others come from the log's metadata where it gives them (the
        sensor description's ``wheel_radius``, ``tread`` and gear ratios,
        the controller's model), else from ``robot``. Default: all of them;
        :meth:`default` has none.

    Raises
    ------
    twmr.exceptions.InputError
        An unknown field, a negative or non-finite uncertainty or mass.
    """

    robot: RobotParams = dataclasses.field(default_factory=RobotParams)
    uncertainty: Mapping[str, float] = dataclasses.field(default_factory=dict)
    default_uncertainty: float | None = None
    total_mass: float | None = None
    geometry: frozenset[str] = frozenset(GEOMETRY)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, RobotParams):
            raise InputTypeError(
                f"Prior `robot` must be a RobotParams, got {type(self.robot).__name__}"
            )
        unknown = sorted(set(self.uncertainty) - set(DEFAULT_UNCERTAINTY))
        if unknown:
            raise InputError(
                f"Prior `uncertainty`: unknown field(s) {', '.join(unknown)} (expected fields of "
                "twmr.identification.DEFAULT_UNCERTAINTY)"
            )
        for k, v in {**self.uncertainty, "default_uncertainty": self.default_uncertainty}.items():
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(f"Prior uncertainty `{k}`: expected a number >= 0, got {v!r}")
        tm = self.total_mass
        if tm is not None and not (isinstance(tm, (int, float)) and math.isfinite(tm) and tm > 0):
            raise InputError(f"Prior `total_mass`: expected a mass > 0 (kg), got {tm!r}")
        bad = sorted(set(self.geometry) - set(GEOMETRY))
        if bad:
            raise InputError(f"Prior `geometry`: not geometry field(s) {', '.join(bad)}")
        object.__setattr__(self, "uncertainty", dict(self.uncertainty))
        object.__setattr__(self, "geometry", frozenset(self.geometry))

    @classmethod
    def default(cls) -> Prior:
        """The default prior: the reference robot, every mass, length and
        inertia within about a factor of 2-3 (:data:`DEFAULT_UNCERTAINTY`),
        the geometry from the log."""
        return cls(geometry=frozenset())

    def sd(self, name: str) -> float:
        """The standard deviation of the field ``name`` (no index)."""
        if name in self.uncertainty:
            return float(self.uncertainty[name])
        if self.default_uncertainty is not None and name not in ABSOLUTE and name != "total_mass":
            return float(self.default_uncertainty)
        return DEFAULT_UNCERTAINTY[name]

    @classmethod
    def from_toml(cls, source: str | os.PathLike[str]) -> Prior:
        """Read a prior file (or TOML text).

        Keys at the top level are a RobotParams file (what ``twmr identify
        --out`` or ``twmr params --toml`` writes: a prior with the default
        uncertainties). Or tables::

            [robot]                   # RobotParams fields; unlisted: the reference robot's
            file = "cad.toml"         # optional: start from a parameter file (a CAD model)
            wheel_radius = 0.08       # geometry given here (or in the file) is measured
            body_mass = 7.9
            [uncertainty]             # standard deviations (DEFAULT_UNCERTAINTY)
            default = 0.1             # relative, every positive field not listed
            body_mass = 0.01          # weighed: 1 %
            wheel_viscous_friction = 0.05   # absolute (N m s/rad)
            [measured]
            total_mass = 14.2         # kg (uncertainty: [uncertainty] total_mass, 2 %)

        The geometry fields the file does not give come from the log.

        Raises
        ------
        twmr.exceptions.ConfigError
            Unreadable file, TOML syntax error, unknown key or wrong type
            (the message names the file and the key).
        """
        if not isinstance(source, (str, os.PathLike)):
            raise InputTypeError(
                f"Prior.from_toml: expected a path or TOML text, got {type(source).__name__}"
            )
        if isinstance(source, os.PathLike) or ("=" not in source and "\n" not in source):
            file = user_path(source, "the prior")
            path: Path | None = file
            text = read_text(file, "the prior")
            where = str(file)
        else:
            path, text, where = None, str(source), "prior"
        data = toml_loads(text, where)
        tables = {"robot", "uncertainty", "measured"}
        top = {k: v for k, v in data.items() if k not in tables}
        if top and "robot" in data:
            raise ConfigError(
                f"{where}: give the robot's fields at the top level or under [robot], not both"
            )
        fields = dict(data.get("robot", top))
        for k, v in data.items():
            if k in tables and not isinstance(v, dict):
                raise ConfigError(f"{where}: `{k}`: expected a table")
        given = set(fields) - {"file"}
        robot = RobotParams()
        if "file" in fields:
            f = fields.pop("file")
            if not isinstance(f, str):
                raise ConfigError(f"{where}: robot.file: expected a file name")
            fpath = user_path((path.parent if path is not None else Path()) / f, "parameters")
            robot = RobotParams.from_toml(fpath, allow_implausible=True)
            ftext = toml_loads(read_text(fpath, "parameters"), str(fpath))
            given |= set(ftext.get("robot", ftext))
        for k, v in fields.items():
            if k not in _D_FIELDS:
                raise ConfigError(f"{where}: robot.{k}: unknown parameter (see `twmr params`)")
            try:
                robot = robot.replace(**{k: v}, allow_implausible=True)
            except TwmrError as e:
                raise ConfigError(f"{where}: robot.{k}: {e}") from None
        unc: dict[str, float] = {}
        default = None
        for k, v in data.get("uncertainty", {}).items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                raise ConfigError(f"{where}: uncertainty.{k}: expected a number >= 0, got {v!r}")
            if k == "default":
                default = float(v)
            elif k not in DEFAULT_UNCERTAINTY:
                raise ConfigError(f"{where}: uncertainty.{k}: not a field of the prior")
            else:
                unc[k] = float(v)
        measured = dict(data.get("measured", {}))
        extra = sorted(set(measured) - {"total_mass"})
        if extra:
            raise ConfigError(f"{where}: measured.{extra[0]}: unknown (expected total_mass)")
        tm = measured.get("total_mass")
        if tm is not None and (isinstance(tm, bool) or not isinstance(tm, (int, float)) or tm <= 0):
            raise ConfigError(f"{where}: measured.total_mass: expected a mass > 0, got {tm!r}")
        return cls(
            robot=robot,
            uncertainty=unc,
            default_uncertainty=default,
            total_mass=None if tm is None else float(tm),
            geometry=frozenset(given & set(GEOMETRY)),
        )


_D_FIELDS = set(RobotParams().to_dict())


def _as_prior(prior: Prior | RobotParams | None) -> Prior:
    if prior is None:
        return Prior.default()
    if isinstance(prior, RobotParams):
        return Prior(robot=prior)
    if isinstance(prior, Prior):
        return prior
    raise InputTypeError(
        f"`prior` must be a Prior, a RobotParams or None, got {type(prior).__name__}"
    )


KINEMATICS = ("wheel_radius", "tread", "wheel_gear_ratio", "arm_gear_ratio")
"""The geometry fields without which the log's motion cannot be read."""


def prior_geometry(prior: Prior, log: Log) -> tuple[RobotParams, dict[str, str]]:
    """The prior's robot with its geometry completed from the log.

    The fields of :data:`GEOMETRY` not in ``prior.geometry`` come from the
    log's metadata where it gives them: the sensor description (its
    ``wheel_radius``, ``tread``, gear ratios) first, then the model of the
    controller that ran. Returns the robot and, per geometry field, where
    its value came from (``"prior"``, ``"log sensor"``, ``"log controller
    model"``, or ``"reference robot"`` when neither the prior's ``geometry``
    nor the log gives it and the prior's robot has the reference robot's
    value)."""
    sensor = log.meta.get("sensor") or {}
    model = (log.meta.get("controller") or {}).get("model") or {}
    reference = RobotParams()
    changes: dict[str, float] = {}
    source: dict[str, str] = {}
    for name in GEOMETRY:
        if name in prior.geometry:
            source[name] = "prior"
            continue
        same = getattr(prior.robot, name) == getattr(reference, name)
        source[name] = "reference robot" if same else "prior"
        for label, src in (("log sensor", sensor), ("log controller model", model)):
            v = src.get(name) if isinstance(src, dict) else None
            if (
                isinstance(v, (int, float))
                and not isinstance(v, bool)
                and math.isfinite(v)
                and v > 0
            ):
                changes[name] = float(v)
                source[name] = label
                break
    try:
        robot = prior.robot.replace(**changes, allow_implausible=True)
    except TwmrError as e:
        raise InputError(f"the log's metadata gives an invalid geometry: {e}") from None
    return robot, source


# ------------------------------------------------------------------ physical estimation


def _theta_rows(f: F64, geo: tuple[float, float, float, float]) -> F64:
    """:func:`base_parameters` of the field vectors ``f`` (n, 22) of
    :data:`FIELDS`, for the geometry ``(R_w, L_t, n_w, n_a)``: (n, 15)."""
    r, lt, nw, na = geo
    mw, iws, iwd, mb, lp, ibx, iby, ibz, big_lp, ma, la, iax, iay, iaz = f.T[:14]
    ml, ll, jmw, jma, bw, cw, ba, ca = f.T[14:]
    jw, ja = jmw * nw * nw, jma * na * na
    a = mb * lp + (ma + ml) * big_lp
    b = ma * la + ml * ll
    arm_pt = ma * la * la + ml * ll * ll
    return np.column_stack(
        [
            mb + ma + ml + 2 * mw + 2 * (iws + jw) / (r * r),
            a,
            b,
            b * big_lp,
            -2 * jw / r,
            iby + iay + mb * lp * lp + (ma + ml) * big_lp**2 + arm_pt + 2 * jw,
            iay + arm_pt,
            iay + arm_pt + ja,
            2 * iwd + lt * lt * (0.5 * mw + (iws + jw) / (2 * r * r)) + ibz + iaz,
            ibx - ibz + mb * lp * lp + (ma + ml) * big_lp**2,
            iax - iaz + arm_pt,
            bw,
            cw,
            ba,
            ca,
        ]
    )


def _geo(params: RobotParams) -> tuple[float, float, float, float]:
    return (params.wheel_radius, params.tread, params.wheel_gear_ratio, params.arm_gear_ratio)


# Indices into FIELDS.
_W, _B, _LP, _A, _ML, _LL = 0, 3, 8, 9, 14, 15


# The physical parameter vector x of the convex estimate (per link, its
# standard parameters at the link's frame: mass, first moment, second
# moments of the mass distribution; the arm joint height L_p and the load's
# distance l_l apart, see _Physical):
#   0 m_w, 1 I_ws, 2 I_wd                       (each wheel)
#   3 m_b, 4 h_b = m_b l_p, 5-7 S_bx, S_by, S_bz (body, at the axle)
#   8 m_a, 9 h_a = m_a l_a, 10-12 S_ax, S_ay, S_az (arm, at its joint)
#   13 m_l (the load, a point mass at l_l)
#   14 J_w = n_w^2 J_mw, 15 J_a = n_a^2 J_ma   (rotor inertias at the joints)
#   16-19 b_w, c_w, b_a, c_a
# S_x = int x^2 dm about the frame origin (x forward, y along the axle, z
# up the body), so that e.g. I_x at the origin is S_y + S_z.
_NX = 20
_BOUNDED = (4, 9, 13, 14, 15, 16, 17, 18, 19)  # >= 0 (may be 0)
_LINK_DET = ((3, 7, 4), (8, 12, 9))  # m S_z - h^2 > 0: body, arm


class _Physical:
    """The convex form of the physical estimate.

    Given the geometry, the arm joint height ``L_p`` and the load's distance
    ``l_l`` (the prior's: the log sees the arm and the load only together),
    the base parameters are linear in ``x`` (:meth:`theta_matrix`). A rigid
    body exists for every link iff its pseudo-inertia ``[[diag(S), h e_z],
    [h e_z^T, m]]`` is positive semidefinite (Wensing, Kim and Slotine 2017;
    twmr's links have their centre of gravity on an axis and the body's
    principal axes): ``m > 0``, ``S_x, S_y > 0`` and ``m S_z - h^2 > 0``
    (positive second moments at the centre of gravity are the triangle
    inequalities), and ``h >= 0`` (the centre of gravity above the axle, on
    the arm). The wheel, symmetric about its axle: ``I_ws <= 2 I_wd`` and
    ``I_ws <= m_w R_w^2``. Rotor inertias, friction and the load mass are
    at least 0. The constraints are linear but for one 2x2 determinant per
    link, whose log is concave: with the least squares' misfit and the
    prior's terms (quadratic in ``x``: the lengths as ``h - l_0 m``, the
    inertias at the centre of gravity linearized about the prior) the
    estimate is a convex program (:func:`_barrier`), and ``L_p`` a
    one-dimensional search (:func:`_estimate`).
    """

    def __init__(self, prior: Prior, robot: RobotParams, fix: Mapping[int, float]) -> None:
        self.r, self.lt = robot.wheel_radius, robot.tread
        self.nw, self.na = robot.wheel_gear_ratio, robot.arm_gear_ratio
        f0 = _field_vector(robot)
        self.f0 = f0
        self.sd = np.array([prior.sd(n.split("[")[0]) for n in FIELDS])
        self.ll = float(f0[_LL])
        self.lp0 = float(f0[_LP])
        self.lp_sd = max(float(self.sd[_LP]), 1e-6)
        self.notes: list[str] = []
        self.x0 = self.x_of(f0)
        self.fix = dict(fix)
        rows, rhs = self._prior_rows(prior)
        self.p_rows, self.p_rhs = rows, rhs
        self.n_prior_fields = len(FIELDS) - 1  # every field but L_p

    # -- the linear model ---------------------------------------------------

    def theta_matrix(self, lp: float) -> tuple[F64, F64]:
        """``(C, dC/dL_p)`` with ``theta = C x`` (15 x 20)."""
        r, lt, ll = self.r, self.lt, self.ll
        c = np.zeros((len(BASE), _NX))
        d = np.zeros((len(BASE), _NX))
        k = {n: i for i, n in enumerate(BASE)}
        c[k["m11"], [3, 8, 13]] = 1.0
        c[k["m11"], 0] = 2.0
        c[k["m11"], [1, 14]] = 2.0 / (r * r)
        c[k["A"], 4] = 1.0
        c[k["A"], [8, 13]] = lp
        d[k["A"], [8, 13]] = 1.0
        c[k["B"], 9] = 1.0
        c[k["B"], 13] = ll
        c[k["BL"], 9] = lp
        c[k["BL"], 13] = ll * lp
        d[k["BL"], 9] = 1.0
        d[k["BL"], 13] = ll
        c[k["m13c"], 14] = -2.0 / r
        # K_by = S_bx + S_bz; K_ay = S_ax + S_az + m_l l_l^2 (at the joints).
        k_ay = np.zeros(_NX)
        k_ay[[10, 12]] = 1.0
        k_ay[13] = ll * ll
        c[k["m33c"], [5, 7]] = 1.0
        c[k["m33c"]] += k_ay
        c[k["m33c"], [8, 13]] += lp * lp
        c[k["m33c"], 14] += 2.0
        d[k["m33c"], [8, 13]] = 2 * lp
        c[k["m34c"]] = k_ay
        c[k["m44"]] = k_ay
        c[k["m44"], 15] = 1.0
        c[k["m22c"], 2] = 2.0
        c[k["m22c"], 0] = 0.5 * lt * lt
        c[k["m22c"], [1, 14]] = lt * lt / (2 * r * r)
        c[k["m22c"], [5, 6, 10, 11]] = 1.0  # K_bz + K_az
        # p22 = K_bx - K_bz + (m_a + m_l) L_p^2 = S_bz - S_bx + ...
        c[k["p22"], 7] = 1.0
        c[k["p22"], 5] = -1.0
        c[k["p22"], [8, 13]] = lp * lp
        d[k["p22"], [8, 13]] = 2 * lp
        # q22 = K_ax - K_az = S_az - S_ax + m_l l_l^2
        c[k["q22"], 12] = 1.0
        c[k["q22"], 10] = -1.0
        c[k["q22"], 13] = ll * ll
        for j, n in enumerate(("b_w", "c_w", "b_a", "c_a")):
            c[k[n], 16 + j] = 1.0
        return c, d

    def x_of(self, f: F64) -> F64:
        """``x`` of the field vector ``f``, moved strictly inside the
        physical set (a prior that is not a rigid body is moved to the
        nearest one, noted; values at 0 a little above it)."""
        x = np.zeros(_NX)
        mw, iws, iwd = f[0], f[1], f[2]
        lim = min(2 * iwd, mw * self.r * self.r)
        if iws > (1 + 1e-9) * lim:
            self.notes.append("wheel_spin_inertia: the prior's breaks the wheel's limits")
        # The start strictly inside (the prior may sit on the boundary: the
        # reference robot's wheel is a thin disc, I_ws = 2 I_wd).
        iws = min(iws, 0.9 * lim)
        x[0:3] = mw, iws, iwd
        for base, xb, name in ((_B, 3, "body_inertia"), (_A, 8, "arm_inertia")):
            m, length = f[base], f[base + 1]
            ix, iy, iz = f[base + 2 : base + 5]
            sig = 0.5 * np.array([iy + iz - ix, ix + iz - iy, ix + iy - iz])
            if np.any(sig < -1e-9 * (ix + iy + iz)):
                self.notes.append(f"{name}: the prior's breaks the triangle inequality")
            sig = np.maximum(sig, 1e-3 * (ix + iy + iz))
            x[xb] = m
            x[xb + 1] = m * length
            x[xb + 2 : xb + 5] = sig[0], sig[1], sig[2] + m * length * length
        x[13] = f[_ML]
        x[14] = f[16] * self.nw**2
        x[15] = f[17] * self.na**2
        x[16:20] = f[18:22]
        return x

    def fields(self, x: F64, lp: float) -> F64:
        """The field vector of ``x`` and ``L_p``."""
        f = np.zeros(len(FIELDS))
        f[0:3] = x[0:3]
        for base, xb in ((_B, 3), (_A, 8)):
            m, h = x[xb], x[xb + 1]
            sx, sy, sz = x[xb + 2], x[xb + 3], x[xb + 4] - h * h / m
            f[base], f[base + 1] = m, h / m
            f[base + 2 : base + 5] = sy + sz, sx + sz, sx + sy
        f[_LP] = lp
        f[_ML] = x[13]
        f[_LL] = self.ll
        f[16] = x[14] / self.nw**2
        f[17] = x[15] / self.na**2
        f[18:22] = x[16:20]
        return f

    def field_gradients(self, x: F64) -> F64:
        """d fields / d x (22 x 20; the row of L_p zero)."""
        g = np.zeros((len(FIELDS), _NX))
        g[0, 0] = g[1, 1] = g[2, 2] = 1.0
        for base, xb in ((_B, 3), (_A, 8)):
            m, h = x[xb], x[xb + 1]
            g[base, xb] = 1.0
            g[base + 1, xb] = -h / (m * m)
            g[base + 1, xb + 1] = 1.0 / m
            # s_z = S_z - h^2 / m
            dsz = np.zeros(_NX)
            dsz[xb + 4] = 1.0
            dsz[xb + 1] = -2 * h / m
            dsz[xb] = h * h / (m * m)
            sx, sy = np.zeros(_NX), np.zeros(_NX)
            sx[xb + 2], sy[xb + 3] = 1.0, 1.0
            g[base + 2] = sy + dsz
            g[base + 3] = sx + dsz
            g[base + 4] = sx + sy
        g[_ML, 13] = 1.0
        g[16, 14] = 1.0 / self.nw**2
        g[17, 15] = 1.0 / self.na**2
        for j in range(4):
            g[18 + j, 16 + j] = 1.0
        return g

    def _prior_rows(self, prior: Prior) -> tuple[F64, F64]:
        """The prior's terms ``rows @ x - rhs`` (each in units of its
        standard deviation): one per field (lengths as ``h - l_0 m``, the
        inertias at the centre of gravity ``K - 2 l_0 h + l_0^2 m``, exact
        at the prior and linear), and the total mass."""
        f0, sd = self.f0, self.sd
        rows: list[F64] = []
        rhs: list[float] = []
        names: list[str] = []

        def add(row: F64, value: float, scale: float, name: str) -> None:
            s = max(scale, 1e-9 * max(abs(value), 1e-9))
            rows.append(row / s)
            rhs.append(value / s)
            names.append(name)

        def e(*idx: int) -> F64:
            v = np.zeros(_NX)
            v[list(idx)] = 1.0
            return v

        def rel(i: int) -> float:
            return max(float(sd[i]), 1e-6)

        for i in range(3):
            add(e(i), f0[i], f0[i] * rel(i), FIELDS[i])
        for base, xb in ((_B, 3), (_A, 8)):
            m0, l0 = f0[base], f0[base + 1]
            add(e(xb), m0, m0 * rel(base), FIELDS[base])
            row = e(xb + 1)
            row[xb] = -l0
            # A length of 0 in the prior: its uncertainty relative to 0.1 m.
            add(row, 0.0, m0 * max(l0, 0.1) * rel(base + 1), FIELDS[base + 1])
            for j, (a, b) in enumerate(((3, 4), (2, 4), (2, 3))):
                # I_x = s_y + s_z, s_z = S_z - h^2/m ~ S_z - 2 l_0 h + l_0^2 m.
                row = np.zeros(_NX)
                row[xb + a] += 1.0
                row[xb + b] += 1.0
                if 4 in (a, b):
                    row[xb + 1] -= 2 * l0
                    row[xb] += l0 * l0
                k = base + 2 + j
                add(row, f0[k], f0[k] * rel(k), FIELDS[k])
        add(e(13), f0[_ML], float(sd[_ML]), "load_mass")
        add(e(14), f0[16] * self.nw**2, float(sd[16]) * self.nw**2, FIELDS[16])
        add(e(15), f0[17] * self.na**2, float(sd[17]) * self.na**2, FIELDS[17])
        for j in range(4):
            add(e(16 + j), f0[18 + j], float(sd[18 + j]), FIELDS[18 + j])
        if prior.total_mass is not None:
            row = e(3, 8, 13)
            row[0] = 2.0
            add(
                row,
                prior.total_mass,
                prior.total_mass * max(prior.sd("total_mass"), 1e-6),
                "total_mass",
            )
        self.p_names = names
        return np.array(rows), np.array(rhs)

    # -- the constraints ----------------------------------------------------

    def constraints(self) -> tuple[F64, F64]:
        """The linear constraints ``G x < h``."""
        rows, rhs = [], []

        def lower(i: int) -> None:
            v = np.zeros(_NX)
            v[i] = -1.0
            rows.append(v)
            rhs.append(0.0)

        for i in (0, 1, 3, 5, 6, 7, 8, 10, 11, 12, *_BOUNDED):
            lower(i)
        v = np.zeros(_NX)  # I_ws < 2 I_wd
        v[1], v[2] = 1.0, -2.0
        rows.append(v)
        rhs.append(0.0)
        v = np.zeros(_NX)  # I_ws < m_w R^2
        v[1], v[0] = 1.0, -self.r * self.r
        rows.append(v)
        rhs.append(0.0)
        return np.array(rows), np.array(rhs)

    def start(self) -> F64:
        """A strictly feasible ``x`` near the prior."""
        x = self.x0.copy()
        size = np.abs(self.x0) + 1e-12
        for i in _BOUNDED:
            # Values at 0 start a little above it (their prior's scale).
            x[i] = max(x[i], 1e-3 * max(abs(self.p_scale(i)), 1e-12))
        for m, s, h in _LINK_DET:
            x[s] = max(x[s], 1.01 * x[h] ** 2 / x[m] + 1e-6 * size[s])
        return x

    def p_scale(self, i: int) -> float:
        """A typical size of ``x[i]``: its prior's standard deviation."""
        f0, sd = self.f0, self.sd
        table = {
            4: f0[_B] * max(f0[_B + 1], 0.1) * sd[_B + 1],
            9: f0[_A] * max(f0[_A + 1], 0.1) * sd[_A + 1],
            13: sd[_ML],
            14: sd[16] * self.nw**2,
            15: sd[17] * self.na**2,
            16: sd[18],
            17: sd[19],
            18: sd[20],
            19: sd[21],
        }
        return float(table.get(i, abs(self.x0[i]) * max(float(np.max(sd)), 1e-6)))


def _barrier(
    rows: F64,
    rhs: F64,
    x0: F64,
    g: F64,
    h: F64,
    dets: tuple[tuple[int, int, int], ...],
    *,
    gap: float = 1e-7,
    t0: float | None = None,
) -> tuple[F64, float]:
    """``argmin |rows x - rhs|^2`` subject to ``g x < h`` and ``x[a] x[b] -
    x[c]^2 > 0`` for ``(a, b, c)`` in ``dets``, from the strictly feasible
    ``x0``: a log-barrier interior-point method (Newton's method on ``t
    |rows x - rhs|^2 - sum log(slack)``, ``t`` raised twentyfold until the
    duality gap ``(constraints) / t`` is below ``gap``), in the coordinates
    ``u = R x`` of the QR factorization of ``rows`` (the objective's Hessian
    the identity: the log's sharp directions and the prior's broad ones
    alike). Returns ``x`` and the final ``t`` (a warm start for a nearby
    problem: start there from its ``x``)."""
    qm, rr = np.linalg.qr(rows)
    target = qm.T @ rhs
    rinv = np.linalg.inv(rr)
    gu = g @ rinv
    n = len(x0)
    forms = []
    for a, b, c in dets:
        m = np.zeros((n, n))
        m[a, b] = m[b, a] = 0.5
        m[c, c] = -1.0
        forms.append(rinv.T @ m @ rinv)
    u = rr @ x0
    n_con = len(h) + len(dets)

    def barrier_terms(uu: F64) -> tuple[F64, F64] | None:
        s = h - gu @ uu
        dd = np.array([uu @ m @ uu for m in forms])
        if np.any(s <= 0) or np.any(dd <= 0):
            return None
        return s, dd

    e0 = u - target
    t = n_con / max(float(e0 @ e0), 1e-9) if t0 is None else t0
    eye = np.eye(n)
    for _outer in range(60):
        for _inner in range(60):
            terms = barrier_terms(u)
            assert terms is not None
            s, dd = terms
            grad = 2 * t * (u - target) + gu.T @ (1.0 / s)
            hess = 2 * t * eye + (gu.T / s**2) @ gu
            for m, dk in zip(forms, dd, strict=True):
                mu = m @ u
                grad -= 2 * mu / dk
                hess += 4 * np.outer(mu, mu) / dk**2 - 2 * m / dk
            try:
                step = -np.linalg.solve(hess, grad)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(hess, grad, rcond=None)[0]
            dec = float(-grad @ step)
            if dec < 1e-9:
                break
            # Armijo on the change of the barrier objective, computed as a
            # change (no cancellation of the large objective itself).
            e = u - target
            alpha = 1.0
            while alpha > 1e-10:
                d = alpha * step
                new_terms = barrier_terms(u + d)
                if new_terms is not None:
                    change = t * float(2 * e @ d + d @ d)
                    change -= float(np.sum(np.log(new_terms[0] / s)))
                    change -= float(np.sum(np.log(new_terms[1] / dd)))
                    if change <= -0.25 * alpha * dec:
                        break
                alpha *= 0.5
            else:
                break
            u = u + d
        if n_con / t < gap:
            break
        t *= 20.0
    out: F64 = rinv @ u
    return out, t


@dataclasses.dataclass
class _LeastSquares:
    """The weighted least squares of one regression (see :func:`_fit`)."""

    idx: npt.NDArray[np.intp]  # the estimated columns
    theta_ref: F64
    scale: F64  # column norms of the weighted regressor (idx)
    ev: F64  # eigenvalues of its column-scaled Gram matrix, descending
    v: F64  # eigenvectors
    keep: npt.NDArray[np.bool_]  # the identifiable directions
    g: F64  # A^T b0 in the scaled coordinates
    cov_n: F64  # sandwich covariance of the kept estimate, scaled coordinates
    rss_full: float  # weighted residual sum of squares of the full solution
    theta: F64  # the estimate, the weak directions kept at theta_ref
    stderr: F64
    cond: float
    rms: F64
    directions: list[F64]
    inflation: float  # sandwich over textbook variance, mean over kept directions
    weights: F64

    def delta(self, theta: F64) -> F64:
        """Scaled coordinates of base-parameter vectors ``theta`` (n, 15)."""
        out: F64 = (theta[:, self.idx] - self.theta_ref[self.idx]) * self.scale
        return out

    def full_delta(self) -> F64:
        """The least-squares solution in every excited direction."""
        ok = self.ev > 1e-14 * self.ev[0]
        out: F64 = self.v[:, ok] @ ((self.v[:, ok].T @ self.g) / self.ev[ok])
        return out

    def rss(self, theta: F64) -> F64:
        """The weighted residual sum of squares at ``theta`` (n, 15)."""
        d = self.delta(theta) - self.full_delta()
        h = (self.v * self.ev) @ self.v.T
        out: F64 = self.rss_full + np.einsum("ni,ij,nj->n", d, h, d)
        return out

    def data_terms(self) -> tuple[F64, F64]:
        """``(L, c)`` with which the data's term of the estimate is ``|L
        delta - c|^2``: the least-squares estimate as a measurement, with
        its sandwich covariance along the identifiable directions and the
        textbook one times :attr:`inflation` along the weak ones."""
        vk = self.v[:, self.keep]
        m = vk.T @ self.cov_n @ vk
        # chol(m)^-1 (vk^T delta - vk^T delta_hat)
        lk = np.linalg.inv(np.linalg.cholesky(m + 1e-300 * np.eye(len(m))))
        d_hat = self.full_delta()
        rows = [lk @ vk.T]
        consts = [lk @ (vk.T @ d_hat)]
        weak = (~self.keep) & (self.ev > 1e-14 * self.ev[0])
        if weak.any():
            vw = self.v[:, weak]
            sw = np.sqrt(self.ev[weak] / self.inflation)
            rows.append(sw[:, None] * vw.T)
            consts.append(sw * (vw.T @ d_hat))
        return np.vstack(rows), np.concatenate(consts)


@dataclasses.dataclass
class _Estimate:
    """The physical robot :func:`_estimate` found."""

    x: F64
    lp: float
    fields: F64
    theta: F64
    theta_cov: F64
    field_sd: F64
    from_prior: npt.NDArray[np.bool_]  # per field: the log narrowed its variance < half
    at_bound: list[str]  # fields of ABSOLUTE the log would put below 0, held at 0
    data_cost: float
    prior_cost: float
    solves: int


def _estimate(
    ls: _LeastSquares, phys: _Physical, *, prior_weight: float = 1.0, tol: float = 1e-7
) -> _Estimate:
    """The physical robot nearest the log and the prior: for each ``L_p`` a
    convex program (:func:`_barrier`: the least squares' misfit ``|L delta -
    c|^2`` plus ``prior_weight^2`` times the prior's terms, under the
    physical constraints of :class:`_Physical`), and ``L_p`` by a safeguarded
    secant search on the derivative of that minimum (plus ``L_p``'s own
    log-normal prior term), from the least squares' ``BL / B``, to ``|d log
    L_p| < tol``."""
    lmat, c = ls.data_terms()
    sdiag = ls.scale
    g_con, h_con = phys.constraints()
    p_rows, p_rhs = phys.p_rows * prior_weight, phys.p_rhs * prior_weight
    kb = {n: i for i, n in enumerate(BASE)}

    def system(lp: float) -> tuple[F64, F64, F64, F64]:
        cm, dm = phys.theta_matrix(lp)
        d_rows = lmat @ (sdiag[:, None] * cm[ls.idx])
        d_rhs = c + lmat @ (sdiag * ls.theta_ref[ls.idx])
        rows = [d_rows, p_rows]
        rhs = [d_rhs, p_rhs]
        for i, v in phys.fix.items():
            s = 1e-6 * max(abs(v), 1e-9)
            rows.append(cm[i][None] / s)
            rhs.append(np.array([v / s]))
        return np.vstack(rows), np.concatenate(rhs), cm, dm

    solves = 0
    cache: dict[float, tuple[F64, float, float]] = {}
    warm: list[tuple[F64, float]] = []
    x_start = phys.start()

    def solve(lp: float) -> tuple[F64, float, float]:
        """x*(L_p), the minimum, and its derivative in log L_p."""
        nonlocal solves
        if lp in cache:
            return cache[lp]
        rows, rhs, _cm, dm = system(lp)
        if warm:
            # The constraints do not depend on L_p: the last solution, moved
            # a little towards the start (the set is convex), is strictly
            # feasible, and near this one.
            x_warm = 0.99 * warm[-1][0] + 0.01 * x_start
            x, t_end = _barrier(rows, rhs, x_warm, g_con, h_con, _LINK_DET, t0=warm[-1][1] / 1e4)
        else:
            x, t_end = _barrier(rows, rhs, x_start, g_con, h_con, _LINK_DET)
        warm.append((x, t_end))
        solves += 1
        res = rows @ x - rhs
        # d/dL_p of the data rows (the prior's do not depend on it).
        dres = np.zeros_like(res)
        nd = len(c)
        dres[:nd] = lmat @ (sdiag * (dm[ls.idx] @ x))
        for k, i in enumerate(phys.fix):
            dres[nd + len(p_rhs) + k] = (dm[i] @ x) / (1e-6 * max(abs(phys.fix[i]), 1e-9))
        z = (math.log(lp) - math.log(phys.lp0)) / phys.lp_sd * prior_weight
        value = float(res @ res) + z * z
        deriv = 2 * float(res @ dres) * lp + 2 * z * prior_weight / phys.lp_sd
        cache[lp] = (x, value, deriv)
        return cache[lp]

    # Start: the least squares' BL / B when it is sensible, else the prior's;
    # search within 4 prior standard deviations of the prior's L_p.
    b_hat, bl_hat = ls.theta[kb["B"]], ls.theta[kb["BL"]]
    lo_u = math.log(phys.lp0) - 4 * phys.lp_sd
    hi_u = math.log(phys.lp0) + 4 * phys.lp_sd
    u = math.log(bl_hat / b_hat) if b_hat > 0 and bl_hat > 0 else math.log(phys.lp0)
    u = min(max(u, lo_u), hi_u)

    def deriv(uu: float) -> float:
        return solve(math.exp(uu))[2]

    # Secant steps on the derivative (extrapolating, at most four times the
    # last step, until it changes sign), then the Illinois variant of
    # regula falsi within the bracket, to |du| < tol.
    a, fa = u, deriv(u)
    b = min(max(a - 0.002 * math.copysign(1.0, fa), lo_u), hi_u)
    fb = deriv(b)
    for _ in range(12):
        if fa * fb <= 0 or b in (lo_u, hi_u):
            break
        nxt = b - fb * (b - a) / (fb - fa) if fb != fa else b + 4 * (b - a)
        if not (b - a) * (nxt - b) > 0 or abs(nxt - b) > 4 * abs(b - a):
            nxt = b + 4 * (b - a)
        nxt = min(max(nxt, lo_u), hi_u)
        a, fa, b, fb = b, fb, nxt, deriv(nxt)
        if abs(b - a) < tol:
            break
    u = b
    if fa * fb < 0 and abs(b - a) >= tol:
        side = 0
        for _ in range(40):
            u_new = (fa * b - fb * a) / (fa - fb)
            fu = deriv(u_new)
            done = abs(u_new - u) < tol
            u = u_new
            if fu == 0 or done:
                break
            if fu * fb > 0:
                b, fb = u, fu
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                a, fa = u, fu
                if side == 1:
                    fb *= 0.5
                side = 1
    lp = math.exp(u)
    x, _, _ = solve(lp)
    rows, rhs, cm, dm = system(lp)
    res = rows @ x - rhs
    # The covariance: the inverse Gauss-Newton Hessian over x and L_p, the
    # variables at a bound (the log would put them below it) held.
    jac = np.hstack([rows, np.zeros((len(rows), 1))])
    nd = len(c)
    jac[:nd, -1] = lmat @ (sdiag * (dm[ls.idx] @ x))
    prow = np.zeros(_NX + 1)
    prow[-1] = prior_weight / (phys.lp_sd * lp)
    jac = np.vstack([jac, prow])
    grad = rows.T @ res
    scale = np.array([phys.p_scale(i) for i in range(_NX)])
    at0 = [i for i in _BOUNDED if x[i] < 1e-6 * scale[i] and grad[i] >= 0]
    x = x.copy()
    for i in at0:
        x[i] = 0.0
    keep = [i for i in range(_NX + 1) if i not in at0]
    cov = np.zeros((_NX + 1, _NX + 1))
    jk = jac[:, keep]
    cov[np.ix_(keep, keep)] = np.linalg.pinv(jk.T @ jk)
    jt = np.hstack([cm, (dm @ x)[:, None]])
    theta = cm @ x
    theta_cov = jt @ cov @ jt.T
    f = phys.fields(x, lp)
    fg = np.hstack([phys.field_gradients(x), np.zeros((len(FIELDS), 1))])
    fg[_LP, -1] = 1.0
    var_f = np.einsum("ij,jk,ik->i", fg, cov, fg)
    prior_var = np.array(
        [
            (phys.sd[i] if FIELDS[i].split("[")[0] in ABSOLUTE else phys.f0[i] * phys.sd[i]) ** 2
            for i in range(len(FIELDS))
        ]
    )
    from_prior = var_f > 0.5 * prior_var * prior_weight**-2
    from_prior[_LL] = True
    bound_field = {13: "load_mass", 14: "wheel_rotor_inertia", 15: "arm_rotor_inertia"}
    bound_field.update({16 + j: FIELDS[18 + j] for j in range(4)})
    at_bound = [bound_field[i] for i in at0 if i in bound_field]
    return _Estimate(
        x=x,
        lp=lp,
        fields=f,
        theta=theta,
        theta_cov=theta_cov,
        field_sd=np.sqrt(np.maximum(var_f, 0.0)),
        from_prior=from_prior,
        at_bound=at_bound,
        data_cost=float(np.sum(res[:nd] ** 2)),
        prior_cost=float(np.sum(res[nd:] ** 2)) / prior_weight**2,
        solves=solves,
    )


def _robot_of(fields: F64, geometry: RobotParams) -> RobotParams:
    """The RobotParams with the geometry of ``geometry`` and the field vector
    ``fields`` (plausible by construction: checked)."""
    d = geometry.to_dict()
    for name, v in zip(FIELDS, fields, strict=True):
        if "[" in name:
            key, i = name.split("[")[0], int(name[-2])
            vec = list(d[key])
            vec[i] = float(v)
            d[key] = tuple(vec)
        else:
            d[name] = float(v)
    return RobotParams(**d)


MAX_ROWS = 2_000_000
"""The longest log :func:`identify` takes (33 min at 1 kHz)."""


DISTANCE_LIMIT = 5.0
"""How far, in the least squares' standard errors (the square root of the
data term ``|L delta - c|^2``: the sandwich covariance of the estimate),
the estimate may be moved from the least-squares one before :func:`identify`
warns: by physical consistency alone (the least-squares estimate is that
far from every physical robot: a model mismatch), or by the prior on top
of it (the prior disagrees with the log)."""

PRIOR_SIGMAS = 4.0
"""A field of the estimate further than this many of the prior's stated
standard deviations from the prior makes :func:`identify` warn that the
prior disagrees with the log (a prior 20 % off that claims 1 % puts fields
24 standard deviations off on ``docs/identification.md``'s logs; the
default prior, or one 20 % off that says so, at most 1.2)."""

GROUPS: dict[str, tuple[str, ...]] = {
    "balance": ("m11", "A", "B", "m13c", "m33c"),
    "arm": ("BL", "m34c", "m44"),
    "yaw": ("m22c", "p22", "q22"),
    "friction": ("b_w", "c_w", "b_a", "c_a"),
}
"""The parameter groups whose condition number :func:`identify` reports:
the travel and pitch (d and pitch rows), the arm, the yaw row, the friction."""

ARM_LEVEL = 0.1
"""A log whose arm angle ``psi = theta_p + theta_a`` deviates from level
(pi/2) by less than this RMS (rad) sees ``m22c`` and ``q22`` nearly only as
their sum (``sin^2 psi`` within about 1 % of 1): the yaw group counts the
sum, and their split is the prior's. The arm loop (47) holds the arm level,
so every log of twmr's controllers is such a log."""

REFERENCE_COLUMN = "ref_d"
"""The log column of an external position reference (motion capture: the
distance the axle centre travelled along the heading, m) from which
:func:`identify` calibrates the effective wheel radius."""


class IdentificationWarning(UserWarning):
    """Something :func:`identify` found that the user should know: one line
    each, the detail in :attr:`Identification.details`."""


class ExcitationWarning(IdentificationWarning):
    """The log excites the parameters too little (see :func:`identify`)."""


@dataclasses.dataclass(frozen=True)
class WheelRadius:
    """An effective wheel radius calibrated from a log
    (:func:`calibrate_wheel_radius`).

    Attributes
    ----------
    radius : float
        The effective (rolling) radius, m.
    nominal : float
        The radius with which the log's ``d`` was computed from the encoders.
    stderr : float
        Standard error of ``radius`` from the fit's residuals (m; for an end
        distance, one encoder count over the travel: the tape's own
        uncertainty is the user's to add).
    source : str
        ``"ref_d column"`` or ``"end distance"``.
    rows : int
        Rows used.
    """

    radius: float
    nominal: float
    stderr: float
    source: str
    rows: int

    @property
    def ratio(self) -> float:
        """``radius / nominal``."""
        return self.radius / self.nominal

    def __str__(self) -> str:
        return (
            f"{self.radius:.6g} m +- {self.stderr:.2g} ({100 * (self.ratio - 1):+.3f} % of the "
            f"nominal {self.nominal:g} m; from the {self.source}, {self.rows} rows)"
        )


def calibrate_wheel_radius(
    log: Log | Any,
    *,
    nominal: float | None = None,
    end_distance: float | None = None,
    column: str = REFERENCE_COLUMN,
) -> WheelRadius:
    """The effective wheel radius from a log with an external position
    reference.

    Encoders count wheel turns; the log's ``d`` is ``R_w`` times the wheel
    angle (plus the pitch). A tyre that deforms, or sinks into a soft floor,
    rolls on a smaller radius, so that ``d`` overstates the travel by
    ``R_w / R_eff``. With a reference of the true travel, ``R_eff = R_w *
    (true travel) / (logged travel)``:

    - a column ``column`` (motion capture: the distance the axle centre
      travelled along the heading, the quantity ``d`` is; rows where it is
      not finite are skipped): the least-squares slope of it against
      ``d`` (with an offset), its standard error the Newey-West one over
      0.5 s of rows;
    - or ``end_distance``: the distance measured from the start to the end
      of a straight run (m), against ``d[-1] - d[0]``.

    Parameters
    ----------
    log : Log or path
    nominal : float, optional
        The radius the log's ``d`` was computed with (default: the log's
        sensor description ``wheel_radius``).
    end_distance : float, optional
        Use a measured end distance instead of the column.
    column : str
        The reference column.

    Raises
    ------
    twmr.exceptions.InputError
        No nominal radius, no reference, or too little travel to calibrate.
    """
    lg = as_log(log)
    if nominal is None:
        nominal = (lg.meta.get("sensor") or {}).get("wheel_radius")
        if not isinstance(nominal, (int, float)) or isinstance(nominal, bool):
            raise InputError(
                "calibrate_wheel_radius: the log's sensor description gives no wheel_radius: "
                "pass nominal= (the radius its d was computed with)"
            )
    nominal = float(nominal)
    if not (math.isfinite(nominal) and nominal > 0):
        raise InputError(f"calibrate_wheel_radius: `nominal` must be > 0, got {nominal!r}")
    d = lg.state[:, 0]
    quantum = (
        2
        * math.pi
        * nominal
        / max(
            1.0,
            float((lg.meta.get("sensor") or {}).get("encoder_counts") or 0)
            * float((lg.meta.get("sensor") or {}).get("wheel_gear_ratio") or 1),
        )
    )
    if end_distance is not None:
        travel = float(d[-1] - d[0])
        if not (math.isfinite(end_distance) and end_distance > 0):
            raise InputError(f"`end_distance` must be a distance > 0 (m), got {end_distance!r}")
        if abs(travel) < 0.5:
            raise InputError(
                f"the log travels {travel:.3g} m from start to end: too little to calibrate the "
                "wheel radius from an end distance (drive a straight run of a few metres)"
            )
        ratio = end_distance / abs(travel)
        return WheelRadius(
            radius=ratio * nominal,
            nominal=nominal,
            stderr=ratio * nominal * quantum / abs(travel),
            source="end distance",
            rows=len(d),
        )
    if column not in lg.extra:
        raise InputError(
            f"calibrate_wheel_radius: the log has no `{column}` column (an external position "
            "reference); give end_distance= for a straight run"
        )
    ref = lg.extra[column]
    ok = np.isfinite(ref)
    x, yv = d[ok], ref[ok]
    if len(x) < 10 or float(np.ptp(x)) < 0.05:
        raise InputError(
            f"the `{column}` reference spans {float(np.ptp(x)) if len(x) else 0:.3g} m over "
            f"{len(x)} rows: too little to calibrate the wheel radius"
        )
    xc, yc = x - x.mean(), yv - yv.mean()
    sxx = float(xc @ xc)
    slope = float(xc @ yc) / sxx
    res = yc - slope * xc
    score = xc * res
    lags = max(1, int(round(0.5 / lg.period)))
    s = float(score @ score)
    for k in range(1, min(lags, len(score) - 1) + 1):
        s += 2 * (1 - k / (lags + 1)) * float(score[k:] @ score[:-k])
    se = math.sqrt(max(s, 0.0)) / sxx
    return WheelRadius(
        radius=slope * nominal,
        nominal=nominal,
        stderr=se * nominal,
        source=f"{column} column",
        rows=int(ok.sum()),
    )


def _rescaled(lg: Log, k: float) -> Log:
    """The log with its travel and yaw (and their rates) times ``k``: what
    the encoders measured with the wheel radius ``k R_w`` instead of
    ``R_w``."""
    state = lg.state.copy()
    state[:, [0, 1, 4, 5]] *= k
    return Log(t=lg.t, state=state, tau=lg.tau, extra=lg.extra, meta=lg.meta)


@dataclasses.dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    Attributes
    ----------
    names : tuple of str
        :data:`BASE`.
    value, stderr : ndarray (15,)
        The base parameters of the robot found (a physical robot) and their
        standard errors (of the estimate, log and prior together).
    identified : ndarray of bool (15,)
        Which the log determines: excited, and not part of a direction it
        cannot identify (``weak_directions``: there the prior decides).
    prior : ndarray (15,)
        The prior robot's base parameters (with the geometry used).
    robot : RobotParams
        The robot found: a plausible rigid-body robot whose base parameters
        are ``value`` (it loads without ``allow_implausible``).
    not_identifiable : list of str
        The RobotParams fields the log hardly informs (their variance after
        the log is more than half the prior's): they are the prior's.
    at_zero : list of str
        Fields (rotor inertias, friction, load) that the log would put below
        zero, held at 0.
    weak_directions : list of ndarray (15,)
        Unit directions of base-parameter space the log does not identify
        (e.g. ``m22c - q22`` when the arm stays level).
    condition_number : float
        Of the column-scaled, weighted regressor (1 is ideal).
    group_condition : dict of str to float
        The condition number of each parameter group (:data:`GROUPS`): how
        weakly the log determines the group's worst combination, the other
        parameters estimated too, relative to its best direction.
    residual_rms : ndarray (4,)
        RMS equation residual of the d, yaw, pitch and arm rows (N, N m, N m, N m).
    samples : int
        Rows of the regression (after filtering and decimation).
    warnings : list of str
        One line each (also issued as :class:`IdentificationWarning`).
    details : dict of str to str
        The detail of each warning (keys: ``excitation``, ``poorly_determined``,
        ``prior``, ``physical``, ``geometry``) and ``notes``.
    unconstrained, unconstrained_stderr : ndarray (15,)
        The weighted least-squares estimate alone (no prior, no physical
        constraint; the weak directions at the model of the last pass) and
        its standard errors.
    fields : dict of str to dict
        Per field of :data:`FIELDS`: ``value``, ``sd``, ``prior``,
        ``prior_sd`` (relative for positive fields, absolute for
        :data:`ABSOLUTE`), ``from_prior``.
    geometry : dict of str to str
        Where each field of :data:`GEOMETRY` came from.
    wheel_radius : WheelRadius or None
        The calibration used, if any.
    physical_distance, prior_distance : float
        How far physical consistency alone, and then the prior, move the
        estimate from the least-squares one, in its standard errors (see
        :data:`DISTANCE_LIMIT`).
    """

    names: tuple[str, ...]
    value: F64
    stderr: F64
    identified: npt.NDArray[np.bool_]
    prior: F64
    robot: RobotParams
    not_identifiable: list[str]
    at_zero: list[str]
    weak_directions: list[F64]
    condition_number: float
    group_condition: dict[str, float]
    residual_rms: F64
    samples: int
    warnings: list[str]
    details: dict[str, str]
    unconstrained: F64
    unconstrained_stderr: F64
    fields: dict[str, dict[str, Any]]
    geometry: dict[str, str]
    wheel_radius: WheelRadius | None
    physical_distance: float
    prior_distance: float

    def table(self, true: RobotParams | None = None) -> list[dict[str, Any]]:
        """One dict per base parameter: ``name``, ``value``, ``stderr``,
        ``identified``, ``unit`` and, with ``true``, ``true`` and ``error``
        (relative)."""
        ref = None if true is None else base_parameters(true)
        rows = []
        for i, n in enumerate(self.names):
            row: dict[str, Any] = {
                "name": n,
                "value": float(self.value[i]),
                "stderr": float(self.stderr[i]),
                "identified": bool(self.identified[i]),
                "unit": BASE_DOC[n][1],
            }
            if ref is not None:
                row["true"] = float(ref[i])
                row["error"] = (
                    float((self.value[i] - ref[i]) / abs(ref[i])) if ref[i] != 0 else float("nan")
                )
            rows.append(row)
        return rows

    def to_dict(self) -> dict[str, Any]:
        """Everything, as JSON-serialisable values."""
        return {
            "base_parameters": self.table(),
            "prior": dict(zip(self.names, map(float, self.prior), strict=True)),
            "unconstrained": dict(zip(self.names, map(float, self.unconstrained), strict=True)),
            "unconstrained_stderr": dict(
                zip(self.names, map(float, self.unconstrained_stderr), strict=True)
            ),
            "robot": self.robot.to_dict(),
            "fields": self.fields,
            "not_identifiable": list(self.not_identifiable),
            "at_zero": list(self.at_zero),
            "weak_directions": [
                dict(zip(self.names, map(float, w), strict=True)) for w in self.weak_directions
            ],
            "condition_number": self.condition_number,
            "group_condition": dict(self.group_condition),
            "residual_rms": [float(v) for v in self.residual_rms],
            "samples": self.samples,
            "warnings": list(self.warnings),
            "details": dict(self.details),
            "geometry": {
                k: {"value": getattr(self.robot, k), "source": v} for k, v in self.geometry.items()
            },
            "wheel_radius": None
            if self.wheel_radius is None
            else dataclasses.asdict(self.wheel_radius),
            "physical_distance": self.physical_distance,
            "prior_distance": self.prior_distance,
        }

    def report(self) -> str:
        """The identification's report (Markdown): the warnings with their
        detail, the base parameters (estimate, least squares alone, prior),
        the groups' condition numbers, the directions the log cannot see,
        every field with its prior, the geometry and where it came from."""
        out = ["# Identification report", ""]
        out.append(
            f"{self.samples} regression rows; condition number {self.condition_number:.3g}; "
            "residual RMS "
            + ", ".join(f"{v:.3g}" for v in self.residual_rms)
            + " (d: N; yaw, pitch, arm: N m)."
        )
        out += ["", "## Warnings", ""]
        if not self.warnings:
            out.append("None.")
        for line in self.warnings:
            out.append(f"- {line}")
        for key, text in self.details.items():
            if key != "notes":
                out += ["", f"**{key}**: {text}"]
        if self.details.get("notes"):
            out += ["", "**notes**: " + self.details["notes"]]
        out += [
            "",
            "## Base parameters",
            "",
            "| parameter | unit | estimate | std. error | least squares alone | std. error "
            "| prior | from the log |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for i, n in enumerate(self.names):
            out.append(
                f"| `{n}` | {BASE_DOC[n][1]} | {self.value[i]:.6g} | {self.stderr[i]:.2g} | "
                f"{self.unconstrained[i]:.6g} | {self.unconstrained_stderr[i]:.2g} | "
                f"{self.prior[i]:.6g} | {'yes' if self.identified[i] else 'no'} |"
            )
        out += ["", "## Parameter groups", "", "| group | parameters | condition number |"]
        out.append("| --- | --- | --- |")
        for g, c in self.group_condition.items():
            out.append(f"| {g} | {', '.join(GROUPS[g])} | {c:.3g} |")
        out += ["", "## Directions the log cannot see (the prior decides)", ""]
        if not self.weak_directions:
            out.append("None.")
        for w in self.weak_directions:
            out.append(f"- {_direction(w)}")
        out += [
            "",
            "## Fields",
            "",
            "| field | estimate | std. dev. | prior | prior std. dev. | decided by |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for name, f in self.fields.items():
            psd = f["prior_sd"]
            shown = f"{psd:.3g}" if name.split("[")[0] in ABSOLUTE else f"{100 * psd:.3g} %"
            who = "the prior" if f["from_prior"] else "the log"
            if name in self.at_zero:
                who = "the bound (0)"
            out.append(
                f"| `{name}` | {f['value']:.6g} | {f['sd']:.2g} | {f['prior']:.6g} | {shown} "
                f"| {who} |"
            )
        out += ["", "## Geometry", "", "| field | value | from |", "| --- | --- | --- |"]
        for name, src in self.geometry.items():
            out.append(f"| `{name}` | {getattr(self.robot, name):.6g} | {src} |")
        if self.wheel_radius is not None:
            out += ["", f"Effective wheel radius: {self.wheel_radius}."]
        out += [
            "",
            "## Fit",
            "",
            "The estimate's distance from the least-squares one, in its standard errors: "
            f"{self.physical_distance:.3g} for physical consistency alone, "
            f"{self.prior_distance:.3g} more with the prior.",
        ]
        return "\n".join(out) + "\n"

    def __repr__(self) -> str:
        k = int(self.identified.sum())
        return (
            f"Identification({k} of {len(self.names)} base parameters from {self.samples} "
            f"samples, condition number {self.condition_number:.3g}, "
            f"{len(self.warnings)} warning(s))"
        )


def _direction(w: F64) -> str:
    big = np.flatnonzero(np.abs(w) >= 0.2)
    return " ".join(f"{w[i]:+.2f} {BASE[i]}" for i in big[np.argsort(-np.abs(w[big]))])


def mass_matrix(params: RobotParams, theta: npt.ArrayLike, q: npt.ArrayLike) -> F64:
    """The mass matrix ``M(q)`` (N, 4, 4) of the robot with base parameters
    ``theta`` and the geometry of ``params``, at N configurations ``q``
    (N, 4): the coefficients of ``q''`` in :func:`regressor` times ``theta``."""
    th = np.asarray(theta, dtype=float)
    qq = np.atleast_2d(np.asarray(q, dtype=float))
    c = {k: float(th[i]) for i, k in enumerate(BASE)}
    tp, ta = qq[:, 2], qq[:, 3]
    sp, cp, ca = np.sin(tp), np.cos(tp), np.cos(ta)
    spsi, cpsi = np.sin(tp + ta), np.cos(tp + ta)
    m = np.zeros((len(qq), 4, 4))
    m[:, 0, 0] = c["m11"]
    m[:, 0, 2] = m[:, 2, 0] = c["A"] * cp + c["B"] * cpsi + c["m13c"]
    m[:, 0, 3] = m[:, 3, 0] = c["B"] * cpsi
    m[:, 1, 1] = c["m22c"] + c["p22"] * sp**2 + c["q22"] * spsi**2 + 2 * c["BL"] * sp * spsi
    m[:, 2, 2] = c["m33c"] + 2 * c["BL"] * ca
    m[:, 2, 3] = m[:, 3, 2] = c["m34c"] + c["BL"] * ca
    m[:, 3, 3] = c["m44"]
    return m


def mass_rate_regressor(params: RobotParams, q: npt.ArrayLike, qd: npt.ArrayLike) -> F64:
    """``Y_mdot`` (N, 4, 15) with ``Y_mdot @ theta = dM/dt(q, q') q'`` for the
    robot with base parameters ``theta`` (``M`` of :func:`mass_matrix`,
    which depends on the pitch and the arm angle only)."""
    q, qd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, qd))
    tp, ta = q[:, 2], q[:, 3]
    v, wf, wp, wa = qd.T
    sp, cp, sa = np.sin(tp), np.cos(tp), np.sin(ta)
    spsi, cpsi = np.sin(tp + ta), np.cos(tp + ta)
    wpsi = wp + wa
    c = {k: i for i, k in enumerate(BASE)}
    y = np.zeros((len(q), 4, len(BASE)))
    y[:, 0, c["A"]] = -sp * wp**2
    y[:, 0, c["B"]] = -spsi * wpsi**2
    y[:, 1, c["p22"]] = 2 * sp * cp * wp * wf
    y[:, 1, c["q22"]] = 2 * spsi * cpsi * wpsi * wf
    y[:, 1, c["BL"]] = 2 * (cp * spsi * wp + sp * cpsi * wpsi) * wf
    y[:, 2, c["A"]] = -sp * wp * v
    y[:, 2, c["B"]] = -spsi * wpsi * v
    y[:, 2, c["BL"]] = -sa * wa * (2 * wp + wa)
    y[:, 3, c["B"]] = -spsi * wpsi * v
    y[:, 3, c["BL"]] = -sa * wa * wp
    return y


def _bias_less_mass_rate(params: RobotParams, q: F64, qd: F64) -> F64:
    """:func:`_bias_terms` as an (N, 4, 15) array."""
    return _dense(_bias_terms(params, q, qd), len(q))


def _acc_regressor(params: RobotParams, q: F64, a: F64) -> F64:
    """:func:`_acc_terms` as an (N, 4, 15) array: ``_acc_regressor(p, q, a)
    @ theta = M(q) a``."""
    return _dense(_acc_terms(params, q, a), len(q))


def _dense(entries: dict[tuple[int, int], F64], n: int) -> F64:
    """The (n, 4, 15) regressor whose non-zero entries are ``entries``
    ((row, column) -> values at the n samples)."""
    y = np.zeros((n, 4, len(BASE)))
    for (row, col), val in entries.items():
        y[:, row, col] = val
    return y


def _window_sums_sparse(
    entries: dict[tuple[int, int], F64], kernel: F64, starts: slice, count: int
) -> F64:
    """:func:`_window_sums` of :func:`_dense` ``(entries)``, summing only the
    non-zero entries (a third of the regressor's 60)."""
    keys = list(entries)
    packed = np.column_stack([entries[k] for k in keys])
    sums = _window_sums(packed, kernel, starts, count)
    out = np.zeros((count, 4, len(BASE)))
    for j, (row, col) in enumerate(keys):
        out[:, row, col] = sums[:, j]
    return out


def _bias_terms(params: RobotParams, q: F64, qd: F64) -> dict[tuple[int, int], F64]:
    """The non-zero entries of ``regressor(q, q', 0) -
    mass_rate_regressor(q, q')`` without the Coulomb columns (zero): the
    gravity, velocity and viscous terms less ``dM/dt q'``, in closed form
    (many terms cancel; tested against the difference)."""
    g, r, h = params.gravity, params.wheel_radius, 0.5 * params.tread
    tp, ta = q[:, 2], q[:, 3]
    v, wf, wp, wa = qd.T
    sp, cp, sa = np.sin(tp), np.cos(tp), np.sin(ta)
    spsi, cpsi = np.sin(tp + ta), np.cos(tp + ta)
    wpsi = wp + wa
    w_fwd, w_turn = v / r - wp, wf * h / r
    wf2 = wf * wf
    c = {k: i for i, k in enumerate(BASE)}
    e: dict[tuple[int, int], F64] = {}
    e[0, c["A"]] = -sp * wf2
    e[0, c["B"]] = -spsi * wf2
    e[0, c["b_w"]] = 2 * w_fwd / r
    e[1, c["A"]] = sp * v * wf
    e[1, c["B"]] = spsi * v * wf
    e[1, c["b_w"]] = 2 * h / r * w_turn
    e[2, c["A"]] = sp * (wp * v - g)
    e[2, c["B"]] = spsi * (wpsi * v - g)
    e[2, c["BL"]] = -np.sin(2 * tp + ta) * wf2
    e[2, c["p22"]] = -sp * cp * wf2
    e[2, c["q22"]] = -spsi * cpsi * wf2
    e[2, c["b_w"]] = -2 * w_fwd
    e[3, c["B"]] = spsi * (wpsi * v - g)
    e[3, c["BL"]] = sa * wp * wpsi - sp * cpsi * wf2
    e[3, c["q22"]] = -spsi * cpsi * wf2
    e[3, c["b_a"]] = wa
    return e


def _logcosh(x: F64) -> F64:
    ax = np.abs(x)
    out: F64 = ax + np.log1p(np.exp(-2.0 * ax)) - math.log(2.0)
    return out


def tick_mean_tanh(v0: npt.ArrayLike, v1: npt.ArrayLike, scale: float) -> F64:
    """The mean of ``tanh(v / scale)`` over a tick along which ``v`` goes
    linearly from ``v0`` to ``v1`` (a constant acceleration: a zero-order-hold
    torque): ``scale (logcosh(v1 / scale) - logcosh(v0 / scale)) / (v1 -
    v0)``, and ``tanh(m) - tanh(m) sech(m)^2 dv^2 / 12`` (``m`` the midpoint,
    ``dv = (v1 - v0) / scale``; error O(dv^4)) where ``|dv| < 1e-3``, whose
    difference quotient would lose digits."""
    a = np.asarray(v0, dtype=float) / scale
    b = np.asarray(v1, dtype=float) / scale
    dv = b - a
    small = np.abs(dv) < 1e-3
    safe = np.where(small, 1.0, dv)
    exact = (_logcosh(b) - _logcosh(a)) / safe
    th = np.tanh(0.5 * (a + b))
    approx = th - th * (1.0 - th * th) * dv * dv / 12.0
    out: F64 = np.where(small, approx, exact)
    return out


def _acc_terms(params: RobotParams, q: F64, a: F64) -> dict[tuple[int, int], F64]:
    """The non-zero entries of the columns of :func:`regressor` that
    multiply ``q''``, at ``q'' = a``."""
    del params  # the acceleration terms do not involve the geometry
    tp, ta = q[:, 2], q[:, 3]
    ad, af, ap, aa = a.T
    sp, cp, ca = np.sin(tp), np.cos(tp), np.cos(ta)
    spsi, cpsi = np.sin(tp + ta), np.cos(tp + ta)
    c = {k: i for i, k in enumerate(BASE)}
    e: dict[tuple[int, int], F64] = {}
    e[0, c["m11"]] = ad
    e[0, c["A"]] = cp * ap
    e[0, c["B"]] = cpsi * (ap + aa)
    e[0, c["m13c"]] = ap
    e[1, c["m22c"]] = af
    e[1, c["p22"]] = sp**2 * af
    e[1, c["q22"]] = spsi**2 * af
    e[1, c["BL"]] = 2 * sp * spsi * af
    e[2, c["A"]] = cp * ad
    e[2, c["B"]] = cpsi * ad
    e[2, c["m13c"]] = ad
    e[2, c["m33c"]] = ap
    e[2, c["m34c"]] = aa
    e[2, c["BL"]] = 2 * ca * ap + ca * aa
    e[3, c["B"]] = cpsi * ad
    e[3, c["m34c"]] = ap
    e[3, c["m44"]] = aa
    e[3, c["BL"]] = ca * ap
    return e


def _window_sums(x: F64, kernel: F64, starts: slice, count: int) -> F64:
    """``sum_l kernel[l] x[s + l]`` for the ``count`` window starts ``s`` of
    the slice ``starts`` (a strided sum: no copy of the windows)."""
    out = np.zeros((count,) + x.shape[1:])
    step = starts.step or 1
    for lag, kl in enumerate(kernel):
        first = starts.start + lag
        out += kl * x[first : first + step * (count - 1) + 1 : step]
    return out


def _per_sample(tick_kernel: F64) -> F64:
    """The weights on the W samples of a window that apply ``tick_kernel``
    (W - 1 weights) to the trapezoid means of its ticks."""
    out = np.zeros(len(tick_kernel) + 1)
    out[:-1] += 0.5 * tick_kernel
    out[1:] += 0.5 * tick_kernel
    return out


class _Filtered:
    """The filtered log, from which :meth:`equations` builds the regression
    for a model of the robot (the model shapes only the velocity ripple
    within a filter window, :meth:`fine_velocity`, and the small terms of
    ``M``'s variation along the window)."""

    def __init__(
        self, lg: Log, prior: RobotParams, window: int, order: int, pitch_from: str, step: int
    ) -> None:
        dt = lg.period
        pos = lg.state[:, :4]
        self.prior, self.window, self.order, self.dt = prior, window, order, dt
        self.q = savgol(pos, window, order, 0, dt)
        self.qd = savgol(pos, window, order, 1, dt)
        self.qdd = savgol(pos, window, order, 2, dt)
        if pitch_from == "gyro":
            # The pitch rate is the smoothed gyro; the acceleration the filter's
            # second derivative of the gyro's integral (trapezoid rule), so that
            # it sees the accelerations through the same kernel as the encoders
            # (a constant gyro bias integrates to a ramp, which it ignores).
            gyro = lg.state[:, 6]
            angle = np.concatenate([[0.0], np.cumsum(0.5 * (gyro[1:] + gyro[:-1]) * dt)])
            self.qd[:, 2] = savgol(gyro, window, order, 0, dt)
            self.qdd[:, 2] = savgol(angle, window, order, 2, dt)
        elif pitch_from != "angle":
            raise InputError(f"`pitch_from` must be 'angle' or 'gyro', got {pitch_from!r}")
        half = window // 2
        n = len(self.q)  # smoothed sample s is log row half + s
        # Filtered centres c (smoothed samples) whose window of ticks
        # [c - half, c + half - 1] lies where the fine velocity is defined
        # (smoothed samples [half, n - half), fine sample j = s - half).
        self.centres = np.arange(window - 1, n - window + 1, step)
        if len(self.centres) < 1:
            raise InputError(f"the log ({len(lg.t)} rows) is too short for the filter window")
        self.starts = slice(int(self.centres[0]) - 2 * half, None, step)
        self.k = zoh_kernel(window, order, dt)
        # -K' over each tick (K piecewise linear): g_k = sum_{j > k} c_j.
        c2 = savgol_coefficients(window, order, 2, dt)
        self.g = np.cumsum(c2[::-1])[::-1][1:] * dt
        # The torque over the tick from smoothed sample s to s + 1 is log
        # row half + s.
        self.e_tau = input_torques(prior, lg.tau[half : half + n - 1])
        self.h_smooth = regressor(prior, self.q[:-1], self.qd[:-1], np.zeros_like(self.q[:-1]))
        c = self.centres
        # Torques of the window of centre c: log rows c .. c + W - 2.
        tau_k = _window_sums(lg.tau, self.k, slice(int(c[0]), None, step), len(c))
        self.rhs = input_torques(prior, tau_k)
        self.y_acc = _acc_regressor(prior, self.q[c], self.qdd[c])

    def fine_velocity(self, theta: F64) -> F64:
        """The velocity of :meth:`fine_state`."""
        return self.fine_state(theta)[1]

    def fine_state(self, theta: F64) -> tuple[F64, F64]:
        """The positions and velocities at every smoothed sample of
        ``[half, n - half)``: the filter's (which average the torque's
        tick-to-tick chatter away, and smooth the motion to a cubic over the
        window) plus what the model ``theta`` predicts they miss.

        The model's accelerations ``a = M^-1 (E tau - h)`` along the smoothed
        trajectory, integrated exactly over each zero-order-hold tick, give
        a velocity ``v_m`` and a position ``x_m``; ``v_m - SG'(x_m)`` and
        ``x_m - SG(x_m)`` are what the filter misses of them: the ripple, and
        the motion that is not a cubic over the window. An error of the
        model that is smooth over the window (a bias, a drift) is removed
        with the filter's own trend; what remains is the model's error in
        the high-frequency response ``M^-1 E`` to the torque, i.e. the
        relative error of its inertias times the ripple."""
        dt, w = self.dt, self.window
        half = w // 2
        m = mass_matrix(self.prior, theta, self.q[:-1])
        f = self.e_tau - self.h_smooth @ theta
        a = np.linalg.solve(m, f[:, :, None])[:, :, 0]
        v = np.zeros((len(self.q), 4))
        v[1:] = np.cumsum(a * dt, axis=0)
        x = np.zeros_like(v)
        x[1:] = np.cumsum(v[:-1] * dt + 0.5 * a * dt * dt, axis=0)
        vel: F64 = self.qd[half:-half] + v[half:-half] - savgol(x, w, self.order, 1, dt)
        pos: F64 = self.q[half:-half] + x[half:-half] - savgol(x, w, self.order, 0, dt)
        return pos, vel

    def equations(self, theta: F64) -> tuple[F64, F64]:
        """The regression ``Y theta = rhs``, (n, 4, 15) and (n, 4), with the
        model ``theta`` for what the filter misses of the motion
        (:meth:`fine_state`).

        At each centre ``c`` the equation of motion integrated against the
        filter's kernel ``K`` (:func:`zoh_kernel`): ``int K M(q) q'' ds +
        int K (h - F) ds = int K E tau ds``. The first term is ``M(q_c)
        SG''(q)`` plus ``int K (M(q) - M(q_c)) q'' ds``, which integrates by
        parts to ``sum_k g_k int_k (M(q) - M(q_c)) q' ds - int K dM/dt q'
        ds`` (``g_k = -K'`` on tick ``k``): exact for any ``M`` along the
        window, where the constant-``M`` approximation would leave the
        change of ``M`` times the chattering accelerations in the residual.
        The gravity, velocity and friction terms and ``M`` take the fine
        positions and velocities (:meth:`fine_state`); the
        velocity is linear along a tick (a zero-order-hold torque), so the
        trapezoid of each tick's ends is exact for the terms linear in it,
        and the Coulomb terms ``tanh(w / omega_c)``, which switch within a
        fraction of a tick, take their exact tick mean
        (:func:`tick_mean_tanh`)."""
        p, n_c, starts = self.prior, len(self.centres), self.starts
        qf, vf = self.fine_state(theta)
        cw, ca = BASE.index("c_w"), BASE.index("c_a")
        total = _window_sums_sparse(_bias_terms(p, qf, vf), _per_sample(self.k), starts, n_c)
        g_s = _per_sample(self.g)
        total += _window_sums_sparse(_acc_terms(p, qf, vf), g_s, starts, n_c)
        total -= _acc_regressor(p, self.q[self.centres], _window_sums(vf, g_s, starts, n_c))
        r, hh, wc = p.wheel_radius, 0.5 * p.tread, p.friction_smoothing_velocity
        wr = (vf[:, 0] + hh * vf[:, 1]) / r - vf[:, 2]
        wl = (vf[:, 0] - hh * vf[:, 1]) / r - vf[:, 2]
        tr, tl, ta = (
            _window_sums(tick_mean_tanh(x[:-1], x[1:], wc), self.k, starts, n_c)
            for x in (wr, wl, vf[:, 3])
        )
        total[:, 0, cw] += (tr + tl) / r
        total[:, 1, cw] += hh / r * (tr - tl)
        total[:, 2, cw] -= tr + tl
        total[:, 3, ca] += ta
        return self.y_acc + total, self.rhs


def _fit(
    y: F64,
    rhs: F64,
    theta_ref: F64,
    free: npt.NDArray[np.bool_],
    condition_limit: float,
    lags: int,
) -> _LeastSquares:
    """Weighted least squares with the weak directions kept at ``theta_ref``.

    The columns ``free`` of ``y`` are estimated, the others held at
    ``theta_ref``. In the column-scaled, row-weighted regressor, directions
    of parameter space whose singular value is below ``1 / condition_limit``
    of the largest are not identifiable: the estimate is ``theta_ref`` plus
    the least-squares correction in the span of the other directions (a
    truncated SVD about ``theta_ref``). The rows of the four equations are
    weighted by the inverse of their residual variance (two-step WLS); the
    standard errors are the Newey-West sandwich over ``lags`` neighbouring
    rows.
    """
    weights = np.ones(4)
    idx = np.flatnonzero(free)
    for _ in range(2):  # OLS, then WLS with per-row weights from its residuals
        sw = np.sqrt(weights)
        a = (y[:, :, idx] * sw[None, :, None]).reshape(-1, len(idx))
        scale = np.maximum(np.sqrt(np.sum(a**2, axis=0)), 1e-300)
        an = a / scale
        # Singular values and right vectors of the scaled matrix from its
        # Gram matrix (15 x 15: fast, and accurate for the directions kept).
        ev, v = np.linalg.eigh(an.T @ an)
        ev, v = np.maximum(ev[::-1], 0.0), v[:, ::-1]
        s = np.sqrt(ev)
        keep = s >= s[0] / condition_limit
        vk, sk = v[:, keep], s[keep]
        b0 = ((rhs - np.einsum("nrk,k->nr", y, theta_ref)) * sw).reshape(-1)
        g = an.T @ b0
        delta_n = vk @ ((vk.T @ g) / sk**2)
        res = (b0 - an @ delta_n).reshape(-1, 4) / sw
        var = np.mean(res**2, axis=0)
        used = weights
        weights = 1.0 / np.maximum(var, 1e-300)
    theta = theta_ref.copy()
    theta[idx] += delta_n / scale
    # Covariance of the estimate: the sandwich H^-1 G H^-1 with H^-1 the
    # truncated inverse V_k S_k^-2 V_k^T of the scaled normal matrix and G
    # the Newey-West (Bartlett) estimate of the covariance of the score
    # sum_i a_i r_i, over `lags` neighbouring samples: the residuals of
    # overlapping filter windows are correlated, and their variance changes
    # along the run, which the textbook sigma^2 (A^T A)^-1 would ignore.
    r_all = (b0 - an @ delta_n).reshape(-1, 4)
    gs = np.einsum("nrk,nr->nk", an.reshape(-1, 4, an.shape[1]), r_all)
    score = gs.T @ gs
    for lag in range(1, lags + 1):
        c = gs[lag:].T @ gs[:-lag]
        score += (1 - lag / (lags + 1)) * (c + c.T)
    dof = len(gs) / max(1.0, len(gs) - float(keep.sum()))
    h_inv = (vk / sk**2) @ vk.T
    cov_n = h_inv @ score @ h_inv * dof
    stderr = np.zeros(len(BASE))
    stderr[idx] = np.sqrt(np.maximum(np.diag(cov_n), 0.0)) / scale
    # How much larger the sandwich variance is than the textbook one
    # (1 / s^2 per direction, the rows weighted to unit variance).
    inflation = float(np.mean(np.einsum("ij,ik,kj->j", vk, cov_n, vk) * sk**2))
    directions = []
    for j in np.flatnonzero(~keep):
        d = np.zeros(len(BASE))
        d[idx] = v[:, j] / scale
        directions.append(d / np.linalg.norm(d))
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    ok = ev > 1e-14 * ev[0]
    d_full = v[:, ok] @ ((v[:, ok].T @ g) / ev[ok])
    rss_full = float(np.sum((b0 - an @ d_full) ** 2))
    return _LeastSquares(
        idx=idx,
        theta_ref=theta_ref.copy(),
        scale=scale,
        ev=ev,
        v=v,
        keep=keep,
        g=g,
        cov_n=cov_n,
        rss_full=rss_full,
        theta=theta,
        stderr=stderr,
        cond=cond,
        rms=np.sqrt(var),
        directions=directions,
        inflation=max(inflation, 1.0),
        weights=used,
    )


def _group_condition(ls: _LeastSquares, arm_level: bool) -> dict[str, float]:
    """The condition number of each group of :data:`GROUPS`: the largest
    singular value of the column-scaled, weighted regressor over the
    smallest of the group's block once the other columns are estimated too
    (the Schur complement of the Gram matrix). With ``arm_level``, ``m22c``
    and ``q22`` count as their sum (see :data:`ARM_LEVEL`)."""
    names = [BASE[i] for i in ls.idx]
    gram = (ls.v * ls.ev) @ ls.v.T
    if arm_level and "m22c" in names and "q22" in names:
        j, k = names.index("m22c"), names.index("q22")
        t = np.eye(len(names))
        t[k, j] = 1.0  # column m22c + q22 in place of m22c
        t = np.delete(t, k, axis=1)
        gram = t.T @ gram @ t
        d = np.sqrt(np.diag(gram))
        gram = gram / np.outer(d, d)
        names = [n for n in names if n != "q22"]
    top = float(np.linalg.eigvalsh(gram)[-1])
    out: dict[str, float] = {}
    for group, members in GROUPS.items():
        g = [i for i, n in enumerate(names) if n in members]
        if not g:
            out[group] = float("inf")
            continue
        o = [i for i in range(len(names)) if i not in g]
        s = gram[np.ix_(g, g)]
        if o:
            s = s - gram[np.ix_(g, o)] @ np.linalg.pinv(gram[np.ix_(o, o)]) @ gram[np.ix_(o, g)]
        low = float(np.linalg.eigvalsh(s)[0])
        out[group] = math.sqrt(top / low) if low > 0 else float("inf")
    return out


def identify(
    log: Log | Any,
    *,
    prior: Prior | RobotParams | None = None,
    window: float = 0.15,
    order: int = 3,
    decimate: int | None = None,
    pitch_from: str = "angle",
    fix: Sequence[str] = (),
    condition_limit: float = 100.0,
    relative_stderr_limit: float = 0.05,
    model_passes: int = 2,
    wheel_radius: float | WheelRadius | None = None,
) -> Identification:
    """Identify the robot from a log: the physical robot nearest the log and
    the prior.

    The filtered equation of motion gives a weighted least-squares problem
    in the 15 base parameters. Its solution alone need not be a robot (a
    negative inertia, an inertia breaking the triangle inequality, a
    negative friction), and along directions the log cannot see it is
    undetermined. So the estimate is the robot, among those that can exist
    (positive masses and lengths, positive definite mass distributions of
    the body, the arm and the wheels, rotor inertias, friction and load at
    least 0: a log-Cholesky parametrization, see ``_Physical``), that
    minimizes the least squares' misfit (measured with its standard errors)
    plus the prior's terms (each field's deviation from the prior over its
    stated uncertainty). The robot found always loads as a plausible
    ``RobotParams``.

    Parameters
    ----------
    log : Log or path
        A log (:func:`twmr.read_log`) of the robot moving; uniformly sampled.
    prior : Prior or RobotParams, optional
        What is known of the robot (:class:`Prior`; a RobotParams is a prior
        with that robot, its geometry and the default uncertainties). Default
        :meth:`Prior.default`: the reference robot within a factor of 2-3,
        the geometry (wheel radius, tread, gear ratios, limits) from the
        log's metadata.
    window : float
        Savitzky-Golay window (s), rounded to an odd number of samples
        (0.15 s: the trade of quantization noise against smoothing,
        ``docs/identification.md``).
    order : int
        Savitzky-Golay polynomial order (3: the acceleration of a cubic is
        exact).
    decimate : int, optional
        Keep every ``decimate``-th filtered sample (default: a quarter of the
        window, so the residuals of neighbouring rows are nearly independent).
    pitch_from : {"angle", "gyro"}
        Pitch acceleration from the logged pitch angle, filtered like the
        encoders (default), or from the gyro column ``theta_p_dot``: its
        integral filtered like the encoders (a constant bias drops out), for
        a noisy pitch estimate.
    fix : sequence of str
        Base parameters held at the prior's values (e.g. the friction of a
        robot known to have none).
    condition_limit : float
        Directions of parameter space whose singular value in the
        column-scaled, weighted regressor is below ``1 / condition_limit`` of
        the largest are not identifiable from the log (reported; the prior
        decides them), and a parameter group with a larger condition number
        is warned as weakly excited.
    relative_stderr_limit : float
        Identified parameters with a larger relative standard error are
        warned as poorly determined.
    model_passes : int
        How many times the regression is built and solved: the velocity
        within each filter window is the filter's plus the ripple a model
        predicts from the logged torque (``_Filtered.fine_state``), the prior
        in the first pass, the previous pass's robot in the next ones.
    wheel_radius : float or WheelRadius, optional
        The effective wheel radius (:func:`calibrate_wheel_radius`): the
        log's travel and yaw are rescaled to it, and the robot found has it.
        Default: calibrated from the log's :data:`REFERENCE_COLUMN` when it
        has one, else the geometry's.

    Returns
    -------
    Identification

    Warns
    -----
    ExcitationWarning
        A column the log never excites, a parameter group weaker than
        ``condition_limit``, a poorly determined parameter.
    IdentificationWarning
        The prior disagrees with the log (a field more than
        :data:`PRIOR_SIGMAS` of its standard deviations from the prior, or
        the prior moving the estimate more than :data:`DISTANCE_LIMIT` of its
        standard errors from the log's);
        the least-squares estimate is far from any physical robot (a model
        mismatch); the geometry is the reference robot's because neither the
        prior nor the log gives it.

    Raises
    ------
    twmr.exceptions.InputError
        A log too short for the filter or longer than :data:`MAX_ROWS`, an
        unknown base parameter in ``fix``.
    """
    lg = as_log(log)
    if len(lg) > MAX_ROWS:
        raise InputError(
            f"identify: {len(lg)} rows, more than the {MAX_ROWS} it takes (the regressor "
            "at every row would need ~0.5 kB each); identify a part (Log.slice)"
        )
    pr = _as_prior(prior)
    unknown = [f for f in fix if f not in BASE]
    if unknown:
        raise InputError(f"`fix`: unknown base parameter(s) {', '.join(unknown)}; see BASE")
    if not 1 <= order <= 6:
        raise InputError(f"`order` must be 1 to 6, got {order}")
    dt = lg.period
    w = max(order + 2, int(round(window / dt)))
    w += 1 - w % 2
    step = max(1, w // 4) if decimate is None else int(decimate)
    if step < 1:
        raise InputError(f"`decimate` must be >= 1, got {decimate}")
    if not 1 <= model_passes <= 10:
        raise InputError(f"`model_passes` must be 1 to 10, got {model_passes}")
    geometry, sources = prior_geometry(pr, lg)
    calibration: WheelRadius | None = None
    radius: float | None
    if isinstance(wheel_radius, WheelRadius):
        calibration, radius = wheel_radius, wheel_radius.radius
    elif wheel_radius is None and REFERENCE_COLUMN in lg.extra:
        calibration = calibrate_wheel_radius(lg, nominal=geometry.wheel_radius)
        radius = calibration.radius
    else:
        radius = None if wheel_radius is None else float(wheel_radius)
    if radius is not None:
        if not (math.isfinite(radius) and radius > 0):
            raise InputError(f"`wheel_radius` must be > 0 (m), got {radius!r}")
        lg = _rescaled(lg, radius / geometry.wheel_radius)
        geometry = geometry.replace(wheel_radius=radius, allow_implausible=True)
        sources["wheel_radius"] = "calibrated" if calibration is not None else "given"
    filt = _Filtered(lg, geometry, w, order, pitch_from, step)
    theta_prior = base_parameters(geometry)
    phys = _Physical(pr, geometry, {BASE.index(n): float(theta_prior[BASE.index(n)]) for n in fix})
    lags = 2 * max(1, -(-w // step))
    theta_model = theta_prior
    for _pass in range(model_passes):
        y, rhs = filt.equations(theta_model)
        free = np.array([n not in fix for n in BASE])
        # Columns the log never excites (e.g. the yaw row if the robot never
        # turns) are not identifiable at all.
        col_norm = np.sqrt(np.sum(y**2, axis=(0, 1)))
        excited = col_norm > 1e-12 * max(float(col_norm.max()), 1e-300)
        free &= excited
        ls = _fit(y, rhs, theta_model, free, condition_limit, lags)
        last = _pass == model_passes - 1
        est = _estimate(ls, phys, tol=1e-7 if last else 1e-4)
        # The next pass models the velocity ripple with the robot found.
        theta_model = est.theta
    robot = _robot_of(est.fields, geometry)
    # The physical robot nearest the log alone: how far physical consistency,
    # and then the prior, move the estimate from the least squares' (in its
    # standard errors).
    bare = _estimate(ls, phys, prior_weight=1e-3, tol=1e-5)
    physical_distance = math.sqrt(max(bare.data_cost, 0.0))
    prior_distance = math.sqrt(max(est.data_cost - bare.data_cost, 0.0))
    psi = lg.state[:, 2] + lg.state[:, 3]
    arm_level = bool(np.sqrt(np.mean((psi - 0.5 * math.pi) ** 2)) < ARM_LEVEL)
    groups = _group_condition(ls, arm_level)
    identified = free.copy()
    for dv in ls.directions:
        identified[np.abs(dv) >= 0.2] = False
    stderr = np.sqrt(np.maximum(np.diag(est.theta_cov), 0.0))
    lines: list[str] = []
    details: dict[str, str] = {}
    kinds: list[type[IdentificationWarning]] = []

    def warn(key: str, line: str, detail: str, kind: type[IdentificationWarning]) -> None:
        lines.append(line)
        details[key] = detail
        kinds.append(kind)

    never = [n for n, e, f in zip(BASE, excited, free, strict=True) if not e and n not in fix]
    weak_groups = {g: c for g, c in groups.items() if c > condition_limit and c < float("inf")}
    if never or weak_groups:
        parts = []
        if never:
            parts.append("not excited at all: " + ", ".join(never))
        if weak_groups:
            parts.append(
                "weak group(s): "
                + ", ".join(f"{g} (condition number {c:.3g})" for g, c in weak_groups.items())
            )
        warn(
            "excitation",
            "the log excites the robot too little: " + "; ".join(parts) + " (see the report)",
            "columns the log never excites keep the prior's values ("
            + (", ".join(never) or "none")
            + "); a group whose condition number exceeds condition_limit = "
            f"{condition_limit:g} is determined by the log only in part, the prior filling in "
            "the rest ("
            + (", ".join(f"{g}: {c:.3g}" for g, c in weak_groups.items()) or "none")
            + "). Record twmr.identification.excitation_command (examples/excitation.toml).",
            ExcitationWarning,
        )
    rel = stderr / np.maximum(np.abs(est.theta), 1e-300)
    poor = [
        n
        for n, r, f, v, e in zip(BASE, rel, identified, est.theta, stderr, strict=True)
        if f and r > relative_stderr_limit and not (n in _ZEROABLE and abs(v) < 3 * e)
    ]
    if poor:
        warn(
            "poorly_determined",
            f"poorly determined (relative standard error over {relative_stderr_limit:.0%}): "
            + ", ".join(poor),
            "; ".join(
                f"{n} = {est.theta[BASE.index(n)]:.4g} +- {stderr[BASE.index(n)]:.2g}" for n in poor
            )
            + ": a longer or livelier log, or a prior that knows them, narrows them.",
            ExcitationWarning,
        )
    if physical_distance > DISTANCE_LIMIT:
        warn(
            "physical",
            f"the least-squares estimate is {physical_distance:.3g} standard errors from the "
            "nearest physical robot (a model mismatch? see the report)",
            "the physical robot nearest the log alone is that far from the least-squares "
            f"estimate (more than {DISTANCE_LIMIT:g} are unlikely when the model describes the "
            "log); the fields at their bound: "
            + (", ".join(bare.at_bound) or "none")
            + ". The least-squares estimate: "
            + ", ".join(f"{n} = {ls.theta[i]:.4g}" for i, n in enumerate(BASE))
            + ". A log whose motion the model does not describe (slip, backlash, a "
            "compliant joint, unmodelled friction) gives such estimates.",
            IdentificationWarning,
        )
    # The prior's terms at the estimate (in its standard deviations), and
    # the arm joint height's.
    rp = list(phys.p_rows @ est.x - phys.p_rhs)
    names = list(phys.p_names)
    rp.append((math.log(est.lp) - math.log(phys.lp0)) / phys.lp_sd)
    names.append("arm_joint_height")
    pulled = [int(k) for k in np.argsort(-np.abs(rp))[:3]]
    if prior_distance > DISTANCE_LIMIT or abs(rp[pulled[0]]) > PRIOR_SIGMAS:
        worst = pulled[0]
        warn(
            "prior",
            f"the prior disagrees with the log: {names[worst]} is {abs(rp[worst]):.1f} of its "
            "standard deviations from it (see the report)",
            "the estimate puts the prior's terms furthest from it at "
            + ", ".join(f"{names[k]} {rp[k]:+.2g}" for k in pulled)
            + f" standard deviations (more than {PRIOR_SIGMAS:g} are unlikely for a prior "
            f"that is right), and moves the estimate {prior_distance:.3g} of the least "
            f"squares' standard errors from the log's (warned above {DISTANCE_LIMIT:g}). "
            "Widen the uncertainty of those fields, or measure them again.",
            IdentificationWarning,
        )
    missing = [n for n in KINEMATICS if sources[n] == "reference robot"]
    if missing:
        warn(
            "geometry",
            "the geometry is the reference robot's (" + ", ".join(missing) + "): neither the "
            "prior nor the log gives it (see the report)",
            "the dynamics scale with the wheel radius, the tread and the gear ratios, which a "
            "log cannot tell from the inertias: give them in a prior file ([robot] "
            "wheel_radius = ..., --prior), or write them into the log's sensor description.",
            IdentificationWarning,
        )
    notes = []
    if arm_level:
        notes.append(
            f"the arm stays level (RMS deviation under {ARM_LEVEL} rad): m22c and q22 enter the "
            "yaw row as their sum, which is identified, their split mostly the prior's"
        )
    if phys.notes:
        notes.append(
            "the prior is not a rigid body, moved to the nearest: " + "; ".join(phys.notes)
        )
    if est.at_bound:
        notes.append("held at zero (the log puts them below): " + ", ".join(est.at_bound))
    details["notes"] = "; ".join(notes)
    for line, kind in zip(lines, kinds, strict=True):
        warnings.warn(line, kind, stacklevel=2)
    prior_fields = _field_vector(geometry)
    fields = {
        name: {
            "value": float(est.fields[i]),
            "sd": float(est.field_sd[i]),
            "prior": float(prior_fields[i]),
            "prior_sd": float(phys.sd[i]),
            "from_prior": bool(est.from_prior[i]),
        }
        for i, name in enumerate(FIELDS)
    }
    return Identification(
        names=BASE,
        value=est.theta,
        stderr=stderr,
        identified=identified,
        prior=theta_prior,
        robot=robot,
        not_identifiable=[n for n in FIELDS if fields[n]["from_prior"]],
        at_zero=list(est.at_bound),
        weak_directions=ls.directions,
        condition_number=ls.cond,
        group_condition=groups,
        residual_rms=np.sqrt(np.mean((rhs - y @ est.theta) ** 2, axis=0)),
        samples=len(y),
        warnings=lines,
        details=details,
        unconstrained=ls.theta,
        unconstrained_stderr=ls.stderr,
        fields=fields,
        geometry=sources,
        wheel_radius=calibration,
        physical_distance=physical_distance,
        prior_distance=prior_distance,
    )


def _get(p: dict[str, Any], field: tuple[str, int | None]) -> float:
    name, i = field
    return float(p[name] if i is None else p[name][i])


def _set(p: dict[str, Any], field: tuple[str, int | None], value: float) -> None:
    name, i = field
    if i is None:
        p[name] = value
    else:
        v = list(p[name])
        v[i] = value
        p[name] = tuple(v)


# Base parameters that may be 0 (a robot without rotor inertia or friction).
_ZEROABLE = {"m13c", "b_w", "c_w", "b_a", "c_a"}

# Free fields allowed to be 0 (the others must stay > 0).
_NONNEGATIVE = {
    "load_mass",
    "wheel_rotor_inertia",
    "arm_rotor_inertia",
    "wheel_viscous_friction",
    "wheel_coulomb_friction",
    "arm_viscous_friction",
    "arm_coulomb_friction",
}


def robot_from_base(
    theta: npt.ArrayLike,
    *,
    prior: RobotParams,
    identified: npt.ArrayLike | None = None,
    weak: Sequence[npt.ArrayLike] = (),
) -> tuple[RobotParams, list[str]]:
    """A :class:`RobotParams` with the base parameters ``theta``, one field
    per base parameter.

    :func:`identify` does not use it: the robot this mapping gives need not
    be a rigid body, or exist at all, when the fields it keeps at the prior
    are far from the truth (a prior 20 % off breaks the arm's triangle
    inequality; the reference robot as the prior of a lighter robot needs a
    negative arm inertia). It is kept for what it shows: how the least
    squares' estimate alone maps onto a robot.

    Each identified base parameter is matched by changing one field
    (:data:`FREE`: the body mass, CoG height and inertias, the load mass, the
    arm joint height, the arm inertias, the rotor inertias, the friction),
    all solved together by Newton's method from ``prior``; every other field
    keeps the prior's value. ``weak`` are directions of parameter space the
    log does not identify (unit vectors over :data:`BASE`, in the units
    ``theta`` is scaled by, e.g. from :func:`identify`): for each, the field
    of the parameter with the largest share in it keeps the prior's value,
    and only the combinations orthogonal to the weak directions are matched.
    A rotor inertia, load or friction coefficient that would come out
    negative (an estimate within its error of zero) is set to zero and its
    base parameter reported.

    Returns
    -------
    robot : RobotParams
    clamped : list of str
        The base parameters whose field was set to zero.

    Raises
    ------
    twmr.exceptions.NumericalError
        No valid robot has these base parameters (a negative mass, length or
        inertia would be needed).
    """
    target = np.asarray(theta, dtype=float)
    mask = (
        np.ones(len(BASE), dtype=bool)
        if identified is None
        else np.asarray(identified, dtype=bool).copy()
    )
    weak_dirs = [np.asarray(w, dtype=float) for w in weak]
    # For each weak direction, the fields that may keep the prior's value,
    # the parameter with the largest share first; the next is tried when
    # the first gives no valid robot (e.g. a negative inertia).
    options = [
        [int(i) for i in np.argsort(-np.abs(w)) if abs(w[i]) >= 0.2][:3]
        or [int(np.argmax(np.abs(w)))]
        for w in weak_dirs
    ]
    error: ValueError | None = None
    for choice in itertools.product(*options):
        if len(set(choice)) < len(choice):
            continue
        try:
            return _solve(target, mask.copy(), weak_dirs, list(choice), prior)
        except ValueError as e:
            error = e
    raise NumericalError(
        f"no valid robot has the identified base parameters ({error}); check the log and the "
        "prior's geometry, or fix parameters"
    ) from None


def _solve(
    target: F64,
    mask: npt.NDArray[np.bool_],
    weak_dirs: list[F64],
    keep_prior: list[int],
    prior: RobotParams,
) -> tuple[RobotParams, list[str]]:
    """:func:`robot_from_base` with the fields of ``keep_prior`` at the prior."""
    d = prior.to_dict()
    clamped: list[str] = []
    for _ in range(len(BASE)):
        rows = np.flatnonzero(mask)
        # The combinations to match: the identified subspace, i.e. the
        # orthogonal complement of the weak directions within `rows`.
        basis = np.eye(len(rows))
        for w in weak_dirs:
            wr = w[rows]
            if np.linalg.norm(wr) < 1e-12:
                continue
            wr = wr / np.linalg.norm(wr)
            basis = basis - np.outer(basis @ wr, wr)
        keep_fields = [int(i) for i in rows if int(i) not in keep_prior]
        u, _, _ = np.linalg.svd(basis)
        combos = u[:, : len(keep_fields)].T  # (k, len(rows))
        fields = [FREE[BASE[i]] for i in keep_fields]
        x = np.array([_get(d, f) for f in fields])

        def base_of(
            xv: F64, fields: list[tuple[str, int | None]] = fields, rows: Any = rows
        ) -> F64:
            dd = dict(d)
            for f, v in zip(fields, xv, strict=True):
                _set(dd, f, float(v))
            out: F64 = base_parameters(_Unchecked(dd))[rows]  # type: ignore[arg-type]
            return out

        tgt = combos @ target[rows]
        ref = np.maximum(np.abs(combos) @ np.abs(target[rows]), 1e-6)
        for _ in range(30):
            r = combos @ base_of(x) - tgt
            if np.all(np.abs(r) <= 1e-13 * ref):
                break
            jac = np.empty((len(x), len(x)))
            for j in range(len(x)):
                hx = 1e-6 * max(abs(x[j]), 1e-3)
                xp, xm = x.copy(), x.copy()
                xp[j] += hx
                xm[j] -= hx
                jac[:, j] = combos @ (base_of(xp) - base_of(xm)) / (2 * hx)
            try:
                x = x - np.linalg.solve(jac, r)
            except np.linalg.LinAlgError:
                raise NumericalError("the base parameters do not determine a robot") from None
        negative = [
            i
            for i, f, v in zip(keep_fields, fields, x, strict=True)
            if v < 0 and f[0] in _NONNEGATIVE
        ]
        if not negative:
            break
        for i in negative:
            _set(d, FREE[BASE[i]], 0.0)
            mask[i] = False
            clamped.append(BASE[i])
    for f, v in zip(fields, x, strict=True):
        _set(d, f, float(v))
    # ParameterError (a ValueError) if a field is out of range. The
    # plausibility check (triangle inequalities) is not applied: a split of
    # the base parameters kept at the prior's values for what the log cannot
    # tell apart need not be a rigid body; identify() reports it.
    robot = RobotParams(**d, allow_implausible=True)
    return robot, clamped


class _Unchecked:
    """Attribute access to a parameter dict without validation (Newton's
    iterates may pass through invalid values)."""

    def __init__(self, d: dict[str, Any]) -> None:
        self.__dict__.update(d)


# ------------------------------------------------------------------ excitation


MAX_EXCITATION_VALUES = 20_000_000
"""The most sine values :func:`excitation_command` computes (``n_sines``
times the samples of each of its two signals): 160 MB a temporary array."""


def excitation_command(
    duration: float = 30.0,
    *,
    amplitude: float = 0.25,
    yaw_amplitude: float = 0.5,
    f_min: float = 0.1,
    f_max: float = 2.0,
    n_sines: int = 8,
    ramp: float = 2.0,
    start: float = 1.0,
    dt: float = 0.01,
    seed: int = 0,
) -> Samples:
    """A multi-sine position and yaw command that excites every base parameter.

    ``d^cmd`` and ``phi^cmd`` are each a sum of ``n_sines`` sines at
    log-spaced frequencies in ``[f_min, f_max]`` (Hz; yaw at frequencies
    interleaved with the position's so the two are uncorrelated), Schroeder
    phases (a low crest factor: large excitation for a given peak),
    amplitudes falling as 1/f (equal speed amplitudes), RMS
    ``amplitude`` (m) and ``yaw_amplitude`` (rad), faded in and out over
    ``ramp`` seconds after a hold of ``start`` seconds, sampled every ``dt``
    and interpolated by a cubic spline. Accelerating the robot back and forth
    swings its pitch (and, through the arm loop (47), the arm joint), which
    excites the pitch and arm rows; turning while leaning excites the yaw row.

    Balance the robot through it with :func:`excitation_controller` (the
    default PFC, :data:`EXCITATION_PFC`, as ``examples/excitation.toml``
    runs it): it acts on the fused speed estimate, which filters the
    differenced encoders' noise (a PFC on the encoders' speed,
    ``preset="ideal"``, chatters between its torque limits with real
    encoders). The defaults (0.25 m, 2 Hz) excite every parameter group of
    the robots of ``docs/identification.md`` within a condition number of
    50 with that controller, and saturate it on none of the ticks.
    """
    # Sizes first, before any array: a huge duration or n_sines would ask
    # numpy for terabytes.
    what = "excitation_command"
    duration, dt = _number(what, "duration", duration), _number(what, "dt", dt)
    amplitude, yaw_amplitude = (
        _number(what, "amplitude", amplitude),
        _number(what, "yaw_amplitude", yaw_amplitude),
    )
    f_min, f_max = _number(what, "f_min", f_min), _number(what, "f_max", f_max)
    ramp, start = _number(what, "ramp", ramp), _number(what, "start", start)
    n_sines = _count(what, "n_sines", n_sines)
    seed = _count(what, "seed", seed)
    if not dt > 0:
        raise InputError(f"excitation_command `dt` must be > 0 s, got {dt!r}")
    samples = duration / dt + 1
    if not samples <= MAX_SAMPLES:
        raise InputError(
            f"excitation_command `duration` = {duration:g} s at `dt` = {dt:g} s asks for "
            f"{samples:.3g} samples, more than the limit of {MAX_SAMPLES:.0e} "
            "(twmr.commands.MAX_SAMPLES)"
        )
    if not n_sines * samples <= MAX_EXCITATION_VALUES:
        raise InputError(
            f"excitation_command `n_sines` = {n_sines} over {samples:.3g} samples asks for "
            f"{n_sines * samples:.3g} sine values, more than the limit of "
            f"{MAX_EXCITATION_VALUES:.0e} (twmr.identification.MAX_EXCITATION_VALUES)"
        )
    # Each condition names its field.
    for ok, field, need in (
        (duration > 2 * ramp + start, "duration", f"> 2 ramp + start = {2 * ramp + start:g} s"),
        (amplitude >= 0, "amplitude", ">= 0"),
        (0 < f_min < f_max, "f_min", f"in (0, f_max = {f_max:g}) Hz"),
        (n_sines >= 1, "n_sines", ">= 1"),
    ):
        if not ok:
            value = {"duration": duration, "amplitude": amplitude, "f_min": f_min}.get(
                field, n_sines
            )
            raise InputError(f"excitation_command `{field}` must be {need}, got {value!r}")
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    f = np.geomspace(f_min, f_max, 2 * n_sines)
    fd, fy = f[0::2], f[1::2]
    rng = np.random.default_rng(seed)

    def multisine(freqs: F64, rms: float) -> F64:
        k = np.arange(1, len(freqs) + 1)
        phase = -np.pi * k * (k - 1) / len(freqs) + rng.uniform(0, 0.1)
        tt = np.maximum(t - start, 0.0)
        # Each sine's amplitude falls as 1/f: every sine has the same speed
        # amplitude, so the low ones do not dominate the travel and the high
        # ones (acceleration ~ f) do not saturate the motors.
        amp = f_min / freqs
        x = np.sum(amp[:, None] * np.sin(2 * np.pi * freqs[:, None] * tt + phase[:, None]), axis=0)
        x -= x[0]
        out: F64 = x * rms / max(float(np.sqrt(np.mean(x**2))), 1e-300)
        return out

    window = np.clip((t - start) / ramp, 0.0, 1.0) * np.clip((duration - t) / ramp, 0.0, 1.0)
    window = window**2 * (3 - 2 * window)  # smoothstep
    d = multisine(fd, amplitude) * window
    phi = multisine(fy, yaw_amplitude) * window
    return Samples(
        t=tuple(t.tolist()), d=tuple(d.tolist()), interpolation="spline", phi=tuple(phi.tolist())
    )


EXCITATION_PFC: dict[str, Any] = {}
"""The PFC options of the identification experiment over the library's
defaults: none. The default PFC acts on the fused speed estimate, with slip
detection, and saturates on none of the ticks of the experiment
(``docs/identification.md``); with 1024-count encoders a PFC fed speeds
differenced from the counts (``preset="ideal"``) chatters between its
torque limits (f_d saturated on 79 % of the reference robot's ticks).
Other options go to :func:`excitation_controller`, or in a scenario file to
its ``[controller]`` and ``[pfc]`` tables."""


def excitation_controller(model: RobotParams | None = None, **options: Any) -> PfcController:
    """The PFC of the identification experiment (:data:`EXCITATION_PFC`,
    ``options`` override it) believing ``model``."""
    return PfcController(model, **{**EXCITATION_PFC, **options})


@dataclasses.dataclass(frozen=True)
class Experiment:
    """An experiment's information, from a simulation of the prior
    (:func:`experiment_information`).

    Attributes
    ----------
    group_condition : dict of str to float
        The condition number of each parameter group (:data:`GROUPS`) that
        :func:`identify` would find on the log.
    condition_number : float
        Of the whole regressor.
    warnings : list of str
        What :func:`identify` would warn of on that log.
    saturation_fraction : float
        Share of ticks with the wheel force at its limit.
    fallen : bool
        Whether the simulated robot fell.
    max_pitch : float
        Largest pitch (rad).
    identification : Identification
        The identification of the simulated log.
    """

    group_condition: dict[str, float]
    condition_number: float
    warnings: list[str]
    saturation_fraction: float
    fallen: bool
    max_pitch: float
    identification: Identification

    @property
    def flagged(self) -> bool:
        """Whether :func:`identify` would warn of the log."""
        return bool(self.warnings) or self.fallen

    def summary(self) -> str:
        """A few lines: the groups' condition numbers, the saturation, the
        verdict."""
        out = [
            "parameter group     condition number",
            *(f"{g:<19} {c:.3g}" for g, c in self.group_condition.items()),
            f"whole regressor     {self.condition_number:.3g}",
            f"f_d saturated       {self.saturation_fraction:.3f} of ticks",
            f"max pitch           {math.degrees(self.max_pitch):.1f} deg"
            + (" (fell)" if self.fallen else ""),
        ]
        if self.flagged:
            out += [f"warning: {w}" for w in self.warnings]
            if self.fallen:
                out.append("warning: the simulated robot fell")
        else:
            out.append("identify would not flag this experiment's log")
        return "\n".join(out)


def experiment_information(
    scenario: Scenario,
    *,
    prior: Prior | RobotParams | None = None,
    controller: Any = None,
    condition_limit: float = 100.0,
) -> Experiment:
    """What a log of ``scenario`` would tell, before recording it.

    Simulates the prior's robot (``prior.robot``; default the scenario's
    robot) on the scenario (its command, sensors, duration) with
    ``controller`` (default :func:`excitation_controller` believing that
    robot without its load), and identifies the log with ``prior``: the
    condition number of each parameter group, whether :func:`identify` would
    flag the log, the saturation.
    """
    pr = _as_prior(prior)
    robot = scenario.params if prior is None else pr.robot
    sc = scenario.replace(params=robot)
    ctrl = excitation_controller(robot.replace(load_mass=0.0)) if controller is None else controller
    run = simulate(sc, ctrl)
    lg = result_log(run)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify(lg, prior=pr, condition_limit=condition_limit)
    return Experiment(
        group_condition=ident.group_condition,
        condition_number=ident.condition_number,
        warnings=list(ident.warnings),
        saturation_fraction=float(run.metrics()["saturation_fraction"]),
        fallen=bool(run.fallen),
        max_pitch=float(np.max(np.abs(run.state[:, 2]))),
        identification=ident,
    )
