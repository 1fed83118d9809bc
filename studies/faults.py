"""Stale and lost channels: the table of docs/faults.md and the numbers its
sentences quote.

The paper scenario (3 kg unknown to the model) with one sensor fault: every
channel frozen, the encoders stopped (positions held, rates 0) or the IMU
stopped (pitch and pitch rate held), at standstill (0.5 s), while
accelerating (3 s) or at cruise, 7.5 m/s (8 s), for 20 ms to 1 s: the
detection latency of a 200 ms fault (ms after it starts, from `status`) and
whether the robot fell, for the default PFC, LQR and MPC (robot-ready,
docs/defaults.md); and the encoder losses at cruise without dead reckoning.

    python -m studies --write faults   # rewrite it (--check: compare)

``tests/test_faults_doc.py`` checks the table against a fresh run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import twmr
from studies import Part

FLAG = {"freeze": "frozen", "encoder_dropout": "encoders_stale", "imu_dropout": "imu_stale"}
WHEN = {"standstill": 0.5, "accelerating": 3.0, "cruise": 8.0}
DURATIONS = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
CONTROLLERS: dict[str, Any] = {
    "PFC (default)": twmr.PfcController,
    "LQR (default)": twmr.LqrController,
    "MPC (default)": twmr.MpcController,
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


Rows = list[tuple[str, str, str, float | None, list[bool]]]


def runs() -> Rows:
    """(fault, when, controller, latency in ms or None, fell for each of
    :data:`DURATIONS`)."""
    out: Rows = []
    for fault in FLAG:
        for when, t0 in WHEN.items():
            for name, make in CONTROLLERS.items():
                lat = latency(fault, t0, make)
                fell = [
                    twmr.simulate(_scenario(fault, t0, dur, 21.0), make()).fallen
                    for dur in DURATIONS
                ]
                out.append((fault, when, name, lat, fell))
    return out


def table(rows: Rows | None = None) -> str:
    rows = runs() if rows is None else rows
    head = "| fault | when | controller | detected after | " + " | ".join(
        f"{d * 1e3:g} ms" for d in DURATIONS
    )
    lines = [head + " |", "|---|---|---|---|" + "---|" * len(DURATIONS)]
    for fault, when, name, lat, fell in rows:
        row = [fault, when, name, "never" if lat is None else f"{lat:g} ms"]
        row += ["fell" if f else "ok" for f in fell]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def _ms(d: float) -> str:
    return f"{d * 1e3:g}"


def prose_values(rows: Rows) -> dict[str, str]:
    """The numbers docs/faults.md's sentences quote: the detection latencies,
    and per fault the longest fault every case survives, how many survive
    the next longer one, and the shortest none survives."""
    lats = [lat for *_, lat, _ in rows if lat is not None]
    slow = [f"{f} at {w}, {c}: {lat:g} ms" for f, w, c, lat, _ in rows if lat and lat > min(lats)]
    out = {
        "latency_min": f"{min(lats):g}",
        "latency_slow": "; ".join(slow) or "none",
    }
    for fault in FLAG:
        fell = [f for ft, *_, f in rows if ft == fault]
        k = next((i for i in range(len(DURATIONS)) if any(f[i] for f in fell)), len(DURATIONS))
        out[f"{fault}_all_ok"] = _ms(DURATIONS[k - 1]) if k > 0 else "0"
        if k < len(DURATIONS):
            out[f"{fault}_next"] = _ms(DURATIONS[k])
            out[f"{fault}_next_ok"] = f"{sum(not f[k] for f in fell)}"
        none = next((i for i in range(len(DURATIONS)) if all(f[i] for f in fell)), None)
        if none is not None:
            out[f"{fault}_none_ok"] = _ms(DURATIONS[none])
    out["cases"] = f"{len(WHEN) * len(CONTROLLERS)}"
    return out


def without_dead_reckoning() -> dict[str, str]:
    """The shortest encoder loss at cruise that each default, and the former
    default PFC, falls on with ``dead_reckoning=False`` (``-``: none of
    :data:`DURATIONS`)."""
    out = {}
    makers = {
        **CONTROLLERS,
        "ideal (former default)": lambda **kw: twmr.PfcController(preset="ideal", **kw),
    }
    for name, make in makers.items():
        short = "-"
        for dur in DURATIONS:
            c = make(dead_reckoning=False)
            if twmr.simulate(_scenario("encoder_dropout", WHEN["cruise"], dur, 21.0), c).fallen:
                short = _ms(dur)
                break
        out[f"no_reckoning_{name.split()[0].lower()}"] = short
    return out


def _make(_figures: Path | None) -> dict[str, str]:
    rows = runs()
    return {"table": table(rows), **prose_values(rows), **without_dead_reckoning()}


PARTS = (Part("table", _make, ("*",), seconds=14),)
