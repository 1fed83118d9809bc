"""Independent symbolic model of the two-wheeled mobile robot with an arm (TWMR),
derived with Kane's method (sympy.physics.mechanics.KanesMethod).

This module is a *reference* for the tests: it derives the equations of motion from
the geometry alone (positions of points, orientations of frames, inertias, forces)
and does not use any of the closed-form expressions of docs/model.md or of the
Rust implementation.  It is used by ``test_derivation.py``.

Model (see the test brief / docs/model.md section 1):

* N: inertial frame, N.z up.  A: yaw frame, A = N rotated by phi about N.z, so
  A.x = e_f (heading), A.y = e_l (left), A.z = e_z.
* B: body frame, A rotated by theta_p about e_l; B.z = sin(tp) e_f + cos(tp) e_z.
* C: arm frame, B rotated by theta_a about e_l (absolute angle psi = tp + ta).
* Wr, Wl: wheel frames, A rotated by the wheel spin angles alpha_r, alpha_l about
  e_l (wheel angular velocity = phi' e_z + alpha' e_l).
* P0 = (x, y, R) axle centre; body CoG P0 + l_p B.z; arm joint P0 + L_p B.z; arm
  CoG joint + l_a C.z; load (particle) joint + l_l C.z; wheel centres
  P0 -/+ (L_t/2) e_l (right/left).

Nonholonomic constraints, handled properly (Kane with dependent speeds):
coordinates q = [x, y, phi, tp, ta, alpha_r, alpha_l]; generalized speeds
u_ind = [v, w, tpd, tad] (v forward speed of the axle centre, w = phi'),
u_dep = [u_lat, w_r, w_l] (lateral speed of the axle centre, wheel spin rates),
with kinematic differential equations
    x' = v cos phi - u_lat sin phi,  y' = v sin phi + u_lat cos phi,
    phi' = w, tp' = tpd, ta' = tad, alpha_r' = w_r, alpha_l' = w_l,
and the velocity constraints "the material point of each wheel in contact with
the ground has zero velocity" (computed with v2pt_theory from the wheel's angular
velocity), which yield u_lat = 0, w_r = (v + L_t w / 2)/R, w_l = (v - L_t w / 2)/R.
KanesMethod forms the 4 dynamical equations of the independent speeds
(Fr~ + Fr*~ = 0, dependent partial velocities eliminated).  We then substitute
u_dep = A u_ind and u_dep' = A u_ind' + A' u_ind (A' = 0 here, but computed) to
obtain M(q) u_ind' = F(q, u_ind, inputs).  The distance d is not part of the
configuration that matters (d' = v only); d appears in no equation.

Loads (all physical, mapped by KanesMethod through partial velocities):
* gravity -m g N.z at every mass centre;
* right wheel axle torque T_r = n_w tau_r + friction(w_r - tpd) about e_l on the
  right wheel and -T_r e_l on the body (same for the left wheel);
* arm joint torque T_a = n_a tau_a + friction(tad) about e_l on the arm and -T_a
  e_l on the body; friction(w) = -(b w + c tanh(w / omega_c));
* push F e_f at the body point P0 + h B.z.

Rotor (reflected) inertia: each rotor is a *fictitious rigid body* with a fixed
axis (its frame has angular velocity rho N.y relative to N, with N.y fixed, so
its angular acceleration is rho' N.y and there are no gyroscopic terms), inertia
J about that axis, massless, centred at a fixed point.  Its kinetic energy is
exactly 1/2 J rho^2 with rho = n_w (w_r - tpd) (right), n_w (w_l - tpd) (left),
n_a tad (arm), as specified, and KanesMethod adds its generalized inertia force
-J rho' d(rho)/d(u).  Because rho is linear in u with constant coefficients
(after the constraints), this contributes J n^2 g g^T to the mass matrix and
nothing velocity dependent.

Sign convention: KanesMethod returns M u' = forcing; with the inputs zero,
bias = C + G = -forcing, so that M qdd + C + G = generalized forces.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import sympy as sm
import sympy.physics.mechanics as me

# Field names of twmr.RobotParams, with their defaults.
DEFAULT_PARAMS = {
    "gravity": 9.81,
    "wheel_radius": 0.10,
    "tread": 0.40,
    "wheel_mass": 1.0,
    "wheel_spin_inertia": 0.005,
    "wheel_diametral_inertia": 0.0025,
    "body_mass": 10.0,
    "body_com_height": 0.25,
    "body_inertia": (0.3, 0.3, 0.05),
    "arm_joint_height": 0.5,
    "arm_mass": 2.0,
    "arm_com_length": 0.2,
    "arm_inertia": (0.03, 0.03, 0.002),
    "load_mass": 3.0,
    "load_distance": 0.4,
    "wheel_gear_ratio": 20.0,
    "arm_gear_ratio": 20.0,
    "wheel_rotor_inertia": 0.0,
    "arm_rotor_inertia": 0.0,
    "wheel_torque_limit": 1.25,
    "arm_torque_limit": 2.0,
    "wheel_viscous_friction": 0.0,
    "wheel_coulomb_friction": 0.0,
    "arm_viscous_friction": 0.0,
    "arm_coulomb_friction": 0.0,
    "friction_smoothing_velocity": 0.01,
}

# Order of the scalar parameter symbols (the lambdified functions take them in this
# order); the tuple-valued fields are expanded into their 3 components.
_PARAM_SYMBOL_NAMES = [
    "g",
    "R",
    "L_t",
    "m_w",
    "I_ws",
    "I_wd",
    "m_b",
    "l_p",
    "I_bx",
    "I_by",
    "I_bz",
    "L_p",
    "m_a",
    "l_a",
    "I_ax",
    "I_ay",
    "I_az",
    "m_l",
    "l_l",
    "n_w",
    "n_a",
    "J_mw",
    "J_ma",
    "b_w",
    "c_w",
    "b_a",
    "c_a",
    "omega_c",
]


def param_vector(params: dict | None = None) -> list[float]:
    """Scalar parameter values in the order of _PARAM_SYMBOL_NAMES.

    ``params`` uses the twmr.RobotParams field names; missing keys take defaults.
    """
    p = dict(DEFAULT_PARAMS)
    if params:
        unknown = set(params) - set(DEFAULT_PARAMS)
        if unknown:
            raise KeyError(f"unknown parameter names: {sorted(unknown)}")
        p.update(params)
    bi = tuple(float(x) for x in p["body_inertia"])
    ai = tuple(float(x) for x in p["arm_inertia"])
    return [
        p["gravity"],
        p["wheel_radius"],
        p["tread"],
        p["wheel_mass"],
        p["wheel_spin_inertia"],
        p["wheel_diametral_inertia"],
        p["body_mass"],
        p["body_com_height"],
        bi[0],
        bi[1],
        bi[2],
        p["arm_joint_height"],
        p["arm_mass"],
        p["arm_com_length"],
        ai[0],
        ai[1],
        ai[2],
        p["load_mass"],
        p["load_distance"],
        p["wheel_gear_ratio"],
        p["arm_gear_ratio"],
        p["wheel_rotor_inertia"],
        p["arm_rotor_inertia"],
        p["wheel_viscous_friction"],
        p["wheel_coulomb_friction"],
        p["arm_viscous_friction"],
        p["arm_coulomb_friction"],
        p["friction_smoothing_velocity"],
    ]


class _Derivation:
    """Holds the symbolic results and the lambdified numeric functions."""


@functools.cache
def derive() -> _Derivation:
    """Derive the equations of motion with KanesMethod (once per process)."""
    t0 = time.perf_counter()
    out = _Derivation()

    ps = sm.symbols(_PARAM_SYMBOL_NAMES, real=True)
    (
        g,
        R,
        L_t,
        m_w,
        I_ws,
        I_wd,
        m_b,
        l_p,
        I_bx,
        I_by,
        I_bz,
        L_p,
        m_a,
        l_a,
        I_ax,
        I_ay,
        I_az,
        m_l,
        l_l,
        n_w,
        n_a,
        J_mw,
        J_ma,
        b_w,
        c_w,
        b_a,
        c_a,
        omega_c,
    ) = ps
    tau_r, tau_l, tau_a, F, h = sm.symbols("tau_r tau_l tau_a F h", real=True)

    x, y, phi, tp, ta, al_r, al_l = me.dynamicsymbols("x y phi theta_p theta_a alpha_r alpha_l")
    v, w, tpd, tad = me.dynamicsymbols("v w theta_p_d theta_a_d")
    ulat, w_r, w_l = me.dynamicsymbols("u_lat w_r w_l")
    q = [x, y, phi, tp, ta, al_r, al_l]
    u_ind = [v, w, tpd, tad]
    u_dep = [ulat, w_r, w_l]

    kd = [
        x.diff() - (v * sm.cos(phi) - ulat * sm.sin(phi)),
        y.diff() - (v * sm.sin(phi) + ulat * sm.cos(phi)),
        phi.diff() - w,
        tp.diff() - tpd,
        ta.diff() - tad,
        al_r.diff() - w_r,
        al_l.diff() - w_l,
    ]
    qd_map = {qi.diff(): sm.solve(kd, [qq.diff() for qq in q])[qi.diff()] for qi in q}

    # ---- frames -----------------------------------------------------------
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [phi, N.z])  # yaw
    B = A.orientnew("B", "Axis", [tp, A.y])  # body (pitch about e_l)
    C = B.orientnew("C", "Axis", [ta, B.y])  # arm (relative pitch)
    Wr = A.orientnew("Wr", "Axis", [al_r, A.y])  # right wheel
    Wl = A.orientnew("Wl", "Axis", [al_l, A.y])  # left wheel
    for fr in (A, B, C, Wr, Wl):
        fr.set_ang_vel(N, fr.ang_vel_in(N).subs(qd_map))

    # A is N turned about N.z, so A.z is N.z (used for 'up', keeps phi out of the
    # unsimplified dot products)
    assert A.z.express(N) == N.z
    up = A.z

    # ---- points -----------------------------------------------------------
    Org = me.Point("O")
    Org.set_vel(N, 0)
    P0 = Org.locatenew("P0", x * N.x + y * N.y + R * N.z)
    # x' N.x + y' N.y, re-expressed in the yaw frame (-> v A.x + u_lat A.y)
    P0.set_vel(N, P0.pos_from(Org).dt(N).subs(qd_map).express(A).simplify())
    Gb = P0.locatenew("Gb", l_p * B.z)
    Gb.v2pt_theory(P0, N, B)
    Jn = P0.locatenew("J", L_p * B.z)
    Jn.v2pt_theory(P0, N, B)
    Ga = Jn.locatenew("Ga", l_a * C.z)
    Ga.v2pt_theory(Jn, N, C)
    Gl = Jn.locatenew("Gl", l_l * C.z)
    Gl.v2pt_theory(Jn, N, C)
    Cwr = P0.locatenew("Cwr", -(L_t / 2) * A.y)  # right wheel centre
    Cwr.v2pt_theory(P0, N, A)
    Cwl = P0.locatenew("Cwl", (L_t / 2) * A.y)  # left wheel centre
    Cwl.v2pt_theory(P0, N, A)
    Kr = Cwr.locatenew("Kr", -R * up)  # contact point (wheel-fixed)
    Kr.v2pt_theory(Cwr, N, Wr)
    Kl = Cwl.locatenew("Kl", -R * up)
    Kl.v2pt_theory(Cwl, N, Wl)
    Qp = P0.locatenew("Qp", h * B.z)  # push point on the body
    Qp.v2pt_theory(P0, N, B)

    # ---- nonholonomic constraints: contact points at rest ----------------
    vKr = Kr.vel(N).express(A)
    vKl = Kl.vel(N).express(A)
    assert sm.simplify(vKr.dot(A.z)) == 0 and sm.simplify(vKl.dot(A.z)) == 0
    # the lateral components of both wheels are the same equation (u_lat = 0)
    assert sm.simplify(vKr.dot(A.y) - vKl.dot(A.y)) == 0
    vel_constraints = [vKr.dot(A.y), vKr.dot(A.x), vKl.dot(A.x)]
    dep_sol = sm.solve(vel_constraints, u_dep, dict=True)[0]
    out.dependent_speeds = dep_sol

    # ---- bodies -----------------------------------------------------------
    body = me.RigidBody("body", Gb, B, m_b, (me.inertia(B, I_bx, I_by, I_bz), Gb))
    arm = me.RigidBody("arm", Ga, C, m_a, (me.inertia(C, I_ax, I_ay, I_az), Ga))
    load = me.Particle("load", Gl, m_l)
    # wheels are axisymmetric about e_l: their central inertia dyadic is the same
    # written in Wr or in A (writing it in A keeps alpha out of the expressions)
    assert sm.simplify(
        (me.inertia(Wr, I_wd, I_ws, I_wd) - me.inertia(A, I_wd, I_ws, I_wd)).to_matrix(A)
    ) == sm.zeros(3, 3)
    wheel_r = me.RigidBody("wheel_r", Cwr, Wr, m_w, (me.inertia(A, I_wd, I_ws, I_wd), Cwr))
    wheel_l = me.RigidBody("wheel_l", Cwl, Wl, m_w, (me.inertia(A, I_wd, I_ws, I_wd), Cwl))
    # fictitious fixed-axis rotors (reflected inertia), see module docstring
    rho_r = n_w * (w_r - tpd)
    rho_l = n_w * (w_l - tpd)
    rho_a = n_a * tad
    rotors = []
    for name, rho, J in (
        ("rotor_r", rho_r, J_mw),
        ("rotor_l", rho_l, J_mw),
        ("rotor_a", rho_a, J_ma),
    ):
        Fr_ = me.ReferenceFrame("F_" + name)
        Fr_.set_ang_vel(N, rho * N.y)
        Pr = Org.locatenew("P_" + name, 0)
        Pr.set_vel(N, 0)
        rotors.append(me.RigidBody(name, Pr, Fr_, 0, (J * (N.y | N.y), Pr)))
    bodies = [body, arm, load, wheel_r, wheel_l] + rotors

    # ---- loads ------------------------------------------------------------
    def fric(rate, b, c):
        return -(b * rate + c * sm.tanh(rate / omega_c))

    T_r = n_w * tau_r + fric(w_r - tpd, b_w, c_w)
    T_l = n_w * tau_l + fric(w_l - tpd, b_w, c_w)
    T_a = n_a * tau_a + fric(tad, b_a, c_a)
    loads = [
        (Gb, -m_b * g * up),
        (Ga, -m_a * g * up),
        (Gl, -m_l * g * up),
        (Cwr, -m_w * g * up),
        (Cwl, -m_w * g * up),
        (Wr, T_r * A.y),
        (Wl, T_l * A.y),
        (C, T_a * A.y),
        (B, -(T_r + T_l + T_a) * A.y),
        (Qp, F * A.x),
    ]

    # ---- Kane -------------------------------------------------------------
    kane = me.KanesMethod(
        N, q_ind=q, u_ind=u_ind, kd_eqs=kd, u_dependent=u_dep, velocity_constraints=vel_constraints
    )
    kane.kanes_equations(bodies, loads)
    n_ind = len(u_ind)
    Mfull = kane.mass_matrix[:n_ind, :]  # 4 x 7 (dynamic rows)
    ffull = kane.forcing[:n_ind, :]  # 4 x 1
    # u_dep = Adep u_ind (linear, homogeneous constraints)
    udep_vec = sm.Matrix([dep_sol[ud] for ud in u_dep])
    Adep = udep_vec.jacobian(u_ind)
    assert sm.simplify(udep_vec - Adep * sm.Matrix(u_ind)) == sm.zeros(len(u_dep), 1)
    Adot = Adep.diff(me.dynamicsymbols._t).subs(qd_map)
    Mi = Mfull[:, :n_ind] + Mfull[:, n_ind:] * Adep
    fi = ffull - Mfull[:, n_ind:] * Adot * sm.Matrix(u_ind)
    dep_subs = dict(dep_sol)
    Mi = Mi.subs(dep_subs)
    fi = fi.subs(dep_subs)
    # (dependent speeds appear nowhere anymore; no accelerations in fi)
    udots = [ui.diff() for ui in u_ind + u_dep]
    assert not (Mi.free_symbols | fi.free_symbols) & set(udots)

    # ---- replace dynamic symbols by plain symbols for lambdify -------------
    s_tp, s_ta, s_v, s_w, s_tpd, s_tad = sm.symbols("tp ta v w tpd tad", real=True)
    plain = {tpd: s_tpd, tad: s_tad, v: s_v, w: s_w, tp: s_tp, ta: s_ta}
    Mi = me.msubs(Mi, plain)
    fi = me.msubs(fi, plain)
    leftover = {
        sym
        for sym in (Mi.free_symbols | fi.free_symbols)
        if isinstance(sym, sm.Function) or sym in set(q)
    }
    leftover |= {
        a
        for a in (Mi.atoms(sm.Function) | fi.atoms(sm.Function))
        if not isinstance(a, (sm.sin, sm.cos, sm.tanh))
    }
    assert not leftover, f"configuration symbols x, y, phi, alpha left: {leftover}"
    out.M_sym = Mi
    out.forcing_sym = fi
    zero_inputs = {tau_r: 0, tau_l: 0, tau_a: 0, F: 0, b_w: 0, c_w: 0, b_a: 0, c_a: 0}
    out.bias_sym = -fi.subs(zero_inputs)
    out.symbols = dict(
        params=ps, q=(s_tp, s_ta), u=(s_v, s_w, s_tpd, s_tad), inputs=(tau_r, tau_l, tau_a, F, h)
    )

    # ---- energy (for the power-balance self-check) -------------------------
    # kinetic energy from sympy's own body definitions (not from M), potential
    # from the heights of the mass centres
    KE = sum(b_.kinetic_energy(N) for b_ in bodies)
    KE = me.msubs(me.msubs(KE, dep_subs), plain)
    PE = g * sum(
        m * pt.pos_from(Org).dot(up)
        for m, pt in ((m_b, Gb), (m_a, Ga), (m_l, Gl), (m_w, Cwr), (m_w, Cwl))
    )
    PE = me.msubs(PE, plain)
    out.KE_sym, out.PE_sym = KE, PE

    args_M = [ps, (s_tp, s_ta)]
    args_f = [ps, (s_tp, s_ta), (s_v, s_w, s_tpd, s_tad), (tau_r, tau_l, tau_a, F, h)]
    out.M_fn = sm.lambdify(args_M, Mi, modules="numpy", cse=True)
    out.forcing_fn = sm.lambdify(args_f, fi, modules="numpy", cse=True)
    out.bias_fn = sm.lambdify(args_f[:3], out.bias_sym, modules="numpy", cse=True)
    # dE/dt along a motion = grad_q E . q' + grad_u KE . u'
    qs, us = sm.Matrix([s_tp, s_ta]), sm.Matrix([s_v, s_w, s_tpd, s_tad])
    E = KE + PE
    out.energy_fn = sm.lambdify(args_f[:3], E, modules="numpy", cse=True)
    out.dE_dq_fn = sm.lambdify(args_f[:3], sm.Matrix([E]).jacobian(qs), modules="numpy", cse=True)
    out.dE_du_fn = sm.lambdify(args_f[:3], sm.Matrix([E]).jacobian(us), modules="numpy", cse=True)
    out.KE_hessian_fn = sm.lambdify(args_M, sm.hessian(KE, us), modules="numpy", cse=True)
    # naive Lagrangian (d treated as a holonomic coordinate, T = 1/2 u^T M u):
    # C_naive_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k, only tp, ta matter
    qdvec = [s_v, s_w, s_tpd, s_tad]
    coord = [None, None, s_tp, s_ta]
    Cn = sm.zeros(4, 1)
    for i in range(4):
        expr = 0
        for j in range(4):
            for k in range(4):
                dMij = Mi[i, j].diff(coord[k]) if coord[k] is not None else 0
                dMjk = Mi[j, k].diff(coord[i]) if coord[i] is not None else 0
                expr += (dMij - sm.Rational(1, 2) * dMjk) * qdvec[j] * qdvec[k]
        Cn[i] = expr
    out.naive_coriolis_fn = sm.lambdify(args_f[:3], Cn, modules="numpy", cse=True)
    out.wheel_rates_fn = sm.lambdify(
        args_f[:3],
        me.msubs(sm.Matrix([dep_sol[w_r], dep_sol[w_l]]), plain),
        modules="numpy",
        cse=True,
    )
    out.derivation_seconds = time.perf_counter() - t0
    return out


# ---------------------------------------------------------------------------
# numeric interface
# ---------------------------------------------------------------------------


def mass_matrix(params: dict | None, q) -> np.ndarray:
    """M(q), 4x4, rows/cols [d, phi, theta_p, theta_a]."""
    d = derive()
    q = np.asarray(q, dtype=float)
    return np.array(d.M_fn(param_vector(params), (q[2], q[3])), dtype=float)


def bias(params: dict | None, q, qd) -> np.ndarray:
    """C(q, qd) + G(q) (no motors, no friction, no push)."""
    d = derive()
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    return np.array(d.bias_fn(param_vector(params), (q[2], q[3]), tuple(qd)), dtype=float).reshape(
        4
    )


def generalized_forces(params, state, tau, push_force=0.0, push_height=0.0) -> np.ndarray:
    """forcing + bias = generalized forces of motors, friction and push."""
    d = derive()
    st = np.asarray(state, dtype=float)
    pv = param_vector(params)
    f = np.array(
        d.forcing_fn(
            pv, (st[2], st[3]), tuple(st[4:8]), (tau[0], tau[1], tau[2], push_force, push_height)
        ),
        dtype=float,
    ).reshape(4)
    return f + bias(params, st[:4], st[4:8])


def accelerations(params: dict | None, state, tau, push_force=0.0, push_height=0.0) -> np.ndarray:
    """qdd = [v', phi'', theta_p'', theta_a''] including motors, friction and push."""
    d = derive()
    st = np.asarray(state, dtype=float)
    pv = param_vector(params)
    M = np.array(d.M_fn(pv, (st[2], st[3])), dtype=float)
    f = np.array(
        d.forcing_fn(
            pv, (st[2], st[3]), tuple(st[4:8]), (tau[0], tau[1], tau[2], push_force, push_height)
        ),
        dtype=float,
    ).reshape(4)
    return np.linalg.solve(M, f)


def energy(params, state) -> float:
    d = derive()
    st = np.asarray(state, dtype=float)
    return float(d.energy_fn(param_vector(params), (st[2], st[3]), tuple(st[4:8])))


def energy_rate(params, state, qdd) -> float:
    """dE/dt along the motion through `state` with accelerations `qdd`."""
    d = derive()
    st = np.asarray(state, dtype=float)
    pv = param_vector(params)
    args = (pv, (st[2], st[3]), tuple(st[4:8]))
    dq = np.array(d.dE_dq_fn(*args), dtype=float).reshape(2)
    du = np.array(d.dE_du_fn(*args), dtype=float).reshape(4)
    return float(dq @ st[6:8] + du @ np.asarray(qdd, dtype=float))


def kinetic_energy_hessian(params, q) -> np.ndarray:
    d = derive()
    q = np.asarray(q, dtype=float)
    return np.array(d.KE_hessian_fn(param_vector(params), (q[2], q[3])), dtype=float)


def naive_lagrangian_coriolis(params, q, qd) -> np.ndarray:
    d = derive()
    q = np.asarray(q, dtype=float)
    return np.array(
        d.naive_coriolis_fn(param_vector(params), (q[2], q[3]), tuple(qd)), dtype=float
    ).reshape(4)


def wheel_rates(params, qd) -> np.ndarray:
    """Absolute wheel spin rates [w_r, w_l] from the rolling constraints."""
    d = derive()
    return np.array(
        d.wheel_rates_fn(param_vector(params), (0.0, 0.0), tuple(qd)), dtype=float
    ).reshape(2)


if __name__ == "__main__":
    t = time.perf_counter()
    dd = derive()
    print(f"derivation: {time.perf_counter() - t:.2f} s")
    print(mass_matrix(None, [0, 0, 0, np.pi / 2]))
