"""Gymnasium environments over twmr's Rust plant; importing this module
registers them.

=============================  ==================================================
id                             task
=============================  ==================================================
``twmr/Balance-v0``            stand still at ``d = 0`` holding a 3 kg load
``twmr/Track-v0``              follow a random trapezoid command (50)
``twmr/LoadUnknown-v0``        the same with a load drawn in 0-5 kg per episode
                               and not observed
=============================  ==================================================

``gymnasium.make("twmr/Track-v0")`` gives one robot (:class:`TwmrEnv`);
``gymnasium.make_vec("twmr/Track-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` gives :class:`TwmrVectorEnv`, which
steps all ``N`` robots in one Rust call with the GIL released
(:class:`twmr._core.VecPlant`). ``render_mode="rgb_array"`` draws the robot
with :class:`twmr.animation.Renderer`. Needs ``pip install "twmr[gym]"``.
See :mod:`twmr.envs.core` for the spaces, the reward and the episode's end.
"""

from __future__ import annotations

from twmr.envs.core import (
    ENV_IDS,
    PERIOD,
    PHYSICS_DT,
    TASKS,
    Task,
    TwmrEnv,
    TwmrVectorEnv,
    register,
)

__all__ = [
    "ENV_IDS",
    "PERIOD",
    "PHYSICS_DT",
    "TASKS",
    "Task",
    "TwmrEnv",
    "TwmrVectorEnv",
    "register",
]

register()
