"""twmr: predictive functional control of a two-wheeled mobile robot with an arm.

A Rust core (``twmr._core``) with a Python harness. Start with
:class:`RobotParams` and :class:`Plant`; see the README for a tour.
"""

from twmr import exceptions
from twmr._core import __version__
from twmr.params import RobotParams
from twmr.plant import Plant

__all__ = ["Plant", "RobotParams", "__version__", "exceptions"]
