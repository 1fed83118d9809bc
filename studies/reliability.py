"""The robustness and fault study behind docs/reliability.md.

Run: python -m studies --write reliability   # rewrite its three tables
Seeded, so the tables are reproducible; ~1000 closed-loop runs, about a minute.
"""

from __future__ import annotations

import math

import numpy as np

import twmr
from studies import table as _table

N = 40
# The controllers compared, as the tables name them.
CONTROLLERS = (("PFC", twmr.PfcController), ("cascade", twmr.CascadeController))


def case(
    rng: np.random.Generator,
    err: float,
    pitch_deg: float,
    load_max: float = 5.0,
    push_max: float = 5.0,
) -> tuple[twmr.Scenario, twmr.RobotParams]:
    truth = twmr.RobotParams(load_mass=rng.uniform(0, load_max))
    errors = rng.uniform(-err, err, twmr.analysis.N_MODEL_ERRORS)
    model = twmr.analysis.perturbed_model(truth, errors)
    x0, _ = twmr.Plant(truth).equilibrium()
    x0 = x0.copy()
    x0[2] += math.radians(rng.uniform(-pitch_deg, pitch_deg))
    x0[3] = math.pi / 2 - x0[2]
    impulse = rng.uniform(-push_max, push_max)
    sc = twmr.presets.paper().replace(
        params=truth,
        initial_state=x0,
        events=(twmr.Push(time=rng.uniform(1.0, 16.0), force=impulse / 0.1, duration=0.1),),
    )
    return sc, model


def header(*columns: str) -> list[str]:
    """The two header rows of a Markdown table with these columns."""
    return ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]


def grid() -> str:
    rows = header(
        "controller",
        "model error",
        "initial pitch offset",
        "tracked (no fall, final error <= 0.05 m)",
        "stayed up",
    )
    for name, ctor in CONTROLLERS:
        for pitch in (0.0, 5.0, 10.0):
            for err in (0.0, 0.1, 0.2):
                rng = np.random.default_rng(1)
                ok = up = 0
                for _ in range(N):
                    sc, model = case(rng, err, pitch)
                    r = twmr.simulate(sc, ctor(model))
                    up += not r.fallen
                    ok += (not r.fallen) and r.metrics()["final_position_error"] <= 0.05
                rows.append(
                    f"| {name} | +-{100 * err:.0f} % | +-{pitch:.0f} deg | {ok}/{N} | {up}/{N} |"
                )
    return "\n".join(rows) + "\n"


def largest() -> str:
    rows = header(
        "controller",
        "largest load survived (kg, of 0-12)",
        "final error there (m)",
        "largest push forward (N s)",
        "backward (N s)",
    )
    for name, ctor in CONTROLLERS:
        best, err_at = 0.0, float("nan")
        for m in np.arange(0.0, 12.01, 0.5):
            r = twmr.simulate(twmr.presets.paper(load_mass=float(m)), ctor())
            if r.fallen:
                break
            best, err_at = float(m), r.metrics()["final_position_error"]
        pushes = []
        for sign in (1, -1):
            lo, hi = 0.0, 200.0
            for _ in range(16):
                mid = 0.5 * (lo + hi)
                sc = twmr.presets.paper().replace(
                    events=(twmr.Push(time=8.0, force=sign * mid / 0.1, duration=0.1),)
                )
                lo, hi = (mid, hi) if not twmr.simulate(sc, ctor()).fallen else (lo, mid)
            pushes.append(lo)
        rows.append(f"| {name} | {best:.1f} | {err_at:.3f} | {pushes[0]:.1f} | {pushes[1]:.1f} |")
    return "\n".join(rows) + "\n"


FAULTS = {
    "NaN burst, 10 ms": (twmr.SensorFault(time=5.0, duration=0.01, fault="nan"),),
    "NaN burst, 50 ms": (twmr.SensorFault(time=5.0, duration=0.05, fault="nan"),),
    "five NaN bursts of 5 ms": tuple(
        twmr.SensorFault(time=3.0 + i, duration=0.005, fault="nan") for i in range(5)
    ),
    "sensor freeze, 20 ms": (twmr.SensorFault(time=5.0, duration=0.02, fault="freeze"),),
    "sensor freeze, 50 ms": (twmr.SensorFault(time=5.0, duration=0.05, fault="freeze"),),
    "sensor freeze, 200 ms": (twmr.SensorFault(time=5.0, duration=0.2, fault="freeze"),),
    "encoder dropout, 100 ms": (twmr.SensorFault(time=5.0, duration=0.1, fault="encoder_dropout"),),
    "gyro bias 0.05 rad/s": (
        twmr.SensorFault(time=0.0, duration=30.0, fault="gyro_bias", bias=0.05),
    ),
    "gyro bias 0.2 rad/s": (
        twmr.SensorFault(time=0.0, duration=30.0, fault="gyro_bias", bias=0.2),
    ),
    "actuators at half the limit": (twmr.ActuatorLimit(time=0.0, duration=30.0, factor=0.5),),
    "load dropped at 8 s": (twmr.LoadChange(time=8.0, mass=0.0),),
    "2 kg more grabbed at 8 s": (twmr.LoadChange(time=8.0, mass=5.0),),
}


def faults() -> str:
    rows = header("fault", *(name for name, _ in CONTROLLERS))

    def cell(r: twmr.SimResult) -> str:
        m = r.metrics()
        return (
            f"falls at {r.fall_time:.2f} s"
            if r.fallen and r.fall_time is not None
            else f"survives, final error {m['final_position_error']:.3f} m"
        )

    def row(label: str, sc: twmr.Scenario) -> str:
        cells = [cell(twmr.simulate(sc, ctor())) for _, ctor in CONTROLLERS]
        return "| " + " | ".join([label, *cells]) + " |"

    base = twmr.presets.paper()
    rows += [row(name, base.replace(events=ev)) for name, ev in FAULTS.items()]
    rows.append(row("one-tick measurement delay", base.replace(one_tick_delay=True)))
    rows.append(
        row(
            "1024-count encoders, gyro noise 0.01 rad/s, pitch noise 0.002 rad",
            base.replace(encoder_counts=1024, gyro_noise=0.01, pitch_noise=0.002),
        )
    )
    return "\n".join(rows) + "\n"


PARTS = (
    _table("grid", grid, seconds=30),
    _table("largest", largest, seconds=5),
    _table("faults", faults, seconds=2),
)
