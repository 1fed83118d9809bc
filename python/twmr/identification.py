"""Parameter identification from a log: :func:`identify`, the regressor, and
the excitation command.

The equation of motion ``M(q) q'' + C(q, q') + G(q) - F(q') = E tau``
(eq. 5-10, ``F`` the friction) is linear in 15 **base parameters**
(:data:`BASE`): the combinations of masses, lengths and inertias the model
actually contains, and the four friction coefficients::

    Y(q, q', q'') theta = E tau

:func:`regressor` is ``Y``, derived by hand from the plant's terms (twmr-core
``plant.rs``) and checked against the plant (``tests/test_identification.py``
to 1e-12 at random states and robots); :func:`base_parameters` maps a
:class:`~twmr.RobotParams` to ``theta``.

:func:`identify` estimates ``theta`` from a log by weighted least squares on
the filtered equation of motion: the accelerations a Savitzky-Golay filter
estimates from the logged positions (see :func:`savgol`), the torques through
the same kernel (:func:`zoh_kernel`), and the velocity terms and friction
along a velocity that restores the torque chatter's ripple the filter
averages away (``_Filtered.fine_velocity``); it reports the standard errors
and the parameters the log does not excite, fixes those from a prior, and
builds a ``RobotParams`` whose base parameters are the identified ones (so
its accelerations are the identified model's). The method and the measured accuracy are in
``docs/identification.md``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._checks import count as _count
from twmr._checks import number as _number
from twmr._rust import core as _core
from twmr.commands import MAX_SAMPLES, Samples
from twmr.exceptions import InputError, NumericalError, TwmrError
from twmr.log import Log, as_log
from twmr.params import RobotParams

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
    p = params
    ibx, iby, ibz = p.body_inertia
    iax, iay, iaz = p.arm_inertia
    r, lt = p.wheel_radius, p.tread
    mb, ma, ml, mw = p.body_mass, p.arm_mass, p.load_mass, p.wheel_mass
    lp, big_lp, la, ll = p.body_com_height, p.arm_joint_height, p.arm_com_length, p.load_distance
    jw = p.wheel_rotor_inertia * p.wheel_gear_ratio**2
    ja = p.arm_rotor_inertia * p.arm_gear_ratio**2
    a = mb * lp + (ma + ml) * big_lp
    b = ma * la + ml * ll
    arm_pt = ma * la * la + ml * ll * ll
    return np.array(
        [
            mb + ma + ml + 2 * mw + 2 * (p.wheel_spin_inertia + jw) / (r * r),
            a,
            b,
            b * big_lp,
            -2 * jw / r,
            iby + iay + mb * lp * lp + (ma + ml) * big_lp**2 + arm_pt + 2 * jw,
            iay + arm_pt,
            iay + arm_pt + ja,
            2 * p.wheel_diametral_inertia
            + lt * lt * (0.5 * mw + (p.wheel_spin_inertia + jw) / (2 * r * r))
            + ibz
            + iaz,
            ibx - ibz + mb * lp * lp + (ma + ml) * big_lp**2,
            iax - iaz + arm_pt,
            p.wheel_viscous_friction,
            p.wheel_coulomb_friction,
            p.arm_viscous_friction,
            p.arm_coulomb_friction,
        ]
    )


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


# ------------------------------------------------------------------ identify


MAX_ROWS = 2_000_000
"""The longest log :func:`identify` takes (33 min at 1 kHz)."""


PRIOR_CONFLICT = 0.005
"""The drop of the weighted residual sum of squares, when the directions
:func:`identify` keeps at the prior are estimated too, above which it warns
that the prior disagrees with the log there (a 20 %-off prior of the yaw
inertias gives 0.5-48 % on the excitation logs of ``docs/identification.md``,
the true robot as the prior less than 0.1 %)."""


class ExcitationWarning(UserWarning):
    """The log excites the parameters too little (see :func:`identify`)."""


@dataclasses.dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    Attributes
    ----------
    names : tuple of str
        :data:`BASE`.
    value, stderr : ndarray (15,)
        The base parameters (identified, or the prior's where fixed) and their
        standard errors (0 where fixed).
    identified : ndarray of bool (15,)
        Which the log determines: estimated, and not part of a direction it
        cannot identify (``weak_directions``; those keep the prior's split).
    prior : ndarray (15,)
        The prior robot's base parameters.
    robot : RobotParams
        A robot with these base parameters (the fixed fields from the prior).
    not_identifiable : list of str
        The RobotParams fields the log cannot tell apart, set from the prior.
    condition_number : float
        Of the column-scaled, weighted regressor (1 is ideal; see the warning).
    residual_rms : ndarray (4,)
        RMS equation residual of the d, yaw, pitch and arm rows (N, N m, N m, N m).
    at_zero : list of str
        Base parameters estimated below zero (a rotor inertia or friction
        within its error of zero) and set to zero; their ``stderr`` is that
        of the estimate.
    weak_directions : list of ndarray (15,)
        Unit directions of base-parameter space the log does not identify
        (kept at the prior; e.g. ``m22c - q22`` when the arm stays level).
    samples : int
        Rows of the regression (after filtering and decimation).
    warnings : list of str
        What the excitation check found.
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
    residual_rms: F64
    samples: int
    warnings: list[str]

    def table(self, true: RobotParams | None = None) -> list[dict[str, Any]]:
        """One dict per base parameter: ``name``, ``value``, ``stderr``,
        ``identified`` and, with ``true``, ``true`` and ``error`` (relative)."""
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

    def __repr__(self) -> str:
        k = int(self.identified.sum())
        return (
            f"Identification({k} of {len(self.names)} base parameters from {self.samples} "
            f"samples, condition number {self.condition_number:.3g})"
        )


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
) -> tuple[F64, F64, float, F64, F64, list[F64]]:
    """Weighted least squares with the weak directions kept at the prior.

    The columns ``free`` of ``y`` are estimated, the others held at
    ``theta_ref``. In the column-scaled, row-weighted regressor, directions
    of parameter space whose singular value is below ``1 / condition_limit``
    of the largest are not identifiable: the estimate is ``theta_ref`` plus
    the least-squares correction in the span of the other directions (a
    truncated SVD about the prior), so those directions keep the prior's
    value. Returns ``(theta, stderr, condition, row_rms, share,
    directions)``: ``share[i]`` is how much of parameter ``i`` lies in the
    unidentifiable directions (0: fully identified, 1: not at all), and
    ``directions`` the unidentifiable directions (unit vectors in the
    space of ``theta``).
    """
    weights = np.ones(4)
    idx = np.flatnonzero(free)
    for _ in range(2):  # OLS, then WLS with per-row weights from its residuals
        sw = np.sqrt(weights)
        a = (y[:, :, idx] * sw[None, :, None]).reshape(-1, len(idx))
        scale = np.sqrt(np.sum(a**2, axis=0))
        an = a / scale
        # Singular values and right vectors of the scaled matrix from its
        # Gram matrix (15 x 15: fast, and accurate for the directions kept).
        ev, v = np.linalg.eigh(an.T @ an)
        ev, v = ev[::-1], v[:, ::-1]
        s = np.sqrt(np.maximum(ev, 0.0))
        keep = s >= s[0] / condition_limit
        vk, sk = v[:, keep], s[keep]
        b0 = ((rhs - np.einsum("nrk,k->nr", y, theta_ref)) * sw).reshape(-1)
        delta_n = vk @ ((vk.T @ (an.T @ b0)) / sk**2)
        res = (b0 - an @ delta_n).reshape(-1, 4) / sw
        var = np.mean(res**2, axis=0)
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
    g = np.einsum("nrk,nr->nk", an.reshape(-1, 4, an.shape[1]), r_all)
    score = g.T @ g
    for lag in range(1, lags + 1):
        c = g[lag:].T @ g[:-lag]
        score += (1 - lag / (lags + 1)) * (c + c.T)
    dof = len(g) / max(1.0, len(g) - float(keep.sum()))
    h_inv = (vk / sk**2) @ vk.T
    cov = h_inv @ score @ h_inv / np.outer(scale, scale) * dof
    stderr = np.zeros(len(BASE))
    stderr[idx] = np.sqrt(np.maximum(np.diag(cov), 0.0))
    share = np.zeros(len(BASE))
    share[idx] = np.sum(v[:, ~keep] ** 2, axis=1)
    share[~free] = 1.0
    directions = []
    for j in np.flatnonzero(~keep):
        d = np.zeros(len(BASE))
        d[idx] = v[:, j] / scale
        directions.append(d / np.linalg.norm(d))
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    return theta, stderr, cond, np.sqrt(var), share, directions


def _clamped_fit(
    y: F64,
    rhs: F64,
    theta_prior: F64,
    free: npt.NDArray[np.bool_],
    prior: RobotParams,
    condition_limit: float,
    lags: int,
) -> tuple[
    F64, F64, float, F64, list[F64], RobotParams, list[str], F64, F64, npt.NDArray[np.bool_]
]:
    """:func:`_fit`, and a robot built from it, repeated while fields are
    set to zero (a rotor inertia or friction estimated below zero) or the
    base parameters held at the prior move with the fields changed."""
    free = free.copy()
    theta_ref = theta_prior
    robot: RobotParams = prior
    at_zero: list[str] = []
    se_last = np.zeros(len(BASE))
    est_last = theta_prior.copy()
    for _ in range(len(BASE)):
        theta, stderr, cond, rms, _share, directions = _fit(
            y, rhs, theta_ref, free, condition_limit, lags=lags
        )
        se_last = np.where(free, stderr, se_last)
        est_last = np.where(free, theta, est_last)
        # The weak directions restricted to the parameters with a real share
        # in them (|component| >= 0.2): the robot then matches every other
        # identified parameter exactly, and only the weak group's split is
        # the prior's.
        sparse = [np.where(np.abs(dv) >= 0.2, dv, 0.0) for dv in directions]
        directions = [dv / np.linalg.norm(dv) for dv in sparse if np.linalg.norm(dv) > 0]
        robot, clamped = robot_from_base(theta, prior=prior, identified=free, weak=directions)
        at_zero += clamped
        for n in clamped:
            free[BASE.index(n)] = False
        # The base parameters held at the prior move with the fields the
        # identified ones changed (robot_from_base): fit again about those.
        new_ref = np.where(free, theta_ref, base_parameters(robot))
        if not clamped and np.allclose(new_ref, theta_ref, rtol=1e-12, atol=0):
            break
        theta_ref = new_ref
    return theta, stderr, cond, rms, directions, robot, at_zero, se_last, est_last, free


def identify(
    log: Log | Any,
    *,
    prior: RobotParams | None = None,
    window: float = 0.15,
    order: int = 3,
    decimate: int | None = None,
    pitch_from: str = "angle",
    fix: Sequence[str] = (),
    condition_limit: float = 100.0,
    relative_stderr_limit: float = 0.05,
    model_passes: int = 2,
) -> Identification:
    """Identify the robot's base parameters from a log.

    Parameters
    ----------
    log : Log or path
        A log (:func:`twmr.read_log`) of the robot moving; uniformly sampled.
    prior : RobotParams, optional
        The prior robot (default: the reference robot ``RobotParams()``). Its
        geometry (:data:`GEOMETRY`) is taken as it is; the base parameters
        the log cannot identify, and the fields that no base parameter
        determines, keep its values.
    window : float
        Savitzky-Golay window (s), rounded to an odd number of samples
        (0.15 s: the trade of quantization noise against smoothing,
        ``docs/identification.md``).
    order : int
        Savitzky-Golay polynomial order (3: the acceleration of a cubic is
        exact, so ``q''`` is unbiased where the motion is smooth over the
        window).
    decimate : int, optional
        Keep every ``decimate``-th filtered sample (default: a quarter of the
        window, so the residuals of neighbouring rows are nearly independent
        and the standard errors honest).
    pitch_from : {"angle", "gyro"}
        Pitch acceleration from the logged pitch angle, filtered like the
        encoders (default; for a pitch estimate with little noise), or from
        the gyro column ``theta_p_dot``: its integral filtered like the
        encoders (a constant bias drops out), for a noisy pitch estimate
        (0.002 rad of white noise already ruins the angle's second
        derivative; ``tests/test_identification.py``).
    fix : sequence of str
        Base parameters to fix without trying (e.g. the friction of a robot
        known to have none).
    condition_limit : float
        Directions of parameter space whose singular value in the
        column-scaled, weighted regressor is below ``1 / condition_limit`` of
        the largest are not identifiable from the log: they keep the prior's
        value (a truncated SVD about the prior) and are reported.
    relative_stderr_limit : float
        Identified inertial parameters with a larger relative standard error
        are reported in the warnings.
    model_passes : int
        How many times the regression is built and solved: the velocity
        within each filter window (for the friction and the velocity terms)
        is the filter's plus the ripple a model predicts from the logged
        torque (:meth:`_Filtered.fine_velocity`); the first pass models with
        the prior, each next one with the robot the previous pass
        identified (2: a third moves the estimates of the excitation logs of
        ``docs/identification.md`` by about 1e-5 of themselves).

    Returns
    -------
    Identification

    Warns
    -----
    ExcitationWarning
        Some parameters were not identifiable, or are poorly determined: the
        log excites too little (record :func:`excitation_command`).

    Raises
    ------
    twmr.exceptions.InputError
        A log too short for the filter or longer than :data:`MAX_ROWS`, an
        unknown base parameter in ``fix``.
    twmr.exceptions.NumericalError
        No robot has the identified base parameters (e.g. a negative inertia).
    """
    lg = as_log(log)
    if len(lg) > MAX_ROWS:
        raise InputError(
            f"identify: {len(lg)} rows, more than the {MAX_ROWS} it takes (the regressor "
            "at every row would need ~0.5 kB each); identify a part (Log.slice)"
        )
    prior = RobotParams() if prior is None else prior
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
    filt = _Filtered(lg, prior, w, order, pitch_from, step)
    theta_prior = base_parameters(prior)
    theta_model = theta_prior
    for _pass in range(model_passes):
        y, rhs = filt.equations(theta_model)
        free = np.array([n not in fix for n in BASE])
        # Columns the log never excites (e.g. the yaw row if the robot never
        # turns) are not identifiable at all.
        col_norm = np.sqrt(np.sum(y**2, axis=(0, 1)))
        free &= col_norm > 1e-12 * max(float(col_norm.max()), 1e-300)
        theta, stderr, cond, rms, directions, robot, at_zero, se_last, est_last, free = (
            _clamped_fit(
                y, rhs, theta_prior, free, prior, condition_limit, 2 * max(1, -(-w // step))
            )
        )
        # The next pass models the velocity ripple with the identified robot.
        theta_model = base_parameters(robot)
    zero_idx = [BASE.index(n) for n in at_zero]
    stderr[zero_idx] = se_last[zero_idx]
    identified = free.copy()
    for dv in directions:
        identified[np.abs(dv) > 0] = False
    identified[zero_idx] = True
    # What is reported: the estimate where the log determines it, else what
    # the robot built has (the prior's fields there).
    theta = np.where(free & identified, theta, base_parameters(robot))
    stderr = np.where(identified, stderr, 0.0)
    notes: list[str] = []
    excited_too_little = [
        n for n, f in zip(BASE, free, strict=True) if not f and n not in fix and n not in at_zero
    ]
    if excited_too_little:
        notes.append(
            "not excited at all by this log (kept at the prior): " + ", ".join(excited_too_little)
        )
    for d in directions:
        big = np.flatnonzero(np.abs(d) >= 0.2)
        combo = " ".join(f"{d[i]:+.2f} {BASE[i]}" for i in big[np.argsort(-np.abs(d[big]))])
        notes.append(
            f"not identifiable from this log: the direction {combo} (kept at the prior; "
            "only the combinations orthogonal to it are identified)"
        )
    if directions:
        # Does the log disagree with the prior along the weak directions? A
        # fit that estimates them too can lower the weighted residual sum of
        # squares by chance by about (their number) / (rows) only.
        lags = 2 * max(1, -(-w // step))
        th_all, se_all, _, rms_all, _, _ = _fit(y, rhs, theta, free, 1e12, lags)
        drop = 1.0 - float(np.mean((rms_all / np.maximum(rms, 1e-300)) ** 2))
        if drop > PRIOR_CONFLICT:
            weak_names = sorted(
                {int(i) for dv in directions for i in np.flatnonzero(np.abs(dv) > 0)}
            )
            notes.append(
                "the prior disagrees with the log along the direction(s) kept at it: "
                f"estimating them too lowers the residual sum of squares by {drop:.1%} "
                f"(by chance about {len(directions) / rhs.size:.3%}), which a wrong prior "
                "there biases other estimates by; their estimate from the log: "
                + ", ".join(f"{BASE[i]} = {th_all[i]:.4g} +- {se_all[i]:.2g}" for i in weak_names)
                + " (a weak direction's estimate, less certain than its standard error "
                "says; identify(..., condition_limit=1e6) uses it; or measure them)"
            )
    if at_zero:
        notes.append(
            "estimated with the wrong sign, their field (a rotor inertia or friction) set "
            "to zero: "
            + ", ".join(
                f"{n} ({est_last[BASE.index(n)]:.3g} +- {se_last[BASE.index(n)]:.2g})"
                for n in at_zero
            )
        )
    beyond = [n for n in at_zero if est_last[BASE.index(n)] < -3 * se_last[BASE.index(n)]]
    rel = stderr / np.maximum(np.abs(theta), 1e-300)
    poor = [
        n
        for n, r, f, v, e in zip(BASE, rel, identified, theta, stderr, strict=True)
        if f
        and r > relative_stderr_limit
        and not (n in _ZEROABLE and abs(v) < 3 * e)
        and n not in at_zero
    ]
    if poor:
        notes.append(
            f"poorly determined (relative standard error over {relative_stderr_limit:.0%}): "
            + ", ".join(poor)
        )
    if beyond:
        notes.append(
            "below zero by more than 3 standard errors (a model mismatch?): " + ", ".join(beyond)
        )
    try:
        _core.check_physical(robot)
    except TwmrError as e:
        implausible = (
            f"the identified robot is not a plausible rigid body ({e}); it is kept with "
            "allow_implausible=True (read its file with RobotParams.from_toml(path, "
            "allow_implausible=True))"
        )
        notes.append(implausible)
        warnings.warn(implausible, UserWarning, stacklevel=2)
    if excited_too_little or directions or poor or beyond:
        warnings.warn(
            "the log excites the robot too little: "
            + "; ".join(notes)
            + " (record twmr.identification.excitation_command, or fix them)",
            ExcitationWarning,
            stacklevel=2,
        )
    fixed_names = [n for n, f in zip(BASE, identified, strict=True) if not f]
    return Identification(
        names=BASE,
        value=theta,
        stderr=stderr,
        identified=identified,
        prior=theta_prior,
        robot=robot,
        not_identifiable=_not_identifiable(prior, [n for n in fixed_names if n not in at_zero]),
        at_zero=at_zero,
        weak_directions=directions,
        condition_number=cond,
        residual_rms=rms,
        samples=len(y),
        warnings=notes,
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


def _not_identifiable(prior: RobotParams, fixed: Sequence[str]) -> list[str]:
    """The RobotParams fields no identified base parameter determines."""
    free_fields = {
        FREE[n][0] + ("" if FREE[n][1] is None else f"[{FREE[n][1]}]")
        for n in BASE
        if n not in fixed
    }
    out = []
    for name, value in prior.to_dict().items():
        if name in GEOMETRY:
            continue
        if isinstance(value, tuple):
            out += [f"{name}[{i}]" for i in range(len(value)) if f"{name}[{i}]" not in free_fields]
        elif name not in free_fields:
            out.append(name)
    return out


def robot_from_base(
    theta: npt.ArrayLike,
    *,
    prior: RobotParams,
    identified: npt.ArrayLike | None = None,
    weak: Sequence[npt.ArrayLike] = (),
) -> tuple[RobotParams, list[str]]:
    """A :class:`RobotParams` with the base parameters ``theta``.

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
    amplitude: float = 0.15,
    yaw_amplitude: float = 0.5,
    f_min: float = 0.1,
    f_max: float = 1.0,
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
