"""The robot's model in plain NumPy (docs/model.md, section 1).

``M(q) q'' + C(q, q') + G(q) = E tau + Q_friction`` with
``q = [d, phi_v, theta_p, theta_a]``. ``M`` is the notes' inertia matrix with
the reflected rotor inertias (``n^2 J_m`` on each motor's joint rate), ``C``
the Christoffel terms of ``M`` plus the two nonholonomic terms of the notes
(``-s phi_v'^2`` in the ``d`` row, ``+s v phi_v'`` in the yaw row), ``G`` the
gravity of (8) and ``E`` the input matrix (9).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class Params:
    """The robot's parameters (SI units), named as in ``twmr.RobotParams``."""

    gravity: float
    wheel_radius: float
    tread: float
    wheel_mass: float
    wheel_spin_inertia: float
    wheel_diametral_inertia: float
    body_mass: float
    body_com_height: float
    body_inertia: tuple[float, float, float]
    arm_joint_height: float
    arm_mass: float
    arm_com_length: float
    arm_inertia: tuple[float, float, float]
    load_mass: float
    load_distance: float
    wheel_gear_ratio: float
    arm_gear_ratio: float
    wheel_rotor_inertia: float
    arm_rotor_inertia: float
    wheel_torque_limit: float
    arm_torque_limit: float
    wheel_viscous_friction: float
    wheel_coulomb_friction: float
    arm_viscous_friction: float
    arm_coulomb_friction: float
    friction_smoothing_velocity: float

    @classmethod
    def of(cls, p: Any) -> Params:
        """From any object with these attributes (e.g. ``twmr.RobotParams``)."""
        values: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            v = getattr(p, f.name)
            values[f.name] = tuple(map(float, v)) if np.ndim(v) else float(v)
        return cls(**values)

    def with_load(self, load_mass: float) -> Params:
        return dataclasses.replace(self, load_mass=float(load_mass))


