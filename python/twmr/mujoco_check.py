"""An independent physics check: the same robot in MuJoCo.

:func:`mjcf` writes an MJCF model of a :class:`~twmr.RobotParams` robot built
from rigid bodies, not from twmr's equations: a floating body, two wheels on
hinges rolling on a plane through MuJoCo's (soft) frictional contacts, an arm
on a hinge carrying the load as a point mass, and motors acting across the
hinges through the gear ratios. :class:`MujocoRobot` reads its state in twmr's
coordinates ``[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']``,
so any twmr controller runs on it through ``tick()`` (:func:`run_closed_loop`).
:func:`run_closed_loop` runs the same loop on twmr's own plant, so that the
two trajectories differ only by the physics. See ``docs/mujoco.md``.

MuJoCo is an optional dependency (``pip install "twmr[mujoco]"``); it is
imported when a model is built.

Conventions: world x forward, y left, z up. The body's pitch is a rotation
about +y (positive leans the body towards +x, as twmr's ``theta_p``); the arm
hinge's angle is twmr's ``theta_a`` (zero along the body axis); a wheel's hinge
angle is its spin relative to the body, the quantity twmr's motors and axle
friction act on.
"""

from __future__ import annotations

import dataclasses
import math
from types import ModuleType
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from twmr._checks import optional_module
from twmr.params import RobotParams
from twmr.plant import Plant
from twmr.scenario import Scenario

F64 = npt.NDArray[np.float64]


class _Controller(Protocol):
    ts: float

    def reset(self, command: Any, initial_state: npt.ArrayLike | None = None) -> None: ...

    def tick(self, t: float, measured: Any, imu: Any = None) -> Any: ...


