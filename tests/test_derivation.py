"""Independent symbolic check of the twmr plant.

`kane_model.py` (next to this file) derives the equations of motion of the robot
with Kane's method from the geometry alone: frames, points, inertias, the rolling
constraints as nonholonomic velocity constraints with dependent speeds, and the
physical forces and torques.  It uses neither the closed forms of docs/model.md nor
the Rust code.  This file checks

* the derivation itself against the hand-derived formulas of
  docs/model.md section 1 and against physics it must satisfy
  (energy balance, reflected rotor inertia, the generalized forces of the
  motors, the known nonholonomic correction to the naive Lagrangian), and
* twmr's plant (`twmr.Plant`) against the derivation: mass matrix, bias C + G
  and accelerations, at random states, torques, pushes and parameters.

Error measure everywhere: norm-wise relative error ||a - b|| / max(||b||, 1).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))  # also under --import-mode=importlib
import kane_model as km  # noqa: E402

TOL = 1e-9
SETTINGS = settings(
    max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)

# worst relative errors seen, per check (printed at the end with `pytest -s`)
WORST: dict[str, float] = {}


def rel_err(a, b) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1.0))


def check(name: str, a, b, tol: float = TOL) -> None:
    e = rel_err(a, b)
    WORST[name] = max(WORST.get(name, 0.0), e)
    assert e < tol, (
        f"{name}: relative error {e:.3e}\n got      {np.asarray(a)}\n expected {np.asarray(b)}"
    )


def teardown_module(module):  # noqa: ARG001 - pytest hook
    if WORST:
        print("\nworst relative errors:")
        for k in sorted(WORST):
            print(f"  {k:40s} {WORST[k]:.3e}")


def _twmr():
    # imported here so that the derivation tests run even before the package
    # is built; the twmr tests then fail (they are never skipped)
    import twmr

    return twmr


def plant_for(params: dict):
    twmr = _twmr()
    # The equations hold for any parameter values, physical or not: the
    # perturbed sets need not pass RobotParams' plausibility check.
    return twmr.Plant(twmr.RobotParams(**params, allow_implausible=True))


# ---------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------

angle = st.floats(-math.pi, math.pi, allow_nan=False)
anything = st.floats(-1e3, 1e3, allow_nan=False)  # d, phi: must not matter
rate = st.floats(-10.0, 10.0, allow_nan=False)
torque = st.floats(-2.0, 2.0, allow_nan=False)

configs = st.tuples(anything, anything, angle, angle).map(np.array)
speeds = st.tuples(rate, rate, rate, rate).map(np.array)
torques = st.tuples(torque, torque, torque).map(np.array)
pushes = st.floats(-200.0, 200.0, allow_nan=False)
heights = st.floats(0.0, 1.5, allow_nan=False)

_SCALED = [
    "gravity",
    "wheel_radius",
    "tread",
    "wheel_mass",
    "wheel_spin_inertia",
    "wheel_diametral_inertia",
    "body_mass",
    "body_com_height",
    "arm_joint_height",
    "arm_mass",
    "arm_com_length",
    "load_mass",
    "load_distance",
    "wheel_gear_ratio",
    "arm_gear_ratio",
]


@st.composite
def robot_params(draw, rotors: bool = True, friction: bool = True) -> dict:
    """Reference robot with every mass, length and inertia scaled by 0.5-2x,
    optionally with nonzero rotor inertias and friction."""
    scale = st.floats(0.5, 2.0)
    p = {k: km.DEFAULT_PARAMS[k] * draw(scale) for k in _SCALED}
    p["body_inertia"] = tuple(x * draw(scale) for x in km.DEFAULT_PARAMS["body_inertia"])
    p["arm_inertia"] = tuple(x * draw(scale) for x in km.DEFAULT_PARAMS["arm_inertia"])
    if rotors:
        # reflected n^2 J is then up to ~0.3 kg m^2 at the joints: not negligible
        p["wheel_rotor_inertia"] = draw(st.floats(1e-6, 2e-4))
        p["arm_rotor_inertia"] = draw(st.floats(1e-6, 2e-4))
    else:
        p["wheel_rotor_inertia"] = 0.0
        p["arm_rotor_inertia"] = 0.0
    if friction:
        p["wheel_viscous_friction"] = draw(st.floats(0.0, 0.5))
        p["wheel_coulomb_friction"] = draw(st.floats(0.0, 0.5))
        p["arm_viscous_friction"] = draw(st.floats(0.0, 0.5))
        p["arm_coulomb_friction"] = draw(st.floats(0.0, 0.5))
        p["friction_smoothing_velocity"] = draw(st.floats(0.005, 1.0))
    return p


def full(params: dict) -> dict:
    p = dict(km.DEFAULT_PARAMS)
    p.update(params)
    return p


# ---------------------------------------------------------------------------
# docs/model.md section 1, transcribed (the cross-check of the derivation)
# ---------------------------------------------------------------------------


def notes_mass_matrix(params: dict, q) -> np.ndarray:
    p = full(params)
    R, Lt, mw = p["wheel_radius"], p["tread"], p["wheel_mass"]
    Iws, Iwd = p["wheel_spin_inertia"], p["wheel_diametral_inertia"]
    mb, lp, (Ibx, Iby, Ibz) = p["body_mass"], p["body_com_height"], p["body_inertia"]
    Lp, ma, la, (Iax, Iay, Iaz) = (
        p["arm_joint_height"],
        p["arm_mass"],
        p["arm_com_length"],
        p["arm_inertia"],
    )
    ml, ll = p["load_mass"], p["load_distance"]
    tp, ta = q[2], q[3]
    psi = tp + ta
    sp, cp, ss, cs = math.sin(tp), math.cos(tp), math.sin(psi), math.cos(psi)
    mt = mb + ma + ml + 2 * mw
    M = np.zeros((4, 4))
    M[0, 0] = mt + 2 * Iws / R**2
    M[0, 2] = M[2, 0] = (mb * lp + (ma + ml) * Lp) * cp + (ma * la + ml * ll) * cs
    M[0, 3] = M[3, 0] = (ma * la + ml * ll) * cs
    M[1, 1] = (
        2 * Iwd
        + Lt**2 * (mw / 2 + Iws / (2 * R**2))
        + Ibx * sp**2
        + Ibz * cp**2
        + Iax * ss**2
        + Iaz * cs**2
        + mb * lp**2 * sp**2
        + ma * (Lp * sp + la * ss) ** 2
        + ml * (Lp * sp + ll * ss) ** 2
    )
    M[2, 2] = (
        Iby
        + Iay
        + mb * lp**2
        + ma * (Lp**2 + 2 * Lp * la * math.cos(ta) + la**2)
        + ml * (Lp**2 + 2 * Lp * ll * math.cos(ta) + ll**2)
    )
    M[2, 3] = M[3, 2] = (
        Iay + ma * la * (Lp * math.cos(ta) + la) + ml * ll * (Lp * math.cos(ta) + ll)
    )
    M[3, 3] = Iay + ma * la**2 + ml * ll**2
    return M


def notes_gravity(params: dict, q) -> np.ndarray:
    p = full(params)
    g = p["gravity"]
    a1 = (
        p["body_mass"] * p["body_com_height"]
        + (p["arm_mass"] + p["load_mass"]) * p["arm_joint_height"]
    ) * g
    b1 = (
        -(p["arm_mass"] * p["arm_com_length"] + p["load_mass"] * p["load_distance"])
        * g
        * math.sin(q[2] + q[3])
    )
    return np.array([0.0, 0.0, -a1 * math.sin(q[2]) + b1, b1])


def notes_s(params: dict, q) -> float:
    p = full(params)
    return (
        p["body_mass"] * p["body_com_height"]
        + (p["arm_mass"] + p["load_mass"]) * p["arm_joint_height"]
    ) * math.sin(q[2]) + (
        p["arm_mass"] * p["arm_com_length"] + p["load_mass"] * p["load_distance"]
    ) * math.sin(q[2] + q[3])


def e_matrix(params: dict) -> np.ndarray:
    p = full(params)
    R, Lt, nw, na = p["wheel_radius"], p["tread"], p["wheel_gear_ratio"], p["arm_gear_ratio"]
    return np.array(
        [
            [nw / R, nw / R, 0.0],
            [Lt * nw / (2 * R), -Lt * nw / (2 * R), 0.0],
            [-nw, -nw, 0.0],
            [0.0, 0.0, na],
        ]
    )


# ===========================================================================
# Part 1: checks of the derivation itself (no twmr needed)
# ===========================================================================


# Kane's mass matrix (independent speeds, constraints eliminated) must equal the
# hand-derived m_ij of docs/model.md section 1 when the rotor inertias are zero, for any
# geometry: this cross-checks frames, points, inertias and the constraint
# elimination (e.g. m11 = m_t + 2 I_ws/R^2 comes from the wheel spin w_r = v/R).
@SETTINGS
@given(params=robot_params(rotors=False, friction=False), q=configs)
def test_derivation_mass_matrix_matches_notes(params, q):
    M = km.mass_matrix(params, q)
    assert np.allclose(M, M.T, rtol=0, atol=1e-12)
    check("derivation M vs NOTES", M, notes_mass_matrix(params, q))


@SETTINGS
@given(q=configs)
def test_derivation_mass_matrix_matches_notes_default(q):
    check("derivation M vs NOTES (default)", km.mass_matrix({}, q), notes_mass_matrix({}, q))


# At rest the bias is pure gravity; docs/model.md: G = [0, 0, -a1 sin tp + b1, b1].
@SETTINGS
@given(params=robot_params(rotors=True, friction=False), q=configs)
def test_derivation_gravity_matches_notes(params, q):
    check("derivation G vs NOTES", km.bias(params, q, np.zeros(4)), notes_gravity(params, q))


# Treating d as an ordinary coordinate (naive Lagrangian, T = 1/2 qd^T M qd, the
# Christoffel symbols of Kane's own M) misses exactly -s phi'^2 in the d row and
# +s v phi' in the yaw row (docs/model.md section 1); the difference must be exactly that.
# Kane gets the nonholonomic terms from the acceleration of the axle centre,
# d/dt(v e_f) = v' e_f + v phi' e_l.
@SETTINGS
@given(params=robot_params(rotors=True, friction=False), q=configs, qd=speeds)
def test_derivation_nonholonomic_terms(params, q, qd):
    kane = km.bias(params, q, qd)
    naive = km.naive_lagrangian_coriolis(params, q, qd) + notes_gravity(params, q)
    s = notes_s(params, q)
    v, w = qd[0], qd[1]
    expected = naive + np.array([-s * w * w, s * v * w, 0.0, 0.0])
    check("derivation Kane - naive Lagrangian", kane, expected)


# Reflected rotor inertia: the fictitious fixed-axis rotor bodies must add
# exactly J_mw n_w^2 (g_r g_r^T + g_l g_l^T) + J_ma n_a^2 e_4 e_4^T to M, with
# g_r,l = d(w_r,l - tp')/du = [1/R, +-L_t/(2R), -1, 0], and nothing to C.
@SETTINGS
@given(params=robot_params(rotors=True, friction=False), q=configs, qd=speeds)
def test_derivation_rotor_inertia(params, q, qd):
    p = full(params)
    no_rotor = dict(params, wheel_rotor_inertia=0.0, arm_rotor_inertia=0.0)
    R, Lt = p["wheel_radius"], p["tread"]
    gr = np.array([1 / R, Lt / (2 * R), -1.0, 0.0])
    gl = np.array([1 / R, -Lt / (2 * R), -1.0, 0.0])
    e4 = np.array([0.0, 0.0, 0.0, 1.0])
    dM = p["wheel_rotor_inertia"] * p["wheel_gear_ratio"] ** 2 * (
        np.outer(gr, gr) + np.outer(gl, gl)
    ) + p["arm_rotor_inertia"] * p["arm_gear_ratio"] ** 2 * np.outer(e4, e4)
    check("derivation rotor M", km.mass_matrix(params, q), km.mass_matrix(no_rotor, q) + dM)
    check("derivation rotor C", km.bias(params, q, qd), km.bias(no_rotor, q, qd))


# M from Kane equals the Hessian in u of the kinetic energy that sympy computes
# from the same bodies (including rotors): T = 1/2 u^T M u.
@SETTINGS
@given(params=robot_params(rotors=True, friction=False), q=configs)
def test_derivation_mass_matrix_is_kinetic_energy_hessian(params, q):
    check(
        "derivation M vs KE hessian",
        km.mass_matrix(params, q),
        km.kinetic_energy_hessian(params, q),
    )


def joint_friction(p: dict, joint: str, w: float) -> float:
    """The friction torque on a joint (``"wheel"`` or ``"arm"``) turning at the
    relative rate ``w``: viscous plus smoothed Coulomb, against the motion."""
    return -(
        p[f"{joint}_viscous_friction"] * w
        + p[f"{joint}_coulomb_friction"] * math.tanh(w / p["friction_smoothing_velocity"])
    )


def wheel_relative_rates(p: dict, qd) -> tuple[float, float]:
    """The right and left wheel rates relative to the body,
    ``w_rel = (v +- L_t phi'/2)/R - tp'``."""
    R, Lt = p["wheel_radius"], p["tread"]
    return (qd[0] + Lt / 2 * qd[1]) / R - qd[2], (qd[0] - Lt / 2 * qd[1]) / R - qd[2]


# A robot with rotors and friction, a state, torques and a push (F at height h).
given_inputs = given(
    params=robot_params(rotors=True, friction=True),
    q=configs,
    qd=speeds,
    tau=torques,
    F=pushes,
    h=heights,
)


# The generalized forces the derivation produced from the physical torques
# (n_w tau on the wheel, reaction on the body; n_a tau_a on the arm, reaction on
# the body), the push (F e_f at P0 + h b_z, whose velocity along e_f is
# v + h cos(tp) tp') and friction (on the wheel-body relative rate
# w_rel = (v +- L_t phi'/2)/R - tp') equal E tau + Q_push + Q_friction.
@SETTINGS
@given_inputs
def test_derivation_generalized_forces(params, q, qd, tau, F, h):
    p = full(params)
    R, Lt, tp = p["wheel_radius"], p["tread"], q[2]
    wr, wl = wheel_relative_rates(p, qd)
    Qf = (
        joint_friction(p, "wheel", wr) * np.array([1 / R, Lt / (2 * R), -1, 0])
        + joint_friction(p, "wheel", wl) * np.array([1 / R, -Lt / (2 * R), -1, 0])
        + joint_friction(p, "arm", qd[3]) * np.array([0, 0, 0, 1])
    )
    Qp = F * np.array([1.0, 0.0, h * math.cos(tp), 0.0])
    expected = e_matrix(params) @ tau + Qp + Qf
    got = km.generalized_forces(params, np.r_[q, qd], tau, F, h)
    check("derivation generalized forces", got, expected)
    check(
        "derivation wheel rates",
        km.wheel_rates(params, qd),
        [(qd[0] + Lt / 2 * qd[1]) / R, (qd[0] - Lt / 2 * qd[1]) / R],
    )


# Energy balance along the derived accelerations: with E = T + V (T from sympy's
# kinetic_energy of the bodies, V from the mass-centre heights), dE/dt must be the
# power of the inputs: sum over joints of torque x relative rate (motor and
# friction torques act between wheel and body, on w_rel; the arm torque on
# theta_a'), plus F times the push point's velocity along e_f.  With zero inputs
# this is energy conservation (the rolling constraints do no work), which checks
# C independently of the notes.
@SETTINGS
@given_inputs
def test_derivation_power_balance(params, q, qd, tau, F, h):
    p = full(params)
    state = np.r_[q, qd]
    wr, wl = wheel_relative_rates(p, qd)
    Tr = p["wheel_gear_ratio"] * tau[0] + joint_friction(p, "wheel", wr)
    Tl = p["wheel_gear_ratio"] * tau[1] + joint_friction(p, "wheel", wl)
    Ta = p["arm_gear_ratio"] * tau[2] + joint_friction(p, "arm", qd[3])
    power = Tr * wr + Tl * wl + Ta * qd[3] + F * (qd[0] + h * math.cos(q[2]) * qd[2])
    qdd = km.accelerations(params, state, tau, F, h)
    dE = km.energy_rate(params, state, qdd)
    # scale: the size of the terms that cancel in dE/dt
    M = km.mass_matrix(params, q)
    scale = max(1.0, abs(qdd @ M @ qd) + abs(power) + np.linalg.norm(qd) ** 3 * np.linalg.norm(M))
    WORST["derivation power balance"] = max(
        WORST.get("derivation power balance", 0.0), abs(dE - power) / scale
    )
    assert abs(dE - power) < TOL * scale, (dE, power)
    # and no inputs: energy conserved
    zero = dict(
        params,
        wheel_viscous_friction=0.0,
        wheel_coulomb_friction=0.0,
        arm_viscous_friction=0.0,
        arm_coulomb_friction=0.0,
    )
    qdd0 = km.accelerations(zero, state, np.zeros(3))
    assert abs(km.energy_rate(zero, state, qdd0)) < TOL * scale


# ===========================================================================
# Part 2: twmr's plant against the derivation
# ===========================================================================


# twmr.Plant.mass_matrix(q) must be Kane's M(q) (rows/cols d, phi, tp, ta) for the
# default robot (this also checks twmr's defaults) ...
@SETTINGS
@given(q=configs)
def test_twmr_mass_matrix_default(q):
    plant = plant_for({})
    check("twmr M (default)", plant.mass_matrix(q), km.mass_matrix({}, q))


# ... and for perturbed geometry, masses, inertias and nonzero rotor inertias
# (reflected inertia n^2 J on the wheel-body relative rate and on theta_a').
@SETTINGS
@given(params=robot_params(rotors=True, friction=True), q=configs)
def test_twmr_mass_matrix_perturbed(params, q):
    plant = plant_for(params)
    check("twmr M (perturbed)", plant.mass_matrix(q), km.mass_matrix(params, q))


# twmr.Plant.bias(q, qd) = C(q, qd) + G(q), the Kane forcing with all inputs zero
# (sign: M qdd + bias = generalized forces), including the nonholonomic terms.
@SETTINGS
@given(q=configs, qd=speeds)
def test_twmr_bias_default(q, qd):
    plant = plant_for({})
    check("twmr bias (default)", plant.bias(q, qd), km.bias({}, q, qd))


@SETTINGS
@given(params=robot_params(rotors=True, friction=True), q=configs, qd=speeds)
def test_twmr_bias_perturbed(params, q, qd):
    plant = plant_for(params)
    check("twmr bias (perturbed)", plant.bias(q, qd), km.bias(params, q, qd))


# twmr.Plant.dynamics returns [qd, qdd]; qdd must be Kane's accelerations with
# motor torques (E tau), push (F at height h) and friction all included.
@SETTINGS
@given(q=configs, qd=speeds, tau=torques, F=pushes, h=heights)
def test_twmr_dynamics_default(q, qd, tau, F, h):
    plant = plant_for({})
    state = np.r_[q, qd]
    xd = np.asarray(plant.dynamics(state, tau, push_force=F, push_height=h), dtype=float)
    assert xd.shape == (8,)
    check("twmr qd passthrough", xd[:4], qd, tol=1e-15)
    check("twmr qdd (default)", xd[4:], km.accelerations({}, state, tau, F, h))


@SETTINGS
@given_inputs
def test_twmr_dynamics_perturbed(params, q, qd, tau, F, h):
    plant = plant_for(params)
    state = np.r_[q, qd]
    xd = np.asarray(plant.dynamics(state, tau, push_force=F, push_height=h), dtype=float)
    check("twmr qd passthrough", xd[:4], qd, tol=1e-15)
    check("twmr qdd (perturbed)", xd[4:], km.accelerations(params, state, tau, F, h))


# Small rates: the smoothed Coulomb friction c tanh(w/omega_c) is steep there, so
# this probes that twmr uses the same relative rates (wheel minus body) as Kane.
@SETTINGS
@given(
    params=robot_params(rotors=True, friction=True),
    q=configs,
    qd=st.tuples(*[st.floats(-0.05, 0.05)] * 4).map(np.array),
    tau=torques,
)
def test_twmr_dynamics_small_rates_friction(params, q, qd, tau):
    plant = plant_for(params)
    state = np.r_[q, qd]
    xd = np.asarray(plant.dynamics(state, tau), dtype=float)
    check("twmr qdd (small rates)", xd[4:], km.accelerations(params, state, tau))


# push_height=None in twmr means the push acts at the body's centre of gravity
# (h = l_p).
@SETTINGS
@given(params=robot_params(rotors=True, friction=True), q=configs, qd=speeds, tau=torques, F=pushes)
def test_twmr_push_height_default_is_body_com(params, q, qd, tau, F):
    plant = plant_for(params)
    state = np.r_[q, qd]
    xd = np.asarray(plant.dynamics(state, tau, push_force=F), dtype=float)
    h = full(params)["body_com_height"]
    check("twmr qdd (push at l_p)", xd[4:], km.accelerations(params, state, tau, F, h))
