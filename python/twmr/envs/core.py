"""The environments of :mod:`twmr.envs`: one robot (:class:`TwmrEnv`) or ``N``
robots stepped together in Rust (:class:`TwmrVectorEnv`), same dynamics,
spaces and rewards.

**Dynamics.** The full nonlinear plant of docs/model.md section 1 (with the
nonholonomic terms), RK4 at :data:`PHYSICS_DT` = 2 ms, :data:`SUBSTEPS` of
them per environment step (:data:`PERIOD` = 10 ms, torques held). The robot
starts balanced at rest for its load (arm horizontal) with a small random
pitch and pitch rate.

**Action** (``Box(-1, 1, (3,))``): the motor torques ``[tau_r, tau_l, tau_a]``
as fractions of their limits (``wheel_torque_limit``, ``arm_torque_limit``);
values outside are clipped.

**Observation** (``Box(-inf, inf, (10,))``, float32): ``d - d^cmd`` (m),
``theta_p`` (rad), the arm's angle from horizontal ``theta_p + theta_a -
pi/2`` (rad), ``d' - v^cmd`` (m/s), ``phi_v`` (rad), ``theta_p'``,
``theta_a'``, ``phi_v'`` (rad/s), ``v^cmd`` (m/s) and ``a^cmd`` (m/s^2).
The load mass is not observed.

**Reward** per step: ``1 - min(1, (e / 0.5 m)^2) - 0.01 |action|^2`` with
``e = d - d^cmd``: at most 1 per step standing on the command. The episode
**terminates** when ``|theta_p|`` exceeds :data:`FALL_ANGLE` or ``|e|`` 2 m,
and is **truncated** after ``max_episode_steps`` (1000 for balance, 600 for
tracking: 10 s and 6 s).

**Commands** (track, load_unknown): a trapezoid (50) per episode: a 0.5 s
hold, then ``accel`` in ``+-[0.3, 1.0]`` m/s^2 for ``t_accel`` in
``[0.5, 1.5]`` s, a cruise of ``[0, 2]`` s, and the same deceleration.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from twmr._rust import core as _core
from twmr.exceptions import InputError, InputTypeError
from twmr.params import RobotParams
from twmr.plant import Plant

F64 = npt.NDArray[np.float64]
PHYSICS_DT = 2e-3
"""Integrator step (s)."""
SUBSTEPS = 5
"""Integrator steps per environment step."""
PERIOD = PHYSICS_DT * SUBSTEPS
"""Time one environment step advances (s)."""
FALL_ANGLE = 0.8
"""``|theta_p|`` (rad) beyond which the robot has fallen (46 degrees)."""
MAX_ERROR = 2.0
"""Position error (m) that ends an episode."""
OBS_SIZE = 10
MAX_ROBOTS = 1_000_000
"""Most robots a :class:`TwmrVectorEnv` holds (8 floats each, plus params)."""


def _action(action: npt.ArrayLike, shape: tuple[int, ...]) -> F64:
    """``action`` as a float64 array of ``shape``: real numbers only (numpy
    would drop an imaginary part or parse a string), of that many values."""
    try:
        a = np.asarray(action)
    except (TypeError, ValueError):
        raise InputTypeError(f"the action must be an array of shape {shape}") from None
    if a.dtype.kind not in "iuf":
        raise InputTypeError(f"the action must be real numbers, got dtype {a.dtype}")
    if a.size != math.prod(shape):
        raise InputError(f"the action must have shape {shape}, got {a.shape}")
    out: F64 = a.astype(np.float64, copy=False).reshape(shape)
    return out


@dataclasses.dataclass(frozen=True)
class Task:
    """What an environment asks: its command and its load.

    Parameters
    ----------
    name : str
        ``"balance"``, ``"track"`` or ``"load_unknown"``.
    track : bool
        A random trapezoid command (otherwise hold ``d = 0``).
    load_range : (float, float) or None
        The load (kg) drawn uniformly per episode; ``None``: the robot's own.
    max_episode_steps : int
        Steps before truncation.
    """

    name: str
    track: bool
    load_range: tuple[float, float] | None
    max_episode_steps: int


TASKS = {
    "balance": Task("balance", track=False, load_range=None, max_episode_steps=1000),
    "track": Task("track", track=True, load_range=None, max_episode_steps=600),
    "load_unknown": Task("load_unknown", track=True, load_range=(0.0, 5.0), max_episode_steps=600),
}
ENV_IDS = {
    "balance": "twmr/Balance-v0",
    "track": "twmr/Track-v0",
    "load_unknown": "twmr/LoadUnknown-v0",
}


def register() -> None:
    """Register the environments of :data:`ENV_IDS` with Gymnasium (done on
    import of :mod:`twmr.envs`; repeated calls do nothing)."""
    for task, env_id in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="twmr.envs.core:TwmrEnv",
            vector_entry_point="twmr.envs.core:TwmrVectorEnv",
            kwargs={"task": task},
            max_episode_steps=TASKS[task].max_episode_steps,
        )


def _task(task: str | Task) -> Task:
    if isinstance(task, Task):
        return task
    if task not in TASKS:
        raise InputError(f"unknown task {task!r}: expected one of {', '.join(TASKS)}")
    return TASKS[task]


def trapezoid(t: F64, start: F64, accel: F64, t_accel: F64, t_cruise: F64) -> tuple[F64, F64, F64]:
    """The trapezoid (50), vectorised: position (m), velocity (m/s) and
    acceleration (m/s^2) at times ``t`` since the episode's start.

    With ``s`` the time since ``start`` (clipped to the profile's end
    ``2 t_accel + t_cruise``), ``u1 = min(s, t_accel)`` the time spent
    accelerating, ``u2`` cruising and ``u3`` decelerating:
    ``v = accel (u1 - u3)`` and ``d = accel (u1^2 / 2 + t_accel (u2 + u3) - u3^2 / 2)``.
    """
    t2 = t_accel + t_cruise
    t3 = t2 + t_accel
    tau = t - start
    s = np.clip(tau, 0.0, t3)
    u1 = np.minimum(s, t_accel)
    u2 = np.clip(s - t_accel, 0.0, t_cruise)
    u3 = np.maximum(s - t2, 0.0)
    d = accel * (0.5 * u1 * u1 + t_accel * (u2 + u3) - 0.5 * u3 * u3)
    v = accel * (u1 - u3)
    # At the switching instants, the convention of the core's command.
    a = accel * (((tau > 0) & (tau <= t_accel)).astype(np.float64) - ((tau > t2) & (tau <= t3)))
    return d, v, a


def _trapezoid_scalar(
    t: float, start: float, accel: float, t_accel: float, t_cruise: float
) -> tuple[float, float, float]:
    """:func:`trapezoid` at one time, in Python floats (same operations)."""
    t2 = t_accel + t_cruise
    t3 = t2 + t_accel
    tau = t - start
    s = min(max(tau, 0.0), t3)
    u1 = min(s, t_accel)
    u2 = min(max(s - t_accel, 0.0), t_cruise)
    u3 = max(s - t2, 0.0)
    d = accel * (0.5 * u1 * u1 + t_accel * (u2 + u3) - 0.5 * u3 * u3)
    v = accel * (u1 - u3)
    a = accel * (float(0 < tau <= t_accel) - float(t2 < tau <= t3))
    return d, v, a


def balanced_states(params: RobotParams, loads: F64) -> F64:
    """The balanced states at rest of ``params`` carrying each of ``loads``
    (kg), arm horizontal, in closed form: ``G3 = 0`` gives
    ``sin(theta_p) = b1 / a1`` with ``a1`` (25), ``b1`` (26) at ``psi = pi/2``
    (docs/model.md section 2 item 1), and ``theta_a = pi/2 - theta_p``; what
    :meth:`twmr.Plant.equilibrium` returns (a test checks it), for many loads
    at once.

    Raises
    ------
    twmr.exceptions.NumericalError
        A load too heavy to balance (``|b1| >= a1``).
    """
    p = params
    a1 = (p.body_mass * p.body_com_height + (p.arm_mass + loads) * p.arm_joint_height) * p.gravity
    b1 = -(p.arm_mass * p.arm_com_length + loads * p.load_distance) * p.gravity
    ratio = b1 / a1
    if np.any(np.abs(ratio) >= 1.0):
        from twmr.exceptions import NumericalError

        raise NumericalError("no balanced posture: a load makes |b1| >= a1")
    x = np.zeros((len(loads), 8))
    x[:, 2] = np.arcsin(ratio)
    x[:, 3] = math.pi / 2 - x[:, 2]
    return x


class _Robots:
    """The state of ``n`` robots and their episodes, as arrays."""

    def __init__(self, n: int, task: Task, params: RobotParams, threads: int | None) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ROBOTS:
            raise InputError(f"`num_envs` must be a whole number in 1..{MAX_ROBOTS}, got {n!r}")
        if not isinstance(params, RobotParams):
            raise InputError(f"`params` must be a twmr.RobotParams, got {type(params).__name__}")
        self.n, self.task, self.base = n, task, params
        self.plant = _core.VecPlant([params] * n, PHYSICS_DT, SUBSTEPS, "rk4", threads)
        self.params = [params] * n
        self.x = np.zeros((n, 8))
        self.steps = np.zeros(n, dtype=np.int64)
        self.load = np.full(n, params.load_mass)
        self.cmd = np.zeros((n, 4))  # start, accel, t_accel, t_cruise
        self.cmd[:, 0] = math.inf
        self.limits = np.array(
            [params.wheel_torque_limit, params.wheel_torque_limit, params.arm_torque_limit]
        )
        self.tau = np.zeros((n, 3))
        self._eq: dict[float, F64] = {}
        self._update()

    def _equilibrium(self, params: RobotParams) -> F64:
        key = params.load_mass
        if key not in self._eq:
            if len(self._eq) > 4096:
                self._eq.clear()
            self._eq[key] = Plant(params).equilibrium()[0]
        return self._eq[key]

    def reset(self, idx: npt.NDArray[np.intp], rng: np.random.Generator) -> None:
        """New episodes for the robots ``idx``."""
        m = len(idx)
        if m == 0:
            return
        lr = self.task.load_range
        if lr is not None:
            loads = rng.uniform(lr[0], lr[1], m)
            for i, mass in zip(idx, loads, strict=True):
                p = self.base.replace(load_mass=float(mass))
                self.params[i] = p
                self.plant.set_params(int(i), p)
            self.load[idx] = loads
        if lr is None:  # one robot for all: one equilibrium, broadcast
            self.x[idx] = self._equilibrium(self.base)
        else:
            self.x[idx] = balanced_states(self.base, self.load[idx])
        self.x[idx, 2] += rng.uniform(-0.05, 0.05, m)
        self.x[idx, 6] += rng.uniform(-0.05, 0.05, m)
        self.steps[idx] = 0
        self.tau[idx] = 0.0
        if self.task.track:
            sign = rng.choice([-1.0, 1.0], m)
            self.cmd[idx, 0] = 0.5
            self.cmd[idx, 1] = sign * rng.uniform(0.3, 1.0, m)
            self.cmd[idx, 2] = rng.uniform(0.5, 1.5, m)
            self.cmd[idx, 3] = rng.uniform(0.0, 2.0, m)
        self._update()

    def command(self) -> tuple[F64, F64, F64]:
        """``d^cmd``, ``v^cmd``, ``a^cmd`` at each robot's current step
        (computed once per step, by :meth:`_update`)."""
        return self._command

    def _update(self) -> None:
        if not self.task.track:
            z = np.zeros(self.n)
            self._command = (z, z, z)
            return
        t: F64 = self.steps.astype(np.float64) * PERIOD
        c = self.cmd
        self._command = trapezoid(t, c[:, 0], c[:, 1], c[:, 2], c[:, 3])

    def observe(self) -> npt.NDArray[np.float32]:
        d, v, a = self.command()
        x = self.x
        obs = np.empty((self.n, OBS_SIZE), dtype=np.float32)
        obs[:, 0] = x[:, 0] - d
        obs[:, 1] = x[:, 2]
        obs[:, 2] = x[:, 2] + x[:, 3] - math.pi / 2
        obs[:, 3] = x[:, 4] - v
        obs[:, 4] = x[:, 1]
        obs[:, 5] = x[:, 6]
        obs[:, 6] = x[:, 7]
        obs[:, 7] = x[:, 5]
        obs[:, 8] = v
        obs[:, 9] = a
        return obs

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[F64, npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        a = _action(action, (self.n, 3))
        if not np.all(np.isfinite(a)):
            raise InputError("the action must be finite")
        a = np.clip(a, -1.0, 1.0)
        self.tau = np.ascontiguousarray(a * self.limits)
        self.plant.step(self.x, self.tau)
        self.steps += 1
        self._update()
        d, _, _ = self.command()
        e = self.x[:, 0] - d
        reward = 1.0 - np.minimum(1.0, (e / 0.5) ** 2) - 0.01 * np.sum(a * a, axis=1)
        fallen = ~np.isfinite(self.x).all(axis=1)
        fallen |= (np.abs(self.x[:, 2]) > FALL_ANGLE) | (np.abs(e) > MAX_ERROR)
        truncated = self.steps >= self.task.max_episode_steps
        return reward, fallen, truncated & ~fallen


class _Render:
    """``render_mode="rgb_array"``: robot ``i`` of ``robots`` as an RGB array."""

    def __init__(self, robots: _Robots) -> None:
        from twmr.animation import Renderer

        self.robots = robots
        self.renderer = Renderer(robots.base)

    def frame(self, i: int = 0) -> npt.NDArray[np.uint8]:
        r = self.robots
        self.renderer.set_params(r.params[i])
        d, _, _ = r.command()
        return self.renderer.render(
            r.x[i],
            t=float(r.steps[i] * PERIOD),
            d_cmd=float(d[i]),
            tau=r.tau[i],
            load_mass=float(r.load[i]),
        )


def _spaces() -> tuple[spaces.Box, spaces.Box]:
    act = spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    obs = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), dtype=np.float32)
    return obs, act


class TwmrEnv(gymnasium.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    """One robot (see :mod:`twmr.envs.core` for the spaces and reward).

    Parameters
    ----------
    task : {"balance", "track", "load_unknown"} or Task
        What to do.
    params : RobotParams, optional
        The robot (default: the reference robot with its 3 kg load).
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns the side view (uint8 RGB).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / PERIOD)}

    def __init__(
        self,
        task: str | Task = "balance",
        *,
        params: RobotParams | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = _task(task)
        self.render_mode = render_mode
        self._robots = _Robots(1, self.task, params or RobotParams(), threads=1)
        obs, act = _spaces()
        self.observation_space: spaces.Box = obs  # type: ignore[assignment]
        self.action_space: spaces.Box = act  # type: ignore[assignment]
        self._render: _Render | None = None
        self._obs = np.zeros(OBS_SIZE, dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        self._robots.reset(np.array([0]), self.np_random)
        self._obs = self._robots.observe()[0]
        return self._obs, {"load_mass": float(self._robots.load[0])}

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        reward, term, trunc = self._step_one(action)
        info = {
            "load_mass": float(self._robots.load[0]),
            "t": float(self._robots.steps[0] * PERIOD),
        }
        return self._obs, reward, term, trunc, info

    def render(self) -> npt.NDArray[np.uint8] | None:
        if self.render_mode != "rgb_array":
            return None
        if self._render is None:
            self._render = _Render(self._robots)
        return self._render.frame(0)

    def _step_one(self, action: npt.ArrayLike) -> tuple[float, bool, bool]:
        """:meth:`_Robots.step` for one robot in scalar arithmetic (a few times
        faster than numpy on arrays of one; the same operations in the same
        order, so bit-identical to the vector env, as a test checks)."""
        r = self._robots
        a = _action(action, (3,)).tolist()
        if not all(math.isfinite(v) for v in a):
            raise InputError("the action must be finite")
        a = [max(-1.0, min(1.0, v)) for v in a]
        lim = r.limits
        r.tau[0, 0], r.tau[0, 1], r.tau[0, 2] = a[0] * lim[0], a[1] * lim[1], a[2] * lim[2]
        r.plant.step(r.x, r.tau)
        r.steps[0] += 1
        t = float(r.steps[0]) * PERIOD
        if r.task.track:
            c = r.cmd[0].tolist()
            d, v, acc = _trapezoid_scalar(t, c[0], c[1], c[2], c[3])
        else:
            d = v = acc = 0.0
        r._command = (np.array([d]), np.array([v]), np.array([acc]))
        x = r.x[0].tolist()
        e = x[0] - d
        reward = 1.0 - min(1.0, (e / 0.5) ** 2) - 0.01 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        fallen = not all(math.isfinite(q) for q in x)
        fallen = fallen or abs(x[2]) > FALL_ANGLE or abs(e) > MAX_ERROR
        trunc = bool(r.steps[0] >= r.task.max_episode_steps) and not fallen
        self._obs = np.array(
            [e, x[2], x[2] + x[3] - math.pi / 2, x[4] - v, x[1], x[6], x[7], x[5], v, acc],
            dtype=np.float32,
        )
        return reward, fallen, trunc

    @property
    def state(self) -> F64:
        """The plant's state ``[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']``."""
        x: F64 = self._robots.x[0].copy()
        return x


class TwmrVectorEnv(VectorEnv[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[Any]]):
    """``num_envs`` robots stepped in one Rust call with the GIL released
    (:class:`twmr._core.VecPlant`, on ``threads`` threads, default one per
    core). Same spaces and rewards as :class:`TwmrEnv`; a robot whose episode
    ended is reset on the next step (``AutoresetMode.NEXT_STEP``: its action
    is ignored, its reward is 0). ``info`` holds every robot's ``load_mass``
    (kg) and time in its episode ``t`` (s), as arrays with Gymnasium's
    ``_load_mass``, ``_t`` masks. ``render_mode="rgb_array"`` draws one frame
    per robot (a tuple of ``num_envs`` arrays, as Gymnasium's vector
    environments do; ``render_envs`` limits it to the first robots).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": round(1 / PERIOD),
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        task: str | Task = "balance",
        *,
        params: RobotParams | None = None,
        render_mode: str | None = None,
        threads: int | None = None,
        max_episode_steps: int | None = None,
        render_envs: int | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if render_envs is not None and (
            isinstance(render_envs, bool) or not isinstance(render_envs, int) or render_envs < 1
        ):
            raise InputError(f"`render_envs` must be a whole number >= 1, got {render_envs!r}")
        t = _task(task)
        if max_episode_steps is not None:
            t = dataclasses.replace(t, max_episode_steps=int(max_episode_steps))
        self.task = t
        self.num_envs = num_envs
        self.render_mode = render_mode
        self._robots = _Robots(num_envs, t, params or RobotParams(), threads)
        self.single_observation_space, self.single_action_space = _spaces()
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, num_envs)
        self._done = np.zeros(num_envs, dtype=bool)
        self._render: _Render | None = None
        self._render_envs = min(num_envs, render_envs or num_envs)

    def _info(self) -> dict[str, Any]:
        """Per robot: the load mass and the time in its episode, with the
        masks Gymnasium's vector ``info`` carries (every robot has both)."""
        r = self._robots
        every = np.ones(self.num_envs, dtype=bool)
        return {
            "load_mass": r.load.copy(),
            "_load_mass": every,
            "t": r.steps.astype(np.float64) * PERIOD,
            "_t": every.copy(),
        }

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        if isinstance(seed, list):
            seed = seed[0] if seed else None
        if seed is not None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(seed)
        self._robots.reset(np.arange(self.num_envs), self.np_random)
        self._done[:] = False
        return self._robots.observe(), self._info()

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[
        npt.NDArray[np.float32],
        F64,
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        r = self._robots
        a = _action(actions, (self.num_envs, 3)).copy()
        was_done = self._done.copy()
        a[was_done] = 0.0
        reward, term, trunc = r.step(a)
        if was_done.any():
            idx = np.flatnonzero(was_done)
            r.reset(idx, self.np_random)
            reward[idx] = 0.0
            term[idx] = False
            trunc[idx] = False
        self._done = term | trunc
        return r.observe(), reward, term, trunc, self._info()

    def render(self) -> tuple[npt.NDArray[np.uint8], ...] | None:
        if self.render_mode != "rgb_array":
            return None
        if self._render is None:
            self._render = _Render(self._robots)
        return tuple(self._render.frame(i) for i in range(self._render_envs))