def _mujoco() -> ModuleType:
    """The ``mujoco`` module (ImportError with a hint when it is missing)."""
    return optional_module(
        "mujoco", 'twmr.mujoco_check needs MuJoCo: pip install "twmr[mujoco]" (or mujoco)'
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class Contact:
    """Wheel-ground contact settings (MuJoCo's soft constraint model).

    Parameters
    ----------
    friction : float
        Sliding friction coefficient (rubber on a floor: about 1; 1.5 is a
        grippy tyre). Rolling and torsional friction are off (``condim=3``):
        twmr's wheels roll without resistance.
    timeconst, dampratio : float
        ``solref``: the contact behaves as a mass-spring-damper with this time
        constant (s) and damping ratio. 5 ms (MuJoCo's default is 20 ms) gives
        a static sinkage of 0.05 mm under this robot's weight, the order
        of a hard tyre on a floor; MuJoCo needs it at least twice the
        timestep.
    solimp : tuple of 3 floats
        ``solimp`` (d0, d_width, width): MuJoCo's default impedance.
    impratio : float
        Ratio of frictional to normal constraint impedance; larger values
        make the friction cone harder (less creep under a tangential force).
    """

    friction: float = 1.5
    timeconst: float = 0.005
    dampratio: float = 1.0
    solimp: tuple[float, float, float] = (0.9, 0.95, 0.001)
    impratio: float = 10.0


def mjcf(
    params: RobotParams | None = None,
    *,
    timestep: float = 0.00025,
    integrator: str = "implicitfast",
    contact: Contact | None = None,
    load_body: bool = False,
) -> str:
    """The MJCF (XML) of the robot ``params`` on a flat floor.

    Bodies: ``body`` (free joint; its frame at the axle centre, its z axis the
    body axis, mass ``m_b`` with inertia ``(I_bx, I_by, I_bz)`` at ``l_p``),
    ``wheel_r`` / ``wheel_l`` (hinges about y at ``y = -/+ L_t / 2``,
    cylinders of radius ``R_w``, inertia ``(I_wd, I_ws, I_wd)``), ``arm``
    (hinge about y at ``L_p``, mass ``m_a`` at ``l_a`` along the arm) with the
    load (``m_l``, a point mass at ``l_l``). Motors ``motor_r``,
    ``motor_l``, ``motor_a``: ``ctrl`` is the motor-side torque, the joint
    torque ``gear * ctrl``, clipped to the torque limits. Rotor inertia is the
    joints' ``armature`` (``n^2 J``), axle friction their ``damping`` and
    ``frictionloss`` (MuJoCo's dry friction is a constraint, twmr's a tanh).
    With ``load_body`` the load body is there even without a load (mass
    1e-6 kg), so that a load change can set its mass during a run.
    """
    p = params if params is not None else RobotParams()
    c = contact if contact is not None else Contact()
    r, half = p.wheel_radius, 0.5 * p.tread
    ibx, iby, ibz = p.body_inertia
    n_w, n_a = p.wheel_gear_ratio, p.arm_gear_ratio
    arm_w = n_w * n_w * p.wheel_rotor_inertia
    arm_a = n_a * n_a * p.arm_rotor_inertia
    width = 0.2 * r  # visual half-width of a wheel; not in the inertia
    f = f"{c.friction:g} 0 0"
    sr = f"{c.timeconst:g} {c.dampratio:g}"
    si = " ".join(f"{v:g}" for v in c.solimp)

    i_wd = p.wheel_diametral_inertia

    def hinge(
        name: str,
        armature: float,
        friction: tuple[float, float],
        com: float,
        mass: float,
        inertia: tuple[float, float, float],
    ) -> str:
        """A joint about y (rotor inertia ``armature``, axle ``friction``:
        viscous, Coulomb) and the mass and diagonal inertia of its body at
        ``com`` along the body's z axis."""
        ix, iy, iz = inertia
        return f"""
        <joint name="{name}" type="hinge" axis="0 1 0" armature="{armature:.17g}"
               damping="{friction[0]:.17g}"
               frictionloss="{friction[1]:.17g}"/>
        <inertial pos="0 0 {com:.17g}" mass="{mass:.17g}"
                  diaginertia="{ix:.17g} {iy:.17g} {iz:.17g}"/>"""

    def wheel(name: str, y: float) -> str:
        w = hinge(
            f"wheel_{name}",
            arm_w,
            (p.wheel_viscous_friction, p.wheel_coulomb_friction),
            0.0,
            p.wheel_mass,
            (i_wd, p.wheel_spin_inertia, i_wd),
        )
        return f"""
      <body name="wheel_{name}" pos="0 {y:.17g} 0">{w}
        <geom name="tyre_{name}" type="sphere" size="{r:.17g}" friction="{f}" condim="3"
              solref="{sr}" solimp="{si}" rgba="0 0 0 0"/>
        <geom type="cylinder" size="{r:.17g} {width:.17g}" zaxis="0 1 0" contype="0"
              conaffinity="0" rgba=".1 .1 .1 1"/>
      </body>"""

    load = ""
    if p.load_mass > 0.0 or load_body:
        m_load = max(p.load_mass, 1e-6)
        load = f"""
        <body name="load" pos="0 0 {p.load_distance:.17g}">
          <inertial pos="0 0 0" mass="{m_load:.17g}" diaginertia="1e-9 1e-9 1e-9"/>
          <geom type="sphere" size="0.03" contype="0" conaffinity="0" mass="0" rgba=".8 .2 .2 1"/>
        </body>"""
    arm = hinge(
        "arm",
        arm_a,
        (p.arm_viscous_friction, p.arm_coulomb_friction),
        p.arm_com_length,
        p.arm_mass,
        p.arm_inertia,
    )
    wl = p.wheel_torque_limit
    al = p.arm_torque_limit
    return f"""<mujoco model="twmr">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{timestep:.17g}" integrator="{integrator}" gravity="0 0 {-p.gravity:.17g}"
          impratio="{c.impratio:g}" cone="elliptic"/>
  <worldbody>
    <light pos="0 -2 3" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="0 0 0.05" friction="{f}" condim="3"
          solref="{sr}" solimp="{si}" rgba=".8 .8 .8 1"/>
    <body name="body" pos="0 0 {r:.17g}">
      <freejoint name="base"/>
      <inertial pos="0 0 {p.body_com_height:.17g}" mass="{p.body_mass:.17g}"
                diaginertia="{ibx:.17g} {iby:.17g} {ibz:.17g}"/>
      <geom type="box" size="0.05 {0.8 * half:.17g} {0.5 * p.arm_joint_height:.17g}"
            pos="0 0 {0.5 * p.arm_joint_height:.17g}" contype="0" conaffinity="0"
            rgba=".3 .4 .8 .6"/>{wheel("r", -half)}{wheel("l", half)}
      <body name="arm" pos="0 0 {p.arm_joint_height:.17g}">{arm}
        <geom type="capsule" fromto="0 0 0 0 0 {p.load_distance:.17g}" size="0.015"
              contype="0" conaffinity="0" rgba=".8 .6 .2 1"/>{load}
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor_r" joint="wheel_r" gear="{n_w:.17g}"
           ctrllimited="true" ctrlrange="{-wl:.17g} {wl:.17g}"/>
    <motor name="motor_l" joint="wheel_l" gear="{n_w:.17g}"
           ctrllimited="true" ctrlrange="{-wl:.17g} {wl:.17g}"/>
    <motor name="motor_a" joint="arm" gear="{n_a:.17g}"
           ctrllimited="true" ctrlrange="{-al:.17g} {al:.17g}"/>
  </actuator>
</mujoco>
"""


def _euler_zyx(quat: F64) -> tuple[float, float, float]:
    """(yaw, pitch, roll) of a unit quaternion (w, x, y, z), R = Rz Ry Rx."""
    w, x, y, z = (float(v) for v in quat)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return yaw, pitch, roll


class MujocoRobot:
    """The robot in MuJoCo, read and driven in twmr's coordinates.

    Parameters
    ----------
    params : RobotParams, optional
        The robot (default: the reference robot with the 3 kg load).
    state : array-like of 8, optional
        Initial twmr state (default: balanced at rest, ``Plant.equilibrium``).
        The robot is placed with its wheels touching the floor.
    timestep, integrator, contact
        Passed to :func:`mjcf`.
    """

    def __init__(
        self,
        params: RobotParams | None = None,
        state: npt.ArrayLike | None = None,
        *,
        timestep: float = 0.00025,
        integrator: str = "implicitfast",
        contact: Contact | None = None,
        load_body: bool = False,
    ) -> None:
        mj = _mujoco()
        self.params = params if params is not None else RobotParams()
        self.xml = mjcf(
            self.params,
            timestep=timestep,
            integrator=integrator,
            contact=contact,
            load_body=load_body,
        )
        self.model: Any = mj.MjModel.from_xml_string(self.xml)
        self.data: Any = mj.MjData(self.model)
        self._mj = mj
        self.timestep = float(self.model.opt.timestep)
        self._arm_q = int(self.model.jnt_qposadr[self.model.joint("arm").id])
        self._arm_v = int(self.model.jnt_dofadr[self.model.joint("arm").id])
        self._wheel_v = [
            int(self.model.jnt_dofadr[self.model.joint(n).id]) for n in ("wheel_r", "wheel_l")
        ]
        self._wheel_q = [
            int(self.model.jnt_qposadr[self.model.joint(n).id]) for n in ("wheel_r", "wheel_l")
        ]
        if state is None:
            x0, _ = Plant(self.params).equilibrium()
            state = x0
        self.reset(state)

    def reset(self, state: npt.ArrayLike) -> None:
        """Place the robot at the twmr state ``state`` (wheels on the floor)."""
        x = np.asarray(state, dtype=float)
        if x.shape != (8,):
            raise ValueError(f"state must have 8 entries, got shape {x.shape}")
        d, phi, tp, ta, v, wphi, wp, wa = (float(s) for s in x)
        mj, m, dat = self._mj, self.model, self.data
        mj.mj_resetData(m, dat)
        # Axle centre at wheel-radius height; orientation Rz(phi) Ry(tp).
        qz = np.array([math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2)])
        qy = np.array([math.cos(tp / 2), 0.0, math.sin(tp / 2), 0.0])
        quat = np.empty(4)
        mj.mju_mulQuat(quat, qz, qy)
        dat.qpos[0:3] = [d * math.cos(phi), d * math.sin(phi), self.params.wheel_radius]
        dat.qpos[3:7] = quat
        dat.qpos[self._arm_q] = ta
        # Free joint: world linear velocity, body-frame angular velocity.
        dat.qvel[0:3] = [v * math.cos(phi), v * math.sin(phi), 0.0]
        dat.qvel[3:6] = [-wphi * math.sin(tp), wp, wphi * math.cos(tp)]
        dat.qvel[self._arm_v] = wa
        r, half = self.params.wheel_radius, 0.5 * self.params.tread
        dat.qvel[self._wheel_v[0]] = (v + half * wphi) / r - wp
        dat.qvel[self._wheel_v[1]] = (v - half * wphi) / r - wp
        mj.mj_forward(m, dat)
        self._d = d
        self._odo0 = d / r - tp  # wheel angle (absolute) that reads d
        # twmr's wheel angles at this state (the hinges start at zero).
        self._alpha0 = [(d + half * phi) / r - tp, (d - half * phi) / r - tp]

    def state(self) -> F64:
        """The twmr state ``[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']``.

        ``d`` is the integral of the axle centre's velocity along the heading
        (the distance it travelled), the angles are the body's yaw-pitch-roll
        Euler angles (roll is not in twmr's model and stays near zero).
        """
        dat = self.data
        yaw, pitch, roll = _euler_zyx(dat.qpos[3:7])
        wx, wy, wz = (float(w) for w in dat.qvel[3:6])
        cr, sr = math.cos(roll), math.sin(roll)
        pitch_rate = wy * cr - wz * sr
        yaw_rate = (wy * sr + wz * cr) / math.cos(pitch)
        v = float(dat.qvel[0]) * math.cos(yaw) + float(dat.qvel[1]) * math.sin(yaw)
        return np.array(
            [
                self._d,
                yaw,
                pitch,
                float(dat.qpos[self._arm_q]),
                v,
                yaw_rate,
                pitch_rate,
                float(dat.qvel[self._arm_v]),
            ]
        )

    def odometry(self) -> F64:
        """The state as wheel encoders and a pitch sensor would give it: ``d``
        and ``d'`` from the mean absolute wheel angle and rate, ``R_w (mean
        hinge angle + theta_p)``, which is ``d`` only while the tyres do not
        slip; the other entries as :meth:`state`."""
        x = self.state()
        dat, r = self.data, self.params.wheel_radius
        hinge = 0.5 * sum(float(dat.qpos[i]) for i in self._wheel_q)
        rate = 0.5 * sum(float(dat.qvel[i]) for i in self._wheel_v)
        x[0] = r * (hinge + x[2] + self._odo0)
        x[4] = r * (rate + x[6])
        return x

    def wheels(self) -> F64:
        """The wheel angles relative to the body and their rates
        ``[alpha_r, alpha_l, alpha_r', alpha_l']`` (rad, rad/s) in twmr's
        convention (``twmr.sensing.slip_state``: at the initial state they
        read ``(d +/- L_t phi_v / 2) / R_w - theta_p``), what wheel encoders
        count."""
        dat = self.data
        q = [float(dat.qpos[i]) + a0 for i, a0 in zip(self._wheel_q, self._alpha0, strict=True)]
        w = [float(dat.qvel[i]) for i in self._wheel_v]
        return np.array([q[0], q[1], w[0], w[1]])

    def set_load_mass(self, mass: float) -> None:
        """Change the load's mass (kg) during a run (the model needs its load
        body: a load at the start, or ``load_body=True``)."""
        self.model.body_mass[self.model.body("load").id] = max(float(mass), 1e-6)

    def push(self, force: float, height: float) -> None:
        """Hold a horizontal push of ``force`` (N, along the heading) on the
        body at ``height`` (m along its axis from the axle) until changed
        (``push(0, 0)`` ends it)."""
        m, dat = self.model, self.data
        bid = m.body("body").id
        yaw = _euler_zyx(dat.qpos[3:7])[0]
        f = np.array([force * math.cos(yaw), force * math.sin(yaw), 0.0])
        rot = np.asarray(dat.xmat[bid], dtype=float).reshape(3, 3)
        point = np.asarray(dat.xpos[bid], dtype=float) + height * rot[:, 2]
        arm = point - np.asarray(dat.xipos[bid], dtype=float)
        dat.xfrc_applied[bid, 0:3] = f
        dat.xfrc_applied[bid, 3:6] = np.cross(arm, f)

    def roll(self) -> float:
        """The body's roll angle (rad); zero in twmr's model."""
        return _euler_zyx(self.data.qpos[3:7])[2]

    def step(self, tau: npt.ArrayLike, n: int = 1) -> None:
        """Hold motor torques ``tau = [tau_r, tau_l, tau_a]`` for ``n`` timesteps."""
        dat = self.data
        dat.ctrl[:] = np.asarray(tau, dtype=float)
        for _ in range(n):
            self._mj.mj_step(self.model, dat)
            yaw = _euler_zyx(dat.qpos[3:7])[0]
            v = float(dat.qvel[0]) * math.cos(yaw) + float(dat.qvel[1]) * math.sin(yaw)
            # Euler / implicitfast update positions with the new velocity.
            self._d += self.timestep * v

    def traction(self) -> float:
        """Friction used at the wheels: total tangential over total normal
        contact force (compare with the friction coefficient; 0 in the air)."""
        m, dat = self.model, self.data
        f6 = np.zeros(6)
        normal = tangential = 0.0
        for i in range(int(dat.ncon)):
            self._mj.mj_contactForce(m, dat, i, f6)
            normal += float(f6[0])
            tangential += math.hypot(float(f6[1]), float(f6[2]))
        return tangential / normal if normal > 0.0 else 0.0

    def slip(self) -> F64:
        """Slip velocity of each wheel (m/s, right, left): ground speed of
        the wheel centre minus ``R_w`` times its absolute spin rate."""
        s = self.state()
        r, half = self.params.wheel_radius, 0.5 * self.params.tread
        spin = [float(self.data.qvel[i]) + s[6] for i in self._wheel_v]
        return np.array([s[4] + half * s[5] - r * spin[0], s[4] - half * s[5] - r * spin[1]])


