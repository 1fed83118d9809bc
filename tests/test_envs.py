"""Gymnasium environments (twmr.envs) over the Rust plant: the API contract
(Gymnasium's own checker), the vectorized step against the plant it wraps,
the integrator's accuracy at the environments' step, rewards and resets."""

from __future__ import annotations

import math

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import twmr  # noqa: E402
import twmr.envs  # noqa: E402
from twmr import _core  # noqa: E402
from twmr.envs import core  # noqa: E402
from twmr.exceptions import InputError  # noqa: E402

# A robot other than the reference one.
OTHER = twmr.RobotParams(body_mass=8.0, arm_joint_height=0.45, load_mass=1.5)


@pytest.mark.parametrize("env_id", sorted(twmr.envs.ENV_IDS.values()))
def test_every_env_passes_gymnasiums_checker(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    # The checker resets with seeds (determinism), steps, checks the spaces and
    # the rgb_array render.
    check_env(env.unwrapped, skip_render_check=False)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


def test_registered_with_time_limits():
    for task, env_id in twmr.envs.ENV_IDS.items():
        spec = gymnasium.spec(env_id)
        assert spec.max_episode_steps == core.TASKS[task].max_episode_steps


def test_vec_plant_matches_the_plant_step_by_step():
    # VecPlant.step = `substeps` RK4 steps of Plant.step per robot, with each
    # robot's own parameters, bit for bit, on the serial and the threaded path
    # (N >= 256 robots use the pool).
    rng = np.random.default_rng(3)
    n = 300
    params = [OTHER.replace(load_mass=float(m)) for m in rng.uniform(0, 4, n)]
    vp = _core.VecPlant([OTHER] * n, 1e-3, 3, "rk4", 2)
    for i, p in enumerate(params):
        vp.set_params(i, p)
    x0 = np.array([twmr.Plant(p).equilibrium()[0] for p in params])
    x0[:, 2] += rng.uniform(-0.1, 0.1, n)
    tau = rng.uniform(-1, 1, (n, 3))
    x = x0.copy()
    vp.step(x, tau)
    for i in (0, 17, 299):
        plant, xi = twmr.Plant(params[i]), x0[i]
        for _ in range(3):
            xi = plant.step(xi, tau[i], 1e-3)
        assert np.array_equal(x[i], xi)
    small = _core.VecPlant(params[:5], 1e-3, 3)  # serial path, same numbers
    xs = x0[:5].copy()
    small.step(xs, tau[:5])
    assert np.array_equal(xs, x[:5])
    assert math.isclose(vp.period, 3e-3) and len(vp) == n


def test_vec_plant_refuses_bad_input():
    vp = _core.VecPlant([OTHER] * 2, 1e-3, 1)
    with pytest.raises(InputError, match="shape"):
        vp.step(np.zeros((3, 8)), np.zeros((3, 3)))
    with pytest.raises(InputError, match="finite"):
        vp.step(np.zeros((2, 8)), np.full((2, 3), np.nan))
    with pytest.raises(InputError, match="substeps"):
        _core.VecPlant([OTHER], 1e-3, 0)
    with pytest.raises(InputError, match="num_envs"):
        core.TwmrVectorEnv(num_envs=0)
    with pytest.raises(InputError, match="num_envs"):
        core.TwmrVectorEnv(num_envs=core.MAX_ROBOTS + 1)
    env = core.TwmrEnv("track")
    env.reset(seed=0)
    with pytest.raises(InputError, match="finite"):
        env.step(np.array([np.nan, 0, 0]))


def test_environment_step_is_accurate():
    # With no torque and no friction the robot's energy is conserved; RK4 at
    # the environments' 2 ms step keeps it to 1e-7 relative over 0.5 s of a
    # falling robot (the error of RK4 scales as dt^4, and the fastest motion
    # here, the fall, has a time scale of about 0.2 s), and the state agrees
    # with RK4 at the simulator's 0.25 ms to 1e-6.
    plant = twmr.Plant(OTHER)
    x0, _ = plant.equilibrium()
    x0 = x0.copy()
    x0[2] += 0.05
    vp = _core.VecPlant([OTHER], core.PHYSICS_DT, core.SUBSTEPS)
    x = x0[None, :].copy()
    for _ in range(50):
        vp.step(x, np.zeros((1, 3)))
    e0, e1 = plant.energy(x0), plant.energy(x[0])
    assert abs(e1 - e0) <= 1e-7 * abs(e0)
    fine = plant.rollout(x0, np.zeros(3), 2.5e-4, 2000)[-1]
    assert np.max(np.abs(fine - x[0])) < 1e-6


def test_reward_and_observation_standing_still():
    # Balanced on the command with no action: the reward is
    # 1 - (e / 0.5)^2 with e the initial error (0 here, the robot at d = 0).
    env = core.TwmrEnv("balance", params=OTHER)
    obs, _ = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == (10,)
    x = env.state
    assert np.isclose(obs[1], x[2]) and np.isclose(obs[2], x[2] + x[3] - math.pi / 2, atol=1e-6)
    _, reward, term, trunc, _ = env.step(np.zeros(3, dtype=np.float32))
    e = env.state[0]
    assert np.isclose(reward, 1 - (e / 0.5) ** 2) and not term and not trunc


def test_falling_terminates_and_the_vector_env_resets_next_step():
    # Full torque on both wheels, held: the motors' reaction tips the body
    # over past 0.8 rad within 1 s; the vector env then resets that
    # robot on the next step (NEXT_STEP autoreset) with reward 0.
    v = core.TwmrVectorEnv(num_envs=3, task="balance", params=OTHER)
    v.reset(seed=0)
    push = np.tile(np.array([1.0, 1.0, 0.0], dtype=np.float32), (3, 1))
    for _ in range(100):
        obs, rew, term, trunc, _ = v.step(push)
        if term.all():
            break
    assert term.all()
    assert np.all(np.abs(obs[:, 1]) > core.FALL_ANGLE)
    obs, rew, term, trunc, _ = v.step(push)
    assert np.all(rew == 0) and not term.any() and np.all(np.abs(obs[:, 1]) < 0.5)


@pytest.mark.parametrize("task", sorted(core.TASKS))
def test_vector_env_with_one_robot_equals_the_single_env(task):
    # The single env steps in scalar arithmetic, the vector env in numpy: the
    # same operations in the same order, so the same bits.
    single = core.TwmrEnv(task, params=OTHER)
    vec = core.TwmrVectorEnv(num_envs=1, task=task, params=OTHER)
    o1, _ = single.reset(seed=7)
    o2, _ = vec.reset(seed=7)
    assert np.array_equal(o1, o2[0])
    rng = np.random.default_rng(0)
    # Same draws, same dynamics: identical until the episode ends (where the
    # vector env resets by itself).
    for _ in range(60):
        a = rng.uniform(-0.2, 0.2, 3).astype(np.float32)
        o1, r1, t1, *_ = single.step(a)
        o2, r2, t2, *_ = vec.step(a[None, :])
        assert np.array_equal(o1, o2[0]) and r1 == r2[0] and t1 == t2[0]
        if t1:
            break


def test_load_unknown_draws_a_load_and_starts_balanced_for_it():
    env = core.TwmrEnv("load_unknown", params=OTHER)
    loads = []
    for seed in range(5):
        _, info = env.reset(seed=seed)
        m = info["load_mass"]
        loads.append(m)
        assert 0.0 <= m <= 5.0
        # Balanced for its own load, up to the random 0.05 rad of pitch.
        x_eq, _ = twmr.Plant(OTHER.replace(load_mass=m)).equilibrium()
        assert abs(env.state[2] - x_eq[2]) <= 0.05 + 1e-12
    assert len(set(loads)) == 5


def test_trapezoid_is_consistent():
    # Position is the integral of velocity, velocity that of acceleration, and
    # the command ends at rest at accel * t_accel * (t_accel + t_cruise).
    t = np.arange(0, 6, 1e-4)
    one = np.ones_like(t)
    d, v, a = core.trapezoid(t, 0.5 * one, 0.8 * one, 1.2 * one, 1.0 * one)
    assert np.allclose(np.cumsum(v) * 1e-4, d, atol=2e-4)
    assert np.allclose(np.cumsum(a) * 1e-4, v, atol=2e-4)
    # The same command as the core's trapezoid (50); the acceleration jumps at
    # the four switching instants, where either side is right.
    ref = twmr.Trapezoid(start=0.5, accel=0.8, t_accel=1.2, t_cruise=1.0).sample(t)
    assert np.allclose(d, ref["d"], atol=1e-12) and np.allclose(v, ref["d_dot"], atol=1e-12)
    away = np.min(np.abs(t[:, None] - np.array([0.5, 1.7, 2.7, 3.9])), axis=1) > 1e-6
    assert np.array_equal(a[away], ref["d_ddot"][away])
    # (at rest up to rounding: the closed form subtracts two equal times)
    assert np.isclose(d[-1], 0.8 * 1.2 * (1.2 + 1.0)) and abs(v[-1]) < 1e-12 and a[-1] == 0


def test_make_vec_uses_the_rust_vector_env():
    v = gymnasium.make_vec("twmr/Track-v0", num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(v.unwrapped, core.TwmrVectorEnv)
    obs, _ = v.reset(seed=0)
    assert obs.shape == (4, 10)
    obs, rew, term, trunc, _ = v.step(v.action_space.sample())
    assert rew.shape == (4,) and obs.dtype == np.float32


def test_vec_plant_releases_the_gil():
    # While one thread is inside VecPlant.step (about 0.1 s of integration),
    # the main thread keeps running Python. Had the step held the GIL, the
    # main thread would stall for the whole step: its longest pause between
    # two loop iterations would be about the step's duration `alone`.
    import threading
    import time

    vp = _core.VecPlant([OTHER] * 1000, 1e-3, 200, "rk4", 1)
    x = np.tile(twmr.Plant(OTHER).equilibrium()[0], (1000, 1))
    tau = np.zeros((1000, 3))
    t0 = time.perf_counter()
    vp.step(x.copy(), tau)
    alone = time.perf_counter() - t0
    th = threading.Thread(target=vp.step, args=(x, tau))
    last, gap = time.perf_counter(), 0.0
    th.start()
    while th.is_alive():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    th.join()
    assert gap < 0.5 * alone, (gap, alone)


def test_balanced_states_are_the_plants_equilibria():
    # The closed form sin(theta_p) = b1 / a1 (G3 = 0, arm horizontal) the
    # load_unknown reset uses is the core's equilibrium, for any load.
    loads = np.array([0.0, 0.7, 2.5, 4.9])
    xs = core.balanced_states(OTHER, loads)
    for m, x in zip(loads, xs, strict=True):
        x_eq, _ = twmr.Plant(OTHER.replace(load_mass=float(m))).equilibrium()
        assert np.allclose(x, x_eq, rtol=0, atol=1e-12)
    # A long arm and a heavy load: |b1| > a1, no posture balances (the core
    # agrees).
    far = OTHER.replace(load_distance=2.0)
    with pytest.raises(twmr.exceptions.NumericalError):
        core.balanced_states(far, np.array([100.0]))
    with pytest.raises(twmr.exceptions.NumericalError):
        twmr.Plant(far.replace(load_mass=100.0)).equilibrium()
