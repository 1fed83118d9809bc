"""twmr's slip contact model against MuJoCo, and the controllers on encoder
odometry (docs/mujoco.md, "twmr's slip model" and "Encoder odometry on a
slipping floor").

Run:
    python -m studies --write slip --figures   # rewrite the tables and figures

Deterministic (no noise); about two minutes. All but the twmr half of the
odometry table need MuJoCo (pip install "twmr[mujoco]"). tests/test_slip.py
reruns the twmr half of the odometry table and checks it against the page,
and checks open-loop numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part
from studies import table as _table
from twmr import sensing

# The slip model's settings for every run here: v_s = 0.01 m/s at a 25 us
# step (lambda dt = 0.9 at mu = 2). The results have converged in v_s: the
# PFC's fall on odometry at mu = 2 comes at 1.172 s with v_s = 0.01 and
# 0.0025 m/s alike, at 0.991 s with 0.02 and at 0.169 s with the default
# 0.1, whose creep (0.1 m/s at a 70 % use of friction) the encoders count
# as travel.
SLIP_VELOCITY = 0.01
SLIP_DT = 2.5e-5
FRICTIONS = (2.0, 1.0, 0.8, 0.6)
CONTROLLERS: dict[str, Callable[[], Any]] = {
    "PFC": twmr.PfcController,
    "LQR": twmr.LqrController,
    "MPC": twmr.MpcController,
    "cascade": twmr.CascadeController,
}


def slip_scenario(mu: float, *, odometry: bool = True, duration: float | None = None) -> Any:
    """The paper scenario (3 kg load unknown to every controller) on twmr's
    slip model with friction ``mu``, the position from encoder odometry."""
    sc = twmr.scenarios.paper()
    return sc.replace(
        friction=mu,
        slip_velocity=SLIP_VELOCITY,
        physics_dt=SLIP_DT,
        odometry=odometry,
        duration=duration if duration is not None else sc.duration,
    )


def _summary(t: np.ndarray, x: np.ndarray, sc: Any) -> dict[str, float | None]:
    """Fall time (None: did not fall), true-position RMS and final error."""
    tp = np.abs(x[:, 2])
    over = np.nonzero(~(tp <= sc.fall_angle))[0]
    fall = float(t[over[0]]) if len(over) else None
    ref = np.asarray(sc.command.position(t), dtype=float)
    e = x[:, 0] - ref
    return {
        "fall_time": fall,
        "rms": float(np.sqrt(np.mean(e * e))),
        "final": float(abs(e[-1])),
    }


def run_twmr(kind: str, mu: float) -> dict[str, float | None]:
    sc = slip_scenario(mu)
    r = twmr.simulate(sc, CONTROLLERS[kind]())
    out = _summary(np.asarray(r.t), np.asarray(r.state), sc)
    if r.fallen:
        out["fall_time"] = float(r.fall_time)
    return out


def run_mujoco(kind: str, mu: float) -> dict[str, float | None]:
    from twmr import mujoco_check as mc

    sc = twmr.scenarios.paper().replace(friction=mu, odometry=True)
    run = mc.run_closed_loop(sc, CONTROLLERS[kind]())
    return _summary(run.t, run.state, sc)


def _cells(m: dict[str, float | None]) -> str:
    if m["fall_time"] is not None:
        return f"fell at {m['fall_time']:.3f} s | - | -"
    return f"no | {m['rms']:.4f} m | {m['final']:.4f} m"


def odometry_table(engine: str) -> str:
    """One table: every controller at every friction, on ``engine``
    (``"twmr"``: the slip model; ``"mujoco"``)."""
    run = run_twmr if engine == "twmr" else run_mujoco
    lines = [
        "| controller | friction | fell | true-position RMS | final error |",
        "| --- | --- | --- | --- | --- |",
    ]
    for kind in CONTROLLERS:
        for mu in FRICTIONS:
            lines.append(f"| {kind} | {mu:.1f} | {_cells(run(kind, mu))} |")
    return "\n".join(lines)


# Open loop -----------------------------------------------------------------


def open_loop_case(
    params: twmr.RobotParams, mu: float, tau: tuple[float, float, float], duration: float
) -> dict[str, np.ndarray]:
    """The same constant torques from the balanced posture in MuJoCo (floor
    friction ``mu``) and in twmr's slip and rolling models; every series on
    MuJoCo's 0.25 ms grid."""
    from twmr import mujoco_check as mc

    dt = 2.5e-4
    n = int(round(duration / dt))
    sub = int(round(dt / SLIP_DT))
    plant = twmr.Plant(params)
    x0, _ = plant.equilibrium()
    robot = mc.MujocoRobot(params, x0, timestep=dt, contact=mc.Contact(friction=mu))
    mj, mj_w, mj_slip = [robot.state()], [robot.wheels()], [robot.slip()]
    for _ in range(n):
        robot.step(tau)
        mj.append(robot.state())
        mj_w.append(robot.wheels())
        mj_slip.append(robot.slip())
    xs0 = sensing.slip_state(params, x0)
    sl = sensing.slip_rollout(
        params, xs0, tau, SLIP_DT, n * sub, friction=mu, slip_velocity=SLIP_VELOCITY
    )[::sub]
    roll = np.asarray(plant.rollout(x0, np.asarray(tau, dtype=float), dt, n))
    return {
        "t": dt * np.arange(n + 1),
        "mujoco": np.array(mj),
        "mujoco_wheels": np.array(mj_w),
        "mujoco_slip": np.array(mj_slip),
        "slip": sl,
        "slip_slip": sensing.slip_velocities(params, sl),
        "rolling": roll,
    }


