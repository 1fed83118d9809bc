"""Why the PFC chatters on encoder rates: the table of docs/sensing.md.

The paper scenario (3 kg load unknown to the model) with the sensing made
worse one step at a time, for the default PFC, two slower PFC designs, the
offset-free PFC with and without the fused speed (``speed_estimate="fused"``)
and the LQR and MPC baselines: RMS position error, the share of ticks with f_d at its
limit and the wheel torque's sign changes per second.

    python -m studies --write sensing   # rewrite the table (--check: compare)

``tests/test_sensing_doc.py`` checks the table in docs/sensing.md against a
fresh run.
"""

from __future__ import annotations

import numpy as np

import twmr
from studies import table as _table

SENSING: dict[str, dict[str, object]] = {
    "ideal (exact state)": {},
    "one-tick delay, exact state": {"one_tick_delay": True},
    "rates differenced over a tick, 2^31-count encoders": {"encoder_counts": 2**31 - 1},
    "65536-count encoders": {"encoder_counts": 65536},
    "1024-count encoders": {"encoder_counts": 1024},
    "1024-count encoders, gyro 0.01 rad/s": {"encoder_counts": 1024, "gyro_noise": 0.01},
}
CONTROLLERS = {
    "PFC (default)": lambda: twmr.PfcController(),
    "PFC t_clrt=0.6": lambda: twmr.PfcController(t_clrt=0.6),
    "PFC n_h=1, n_b=2": lambda: twmr.PfcController(n_h=1, n_b=2),
    "PFC offset_free": lambda: twmr.PfcController(preset="offset_free"),
    "PFC offset_free, fused speed": lambda: twmr.PfcController(
        preset="offset_free", speed_estimate="fused"
    ),
    "LQR": lambda: twmr.LqrController(),
    "MPC": lambda: twmr.MpcController(),
}


def row(sensing: str, controller: str) -> str:
    sc = twmr.presets.paper().replace(**SENSING[sensing])  # type: ignore[arg-type]
    r = twmr.simulate(sc, CONTROLLERS[controller]())
    m = r.metrics()
    sign = np.sign(r.tau[:, 0])
    flips = float(np.sum(sign[1:] != sign[:-1]) / r.t[-1])
    fell = f"{r.fall_time:.2f} s" if r.fallen else "-"
    return (
        f"| {sensing} | {controller} | {m['rms_position_error']:.4f} "
        f"| {100 * m['saturation_fraction']:.1f} % | {flips:.0f} | {fell} |"
    )


def table() -> str:
    lines = [
        "| sensing | controller | RMS error (m) | f_d at its limit | wheel torque sign "
        "changes per s | fell |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += [row(s, c) for s in SENSING for c in CONTROLLERS]
    return "\n".join(lines)


PARTS = (_table("table", table, seconds=2),)
