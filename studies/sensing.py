"""Why the former default PFC chattered on encoder rates, and what the
defaults do there: the table of docs/sensing.md and the numbers its
sentences quote.

The paper scenario (3 kg load unknown to the model) with the sensing made
worse one step at a time, for the default controllers (robot-ready: the
offset-free PFC with the fused speed and slip detection, the LQR on the
inversion reference and the MPC with a fused pitch rate, each on the
robot's sensing options), the former defaults (``preset="ideal"``), two
slower PFC designs of the former family, and the offset-free PFC with the
exact-measurement options (``preset="offset_free"``) with and without the
fused speed on the balance model: RMS position error, the share of ticks
with f_d at its limit and the wheel torque's sign changes per second.

    python -m studies --write sensing   # rewrite the table (--check: compare)

``tests/test_sensing_doc.py`` checks the table and the quoted numbers in
docs/sensing.md against a fresh run.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import twmr
from studies import Part

SENSING: dict[str, dict[str, object]] = {
    "ideal (exact state)": {},
    "one-tick delay, exact state": {"one_tick_delay": True},
    "rates differenced over a tick, 2^31-count encoders": {"encoder_counts": 2**31 - 1},
    "65536-count encoders": {"encoder_counts": 65536},
    "1024-count encoders": {"encoder_counts": 1024},
    "1024-count encoders, gyro 0.01 rad/s": {"encoder_counts": 1024, "gyro_noise": 0.01},
}
IDEAL = "PFC ideal (former default)"
CONTROLLERS: dict[str, Callable[[], Any]] = {
    "PFC (default)": lambda: twmr.PfcController(),
    IDEAL: lambda: twmr.PfcController(preset="ideal"),
    "PFC ideal, t_clrt=0.6": lambda: twmr.PfcController(preset="ideal", t_clrt=0.6),
    "PFC ideal, n_h=1, n_b=2": lambda: twmr.PfcController(preset="ideal", n_h=1, n_b=2),
    "PFC offset_free": lambda: twmr.PfcController(preset="offset_free"),
    "PFC offset_free, fused speed (balance model)": lambda: twmr.PfcController(
        preset="offset_free", speed_estimate="fused", acceleration_model="balance"
    ),
    "LQR (default)": lambda: twmr.LqrController(),
    "LQR ideal (former default)": lambda: twmr.LqrController(preset="ideal"),
    "MPC (default)": lambda: twmr.MpcController(),
    "MPC ideal (former default)": lambda: twmr.MpcController(preset="ideal"),
}
# The configurations that never hold the motors at the limit on encoder
# rates (docs/sensing.md says so of them).
CALM = tuple(c for c in CONTROLLERS if c != IDEAL)


def run(sensing: str, controller: str) -> dict[str, float | None]:
    """One run: RMS error (m), the share of ticks with f_d at its limit (%),
    the right wheel torque's sign changes per second, the fall time."""
    sc = twmr.presets.paper().replace(**SENSING[sensing])  # type: ignore[arg-type]
    r = twmr.simulate(sc, CONTROLLERS[controller]())
    m = r.metrics()
    sign = np.sign(r.tau[:, 0])
    return {
        "rms": float(m["rms_position_error"]),
        "sat": 100 * float(m["saturation_fraction"]),
        "flips": float(np.sum(sign[1:] != sign[:-1]) / r.t[-1]),
        "fell": float(r.fall_time) if r.fallen else None,
    }


def runs() -> dict[tuple[str, str], dict[str, float | None]]:
    return {(s, c): run(s, c) for s in SENSING for c in CONTROLLERS}


def _rms(v: Any) -> str:
    return f"{v['rms']:.4f}"


def _sat(v: Any) -> str:
    return f"{v['sat']:.1f}"


def _flips(v: Any) -> str:
    return f"{v['flips']:.0f}"


def row(sensing: str, controller: str, v: dict[str, Any]) -> str:
    fell = f"{v['fell']:.2f} s" if v["fell"] is not None else "-"
    return f"| {sensing} | {controller} | {_rms(v)} | {_sat(v)} % | {_flips(v)} | {fell} |"


def table(data: dict[tuple[str, str], dict[str, Any]] | None = None) -> str:
    data = runs() if data is None else data
    lines = [
        "| sensing | controller | RMS error (m) | f_d at its limit | wheel torque sign "
        "changes per s | fell |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += [row(s, c, data[(s, c)]) for s in SENSING for c in CONTROLLERS]
    return "\n".join(lines)


def _range(values: list[str]) -> str:
    lo, hi = min(values, key=float), max(values, key=float)
    return lo if lo == hi else f"{lo}-{hi}"


def prose_values(data: dict[tuple[str, str], dict[str, Any]]) -> dict[str, str]:
    """The numbers docs/sensing.md's sentences quote, formatted as the table
    shows them."""
    ideal, delay = "ideal (exact state)", "one-tick delay, exact state"
    fine, e1024 = "rates differenced over a tick, 2^31-count encoders", "1024-count encoders"
    e65536, noisy = "65536-count encoders", "1024-count encoders, gyro 0.01 rad/s"
    plain, fused = "PFC offset_free", "PFC offset_free, fused speed (balance model)"
    slow = ("PFC ideal, t_clrt=0.6", "PFC ideal, n_h=1, n_b=2", "MPC ideal (former default)")
    d = data
    return {
        "ideal_1024_sat": f"{d[(e1024, IDEAL)]['sat']:.0f}",
        "ideal_1024_flips": _flips(d[(e1024, IDEAL)]),
        "ideal_fine_sat": f"{d[(fine, IDEAL)]['sat']:.0f}",
        "ideal_delay_sat": f"{d[(delay, IDEAL)]['sat']:.0f}",
        "calm_max_sat": _sat(
            max((d[(s, c)] for s in SENSING for c in CALM), key=lambda v: v["sat"])
        ),
        "slow_rms": _range([_rms(d[(s, c)]) for s in (e1024, noisy) for c in slow]),
        "ideal_1024_rms": _rms(d[(e1024, IDEAL)]),
        "slow_flips": _range([_flips(d[(s, c)]) for s in (e1024, noisy) for c in slow]),
        "fused_noisy_flips": _flips(d[(noisy, fused)]),
        "plain_noisy_flips": _flips(d[(noisy, plain)]),
        "fused_65536_flips": _flips(d[(e65536, fused)]),
        "plain_65536_flips": _flips(d[(e65536, plain)]),
        "plain_1024_flips": _flips(d[(e1024, plain)]),
        "plain_ideal_rms": _rms(d[(ideal, plain)]),
        "fused_ideal_rms": _rms(d[(ideal, fused)]),
        "default_ideal_rms": _rms(d[(ideal, "PFC (default)")]),
        "default_rms": _range(
            [_rms(d[(s, "PFC (default)")]) for s in SENSING],
        ),
        "default_noisy_flips": _flips(d[(noisy, "PFC (default)")]),
        "default_1024_flips": _flips(d[(e1024, "PFC (default)")]),
        "lqr_noisy_flips": _flips(d[(noisy, "LQR (default)")]),
        "lqr_ideal_noisy_flips": _flips(d[(noisy, "LQR ideal (former default)")]),
        "mpc_noisy_flips": _flips(d[(noisy, "MPC (default)")]),
        "mpc_ideal_noisy_flips": _flips(d[(noisy, "MPC ideal (former default)")]),
    }


def _make(_figures: object) -> dict[str, str]:
    data = runs()
    return {"table": table(data), **prose_values(data)}


PARTS = (Part("table", _make, ("*",), seconds=3),)
