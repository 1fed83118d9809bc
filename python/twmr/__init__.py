"""twmr: predictive functional control of a two-wheeled mobile robot with an arm.

A Rust core (``twmr._core``) with a Python harness. Start with
:func:`simulate` on :func:`presets.paper`, or a scenario file with
:func:`load_scenario`; see the README for a tour.
"""

# Every module that implements a hook of a lower layer (twmr._hooks) is
# imported here, so that SimResult.save, .plot, ... and Scenario.to_toml work
# whichever twmr module a user imports first.
from twmr import (
    analysis,
    animation,
    config,
    exceptions,
    identification,
    kinds,
    log,
    plotting,
    presets,
    result_io,
)
from twmr._core import __version__
from twmr.baselines import LqrController, MpcController
from twmr.batch import sweep
from twmr.commands import Hold, Samples, Step, Trapezoid
from twmr.config import load_scenario
from twmr.controllers import CascadeController, PfcController
from twmr.events import ActuatorLimit, LoadChange, Push, SensorFault
from twmr.identification import identify
from twmr.log import Log, read_log
from twmr.params import RobotParams
from twmr.plant import Plant
from twmr.replay import replay
from twmr.result import SimResult
from twmr.scenario import Scenario
from twmr.sim import simulate, simulate_batch

scenarios = presets
"""The former name of :mod:`twmr.presets` (``twmr.scenarios.paper()``), kept
so that code written for it runs unchanged."""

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
    "log",
    "plotting",
    "presets",
    "read_log",
    "replay",
    "result_io",
    "scenarios",
    "simulate",
    "simulate_batch",
    "sweep",
]
