"""twmr's default PFC controller written out in NumPy, from the paper's
equations and the choices twmr documents (docs/model.md, sections 2 and 3).

Only the default configuration: SPADO (15)-(17) with the a priori model's
nominal inertias; the RTOB (41)-(44) with the Coriolis, friction and
``M'(q) q'`` terms; the load read from the balanced posture at reset and
latched from the RTOB's ``b1``, averaged over the hold, when the motion
starts; the PFC (18)-(36) with ``n_h = 2``, ``n_B = 3``, ``T_CLRT = 0.4 s``,
preview, the affine term ``E_M = -Ts b1 / den`` and ``B_3`` of the linearized
robot scaled by 1.15; saturation of
``f_d``; the arm (47) and yaw (48) DOB + PD; the wheel split (11).

Every observer is the DOB ``est = LPF(u - d/dt (m w))`` sampled at ``Ts`` with
``u`` held over each step: ``r[k] = u[k-1] - (p[k] - p[k-1]) / Ts`` and
``est[k] = est[k-1] + (1 - e^{-g Ts}) (r[k] - est[k-1])``; the first sample
only records the momentum ``p``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .plant import Params, Plant

TS = 1e-3
HALF_PI = math.pi / 2


@dataclass
class Observer:
    """``est = LPF(u - d p / dt)`` as described in the module docs."""

    cutoff: float
    est: float = 0.0
    p_prev: float = 0.0
    primed: bool = False
    gain: float = field(init=False)

    def __post_init__(self) -> None:
        self.gain = 1.0 - math.exp(-self.cutoff * TS)

    def prime(self, p: float, est: float) -> None:
        self.p_prev, self.est, self.primed = p, est, True

    def step(self, u: float, p: float) -> float:
        if not self.primed:
            self.prime(p, self.est)
            return self.est
        r = u - (p - self.p_prev) / TS
        self.p_prev = p
        self.est += self.gain * (r - self.est)
        return self.est


@dataclass
class PdDob:
    """A DOB + PD axis: command ``m_n (K_p e + K_d e') + d_hat``."""

    m_n: float
    cutoff: float
    kp: float = 100.0
    kd: float = 20.0
    obs: Observer = field(init=False)

    def __post_init__(self) -> None:
        self.obs = Observer(self.cutoff)

    def observe(self, u_applied: float, rate: float) -> None:
        self.obs.step(u_applied, self.m_n * rate)

    def command(self, x_cmd: float, xd_cmd: float, x: float, xd: float) -> float:
        return self.m_n * (self.kp * (x_cmd - x) + self.kd * (xd_cmd - xd)) + self.obs.est


def trapezoid(
    t: float, start: float, accel: float = 1.5, t_accel: float = 5.0, t_cruise: float = 5.0
):
    """The command (50) after a hold until ``start``: ``(d, d'')``."""
    tau = t - start
    v = accel * t_accel
    if tau <= 0:
        return 0.0, 0.0
    if tau <= t_accel:
        return 0.5 * accel * tau**2, accel
    if tau <= t_accel + t_cruise:
        return 0.5 * accel * t_accel**2 + v * (tau - t_accel), 0.0
    if tau <= 2 * t_accel + t_cruise:
        s = tau - t_accel - t_cruise
        return 0.5 * accel * t_accel**2 + v * t_cruise + v * s - 0.5 * accel * s**2, -accel
    return accel * t_accel**2 + v * t_cruise, 0.0


class PfcGains:
    """The PFC law for one internal model, by direct summation.

    Internal model (18)-(24): ``x = [d, theta_p, d', theta_p']``,
    ``x+ = A x + B u + E``, ``y = C x``. The prediction at ``h`` for the input
    ``u[k+i] = sum_l mu_l i^l`` is ``C A^h x + sum_l mu_l G_l[h] + C F_h`` with
    ``G_l[h] = sum_{q=1}^{h} C A^{q-1} B (h-q)^l`` and
    ``F_h = sum_{q=1}^{h} A^{q-1} E``; ``mu`` minimises the squared distance to
    the reference trajectory (28) at the coincidence points, and ``u = mu_0``.
    """

    def __init__(
        self, a1: float, den: float, b3: float, b1: float, points=(200, 400), n_b=3, t_clrt=0.4
    ):
        a = np.eye(4)
        a[0, 2] = a[1, 3] = TS
        a[2, 1] = TS * a1 / den
        b = np.array([0.0, 0.0, b3, TS])
        e = np.array([0.0, 0.0, -TS * b1 / den, 0.0])
        c = np.eye(2, 4)
        self.points = points
        self.alpha_h = [math.exp(-3 * TS * h / t_clrt) for h in points]
        self.c_a_h, self.c_f_h, blocks = [], [], []
        for h in points:
            powers = [np.eye(4)]
            for _ in range(h):
                powers.append(powers[-1] @ a)
            g = np.zeros((2, n_b))
            f = np.zeros(4)
            for q in range(1, h + 1):
                cab = c @ powers[q - 1] @ b
                g += np.outer(cab, [(h - q) ** deg for deg in range(n_b)])
                f += powers[q - 1] @ e
            blocks.append(g)
            self.c_a_h.append(c @ powers[h])
            self.c_f_h.append(c @ f)
        g_f = np.vstack(blocks)
        # Least squares with the columns scaled to unit norm (the basis in
        # ticks spans twelve orders of magnitude); mu_0 scales back by d_0.
        d = np.linalg.norm(g_f, axis=0)
        self.first_row = np.linalg.pinv(g_f / d)[0] / d[0]

    def control(self, x: np.ndarray, y_p: np.ndarray, s_now: np.ndarray, s_future: list) -> float:
        targets = [
            s_j - alpha * (s_now - y_p) - cah @ x - cf
            for s_j, alpha, cah, cf in zip(
                s_future, self.alpha_h, self.c_a_h, self.c_f_h, strict=True
            )
        ]
        return float(self.first_row @ np.concatenate(targets))


class PfcReference:
    """The default ``twmr.PfcController`` for a model ``prior`` (its load is
    what the observers must find)."""

    def __init__(self, prior: Params, b3_scale: float = 1.15) -> None:
        self.prior = prior
        # twmr's default design scales B3 by 1.15 (docs/reliability.md).
        self.b3_scale = b3_scale

    def _nominal(self, plant: Plant) -> np.ndarray:
        """``M`` at the paper's nominal posture ``theta_p = 0``, ``theta_a = pi/2``."""
        return plant.mass_matrix(np.array([0.0, 0.0, 0.0, HALF_PI]))

    def _believe(self, load_mass: float) -> None:
        """Set the believed load: ``a1``, ``b1`` (25)-(26) and the internal
        model's nominal inertias follow, and the PFC gains are recomputed."""
        load_mass = min(max(load_mass, 0.0), 100.0)
        self.model = Plant(self.prior.with_load(load_mass))
        g = self.prior.gravity
        self.a1 = self.model.mass_a * g
        self.b1 = -self.model.mass_b * g  # sin(psi) = 1 at the nominal posture
        m = self._nominal(self.model)
        r = self.prior.wheel_radius
        self.den = r * m[0, 0] + m[2, 0]
        b3 = -TS * (m[2, 2] + r * m[2, 0]) / self.den  # B3 of the linearized robot
        b3 *= self.b3_scale
        self.gains = PfcGains(self.a1, self.den, b3, self.b1)

    def reset(self, start: float, x0: np.ndarray) -> None:
        p = self.prior
        self.start = start
        prior_plant = Plant(p)
        m = self._nominal(prior_plant)
        self.m11, self.m31, self.m33 = m[0, 0], m[2, 0], m[2, 2]  # SPADO's, fixed
        self.f_limit = 2 * p.wheel_gear_ratio * p.wheel_torque_limit / p.wheel_radius  # (37)
        self.spado = Observer(2 * math.pi * 4)
        self.arm = PdDob(m[3, 3], 2 * math.pi * 5)
        self.yaw = PdDob(m[1, 1], 2 * math.pi * 4)
        self.rtob_p = Observer(2 * math.pi * 15)
        self.rtob_a = Observer(2 * math.pi * 15)
        # The load m implied by the balanced posture at rest: G3 = 0 with a1(m)
        # and b1(m) of (25)-(26) is linear in m.
        sp, spsi = math.sin(x0[2]), math.sin(x0[2] + x0[3])
        den = p.arm_joint_height * sp + p.load_distance * spsi
        bare = p.body_mass * p.body_com_height + p.arm_mass * p.arm_joint_height
        load = -(p.arm_mass * p.arm_com_length * spsi + bare * sp) / den if den else -1.0
        ok = abs(den) > 1e-6 and load >= -1e-9
        self._believe(max(load, 0.0) if ok else p.load_mass)
        self.rtob_a1, self.rtob_b1 = self.a1, self.b1
        self.rtob_a.est = self.b1
        self.h_prev = np.zeros(2)
        self.latched = False
        self.b1_avg: float | None = None
        self.last_f_d, self.last_tau = 0.0, np.zeros(3)

    def _rtob(self, x: np.ndarray) -> None:
        """(41)-(44) on the believed model, with the model's Coriolis,
        friction and ``M'(q) q'`` in the input (trapezoid over the step)."""
        q, qd = x[:4], x[4:]
        model = self.model
        mom = model.mass_matrix(q) @ qd
        m_dot = np.tensordot(qd, model.mass_matrix_gradient(q), axes=1)
        h = (-model.coriolis(q, qd) + model.friction(qd) + m_dot @ qd)[2:]
        if not self.rtob_p.primed:
            self.rtob_p.prime(mom[2], -self.rtob_a1 * math.sin(q[2]) + self.rtob_b1)
            self.rtob_a.prime(mom[3], self.rtob_b1)
            self.h_prev = h
            return
        u3 = -self.prior.wheel_radius * self.last_f_d + 0.5 * (self.h_prev[0] + h[0])
        u4 = self.prior.arm_gear_ratio * self.last_tau[2] + 0.5 * (self.h_prev[1] + h[1])
        tau_p = self.rtob_p.step(u3, mom[2])
        tau_a = self.rtob_a.step(u4, mom[3])
        self.h_prev = h
        self.rtob_b1 = tau_a
        if abs(math.sin(q[2])) > 0.05:
            self.rtob_a1 = -(tau_p - tau_a) / math.sin(q[2])

    def _output(self, t: float) -> np.ndarray:
        """``s = [d^cmd, theta_p^cmd]``, (49) read as the notes do."""
        d, dd = trapezoid(t, self.start)
        return np.array([d, (self.den * dd + self.b1) / self.a1])

    def tick(self, t: float, x: np.ndarray) -> np.ndarray:
        p = self.prior
        n_w, n_a, r = p.wheel_gear_ratio, p.arm_gear_ratio, p.wheel_radius
        # Observers, with what was applied over the step that just ended.
        self.spado.step(-self.m31 / self.m11 * self.last_f_d, self.m33 * x[6])
        self._rtob(x)
        self.arm.observe(n_a * self.last_tau[2], x[7])
        self.yaw.observe(p.tread * n_w / (2 * r) * (self.last_tau[0] - self.last_tau[1]), x[5])
        if t < self.start:
            # The RTOB's b1 averaged over the hold (time constant 0.25 s).
            k = min(TS / 0.25, 1.0)
            b1 = self.rtob_b1
            self.b1_avg = b1 if self.b1_avg is None else self.b1_avg + k * (b1 - self.b1_avg)
        elif not self.latched:
            # The load implied by the averaged b1 (26), latched into the model.
            self.latched = True
            s = math.sin(x[2] + x[3])
            b1 = self.rtob_b1 if self.b1_avg is None else self.b1_avg
            if abs(s) > 0.05:
                m_l = (-b1 / (p.gravity * s) - p.arm_mass * p.arm_com_length) / p.load_distance
                self._believe(m_l)
        # PFC with preview of the command at the coincidence points.
        s_now = self._output(t)
        s_future = [self._output(t + h * TS) for h in self.gains.points]
        u = self.gains.control(x[[0, 2, 4, 6]], x[[0, 2]], s_now, s_future)
        # (38)-(39) and saturation; SPADO's model (16) gives the force.
        tau_s = self.spado.est
        k = self.m31 / self.m11 * self.f_limit
        lo, hi = sorted(((k - tau_s) / self.m33, (-k - tau_s) / self.m33))
        u = min(max(u, lo), hi)
        f_d = -(self.m11 / self.m31) * (self.m33 * u + tau_s)
        f_d = min(max(f_d, -self.f_limit), self.f_limit)
        # Arm (47) and yaw (48) DOB + PD, then the wheel split (11).
        tau_a = self.arm.command(HALF_PI - x[2], -x[6], x[3], x[7]) / n_a
        tau_a = min(max(tau_a, -p.arm_torque_limit), p.arm_torque_limit)
        yaw = self.yaw.command(0.0, 0.0, x[1], x[5])
        lim = p.wheel_torque_limit
        total = min(max(f_d * r / n_w, -2 * lim), 2 * lim)
        room = 2 * lim - abs(total)
        diff = min(max(yaw * 2 * r / (p.tread * n_w), -room), room)
        tau = np.array(
            [
                min(max(0.5 * (total + diff), -lim), lim),
                min(max(0.5 * (total - diff), -lim), lim),
                tau_a,
            ]
        )
        self.last_f_d = n_w / r * (tau[0] + tau[1])
        self.last_tau = tau
        return tau