class Plant:
    """The nonlinear model: inertia matrix, bias terms, forces, RK4."""

    def __init__(self, p: Params) -> None:
        self.p = p
        mb, ma, ml = p.body_mass, p.arm_mass, p.load_mass
        self.mass_a = mb * p.body_com_height + (ma + ml) * p.arm_joint_height  # a1 / g
        self.mass_b = ma * p.arm_com_length + ml * p.load_distance  # -b1 / (g sin psi)
        self.jw = p.wheel_rotor_inertia * p.wheel_gear_ratio**2  # reflected, per wheel
        self.ja = p.arm_rotor_inertia * p.arm_gear_ratio**2

    # -- inertia ---------------------------------------------------------
    def _m22_parts(self, tp: float, ta: float) -> tuple[float, float, float]:
        """``m22`` and its derivatives along ``theta_p`` and ``theta_a``."""
        p = self.p
        ibx, _, ibz = p.body_inertia
        iax, _, iaz = p.arm_inertia
        r, lt = p.wheel_radius, p.tread
        sp, cp = np.sin(tp), np.cos(tp)
        spsi, cpsi = np.sin(tp + ta), np.cos(tp + ta)
        # Horizontal distances from the axle of the arm's CoG and of the load.
        xa = p.arm_joint_height * sp + p.arm_com_length * spsi
        xl = p.arm_joint_height * sp + p.load_distance * spsi
        const = (
            2 * p.wheel_diametral_inertia
            + lt**2 * (p.wheel_mass / 2 + p.wheel_spin_inertia / (2 * r**2))
            + lt**2 * self.jw / (2 * r**2)
        )
        m22 = (
            const
            + ibx * sp**2
            + ibz * cp**2
            + iax * spsi**2
            + iaz * cpsi**2
            + p.body_mass * p.body_com_height**2 * sp**2
            + p.arm_mass * xa**2
            + p.load_mass * xl**2
        )
        # d/dtheta_a moves psi only; d/dtheta_p moves theta_p and psi.
        d_psi = (
            2 * (iax - iaz) * spsi * cpsi
            + 2 * p.arm_mass * xa * p.arm_com_length * cpsi
            + 2 * p.load_mass * xl * p.load_distance * cpsi
        )
        d_tp = (
            2 * (ibx - ibz) * sp * cp
            + 2 * p.body_mass * p.body_com_height**2 * sp * cp
            + 2 * p.arm_mass * xa * p.arm_joint_height * cp
            + 2 * p.load_mass * xl * p.arm_joint_height * cp
            + d_psi
        )
        return m22, d_tp, d_psi

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` (6), with ``n^2 J_m`` rotor terms."""
        p = self.p
        _, _, tp, ta = q
        r = p.wheel_radius
        _, iby, _ = p.body_inertia
        _, iay, _ = p.arm_inertia
        mb, ma, ml = p.body_mass, p.arm_mass, p.load_mass
        lp, big_lp, la, ll = (
            p.body_com_height,
            p.arm_joint_height,
            p.arm_com_length,
            p.load_distance,
        )
        m_t = mb + ma + ml + 2 * p.wheel_mass
        cpsi = np.cos(tp + ta)
        ca = np.cos(ta)
        m11 = m_t + 2 * (p.wheel_spin_inertia + self.jw) / r**2
        m13 = self.mass_a * np.cos(tp) + self.mass_b * cpsi - 2 * self.jw / r
        m14 = self.mass_b * cpsi
        m22, _, _ = self._m22_parts(tp, ta)
        m33 = (
            iby
            + iay
            + mb * lp**2
            + ma * (big_lp**2 + 2 * big_lp * la * ca + la**2)
            + ml * (big_lp**2 + 2 * big_lp * ll * ca + ll**2)
            + 2 * self.jw
        )
        m34 = iay + ma * la * (big_lp * ca + la) + ml * ll * (big_lp * ca + ll)
        m44 = iay + ma * la**2 + ml * ll**2 + self.ja
        return np.array(
            [
                [m11, 0.0, m13, m14],
                [0.0, m22, 0.0, 0.0],
                [m13, 0.0, m33, m34],
                [m14, 0.0, m34, m44],
            ]
        )

    def mass_matrix_gradient(self, q: np.ndarray) -> np.ndarray:
        """``dM/dq_k`` for ``k = 0..3`` as an array ``[k, i, j]`` (only
        ``theta_p`` and ``theta_a`` enter)."""
        p = self.p
        _, _, tp, ta = q
        spsi, sa = np.sin(tp + ta), np.sin(ta)
        _, d22_tp, d22_ta = self._m22_parts(tp, ta)
        bl = self.mass_b * p.arm_joint_height
        out = np.zeros((4, 4, 4))
        # theta_p
        d13 = -self.mass_a * np.sin(tp) - self.mass_b * spsi
        d14 = -self.mass_b * spsi
        out[2, 0, 2] = out[2, 2, 0] = d13
        out[2, 0, 3] = out[2, 3, 0] = d14
        out[2, 1, 1] = d22_tp
        # theta_a
        out[3, 0, 2] = out[3, 2, 0] = d14
        out[3, 0, 3] = out[3, 3, 0] = d14
        out[3, 1, 1] = d22_ta
        out[3, 2, 2] = -2 * bl * sa
        out[3, 2, 3] = out[3, 3, 2] = -bl * sa
        return out

    # -- bias and forces ---------------------------------------------------
    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``C(q, q')`` (7): ``C_i = sum_jk (dM_ij/dq_k - dM_jk/dq_i / 2) q'_j q'_k``
        plus the nonholonomic ``-s phi'^2`` (``d`` row) and ``+s v phi'`` (yaw)."""
        dm = self.mass_matrix_gradient(q)
        m_dot = np.tensordot(qd, dm, axes=1)  # sum_k q'_k dM/dq_k
        c = m_dot @ qd - 0.5 * np.einsum("ijk,j,k->i", dm, qd, qd)
        _, _, tp, ta = q
        s = self.mass_a * np.sin(tp) + self.mass_b * np.sin(tp + ta)
        v, w_phi = qd[0], qd[1]
        c[0] -= s * w_phi**2
        c[1] += s * v * w_phi
        return c

    def gravity_terms(self, q: np.ndarray) -> np.ndarray:
        """``G(q)`` (8): ``G3 = -a1 sin(theta_p) + b1``, ``G4 = b1``."""
        g = self.p.gravity
        a1 = self.mass_a * g
        b1 = -self.mass_b * g * np.sin(q[2] + q[3])
        return np.array([0.0, 0.0, -a1 * np.sin(q[2]) + b1, b1])

    def input_matrix(self) -> np.ndarray:
        """``E`` (9): each wheel motor acts between body and wheel."""
        p = self.p
        n, r, h = p.wheel_gear_ratio, p.wheel_radius, p.tread / 2
        return np.array(
            [
                [n / r, n / r, 0.0],
                [h * n / r, -h * n / r, 0.0],
                [-n, -n, 0.0],
                [0.0, 0.0, p.arm_gear_ratio],
            ]
        )

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """Generalized friction forces: viscous plus ``c tanh(w / omega_c)`` on
        each wheel's rate relative to the body and on the arm joint, mapped
        through the joint rates' Jacobian (the transpose of ``E``'s pattern)."""
        p = self.p
        r, h = p.wheel_radius, p.tread / 2
        jac = np.array(
            [[1 / r, h / r, -1.0, 0.0], [1 / r, -h / r, -1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
        )
        w = jac @ qd  # right wheel, left wheel, arm joint (rad/s)
        b = np.array([p.wheel_viscous_friction, p.wheel_viscous_friction, p.arm_viscous_friction])
        c = np.array([p.wheel_coulomb_friction, p.wheel_coulomb_friction, p.arm_coulomb_friction])
        torque = -(b * w + c * np.tanh(w / p.friction_smoothing_velocity))
        return jac.T @ torque

    def dynamics(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``x' = [q', M^-1 (E tau + Q_friction - C - G)]``."""
        q, qd = x[:4], x[4:]
        rhs = (
            self.input_matrix() @ tau
            + self.friction(qd)
            - self.coriolis(q, qd)
            - self.gravity_terms(q)
        )
        return np.concatenate([qd, np.linalg.solve(self.mass_matrix(q), rhs)])

    def rk4_step(self, x: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
        f = self.dynamics
        k1 = f(x, tau)
        k2 = f(x + 0.5 * dt * k1, tau)
        k3 = f(x + 0.5 * dt * k2, tau)
        k4 = f(x + dt * k3, tau)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