def open_loop_cases() -> list[tuple[str, dict[str, np.ndarray]]]:
    p = twmr.RobotParams()
    _, tau0 = twmr.Plant(p).equilibrium()
    hold = float(tau0[2])
    lim = p.wheel_torque_limit
    return [
        ("fall, zero torque, mu 1.0, 0.3 s", open_loop_case(p, 1.0, (0.0, 0.0, 0.0), 0.3)),
        (
            "full wheel torque (1.25 N m), mu 2.0, 0.1 s",
            open_loop_case(p, 2.0, (lim, lim, hold), 0.1),
        ),
        (
            "full wheel torque (1.25 N m), mu 0.6, 0.1 s",
            open_loop_case(p, 0.6, (lim, lim, hold), 0.1),
        ),
        (
            "half wheel torque, mu 0.6, 0.1 s",
            open_loop_case(p, 0.6, (0.5 * lim, 0.5 * lim, hold), 0.1),
        ),
    ]


def open_loop_table(cases: list[tuple[str, dict[str, np.ndarray]]]) -> str:
    lines = [
        "| open-loop case | max slip MuJoCo / twmr slip | max d diff slip / rolling "
        "| max theta_p diff slip / rolling | wheel spin at the end MuJoCo / slip / rolling |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, c in cases:
        mj, sl, ro = c["mujoco"], c["slip"], c["rolling"]
        p = twmr.RobotParams()
        # Absolute spin rate of the right wheel (rad/s): hinge rate + pitch rate.
        spin_mj = c["mujoco_wheels"][-1, 2] + mj[-1, 6]
        spin_sl = sl[-1, 10] + sl[-1, 8]
        spin_ro = (ro[-1, 4] + 0.5 * p.tread * ro[-1, 5]) / p.wheel_radius
        lines.append(
            f"| {name} | {np.abs(c['mujoco_slip']).max():.3g} / "
            f"{np.abs(c['slip_slip']).max():.3g} m/s "
            f"| {1e3 * np.abs(sl[:, 0] - mj[:, 0]).max():.3g} / "
            f"{1e3 * np.abs(ro[:, 0] - mj[:, 0]).max():.3g} mm "
            f"| {1e3 * np.abs(sl[:, 2] - mj[:, 2]).max():.3g} / "
            f"{1e3 * np.abs(ro[:, 2] - mj[:, 2]).max():.3g} mrad "
            f"| {spin_mj:.1f} / {spin_sl:.1f} / {spin_ro:.1f} rad/s |"
        )
    return "\n".join(lines)


# Closed loop, exact measurements -----------------------------------------


def closed_loop_table() -> tuple[str, dict[str, Any]]:
    """The PFC on the paper scenario with the exact state, MuJoCo against
    twmr's slip model at each friction: how close the two contact models
    are in the loop, slip episodes included."""
    from twmr import mujoco_check as mc

    lines = [
        "| friction | max d diff | max theta_p diff | RMS error MuJoCo / slip model "
        "| max slip MuJoCo / slip model |",
        "| --- | --- | --- | --- | --- |",
    ]
    keep: dict[str, Any] = {}
    p = twmr.RobotParams()
    for mu in FRICTIONS:
        sc = twmr.scenarios.paper().replace(friction=mu)
        mj = mc.run_closed_loop(sc, twmr.PfcController())
        ssc = slip_scenario(mu, odometry=False)
        r, wheels = twmr.sim.simulate_with_wheels(ssc, twmr.PfcController())
        x = np.asarray(r.state)
        n = min(len(x), len(mj.t))
        assert wheels is not None
        w = wheels
        spin = w[:, 2:4] + x[:, 6:7]
        h = 0.5 * p.tread
        sr = x[:, 4] + h * x[:, 5] - p.wheel_radius * spin[:, 0]
        sl_ = x[:, 4] - h * x[:, 5] - p.wheel_radius * spin[:, 1]
        slip = np.maximum(np.abs(sr), np.abs(sl_))
        a = _summary(mj.t, mj.state, sc)
        b = _summary(np.asarray(r.t), x, ssc)
        assert mj.slip is not None
        lines.append(
            f"| {mu:.1f} | {1e3 * np.abs(x[:n, 0] - mj.state[:n, 0]).max():.3g} mm "
            f"| {1e3 * np.abs(x[:n, 2] - mj.state[:n, 2]).max():.3g} mrad "
            f"| {a['rms']:.4f} / {b['rms']:.4f} m "
            f"| {np.abs(mj.slip).max():.2f} / {slip.max():.2f} m/s |"
        )
        if mu == 1.0:
            keep = {"mj": mj, "tw": r, "slip": slip}
    return "\n".join(lines), keep


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def open_loop_figure(out: Path, cases: list[tuple[str, dict[str, np.ndarray]]]) -> None:
    plt = _pyplot()
    name, c = cases[2]
    t = 1e3 * c["t"]
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    ax[0].plot(t, c["mujoco_slip"][:, 0], label="MuJoCo")
    ax[0].plot(t, c["slip_slip"][:, 0], "--", label="twmr slip model")
    ax[0].set_ylabel("slip velocity (m/s)")
    ax[0].legend()
    ax[1].plot(t, 1e3 * c["mujoco"][:, 0], label="MuJoCo")
    ax[1].plot(t, 1e3 * c["slip"][:, 0], "--", label="twmr slip model")
    ax[1].plot(t, 1e3 * c["rolling"][:, 0], ":", label="twmr rolling")
    ax[1].set_ylabel("d (mm)")
    ax[1].legend()
    ax[2].plot(t, c["mujoco"][:, 2], label="MuJoCo")
    ax[2].plot(t, c["slip"][:, 2], "--", label="twmr slip model")
    ax[2].plot(t, c["rolling"][:, 2], ":", label="twmr rolling")
    ax[2].set_ylabel("theta_p (rad)")
    ax[2].set_xlabel("t (ms)")
    ax[0].set_title(f"open loop: {name}")
    fig.tight_layout()
    fig.savefig(out / "slip_open_loop.png", dpi=110)
    plt.close(fig)


def closed_loop_figure(out: Path, keep: dict) -> None:
    plt = _pyplot()
    mj, tw = keep["mj"], keep["tw"]
    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax[0].plot(mj.t, mj.state[:, 2], label="MuJoCo")
    ax[0].plot(tw.t, np.asarray(tw.state)[:, 2], "--", label="twmr slip model")
    ax[0].set_ylabel("theta_p (rad)")
    ax[0].legend()
    ax[0].set_title("PFC, paper scenario, exact state, friction 1.0")
    assert mj.slip is not None
    ax[1].plot(mj.t, np.abs(mj.slip).max(axis=1), label="MuJoCo")
    ax[1].plot(tw.t, keep["slip"], "--", label="twmr slip model")
    ax[1].set_ylabel("larger slip speed (m/s)")
    ax[1].set_xlabel("t (s)")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(out / "slip_closed_loop.png", dpi=110)
    plt.close(fig)


def _open_loop(figures: Path | None) -> dict[str, str]:
    cases = open_loop_cases()
    if figures is not None:
        open_loop_figure(figures, cases)
    return {"open-loop": open_loop_table(cases)}


def _closed_loop(figures: Path | None) -> dict[str, str]:
    text, keep = closed_loop_table()
    if figures is not None:
        closed_loop_figure(figures, keep)
    return {"closed-loop": text}


PARTS = (
    Part("open-loop", _open_loop, ("open-loop",), seconds=1, needs=("mujoco",)),
    Part("closed-loop", _closed_loop, ("closed-loop",), seconds=10, needs=("mujoco",)),
    _table("odometry-twmr", lambda: odometry_table("twmr"), seconds=6),
    _table("odometry-mujoco", lambda: odometry_table("mujoco"), seconds=25, needs=("mujoco",)),
)
