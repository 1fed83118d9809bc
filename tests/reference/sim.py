"""The closed loop: the reference controller at ``Ts = 1 ms`` with
zero-order hold on the reference plant, RK4 at ``physics_dt``, ideal sensors,
no events; logging the state at each tick as ``twmr.simulate`` does."""

from __future__ import annotations

import numpy as np

from .pfc import TS, PfcReference
from .plant import Params, Plant


def simulate(scenario, prior) -> dict[str, np.ndarray]:
    """Run ``scenario`` (a ``twmr.Scenario`` with a trapezoid command, no
    events, ideal sensors) with the reference PFC believing ``prior``."""
    if scenario.events or scenario.method != "rk4":
        raise NotImplementedError("the reference runs RK4 without events")
    plant = Plant(Params.of(scenario.params))
    ctrl = PfcReference(Params.of(prior))
    x = np.array(scenario.resolved_initial_state(), dtype=float)
    ctrl.reset(scenario.command.start, x)
    n_sub = round(TS / scenario.physics_dt)
    dt = TS / n_sub
    n = round(scenario.duration / TS)
    t_log, x_log, tau_log = [], [], []
    for k in range(n):
        t = k * TS
        tau = ctrl.tick(t, x)
        t_log.append(t)
        x_log.append(x)
        tau_log.append(tau)
        for _ in range(n_sub):
            x = plant.rk4_step(x, tau, dt)
        if abs(x[2]) > scenario.fall_angle or np.isnan(x[2]):
            break
    return {"t": np.array(t_log), "state": np.array(x_log), "tau": np.array(tau_log)}
