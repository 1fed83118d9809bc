"""The robustness and fault study behind docs/reliability.md.

Run: python -m studies --write reliability   # rewrite its tables and quoted numbers
Seeded, so the tables are reproducible; about 2500 closed-loop runs, a few
minutes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part

N = 40


def _ideal(model: twmr.RobotParams | None = None, **o: Any) -> twmr.PfcController:
    return twmr.PfcController(model, preset="ideal", **o)


# The controllers compared, as the tables name them: twmr's default PFC (the
# robot-ready one, docs/defaults.md), the PFC of before (preset="ideal", for
# exact measurements) and the paper's cascade.
CONTROLLERS: tuple[tuple[str, Callable[..., Any]], ...] = (
    ("PFC (default)", twmr.PfcController),
    ("PFC ideal (former default)", _ideal),
    ("cascade", twmr.CascadeController),
)
PITCHES = (0.0, 5.0, 10.0)
ERRORS = (0.0, 0.1, 0.2)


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


def tracked_cases(
    ctor: Callable[..., Any], err: float, pitch: float, **options: Any
) -> tuple[int, int, list[float]]:
    """``(tracked, stayed up, final errors)`` of the N seeded cases at
    ``err`` and ``pitch`` (the same cases for every controller)."""
    rng = np.random.default_rng(1)
    ok = up = 0
    finals = []
    for _ in range(N):
        sc, model = case(rng, err, pitch)
        r = twmr.simulate(sc, ctor(model, **options))
        final = r.metrics()["final_position_error"]
        up += not r.fallen
        ok += (not r.fallen) and final <= 0.05
        finals.append(final)
    return ok, up, finals


def _grid(_figures: Path | None) -> dict[str, str]:
    rows = header(
        "controller",
        "model error",
        "initial pitch offset",
        "tracked (no fall, final error <= 0.05 m)",
        "stayed up",
    )
    got: dict[tuple[str, float, float], tuple[int, int, list[float]]] = {}
    for name, ctor in CONTROLLERS:
        for pitch in PITCHES:
            for err in ERRORS:
                ok, up, _ = got[name, err, pitch] = tracked_cases(ctor, err, pitch)
                rows.append(
                    f"| {name} | +-{100 * err:.0f} % | +-{pitch:.0f} deg | {ok}/{N} | {up}/{N} |"
                )
    pfc = [n for n, _ in CONTROLLERS if n.startswith("PFC")]

    def t(name: str, err: float, pitch: float) -> str:
        return f"{got[name, err, pitch][0]}/{N}"

    default, ideal = pfc
    fell = sum(N - up for (n, _, _), (_, up, _) in got.items() if n in pfc)
    cascade = [v for (n, _, _), v in got.items() if n == "cascade"]
    cascade_final = [f for _, _, fs in cascade for f in fs]
    return {
        "grid": "\n".join(rows) + "\n",
        "default_least": min((t(default, e, p) for e in ERRORS for p in PITCHES), key=_count),
        "ideal_10_10": t(ideal, 0.1, 10.0),
        "ideal_20": t(ideal, 0.2, 0.0),
        "ideal_20_10": t(ideal, 0.2, 10.0),
        "pfc_fell": str(fell),
        "cascade_tracked": f"{max(ok for ok, _, _ in cascade)}/{N}",
        "cascade_up": f"{min(up for _, up, _ in cascade)}/{N}",
        "cascade_final": f"{min(cascade_final):.1f}-{max(cascade_final):.1f}",
    }


def _count(cell: str) -> int:
    return int(cell.split("/")[0])


# The changes "What was improved" names, each undone on the default and on
# preset="ideal" at the levels where it showed: (key, label, options, model
# error, initial pitch offset in degrees).
ABLATIONS: tuple[tuple[str, str, dict[str, Any], float, float], ...] = (
    ("margin_20", "no `B3` margin (`b3_scale = 1`)", {"b3_scale": 1.0}, 0.2, 0.0),
    ("margin_10_10", "no `B3` margin (`b3_scale = 1`)", {"b3_scale": 1.0}, 0.1, 10.0),
    (
        "rtob_10_10",
        'the RTOB\'s `b1` not averaged (`latch_source = "rtob"`)',
        {"latch_source": "rtob"},
        0.1,
        10.0,
    ),
    (
        "rtob_20_10",
        'the RTOB\'s `b1` not averaged (`latch_source = "rtob"`)',
        {"latch_source": "rtob"},
        0.2,
        10.0,
    ),
    (
        "tracking",
        "the load followed through the hold (`hold_tracking_period = 10`)",
        {"hold_tracking_period": 10},
        0.0,
        0.0,
    ),
    (
        "posture",
        'the averaged posture latched (`latch_source = "average_posture"`)',
        {"latch_source": "average_posture"},
        0.0,
        0.0,
    ),
)


def _ablations(_figures: Path | None) -> dict[str, str]:
    pfc = [(n, c) for n, c in CONTROLLERS if n.startswith("PFC")]
    rows = header(
        "undone", "model error", "initial pitch offset", *(f"{n}: tracked" for n, _ in pfc)
    )
    out: dict[str, str] = {}
    for key, label, o, err, pitch in ABLATIONS:
        cells = []
        for (_, ctor), tag in zip(pfc, ("default", "ideal"), strict=True):
            ok, _, _ = tracked_cases(ctor, err, pitch, **o)
            cells.append(out.setdefault(f"abl_{tag}_{key}", f"{ok}/{N}"))
        rows.append(f"| {label} | +-{100 * err:.0f} % | +-{pitch:.0f} deg | {' | '.join(cells)} |")
    return {"ablations": "\n".join(rows) + "\n", **out}


def _largest(_figures: Path | None) -> dict[str, str]:
    rows = header(
        "controller",
        "largest load survived (kg, of 0-12)",
        "final error there (m)",
        "largest push forward (N s)",
        "backward (N s)",
    )
    push: dict[str, list[float]] = {}
    load: dict[str, float] = {}
    for name, ctor in CONTROLLERS:
        best, err_at = 0.0, float("nan")
        for m in np.arange(0.0, 12.01, 0.5):
            r = twmr.simulate(twmr.presets.paper(load_mass=float(m)), ctor())
            if r.fallen:
                break
            best, err_at = float(m), r.metrics()["final_position_error"]
        load[name] = best
        pushes = push[name] = []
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
    default, ideal, cascade = (push[n] for n, _ in CONTROLLERS)
    loads = [load[n] for n, _ in CONTROLLERS]

    def share(a: list[float]) -> str:
        lo, hi = sorted(x / c for x, c in zip(a, cascade, strict=True))
        return f"{100 * lo:.0f}-{100 * hi:.0f}"

    return {
        "largest": "\n".join(rows) + "\n",
        "push_default": share(default),
        "push_ideal": share(ideal),
        "load_default": f"{loads[0]:g}",
        "load_ideal": f"{loads[1]:g}",
    }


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


def _faults(_figures: Path | None) -> dict[str, str]:
    rows = header("fault", *(name for name, _ in CONTROLLERS))
    runs: dict[str, list[twmr.SimResult]] = {}

    def cell(r: twmr.SimResult) -> str:
        m = r.metrics()
        return (
            f"falls at {r.fall_time:.2f} s"
            if r.fallen and r.fall_time is not None
            else f"survives, final error {m['final_position_error']:.3f} m"
        )

    def row(label: str, sc: twmr.Scenario) -> str:
        rs = runs[label] = [twmr.simulate(sc, ctor()) for _, ctor in CONTROLLERS]
        return "| " + " | ".join([label, *map(cell, rs)]) + " |"

    base = twmr.presets.paper()
    rows += [row(name, base.replace(events=ev)) for name, ev in FAULTS.items()]
    rows.append(row("one-tick measurement delay", base.replace(one_tick_delay=True)))
    noisy = "1024-count encoders, gyro noise 0.01 rad/s, pitch noise 0.002 rad"
    rows.append(row(noisy, base.replace(encoder_counts=1024, gyro_noise=0.01, pitch_noise=0.002)))

    def final(label: str, i: int) -> str:
        return f"{runs[label][i].metrics()['final_position_error']:.3f}"

    quoted = {
        "noisy": noisy,
        "bias": "gyro bias 0.2 rad/s",
        "drop": "load dropped at 8 s",
        "grab": "2 kg more grabbed at 8 s",
        "freeze": "sensor freeze, 50 ms",
    }
    return {
        "faults": "\n".join(rows) + "\n",
        **{f"{k}_default": final(label, 0) for k, label in quoted.items()},
        **{f"{k}_ideal": final(label, 1) for k, label in quoted.items() if k != "freeze"},
    }


PARTS = (
    Part("grid", _grid, ("grid", "default_least", "ideal_*", "pfc_fell", "cascade_*"), seconds=60),
    Part("ablations", _ablations, ("ablations", "abl_*"), seconds=40),
    Part("largest", _largest, ("largest", "push_*", "load_*"), seconds=10),
    Part(
        "faults",
        _faults,
        ("faults", *(f"{k}_*" for k in ("noisy", "bias", "drop", "grab", "freeze"))),
        seconds=3,
    ),
)
