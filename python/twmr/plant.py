"""The nonlinear plant: :class:`Plant`."""

from __future__ import annotations

from typing import Any

from twmr._rust import core as _core
from twmr.params import RobotParams


class Plant(_core.Plant):
    """The full nonlinear model of the robot, eq. (5)-(10) of the paper.

    ``M(q) q'' + C(q, q') + G(q) = E tau + friction + push`` with
    ``q = [d, phi_v, theta_p, theta_a]``, state
    ``[d, phi_v, theta_p, theta_a, d', phi_v', theta_p', theta_a']`` and motor
    torques ``tau = [tau_r, tau_l, tau_a]``. Arrays in, ``numpy`` arrays out.

    Parameters
    ----------
    params : RobotParams or dict, optional
        The robot (default: the reference robot with the 3 kg load).

    Notes
    -----
    Methods (implemented in Rust): ``mass_matrix(q)``, ``bias(q, q_dot)``
    (C + G), ``coriolis``, ``gravity``, ``friction``, ``input_matrix()`` (E of
    eq. 9), ``dynamics(state, tau, *, push_force=0, push_height=None)``,
    ``step(state, tau, dt, method="rk4", *, push_force=0, push_height=None)``,
    ``step_with_pose``, ``rollout``, ``energy(state)``,
    ``equilibrium(load_mass=None, arm_angle=pi/2) -> (state, tau)``,
    ``linearize(state, tau) -> (A, B)``. See ``twmr/_core.pyi`` for signatures.

    Examples
    --------
    >>> import twmr
    >>> plant = twmr.Plant(twmr.RobotParams())
    >>> x0, tau0 = plant.equilibrium()
    >>> round(float(x0[2]), 4)  # the body leans back against the 3 kg load
    -0.3257
    """

    def __new__(cls, params: RobotParams | dict[str, Any] | None = None) -> Plant:
        return super().__new__(cls, RobotParams() if params is None else params)

    @property
    def params(self) -> RobotParams:
        """The robot parameters (a :class:`RobotParams`)."""
        return RobotParams(**self.params_dict())

    def with_load_mass(self, load_mass: float) -> Plant:
        """A plant with the same robot holding a different load (kg)."""
        return Plant(self.params.replace(load_mass=load_mass))