@dataclasses.dataclass(frozen=True)
class Run:
    """A logged run: times (s), twmr states (n x 8), torques (n x 3), and,
    for MuJoCo, the roll angle (rad) and the wheel slip speeds (m/s, n x 2)."""

    t: F64
    state: F64
    tau: F64
    roll: F64 | None = None
    slip: F64 | None = None
    traction: F64 | None = None


def open_loop(
    params: RobotParams | None = None,
    state: npt.ArrayLike | None = None,
    tau: npt.ArrayLike = (0.0, 0.0, 0.0),
    duration: float = 0.3,
    dt: float = 0.00025,
    *,
    contact: Contact | None = None,
) -> tuple[Run, Run]:
    """The same constant-torque motion in MuJoCo and in twmr's plant (RK4).

    Returns ``(mujoco, twmr)`` runs sampled every ``dt`` from ``state``
    (default: the equilibrium pose at rest).
    """
    p = params if params is not None else RobotParams()
    plant = Plant(p)
    x0 = np.asarray(state if state is not None else plant.equilibrium()[0], dtype=float)
    u = np.asarray(tau, dtype=float)
    n = int(round(duration / dt))
    robot = MujocoRobot(p, x0, timestep=dt, contact=contact)
    xs, rolls, slips = [robot.state()], [robot.roll()], [robot.slip()]
    trac = [robot.traction()]
    for _ in range(n):
        robot.step(u)
        xs.append(robot.state())
        rolls.append(robot.roll())
        slips.append(robot.slip())
        trac.append(robot.traction())
    t = dt * np.arange(n + 1, dtype=np.float64)
    taus = np.tile(u, (n + 1, 1))
    mj_run = Run(t, np.array(xs), taus, np.array(rolls), np.array(slips), np.array(trac))
    tw_run = Run(t, np.asarray(plant.rollout(x0, u, dt, n)), taus)
    return mj_run, tw_run


