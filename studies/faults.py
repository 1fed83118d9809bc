"""Stale and lost channels: the table of docs/faults.md.

The paper scenario (3 kg unknown to the model) with one sensor fault: every
channel frozen, the encoders stopped (positions held, rates 0) or the IMU
stopped (pitch and pitch rate held), at standstill (0.5 s), while
accelerating (3 s) or at cruise, 7.5 m/s (8 s), for 20 ms to 1 s: the
detection latency of a 200 ms fault (ms after it starts, from `status`) and
whether the robot fell, for the PFC, the LQR and the MPC.

    python -m studies --write faults   # rewrite it (--check: compare)

``tests/test_faults_doc.py`` checks the table against a fresh run.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import twmr
from studies import table as _table

FLAG = {"freeze": "frozen", "encoder_dropout": "encoders_stale", "imu_dropout": "imu_stale"}
WHEN = {"standstill": 0.5, "accelerating": 3.0, "cruise": 8.0}
DURATIONS = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
CONTROLLERS: dict[str, Any] = {
    "PFC": twmr.PfcController,
    "LQR": twmr.LqrController,
    "MPC": twmr.MpcController,
}


def _scenario(fault: str, t0: float, dur: float, until: float) -> twmr.Scenario:
    sc = twmr.scenarios.paper()
    event = twmr.SensorFault(time=t0, duration=dur, fault=fault)  # type: ignore[arg-type]
    return dataclasses.replace(sc, events=(event,), duration=until)


def latency(fault: str, t0: float, make: Any) -> float | None:
    """Milliseconds from the fault's start until its flag is raised (a
    200 ms fault), by bisection on the run's length; None if never."""

    def flagged(ms: int) -> bool:
        r = twmr.simulate(_scenario(fault, t0, 0.2, t0 + ms * 1e-3 + 1e-9), make())
        return bool(r.status[FLAG[fault]])

    if not flagged(200):
        return None
    lo, hi = 0, 200
    while lo < hi:
        mid = (lo + hi) // 2
        if flagged(mid):
            hi = mid
        else:
            lo = mid + 1
    return float(lo)


def table() -> str:
    head = "| fault | when | controller | detected after | " + " | ".join(
        f"{d * 1e3:g} ms" for d in DURATIONS
    )
    lines = [head + " |", "|---|---|---|---|" + "---|" * len(DURATIONS)]
    for fault in FLAG:
        for when, t0 in WHEN.items():
            for name, make in CONTROLLERS.items():
                lat = latency(fault, t0, make)
                row = [fault, when, name, "never" if lat is None else f"{lat:g} ms"]
                for dur in DURATIONS:
                    r = twmr.simulate(_scenario(fault, t0, dur, 21.0), make())
                    row.append("fell" if r.fallen else "ok")
                lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


PARTS = (_table("table", table, seconds=5),)
