"""twmr: predictive functional control of a two-wheeled mobile robot with an arm.

A Rust core (``twmr._core``) with a Python harness. Start with
:class:`RobotParams` and :class:`Plant`; see the README for a tour.
"""

from twmr import analysis, exceptions, scenarios  # noqa: E402  (need the names above)
from twmr._core import __version__
from twmr.baselines import LqrController, MpcController
from twmr.control import CascadeController, PfcController, SimResult, simulate
from twmr.faults import ActuatorLimit, SensorFault
from twmr.params import RobotParams
from twmr.plant import Plant
from twmr.scenario import Hold, LoadChange, Push, Scenario, Step, Trapezoid

__all__ = [
    "ActuatorLimit",
    "CascadeController",
    "Hold",
    "LoadChange",
    "LqrController",
    "MpcController",
    "PfcController",
    "Plant",
    "Push",
    "RobotParams",
    "Scenario",
    "SensorFault",
    "SimResult",
    "Step",
    "Trapezoid",
    "__version__",
    "analysis",
    "exceptions",
    "scenarios",
    "simulate",
]