def _uses_sensors(sc: Scenario) -> bool:
    return bool(
        sc.encoder_counts
        or sc.gyro_noise
        or sc.pitch_noise
        or sc.one_tick_delay
        or sc.odometry
        or sc.gyro_bias
        or sc.imu is not None
    )


class _Events:
    """The scenario's events, applied as :func:`twmr.simulate` applies them
    (``twmr_core::sim``): load changes at the first tick at or after their
    time, pushes at every physics step, sensor faults on the measurement
    after the sensor model, actuator limits on the commanded torque."""

    def __init__(self, sc: Scenario) -> None:
        evs = [e.to_dict(sc.params) for e in sc.events]
        self.loads = sorted(
            ((e["time"], e["mass"]) for e in evs if e["kind"] == "load"), key=lambda e: e[0]
        )
        self.pushes = [
            (e["time"], e["time"] + e["duration"], e["force"], e["height"])
            for e in evs
            if e["kind"] == "push"
        ]
        self.faults = [e for e in evs if e["kind"] == "sensor"]
        self.limits = [e for e in evs if e["kind"] == "actuator"]
        self.next_load = 0
        self.last_clean: tuple[F64, F64 | None] | None = None
        p = sc.params
        self.limit = np.array([p.wheel_torque_limit, p.wheel_torque_limit, p.arm_torque_limit])

    def load(self, t: float) -> float | None:
        mass = None
        while self.next_load < len(self.loads) and self.loads[self.next_load][0] <= t + 1e-12:
            mass = self.loads[self.next_load][1]
            self.next_load += 1
        return mass

    def push(self, t: float) -> tuple[float, float]:
        force, height = 0.0, 0.0
        for start, end, f, h in self.pushes:
            if start <= t < end:
                force += f
                height = h
        return force, height

    def measure(self, t: float, m: F64, imu: F64 | None = None) -> tuple[F64, F64 | None]:
        """The reading ``(m, imu)`` (the measured state, and a raw IMU sample
        or ``None``) with the sensor faults active at ``t`` applied, as
        ``twmr_core::sim::Reading::apply_fault`` does."""
        if self.last_clean is None:
            self.last_clean = (m.copy(), None if imu is None else imu.copy())
        faulty = False
        out = m.copy()
        out_imu = None if imu is None else imu.copy()
        clean, clean_imu = self.last_clean
        for e in self.faults:
            if t + 1e-12 >= e["time"] and t < e["time"] + e["duration"]:
                faulty = True
                if e["fault"] == "freeze":
                    out = clean.copy()
                    out_imu = None if clean_imu is None else clean_imu.copy()
                elif e["fault"] == "nan":
                    out = np.full(8, np.nan)
                    if out_imu is not None:
                        out_imu = np.full(3, np.nan)
                elif e["fault"] == "encoder_dropout":
                    out[[0, 1, 3]] = clean[[0, 1, 3]]
                    out[[4, 5, 7]] = 0.0
                elif e["fault"] == "imu_dropout":
                    out[[2, 6]] = clean[[2, 6]]
                    if out_imu is not None and clean_imu is not None:
                        out_imu = clean_imu.copy()
                elif e["fault"] == "gyro_bias":
                    out[6] += e["bias"]
                    if out_imu is not None:
                        out_imu[0] += e["bias"]
        if not faulty:
            self.last_clean = (out.copy(), None if out_imu is None else out_imu.copy())
        return out, out_imu

    def torque(self, t: float, u: F64) -> F64:
        factor = 1.0
        for e in self.limits:
            if t + 1e-12 >= e["time"] and t < e["time"] + e["duration"]:
                factor = min(factor, e["factor"])
        lim = factor * self.limit
        return np.asarray(np.clip(u, -lim, lim), dtype=float)


