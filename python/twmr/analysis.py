"""Linear analysis of PFC designs.

With the internal model realigned to the measured state every tick and a
constant command, the PFC law (32)/(36) is ``u = K x + const`` with
``K = kx - C^T ky``, so the closed loop is ``x[k+1] = (A + B K) x[k] + const``.
Its eigenvalues (per tick, in the z-plane) decide stability: every magnitude
must be below 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from twmr.control import PfcController
from twmr.exceptions import InputError
from twmr.params import RobotParams
from twmr.plant import Plant


def _pitch_translation_model(
    params: RobotParams, ts: float, theta_p: float, theta_a: float
) -> tuple[np.ndarray, np.ndarray]:
    # The (d, theta_p) pair of the plant linearized at (theta_p, theta_a), with
    # the pitch acceleration as input: eliminating f_d between the d and
    # theta_p rows of (5) gives
    # (R m11 + m31) d'' = a1 theta_p - b1 - (m33 + R m13) theta_p''.
    plant = Plant(params)
    m = plant.mass_matrix([0.0, 0.0, theta_p, theta_a])
    r = params.wheel_radius
    den = r * m[0, 0] + m[2, 0]
    a = np.eye(4)
    a[0, 2] = a[1, 3] = ts
    a[2, 1] = ts * plant.a1 / den
    b = np.array([0.0, 0.0, -ts * (m[2, 2] + r * m[0, 2]) / den, ts])
    return a, b


def pfc_closed_loop_poles(
    controller_or_options: PfcController | dict[str, Any] | None = None,
    params: RobotParams | None = None,
) -> dict[str, Any]:
    """Closed-loop eigenvalues of a PFC configuration.

    Parameters
    ----------
    controller_or_options : PfcController or dict, optional
        A controller (its gains as they are now), or PfcController options; a
        controller is then built whose model is ``params`` (load known).
    params : RobotParams, optional
        The plant (default: the reference robot with the 3 kg load).

    Returns
    -------
    dict
        ``internal_model``: eigenvalues of ``A_M + B_M K`` on the controller's
        internal model; ``plant``: the same law on the plant's (d, theta_p)
        linearization at the nominal posture; ``spectral_radius_model`` and
        ``spectral_radius_plant``; ``stable`` (both radii below 1).
    """
    params = RobotParams() if params is None else params
    if isinstance(controller_or_options, PfcController):
        controller = controller_or_options
    else:
        controller = PfcController(params, **(controller_or_options or {}))
    g = controller.gains()
    c = np.zeros((2, 4))
    c[0, 0] = c[1, 1] = 1.0
    k = g["kx"] - c.T @ g["ky"]
    ts = controller.ts
    opts = controller.options
    posture = (opts.get("nominal_theta_p", 0.0), opts.get("nominal_theta_a", math.pi / 2))
    a_p, b_p = _pitch_translation_model(params, ts, *posture)
    eig_m = np.linalg.eigvals(g["a"] + np.outer(g["b"], k))
    eig_p = np.linalg.eigvals(a_p + np.outer(b_p, k))
    rho_m, rho_p = float(np.abs(eig_m).max()), float(np.abs(eig_p).max())
    return {
        "internal_model": eig_m,
        "plant": eig_p,
        "spectral_radius_model": rho_m,
        "spectral_radius_plant": rho_p,
        "stable": rho_m < 1.0 and rho_p < 1.0,
    }


#: The masses, lengths and inertias of a model that robustness studies perturb
#: (gravity, gear ratios, limits and friction are taken as known; the load mass
#: is what the observers must find).
MODEL_FIELDS: tuple[str, ...] = (
    "wheel_radius", "wheel_mass", "wheel_spin_inertia", "wheel_diametral_inertia",
    "body_mass", "body_com_height", "body_inertia", "arm_joint_height", "arm_mass",
    "arm_com_length", "arm_inertia", "load_distance",
)  # fmt: skip
#: How many relative errors :func:`perturbed_model` takes (inertias count 3).
N_MODEL_ERRORS = len(MODEL_FIELDS) + 4


def perturbed_model(
    truth: RobotParams, errors: Sequence[float] | np.ndarray, *, load_mass: float = 0.0
) -> RobotParams:
    """The model a controller believes: every field of :data:`MODEL_FIELDS`
    scaled by ``1 + e`` with its own relative error ``e`` (each inertia
    component too, in order), and the load replaced by ``load_mass``.

    Raises
    ------
    twmr.exceptions.InputError
        ``errors`` does not have :data:`N_MODEL_ERRORS` entries.
    """
    if len(errors) != N_MODEL_ERRORS:
        raise InputError(f"`errors` must have {N_MODEL_ERRORS} entries, got {len(errors)}")
    it = iter(errors)
    changes: dict[str, Any] = {}
    for f in MODEL_FIELDS:
        v = getattr(truth, f)
        if isinstance(v, tuple):
            changes[f] = tuple(x * (1 + next(it)) for x in v)
        else:
            changes[f] = v * (1 + next(it))
    return truth.replace(load_mass=load_mass, **changes)
