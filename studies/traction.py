"""Encoder odometry on the slip model: the tables of docs/faults.md.

The paper scenario (3 kg unknown) on twmr's slip model (studies/slip.py's
setup: slip velocity 0.01 m/s, 25 us steps), the position from encoder
odometry, at friction 2.0, 1.0 and 0.6: fall time, or the true-position RMS
against the command as given and the final error (m). The controllers plain,
with the traction bound (`traction_limit=1.0`), with slip detection and
traction control (`slip_speed=0.3`), and with the fused speed besides
(`speed_estimate="fused"`, ", fused" in a row's name).

    python -m studies --write traction   # rewrite the tables (--check: compare)

``tests/test_odometry.py`` reruns the slip-detection table's 0.6 column.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import slip as ss
from studies import table as _table

FRICTIONS = (2.0, 1.0, 0.6)
TRACTION: dict[str, Callable[[], Any]] = {
    "PFC": lambda: twmr.PfcController(),
    "PFC, traction_limit=1.0": lambda: twmr.PfcController(traction_limit=1.0),
    "LQR": lambda: twmr.LqrController(),
    "LQR, traction_limit=1.0": lambda: twmr.LqrController(traction_limit=1.0),
}
SLIP: dict[str, Callable[[], Any]] = {
    "PFC, slip_speed=0.3": lambda: twmr.PfcController(slip_speed=0.3),
    "PFC, slip_speed=0.3, fused": lambda: twmr.PfcController(
        slip_speed=0.3, speed_estimate="fused"
    ),
    "PFC offset_free, slip_speed=0.3": lambda: twmr.PfcController(
        preset="offset_free", slip_speed=0.3
    ),
    "PFC offset_free, slip_speed=0.3, fused": lambda: twmr.PfcController(
        preset="offset_free", slip_speed=0.3, speed_estimate="fused"
    ),
    "LQR, slip_speed=0.3": lambda: twmr.LqrController(slip_speed=0.3),
    "MPC, slip_speed=0.3": lambda: twmr.MpcController(slip_speed=0.3),
}


def cell(make: Callable[[], Any], mu: float) -> str:
    sc = ss.slip_scenario(mu)
    r = twmr.simulate(sc, make())
    if r.fallen:
        return f"fell at {r.fall_time:.3f} s"
    m = ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
    slip = ", slip seen" if r.status.get("wheel_slip") else ""
    return f"{m['rms']:.4f} / {m['final']:.4f}{slip}"


def mujoco_cell(make: Callable[[], Any], mu: float) -> str:
    """The same in MuJoCo (its contact physics; `pip install ".[mujoco]"`)."""
    from twmr import mujoco_check as mc

    sc = twmr.scenarios.paper().replace(friction=mu, odometry=True)
    m = ss._summary(*_run(mc.run_closed_loop(sc, make())), sc)
    if m["fall_time"] is not None:
        return f"fell at {m['fall_time']:.3f} s"
    return f"{m['rms']:.4f} / {m['final']:.4f}"


def _run(run: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(run.t), np.asarray(run.state)


def table(
    rows: dict[str, Callable[[], Any]],
    frictions: tuple[float, ...] = FRICTIONS,
    one: Callable[[Callable[[], Any], float], str] = cell,
) -> str:
    head = "| controller | " + " | ".join(f"friction {mu:g}" for mu in frictions) + " |"
    lines = [head, "|---" * (len(frictions) + 1) + "|"]
    for name, make in rows.items():
        lines.append(f"| {name} | " + " | ".join(one(make, mu) for mu in frictions) + " |")
    return "\n".join(lines)


MUJOCO: dict[str, Callable[[], Any]] = {"PFC": TRACTION["PFC"], **SLIP}
NOISY: dict[str, Callable[[], Any]] = {
    "PFC": TRACTION["PFC"],
    **SLIP,
    "cascade": lambda: twmr.CascadeController(),
}


def noisy_cell(make: Callable[[], Any], mu: float) -> str:
    """With 1024-count encoders and 0.01 rad/s gyro noise besides: RMS /
    final (m), the share of ticks at the force limit, the right wheel
    torque's sign changes per second."""
    sc = ss.slip_scenario(mu).replace(encoder_counts=1024, gyro_noise=0.01)
    r = twmr.simulate(sc, make())
    if r.fallen:
        return f"fell at {r.fall_time:.3f} s"
    m = ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
    sign = np.sign(r.tau[:, 0])
    changes = float(np.sum(sign[1:] * sign[:-1] < 0)) / float(r.t[-1] - r.t[0])
    sat = 100 * r.metrics()["saturation_fraction"]
    return f"{m['rms']:.4f} / {m['final']:.4f}, {sat:.1f} %, {changes:.0f}/s"


EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
RULES: dict[str, dict[str, Any]] = {
    "gap alone (slip_onset_time=inf)": {"slip_onset_time": float("inf")},
    "gap and onset (default, slip_onset_time=0.02)": {},
}


def alarms(options: dict[str, Any]) -> tuple[int, list[str], list[str]]:
    """Every example scenario file (but the sweep) with every kind, its own
    options and belief, ``slip_speed=0.3`` and ``options`` besides: the
    number of runs, and those that raise ``wheel_slip`` on the rolling
    plant (false alarms: no slip is possible) and on the slip contact."""
    from twmr import config, kinds

    runs, rolling, slipping = 0, [], []
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.stem == "sweep":
            continue
        sf = config.load(path)
        for kind in kinds.NAMES:
            opts = {**sf.options.get(kind, {}), "slip_speed": 0.3, **options}
            r = twmr.simulate(sf.scenario, kinds.get(kind).cls(sf.model, **opts))
            runs += 1
            if r.status.get("wheel_slip"):
                name = f"{path.stem} {kind}" + (" (fell)" if r.fallen else "")
                (slipping if sf.scenario.friction is not None else rolling).append(name)
    return runs, rolling, slipping


def alarms_table() -> str:
    lines = [
        "| onset rule | runs | wheel_slip on the rolling plant | on the slip contact |",
        "|---|---|---|---|",
    ]
    for rule, options in RULES.items():
        n, rolling, slipping = alarms(options)
        lines.append(
            f"| {rule} | {n} | {len(rolling)}: {', '.join(rolling) or '-'} "
            f"| {len(slipping)}: {', '.join(slipping) or '-'} |"
        )
    return "\n".join(lines)


PARTS = (
    _table("traction", lambda: table(TRACTION), seconds=2),
    _table("slip", lambda: table(SLIP), seconds=5),
    _table("slip-mujoco", lambda: table(MUJOCO, one=mujoco_cell), seconds=90, needs=("mujoco",)),
    _table("noisy", lambda: table(NOISY, one=noisy_cell), seconds=10),
    _table("false-alarms", alarms_table, seconds=5),
)