def run_closed_loop(
    scenario: Scenario,
    controller: _Controller,
    *,
    engine: str = "mujoco",
    contact: Contact | None = None,
    odometry: bool = False,
    sensors: bool = True,
    stop_on_fall: bool = False,
) -> Run:
    """Run ``controller`` through ``tick()`` on ``scenario``'s robot.

    Each controller period ``ts``: measure the state, ``tau = tick(t, x)``,
    hold ``tau`` over ``ts / scenario.physics_dt`` physics steps. ``engine``
    is ``"mujoco"`` (:class:`MujocoRobot`) or ``"twmr"`` (twmr's rolling
    plant, RK4, the loop of :func:`twmr.simulate` written in Python; for the
    slip model, ``scenario.friction``, use :func:`twmr.simulate`). The
    scenario's command, robot, initial state, duration, physics step,
    events (pushes, load changes, sensor faults, actuator limits) and
    sensor model (``encoder_counts``, noise, delay, ``odometry``,
    ``gyro_bias``, ``imu``: :class:`twmr.sensing.Sensors`, the simulator's
    own code, given MuJoCo's wheel hinge angles) are used. MuJoCo's floor
    friction is ``contact`` (default: ``Contact(friction=scenario.friction)``
    when the scenario has a friction, else :class:`Contact`'s). ``odometry``
    is ``scenario.replace(odometry=True)``: the controller measures ``d, d'``
    from the wheel angles instead of the true axle motion. With ``sensors``
    false the controller is given the exact state whatever the scenario's
    sensor model (as before the sensor model was applied here; events still
    apply). ``controller`` is reset here. The log holds the true state either
    way. With ``stop_on_fall`` the run ends at the first tick whose
    ``|theta_p|`` exceeds the scenario's fall angle (as :func:`twmr.simulate`
    ends), else it runs to the scenario's duration.
    """
    from twmr.sensing import Sensors

    if odometry:
        scenario = scenario.replace(odometry=True)
    p = scenario.params
    x0 = scenario.resolved_initial_state()
    dt = scenario.physics_dt
    ts = float(controller.ts)
    sub = int(round(ts / dt))
    n = int(round(scenario.duration / ts))
    if contact is None and scenario.friction is not None:
        contact = Contact(friction=scenario.friction)
    events = _Events(scenario)
    meter = Sensors(scenario) if sensors and _uses_sensors(scenario) else None
    controller.reset(scenario.command, x0)
    ts_: list[float] = []
    xs: list[F64] = []
    taus: list[F64] = []
    rolls: list[float] = []
    slips: list[F64] = []
    trac: list[float] = []
    if engine == "mujoco":
        has_load_events = bool(events.loads)
        robot = MujocoRobot(p, x0, timestep=dt, contact=contact, load_body=has_load_events)
        for k in range(n):
            t = k * ts
            mass = events.load(t)
            if mass is not None:
                robot.set_load_mass(mass)
            x = robot.state()
            meas, imu = meter.read(x, robot.wheels(), ts) if meter is not None else (x, None)
            meas, imu = events.measure(t, meas, imu)
            u = np.asarray(controller.tick(t, meas, imu), dtype=float)
            ts_.append(t)
            xs.append(x)
            taus.append(u)
            rolls.append(robot.roll())
            slips.append(robot.slip())
            trac.append(robot.traction())
            if stop_on_fall and abs(x[2]) > scenario.fall_angle:
                # The fallen state is logged, as the simulator's fall time is.
                break
            u = events.torque(t, u)
            if events.pushes:
                for s in range(sub):
                    robot.push(*events.push(t + s * dt))
                    robot.step(u)
            else:
                robot.step(u, sub)
        return Run(
            np.array(ts_),
            np.array(xs),
            np.array(taus),
            np.array(rolls),
            np.array(slips),
            np.array(trac),
        )
    if engine == "twmr":
        if scenario.friction is not None or events.pushes or events.loads:
            raise ValueError(
                "engine='twmr' runs the rolling plant without pushes or load changes; "
                "for the slip model and events use twmr.simulate"
            )
        from twmr.sensing import rolling_wheels

        plant = Plant(p)
        x = x0.copy()
        for k in range(n):
            t = k * ts
            meas, imu = meter.read(x, rolling_wheels(p, x), ts) if meter is not None else (x, None)
            meas, imu = events.measure(t, meas, imu)
            u = np.asarray(controller.tick(t, meas, imu), dtype=float)
            ts_.append(t)
            xs.append(x)
            taus.append(u)
            x = np.asarray(plant.rollout(x, events.torque(t, u), dt, sub))[-1]
        return Run(np.array(ts_), np.array(xs), np.array(taus))
    raise ValueError(f"engine must be 'mujoco' or 'twmr', got {engine!r}")


