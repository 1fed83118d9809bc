"""twmr against the independent NumPy reference of ``tests/reference``: the
plant's dynamics, and 1 s of the paper scenario in closed loop with the
default PFC (the hold, the load latched at the motion start, the first
half second of the motion). Agreement only; the speed comparison is
``scripts/bench_python.py``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import twmr

sys.path.insert(0, str(Path(__file__).resolve().parent))  # also under --import-mode=importlib
from reference.plant import Params, Plant  # noqa: E402
from reference.sim import simulate  # noqa: E402

FRICTION = twmr.RobotParams(
    wheel_viscous_friction=0.3,
    wheel_coulomb_friction=0.1,
    arm_viscous_friction=0.05,
    arm_coulomb_friction=0.2,
    wheel_rotor_inertia=1e-5,
    arm_rotor_inertia=2e-5,
)


@pytest.mark.parametrize("params", [twmr.RobotParams(), FRICTION], ids=["reference", "friction"])
def test_dynamics_agree(params: twmr.RobotParams) -> None:
    ref, plant = Plant(Params.of(params)), twmr.Plant(params)
    rng = np.random.default_rng(5)
    for _ in range(100):
        x, tau = rng.normal(size=8), rng.normal(size=3)
        want = plant.dynamics(x, tau)
        np.testing.assert_allclose(
            ref.dynamics(x, tau), want, rtol=0, atol=1e-12 * max(1, abs(want).max())
        )


def test_paper_scenario_agrees_to_1e_9() -> None:
    scenario = twmr.scenarios.paper(hold=0.5).replace(duration=1.0)
    prior = twmr.RobotParams(load_mass=0.0)
    ref = simulate(scenario, prior)
    # The reference implements the PFC for exact measurements (preset="ideal":
    # no integral action, no slip detection or fused speed).
    got = twmr.simulate(scenario, twmr.PfcController(prior, preset="ideal"))
    assert ref["state"].shape == got.state.shape == (1000, 8)
    # The run does what it is meant to exercise: the load latched at 0.5 s,
    # the robot moving and leaning. The latch averages the RTOB over the
    # 0.5 s hold (time constant 0.25 s), settling included, so it lands
    # within 0.03 kg of the 3 kg.
    assert got.load_estimate[-1] == pytest.approx(3.0, abs=0.03)
    assert got.state[-1, 0] > 0.1 and got.state[:, 2].min() < -0.3
    assert np.abs(ref["state"] - got.state).max() <= 1e-9
    assert np.abs(ref["tau"] - got.tau).max() <= 1e-9
