"""twmr: predictive functional control of a two-wheeled mobile robot with an arm.

A Rust core (``twmr._core``) with a Python harness. Start with
:func:`simulate` on :func:`scenarios.paper`, or a scenario file with
:func:`load_scenario`; see the README for a tour.
"""

from twmr import (  # noqa: E402
    analysis,
    animation,
    config,
    exceptions,
    identification,
    kinds,
    plotting,
    scenarios,
)
from twmr._core import __version__
from twmr.baselines import LqrController, MpcController
from twmr.batch import simulate_batch, sweep
from twmr.config import load_scenario
from twmr.control import CascadeController, PfcController, SimResult, simulate
from twmr.faults import ActuatorLimit, SensorFault
from twmr.identification import identify
from twmr.log import Log, read_log
from twmr.params import RobotParams
from twmr.plant import Plant
from twmr.replay import replay
from twmr.scenario import Hold, LoadChange, Push, Samples, Scenario, Step, Trapezoid

__all__ = [
    "ActuatorLimit",
    "CascadeController",
    "Hold",
    "LoadChange",
    "Log",
    "LqrController",
    "MpcController",
    "PfcController",
    "Plant",
    "Push",
    "RobotParams",
    "Samples",
    "Scenario",
    "SensorFault",
    "SimResult",
    "Step",
    "Trapezoid",
    "__version__",
    "analysis",
    "animation",
    "config",
    "exceptions",
    "identification",
    "identify",
    "kinds",
    "load_scenario",
    "plotting",
    "read_log",
    "replay",
    "scenarios",
    "simulate",
    "simulate_batch",
    "sweep",
]