def compare(a: Run, b: Run) -> dict[str, float]:
    """Largest differences between two runs on the same time grid:
    ``max_position`` (m), ``max_pitch``, ``max_arm``, ``max_yaw`` (rad),
    ``max_velocity`` (m/s), ``max_pitch_rate`` (rad/s)."""
    n = min(len(a.t), len(b.t))
    diff = np.abs(a.state[:n] - b.state[:n])
    return {
        "max_position": float(diff[:, 0].max()),
        "max_yaw": float(diff[:, 1].max()),
        "max_pitch": float(diff[:, 2].max()),
        "max_arm": float(diff[:, 3].max()),
        "max_velocity": float(diff[:, 4].max()),
        "max_pitch_rate": float(diff[:, 6].max()),
    }


def tracking(run: Run, scenario: Scenario) -> dict[str, float]:
    """``rms_position_error`` and ``max_position_error`` (m) against the
    command, ``max_abs_pitch`` (rad) and ``fallen`` (1.0 if
    ``|theta_p|`` passed the scenario's fall angle)."""
    ref = np.asarray(scenario.command.position(run.t), dtype=float)
    e = run.state[:, 0] - ref
    tp = np.abs(run.state[:, 2])
    return {
        "rms_position_error": float(np.sqrt(np.mean(e * e))),
        "max_position_error": float(np.abs(e).max()),
        "max_abs_pitch": float(tp.max()),
        "fallen": float(tp.max() > scenario.fall_angle),
    }
