"""Ready-made scenarios.

- :func:`paper`: section IV-B. The robot stands balanced at rest holding the
  3 kg load (leaning back 18.7 degrees) when the trapezoid command (50) starts,
  after a hold phase of ``hold`` seconds (default 1 s) in which the observers
  may settle; 20 s of motion. The controller's model does not contain the
  load: the RTOB must find it.
- :func:`paper_grab`: the harsher variant: the robot starts upright and at rest
  without the load, grabs the 3 kg load at t = 0, and the command starts at
  once.
"""

from __future__ import annotations

import numpy as np

from twmr.commands import Trapezoid
from twmr.events import LoadChange
from twmr.params import RobotParams
from twmr.scenario import Scenario


def paper(*, hold: float = 1.0, load_mass: float = 3.0) -> Scenario:
    """The paper's scenario (IV-B) with a hold phase of ``hold`` seconds."""
    # Balanced at rest is the default initial state (Plant.equilibrium).
    return Scenario(
        command=Trapezoid(start=hold),
        params=RobotParams(load_mass=load_mass),
        duration=20.0 + hold,
        name=f"paper (hold {hold:g} s, load {load_mass:g} kg)",
    )


def paper_grab(*, load_mass: float = 3.0) -> Scenario:
    """Upright start without the load; the load is grabbed at t = 0."""
    params = RobotParams(load_mass=0.0)
    x0 = np.array([0.0, 0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0])
    return Scenario(
        command=Trapezoid(start=0.0),
        params=params,
        duration=20.0,
        initial_state=x0,
        events=(LoadChange(time=0.0, mass=load_mass),),
        name=f"grab {load_mass:g} kg at t = 0",
    )


def excitation(
    *,
    params: RobotParams | None = None,
    duration: float = 30.0,
    encoder_counts: int = 1024,
    gyro_noise: float = 0.01,
    sensor_seed: int = 1,
    **command: float,
) -> Scenario:
    """The identification experiment: the multi-sine position and yaw command
    of :func:`twmr.identification.excitation_command` (``**command`` are its
    options) for ``duration`` seconds, with 1024-count encoders and a gyro
    with 0.01 rad/s noise (``docs/identification.md``)."""
    from twmr.identification import excitation_command

    return Scenario(
        command=excitation_command(duration, **command),  # type: ignore[arg-type]
        params=RobotParams() if params is None else params,
        duration=duration,
        encoder_counts=encoder_counts,
        gyro_noise=gyro_noise,
        sensor_seed=sensor_seed,
        name=f"excitation ({duration:g} s multi-sine)",
    )
