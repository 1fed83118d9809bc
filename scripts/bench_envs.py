"""Environment steps per second: twmr's Gymnasium environments, single and
vectorized, beside Gymnasium's CartPole and MuJoCo's InvertedPendulum, all
measured in the same run; writes the ``envs:`` section of BENCHMARKS.md with
``--doc``.

Each figure is the median of ``--repeats`` timed blocks of steps with actions
sampled beforehand (random, so episodes end and reset as in training), wall
time and process CPU time both recorded. A "step" is one environment step of
one robot (vectorized: ``num_envs`` of them per call).

    python scripts/bench_envs.py [--repeats 3] [--num-envs 4096] [--doc BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import twmr.envs
from twmr import _core
from twmr.envs import core

# The markers of its section of BENCHMARKS.md (studies/markers.py).
BEGIN, END = "<!--gen:benchmarks.envs-->", "<!--/gen-->"


def _timed(block: Callable[[], int], repeats: int) -> dict[str, float]:
    walls, cpus, n = [], [], 0
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        n = block()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    w, c = statistics.median(walls), statistics.median(cpus)
    return {"steps": n, "wall": w, "cpu": c, "per_s": n / w, "per_cpu_s": n / c}


def _actions(env: Any, n: int, seed: int) -> list[Any]:
    """Reset ``env`` with ``seed`` and draw ``n`` actions of its action space,
    seeded too, before the timing."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(n)]


def single(env: Any, steps: int, seed: int = 0) -> Callable[[], int]:
    actions = _actions(env, steps, seed)

    def run() -> int:
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return steps

    return run


def vector(env: Any, calls: int, seed: int = 0) -> Callable[[], int]:
    actions = _actions(env, calls, seed)

    def run() -> int:
        for a in actions:
            env.step(a)
        return calls * env.num_envs

    return run


def plant_only(n: int, calls: int, threads: int | None) -> Callable[[], int]:
    vp = _core.VecPlant([twmr.RobotParams()] * n, core.PHYSICS_DT, core.SUBSTEPS, "rk4", threads)
    x = np.tile(twmr.Plant(twmr.RobotParams()).equilibrium()[0], (n, 1))
    tau = np.zeros((n, 3))

    def run() -> int:
        for _ in range(calls):
            vp.step(x, tau)
        return n * calls

    return run


def measure(repeats: int, num_envs: int) -> list[tuple[str, dict[str, float]]]:
    rows: list[tuple[str, dict[str, float]]] = []
    for env_id in ("twmr/Balance-v0", "twmr/Track-v0"):
        rows.append(
            (f"{env_id}, gymnasium.make", _timed(single(gymnasium.make(env_id), 5000), repeats))
        )
    rows.append(("twmr/Track-v0, unwrapped", _timed(single(core.TwmrEnv("track"), 5000), repeats)))
    for threads in (1, None):
        env = core.TwmrVectorEnv(num_envs=num_envs, task="track", threads=threads)
        name = f"twmr/Track-v0, vector, {num_envs} robots, {threads or os.cpu_count()} thread(s)"
        rows.append((name, _timed(vector(env, 60), repeats)))
    rows.append(
        (
            f"twmr VecPlant.step only, {num_envs} robots, {os.cpu_count()} threads",
            _timed(plant_only(num_envs, 60, None), repeats),
        )
    )
    rows.append(
        (
            "CartPole-v1, gymnasium.make",
            _timed(single(gymnasium.make("CartPole-v1"), 20000), repeats),
        )
    )
    cp = gymnasium.make_vec(
        "CartPole-v1", num_envs=num_envs, vectorization_mode="vector_entry_point"
    )
    rows.append(
        (f"CartPole-v1, vector_entry_point, {num_envs} envs", _timed(vector(cp, 200), repeats))
    )
    try:
        ip = gymnasium.make("InvertedPendulum-v5")
    except Exception as e:  # mujoco not installed
        print(f"InvertedPendulum-v5 skipped: {type(e).__name__}: {e}")
    else:
        rows.append(
            ("InvertedPendulum-v5 (MuJoCo), gymnasium.make", _timed(single(ip, 5000), repeats))
        )
        sync = gymnasium.make_vec("InvertedPendulum-v5", num_envs=16, vectorization_mode="sync")
        rows.append(
            ("InvertedPendulum-v5, SyncVectorEnv, 16 envs", _timed(vector(sync, 300), repeats))
        )
    return rows


def report(rows: list[tuple[str, dict[str, float]]], num_envs: int) -> str:
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    lines = [
        "| environment | steps/s (wall) | steps per CPU-second |",
        "| --- | --- | --- |",
    ]
    for name, m in rows:
        lines.append(f"| {name} | {m['per_s']:.3g} | {m['per_cpu_s']:.3g} |")
    vec = max(m["per_s"] for name, m in rows if name.startswith("twmr/Track-v0, vector"))
    one = next(
        m for name, m in rows if name.startswith("twmr/Track-v0, vector") and "1 thread" in name
    )
    met = "yes" if vec >= 1e6 else "no"
    cores = os.cpu_count() or 1
    extrapolated = one["per_cpu_s"] * cores
    return f"""{BEGIN}
## Gymnasium environments

`python scripts/bench_envs.py --doc BENCHMARKS.md`: environment steps per
second, every row measured in the same run (median of the repetitions,
random actions sampled beforehand, episodes resetting as they end). One twmr
step is 10 ms of robot time: 5 RK4 steps of the full plant at 2 ms
(`twmr.envs.core`). The vectorized rows count robot steps (`num_envs` per
call). CartPole is Gymnasium's own vectorized implementation; InvertedPendulum
is MuJoCo's through Gymnasium. Load average when written: {load};
{platform.machine()}, {os.cpu_count()} cores.

{chr(10).join(lines)}

Target: >= 1e6 vectorized robot steps per second on this machine (wall).
Best vectorized twmr row: {vec:.3g} per second: met? **{met}**. "Steps per
CPU-second" is the code's own cost (with two threads, the process's CPU time
over both); wall figures are what the other users of the shared machine left.
At the one-thread row's cost ({1e6 / one["per_cpu_s"]:.2f} us of CPU per robot
step), {cores} free cores would give about {extrapolated:.2g} robot steps per
second: an extrapolation, not a measurement.
{END}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--doc", type=Path, help="rewrite the envs section of this file")
    args = ap.parse_args()
    rows = measure(args.repeats, args.num_envs)
    section = report(rows, args.num_envs)
    print(section)
    if args.doc:
        text = args.doc.read_text(encoding="utf-8")
        if BEGIN in text:
            text = re.sub(
                re.escape(BEGIN) + ".*?" + re.escape(END) + "\n",
                lambda _: section,
                text,
                flags=re.S,
            )
        else:
            text = text.rstrip("\n") + "\n\n" + section
        args.doc.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
