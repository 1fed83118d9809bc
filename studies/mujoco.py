"""The measured MuJoCo check behind docs/mujoco.md: the robot generated as an
MJCF from RobotParams, the twmr controllers in the loop, against twmr's plant.

Run: python -m studies --write mujoco --figures
Deterministic (no noise); about a minute. Needs MuJoCo (pip install
"twmr[mujoco]"); tests/test_mujoco.py checks the same things over shorter
runs.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import twmr  # noqa: E402
from studies import Part  # noqa: E402
from twmr import mujoco_check as mc  # noqa: E402

CONTROLLERS = {
    "PFC": twmr.PfcController,
    "cascade": twmr.CascadeController,
    "LQR": twmr.LqrController,
}


def fmt(x: float, unit: str) -> str:
    """``x`` (SI) in ``unit``, three significant digits; rounding error
    (below 1e-12) as 0, and a thousand mm or more in m."""
    if abs(x) < 1e-12:
        return "0"
    scale = {"mm": 1e3, "mrad": 1e3, "mm/s": 1e3}[unit]
    if unit.startswith("mm") and abs(x * scale) >= 1e3:
        text = f"{x:.3g}"
        return f"{text if '.' in text else text + '.0'} {unit[1:]}"
    return f"{x * scale:.3g} {unit}"


def open_loop_cases() -> list[tuple[str, mc.Run, mc.Run]]:
    plant = twmr.Plant()
    x0, tau0 = plant.equilibrium()
    cases = [
        ("fall, zero torque, 0.3 s", mc.open_loop(duration=0.3)),
        (
            "turn on the spot: holding torques +/- 0.1 N m, 0.3 s",
            mc.open_loop(state=x0, tau=tau0 + np.array([0.1, -0.1, 0.0]), duration=0.3),
        ),
        (
            "hard turn while falling: (0.3, -0.1, 0.2) N m, 0.2 s",
            mc.open_loop(state=x0, tau=(0.3, -0.1, 0.2), duration=0.2),
        ),
    ]
    return [(name, a, b) for name, (a, b) in cases]


def table_open_loop(cases: list[tuple[str, mc.Run, mc.Run]]) -> str:
    lines = [
        "| open-loop case | max d diff | max theta_p diff | max theta_a diff |"
        " max yaw diff | max roll | max slip |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, a, b in cases:
        d = mc.compare(a, b)
        assert a.roll is not None and a.slip is not None
        lines.append(
            f"| {name} | {fmt(d['max_position'], 'mm')} | {fmt(d['max_pitch'], 'mrad')} | "
            f"{fmt(d['max_arm'], 'mrad')} | {fmt(d['max_yaw'], 'mrad')} | "
            f"{fmt(float(np.abs(a.roll).max()), 'mrad')} | "
            f"{fmt(float(np.abs(a.slip).max()), 'mm/s')} |"
        )
    return "\n".join(lines)


def closed_loop(sc: twmr.Scenario, name: str, factory: type, **kw: object) -> dict[str, float]:
    t0 = time.perf_counter()
    mj = mc.run_closed_loop(sc, factory(), **kw)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    tw = mc.run_closed_loop(sc, factory(), engine="twmr")
    out = {f"diff_{k}": v for k, v in mc.compare(mj, tw).items()}
    out.update({f"mj_{k}": v for k, v in mc.tracking(mj, sc).items()})
    out.update({f"tw_{k}": v for k, v in mc.tracking(tw, sc).items()})
    assert mj.slip is not None and mj.traction is not None
    slip = np.abs(mj.slip).max(axis=1)
    out["max_slip"] = float(slip.max())
    # Distance the tyres slid (integral of the slip speed; 1 ms samples).
    out["slid"] = float(np.sum(slip) * (mj.t[1] - mj.t[0]))
    out["max_traction"] = float(mj.traction.max())
    out["wall"] = wall
    out["_mj"] = mj  # type: ignore[assignment]
    out["_tw"] = tw  # type: ignore[assignment]
    return out


def row(label: str, r: dict[str, float]) -> str:
    return (
        f"| {label} | {fmt(r['diff_max_position'], 'mm')} | "
        f"{fmt(r['diff_max_pitch'], 'mrad')} | "
        f"{r['mj_rms_position_error']:.4f} / {r['tw_rms_position_error']:.4f} m | "
        f"{'yes' if r['mj_fallen'] else 'no'} | "
        f"{fmt(r['max_slip'], 'mm/s')} | {fmt(r['slid'], 'mm')} | {r['max_traction']:.2f} |"
    )


HEADER = (
    "| run | max d diff | max theta_p diff | RMS error MuJoCo / twmr | MuJoCo fell |"
    " max slip | slid | max friction used |\n|---|---|---|---|---|---|---|---|"
)


def figure(sc: twmr.Scenario, r: dict[str, float], path: str) -> None:
    mj: mc.Run = r["_mj"]  # type: ignore[assignment]
    tw: mc.Run = r["_tw"]  # type: ignore[assignment]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    ax[0].plot(mj.t, sc.command.position(mj.t), "k:", lw=1, label="command")
    ax[0].plot(tw.t, tw.state[:, 0], lw=2, label="twmr plant")
    ax[0].plot(mj.t, mj.state[:, 0], "--", lw=1.2, label="MuJoCo")
    ax[0].set_ylabel("d (m)")
    ax[0].legend()
    ax[1].plot(tw.t, np.degrees(tw.state[:, 2]), lw=2, label="twmr plant")
    ax[1].plot(mj.t, np.degrees(mj.state[:, 2]), "--", lw=1.2, label="MuJoCo")
    ax[1].set_ylabel("theta_p (deg)")
    ax[1].legend()
    ax[2].plot(mj.t, 1e3 * (mj.state[:, 0] - tw.state[:, 0]), label="d, MuJoCo - twmr (mm)")
    ax[2].plot(mj.t, 1e3 * (mj.state[:, 2] - tw.state[:, 2]), label="theta_p, MuJoCo - twmr (mrad)")
    ax[2].set_ylabel("difference")
    ax[2].set_xlabel("t (s)")
    ax[2].legend()
    fig.suptitle(f"{sc.name}, PFC: MuJoCo against the twmr plant")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_open_loop(a: mc.Run, b: mc.Run, path: str) -> None:
    fig, ax = plt.subplots(1, 3, figsize=(10, 3.2))
    for i, (k, lab, s) in enumerate(
        [(0, "d (m)", 1.0), (2, "theta_p (deg)", 57.29578), (3, "theta_a (deg)", 57.29578)]
    ):
        ax[i].plot(b.t, s * b.state[:, k], lw=2, label="twmr plant")
        ax[i].plot(a.t, s * a.state[:, k], "--", lw=1.2, label="MuJoCo")
        ax[i].set_xlabel("t (s)")
        ax[i].set_ylabel(lab)
    ax[0].legend()
    fig.suptitle("open loop: zero torque from the equilibrium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _open_loop(figures: Path | None) -> dict[str, str]:
    cases = open_loop_cases()
    if figures is not None:
        figure_open_loop(cases[0][1], cases[0][2], str(figures / "mujoco_open_loop.png"))
    return {"open-loop": table_open_loop(cases)}


def _closed_loop(figures: Path | None) -> dict[str, str]:
    sc = twmr.presets.paper()
    results = {name: closed_loop(sc, name, factory) for name, factory in CONTROLLERS.items()}
    if figures is not None:
        figure(sc, results["PFC"], str(figures / "mujoco_paper.png"))
    return {"closed-loop": "\n".join([HEADER, *(row(n, r) for n, r in results.items())])}


CONTACTS: list[tuple[str, dict[str, object]]] = [
    ("default: mu 1.5, 5 ms, impratio 10", {}),
    ("mu 0.8", {"contact": mc.Contact(friction=0.8)}),
    ("mu 0.5", {"contact": mc.Contact(friction=0.5)}),
    ("softer contact: 20 ms (MuJoCo default)", {"contact": mc.Contact(timeconst=0.02)}),
    ("stiffer contact: 2 ms", {"contact": mc.Contact(timeconst=0.002)}),
    ("impratio 1 (MuJoCo default)", {"contact": mc.Contact(impratio=1.0)}),
]


def contact_table() -> str:
    """Contact and integrator sensitivity (PFC, paper scenario)."""
    sc = twmr.presets.paper()
    rows = [row(label, closed_loop(sc, "PFC", twmr.PfcController, **kw)) for label, kw in CONTACTS]
    return "\n".join([HEADER, *rows])


def odometry_table() -> str:
    """Measuring d with wheel encoders (odometry), paper scenario."""
    sc = twmr.presets.paper()
    lines = [
        "| run | MuJoCo fell (at) | RMS error | slid | max abs theta_p |",
        "|---|---|---|---|---|",
    ]
    odo: list[tuple[str, twmr.Scenario, type]] = [
        (name, sc, factory) for name, factory in CONTROLLERS.items()
    ]
    for lim in (0.6, 0.4):
        s2 = sc.replace(params=sc.params.replace(wheel_torque_limit=lim))
        odo.append((f"PFC, motors limited to {lim} N m", s2, twmr.PfcController))
    for label, s2, factory in odo:
        mj = mc.run_closed_loop(s2, factory(), odometry=True)
        assert mj.slip is not None
        tp = np.abs(mj.state[:, 2])
        fell = tp > sc.fall_angle
        k = int(np.argmax(fell)) if fell.any() else len(mj.t)
        tr = mc.tracking(mj, sc)
        slid = float(np.abs(mj.slip[:k]).max(axis=1).sum() * (mj.t[1] - mj.t[0]))
        at = f"yes ({mj.t[k]:.3f} s)" if fell.any() else "no"
        rms = "-" if fell.any() else f"{tr['rms_position_error']:.4f} m"
        lines.append(f"| {label} | {at} | {rms} | {fmt(slid, 'mm')} | {tp[:k].max():.3f} rad |")
    return "\n".join(lines)


PARTS = (
    Part("open-loop", _open_loop, ("open-loop",), seconds=1, needs=("mujoco",)),
    Part("closed-loop", _closed_loop, ("closed-loop",), seconds=12, needs=("mujoco",)),
    Part("contact", lambda _f: {"contact": contact_table()}, ("contact",), 13, ("mujoco",)),
    Part("odometry", lambda _f: {"odometry": odometry_table()}, ("odometry",), 5, ("mujoco",)),
)
