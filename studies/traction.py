"""Encoder odometry on the slip model: the tables of docs/faults.md, "Wheel
slip", and the numbers its sentences quote.

The paper scenario (3 kg unknown) on twmr's slip model (studies/slip.py's
setup: slip velocity 0.01 m/s, 25 us steps), the position from encoder
odometry, at friction 2.0, 1.0 and 0.6: fall time, or the true-position RMS
against the command as given and the final error (m). The former defaults
(``preset="ideal"``, for exact measurements) plain, with the traction bound
(``traction_limit=1.0``), with slip detection and traction control
(``slip_speed=0.3``) and with the fused speed besides
(``speed_estimate="fused"``, ", fused" in a row's name: on the balance model,
as the exact-measurement presets have it); the offset-free PFC with the
exact-measurement options (``preset="offset_free"``) likewise; and the
robot-ready defaults, which have all of it (``slip_speed=0.3``,
``slip_traction=0.5``, the fused speed on the force model).

    python -m studies --write traction   # rewrite the tables (--check: compare)

``tests/test_odometry.py`` reruns the slip and noisy tables' 0.6 columns and
the false alarms.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part
from studies import slip as ss
from twmr import config as files

FRICTIONS = (2.0, 1.0, 0.6)
TRACTION: dict[str, Callable[[], Any]] = {
    "PFC ideal (former default)": lambda: twmr.PfcController(preset="ideal"),
    "PFC ideal, traction_limit=1.0": lambda: twmr.PfcController(preset="ideal", traction_limit=1.0),
    "LQR ideal (former default)": lambda: twmr.LqrController(preset="ideal"),
    "LQR ideal, traction_limit=1.0": lambda: twmr.LqrController(preset="ideal", traction_limit=1.0),
}
IDEAL_SLIP = "PFC ideal, slip_speed=0.3"
OFFSET_FREE = "PFC offset_free, slip_speed=0.3"
DEFAULT = "PFC (default)"
SLIP: dict[str, Callable[[], Any]] = {
    IDEAL_SLIP: lambda: twmr.PfcController(preset="ideal", slip_speed=0.3),
    "PFC ideal, slip_speed=0.3, fused": lambda: twmr.PfcController(
        preset="ideal", slip_speed=0.3, speed_estimate="fused"
    ),
    OFFSET_FREE: lambda: twmr.PfcController(preset="offset_free", slip_speed=0.3),
    "PFC offset_free, slip_speed=0.3, fused": lambda: twmr.PfcController(
        preset="offset_free", slip_speed=0.3, speed_estimate="fused"
    ),
    DEFAULT: lambda: twmr.PfcController(),
    "LQR ideal, slip_speed=0.3": lambda: twmr.LqrController(preset="ideal", slip_speed=0.3),
    "LQR (default)": lambda: twmr.LqrController(),
    "MPC ideal, slip_speed=0.3": lambda: twmr.MpcController(preset="ideal", slip_speed=0.3),
    "MPC (default)": lambda: twmr.MpcController(),
}
DEFAULTS = tuple(n for n in SLIP if n.endswith("(default)"))
FUSED = tuple(n for n in SLIP if n.endswith(", fused") or n in DEFAULTS)


Data = dict[str, Any]


def cell_data(make: Callable[[], Any], mu: float) -> Data:
    """One run on the slip model: fall time (None: stood), true-position RMS
    and final error (m), whether a slip was seen."""
    sc = ss.slip_scenario(mu)
    r = twmr.simulate(sc, make())
    m = ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
    return {
        "fell": float(r.fall_time) if r.fallen else None,
        "rms": m["rms"],
        "final": m["final"],
        "slip": bool(r.status.get("wheel_slip")),
    }


def _fell(v: Data) -> str:
    return f"fell at {v['fell']:.3f} s"


def _rms(v: Data) -> str:
    return f"{v['rms']:.4f}"


def _final(v: Data) -> str:
    return f"{v['final']:.4f}"


def fmt_cell(v: Data) -> str:
    if v["fell"] is not None:
        return _fell(v)
    return f"{_rms(v)} / {_final(v)}" + (", slip seen" if v.get("slip") else "")


def cell(make: Callable[[], Any], mu: float) -> str:
    return fmt_cell(cell_data(make, mu))


def mujoco_data(make: Callable[[], Any], mu: float) -> Data:
    """The same in MuJoCo (its contact physics; `pip install ".[mujoco]"`)."""
    from twmr import mujoco_check as mc

    sc = twmr.scenarios.paper().replace(friction=mu, odometry=True)
    run = mc.run_closed_loop(sc, make(), stop_on_fall=True)
    m = ss._summary(np.asarray(run.t), np.asarray(run.state), sc)
    return {"fell": m["fall_time"], "rms": m["rms"], "final": m["final"]}


def mujoco_cell(make: Callable[[], Any], mu: float) -> str:
    return fmt_cell(mujoco_data(make, mu))


def grid(
    rows: dict[str, Callable[[], Any]],
    one: Callable[[Callable[[], Any], float], Data] = cell_data,
    frictions: tuple[float, ...] = FRICTIONS,
) -> dict[tuple[str, float], Data]:
    return {(name, mu): one(make, mu) for name, make in rows.items() for mu in frictions}


def table(
    data: dict[tuple[str, float], Data],
    fmt: Callable[[Data], str] = fmt_cell,
    frictions: tuple[float, ...] = FRICTIONS,
) -> str:
    names = list(dict.fromkeys(n for n, _ in data))
    head = "| controller | " + " | ".join(f"friction {mu:g}" for mu in frictions) + " |"
    lines = [head, "|---" * (len(frictions) + 1) + "|"]
    for name in names:
        lines.append(f"| {name} | " + " | ".join(fmt(data[(name, mu)]) for mu in frictions) + " |")
    return "\n".join(lines)


MUJOCO: dict[str, Callable[[], Any]] = {
    "PFC ideal (former default)": TRACTION["PFC ideal (former default)"],
    **SLIP,
}
NOISY: dict[str, Callable[[], Any]] = {
    "PFC ideal (former default)": TRACTION["PFC ideal (former default)"],
    **SLIP,
    "cascade": lambda: twmr.CascadeController(),
}


def _weight(p: twmr.RobotParams) -> float:
    """The robot's weight (N), its load included."""
    return (p.body_mass + p.arm_mass + p.load_mass + 2 * p.wheel_mass) * p.gravity


def _noisy_scenario(mu: float) -> Any:
    return ss.slip_scenario(mu).replace(encoder_counts=1024, gyro_noise=0.01)


def noisy_data(make: Callable[[], Any], mu: float) -> Data:
    """With 1024-count encoders and 0.01 rad/s gyro noise besides: RMS /
    final (m), the share of ticks at the force limit (%), the right wheel
    torque's sign changes per second, and the share of ticks (%) with a wheel
    force beyond what the floor transmits (``mu`` times the robot's weight,
    the load included)."""
    sc = _noisy_scenario(mu)
    r = twmr.simulate(sc, make())
    m = ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
    sign = np.sign(r.tau[:, 0])
    p = sc.params
    force = p.wheel_gear_ratio * (r.tau[:, 0] + r.tau[:, 1]) / p.wheel_radius
    traction = mu * _weight(p)
    return {
        "fell": float(r.fall_time) if r.fallen else None,
        "rms": m["rms"],
        "final": m["final"],
        "sat": 100 * float(r.metrics()["saturation_fraction"]),
        "flips": float(np.sum(sign[1:] * sign[:-1] < 0)) / float(r.t[-1] - r.t[0]),
        "beyond": 100 * float(np.mean(np.abs(force) > traction)),
    }


def _sat(v: Data) -> str:
    return f"{v['sat']:.1f}"


def _flips(v: Data) -> str:
    return f"{v['flips']:.0f}"


def fmt_noisy(v: Data) -> str:
    if v["fell"] is not None:
        return _fell(v)
    return f"{_rms(v)} / {_final(v)}, {_sat(v)} %, {_flips(v)}/s"


def noisy_cell(make: Callable[[], Any], mu: float) -> str:
    return fmt_noisy(noisy_data(make, mu))


def _span(texts: list[str]) -> str:
    """``lo-hi`` of numbers formatted alike (one value if they agree)."""
    lo, hi = min(texts, key=float), max(texts, key=float)
    return lo if lo == hi else f"{lo}-{hi}"


def _stood(data: dict[tuple[str, float], Data], names: tuple[str, ...]) -> list[Data]:
    return [v for (n, _), v in data.items() if n in names and v["fell"] is None]


def _worst(vs: list[Data], key: str) -> Data:
    return max(vs, key=lambda v: v[key])


# Parts ---------------------------------------------------------------------


def _traction(_figures: Path | None) -> dict[str, str]:
    data = grid(TRACTION)
    return {"traction": table(data)}


def _slip(_figures: Path | None) -> dict[str, str]:
    data = grid(SLIP)
    defaults = _stood(data, (DEFAULT,))
    fused = _stood(data, ("PFC ideal, slip_speed=0.3, fused",))
    lqr = _stood(data, ("LQR ideal, slip_speed=0.3",))
    return {
        "slip": table(data),
        "slip_default_rms": _rms(_worst(defaults, "rms")),
        "slip_default_final": _final(_worst(defaults, "final")),
        "slip_defaults_rms": _span([_rms(v) for v in _stood(data, DEFAULTS)]),
        "slip_ideal_06_rms": _rms(data[(IDEAL_SLIP, 0.6)]),
        "slip_ideal_fused_rms": _rms(_worst(fused, "rms")),
        "slip_lqr_ideal_rms": _span([_rms(v) for v in lqr]),
    }


def _slip_mujoco(_figures: Path | None) -> dict[str, str]:
    data = grid(MUJOCO, mujoco_data)
    defaults = _stood(data, (DEFAULT,))
    return {
        "slip-mujoco": table(data),
        "mujoco_default_rms": _rms(_worst(defaults, "rms")),
        "mujoco_default_final": _final(_worst(defaults, "final")),
        "mujoco_ideal_06_rms": _rms(data[(IDEAL_SLIP, 0.6)]),
    }


def _noisy(_figures: Path | None) -> dict[str, str]:
    data = grid(NOISY, noisy_data)
    of06 = data[(OFFSET_FREE, 0.6)]
    fused06 = data[("PFC offset_free, slip_speed=0.3, fused", 0.6)]
    defaults = _stood(data, DEFAULTS)
    pfc = _stood(data, (DEFAULT,))
    return {
        "noisy": table(data, fmt_noisy),
        "noisy_of_06_sat": _sat(of06),
        "noisy_of_06_rms": _rms(of06),
        "noisy_of_06_beyond": f"{of06['beyond']:.1f}",
        "noisy_fused_06_beyond": f"{fused06['beyond']:.1f}",
        "noisy_traction_06": f"{0.6 * _weight(_noisy_scenario(0.6).params):.0f}",
        "noisy_of_flips": _span([_flips(v) for v in _stood(data, (OFFSET_FREE,))]),
        "noisy_defaults_sat": _sat(_worst(defaults, "sat")),
        "noisy_defaults_rms": _span([_rms(v) for v in defaults]),
        "noisy_defaults_final": _final(_worst(defaults, "final")),
        "noisy_pfc_flips": _span([_flips(v) for v in pfc]),
        "noisy_pfc_fused_flips": _span(
            [_flips(v) for v in _stood(data, ("PFC offset_free, slip_speed=0.3, fused",))]
        ),
        "noisy_lqr_flips": _span([_flips(v) for v in _stood(data, ("LQR (default)",))]),
        "noisy_mpc_flips": _span([_flips(v) for v in _stood(data, ("MPC (default)",))]),
        "noisy_lqr_ideal_flips": _span(
            [_flips(v) for v in _stood(data, ("LQR ideal, slip_speed=0.3",))]
        ),
        "noisy_mpc_ideal_flips": _span(
            [_flips(v) for v in _stood(data, ("MPC ideal, slip_speed=0.3",))]
        ),
        "noisy_cascade_flips": _span([_flips(v) for v in _stood(data, ("cascade",))]),
        "noisy_cascade_rms": _span([f"{v['rms']:.1f}" for v in _stood(data, ("cascade",))]),
    }


# The onset rule --------------------------------------------------------------

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
RULES: dict[str, dict[str, Any]] = {
    "gap alone (slip_onset_time=inf)": {"slip_onset_time": float("inf")},
    "gap and onset (default, slip_onset_time=0.02)": {},
}
# The controllers of the false-alarm table: each kind's former default with
# slip detection (the cascade has no preset="ideal": its default, which is
# the former one), and the defaults (the cascade's, which has no slip
# detection, with slip_speed=0.3 to be in the table).
CONFIGS: dict[str, dict[str, dict[str, Any]]] = {
    "former defaults, slip_speed=0.3": {
        "pfc": {"preset": "ideal", "slip_speed": 0.3},
        "lqr": {"preset": "ideal", "slip_speed": 0.3},
        "mpc": {"preset": "ideal", "slip_speed": 0.3},
        "cascade": {"slip_speed": 0.3},
    },
    "defaults (the cascade with slip_speed=0.3)": {"cascade": {"slip_speed": 0.3}},
}


def alarms(
    config: dict[str, dict[str, Any]], options: dict[str, Any]
) -> tuple[int, list[str], list[str]]:
    """Every example scenario file (but the sweep) with every kind, its own
    options and belief, the kind's options of ``config`` and ``options``
    besides: the number of runs, and those that raise ``wheel_slip`` on the
    rolling plant (false alarms: no slip is possible) and on the slip
    contact."""
    from twmr import kinds

    runs, rolling, slipping = 0, [], []
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.stem == "sweep":
            continue
        sf = files.load(path)
        for kind in kinds.NAMES:
            opts = {**config.get(kind, {}), **sf.controller_options(kind), **options}
            r = twmr.simulate(sf.scenario, kinds.get(kind).cls(sf.model, **opts))
            runs += 1
            if r.status.get("wheel_slip"):
                name = f"{path.stem} {kind}" + (" (fell)" if r.fallen else "")
                (slipping if sf.scenario.friction is not None else rolling).append(name)
    return runs, rolling, slipping


def alarms_table() -> str:
    lines = [
        "| controllers | onset rule | runs | wheel_slip on the rolling plant "
        "| on the slip contact |",
        "|---|---|---|---|---|",
    ]
    for label, config in CONFIGS.items():
        for rule, options in RULES.items():
            n, rolling, slipping = alarms(config, options)
            lines.append(
                f"| {label} | {rule} | {n} | {len(rolling)}: {', '.join(rolling) or '-'} "
                f"| {len(slipping)}: {', '.join(slipping) or '-'} |"
            )
    return "\n".join(lines)


def _false_alarms(_figures: Path | None) -> dict[str, str]:
    # The false alarm of robot.toml's former default PFC: the lean it
    # balances its unknown load at, and how fast its first move pitches it.
    sf = files.load(EXAMPLES / "robot.toml")
    sc = sf.scenario.replace(duration=0.05)
    former = CONFIGS["former defaults, slip_speed=0.3"]["pfc"]
    c = twmr.PfcController(sf.model, **{**former, **sf.controller_options("pfc")})
    r = twmr.simulate(sc, c)
    first = r.t <= 0.01 + 1e-9
    return {
        "false-alarms": alarms_table(),
        "robot_lean": f"{abs(float(r.state[0, 2])):.2f}",
        "robot_pitch_rate": f"{np.abs(r.state[first, 6]).max():.1f}",
    }


def onset_data() -> dict[str, list[Data]]:
    """What the onset rule costs: friction 0.6, the slip model and the noisy
    sensors of the noisy table, with the rule (the default) and without
    (``slip_onset_time=inf``): per row of :data:`SLIP`, the four cells."""
    out: dict[str, list[Data]] = {}
    for name, make in SLIP.items():

        def off(m: Callable[[], Any] = make) -> Any:
            c = m()
            return type(c)(**{**c.options, "slip_onset_time": math.inf})

        out[name] = [
            cell_data(make, 0.6),
            cell_data(off, 0.6),
            noisy_data(make, 0.6),
            noisy_data(off, 0.6),
        ]
    return out


def onset_table(data: dict[str, list[Data]]) -> str:
    lines = [
        "| controller | slip model, with the rule | without | noisy sensors, with the rule "
        "| without |",
        "|---|---|---|---|---|",
    ]
    for name, (a, b, c, d) in data.items():
        cells = [fmt_cell(a), fmt_cell(b), fmt_noisy(c), fmt_noisy(d)]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _onset(_figures: Path | None) -> dict[str, str]:
    data = onset_data()
    ideal, of = data[IDEAL_SLIP], data[OFFSET_FREE]
    moved = max(
        max(abs(v[0]["rms"] - v[1]["rms"]), abs(v[2]["rms"] - v[3]["rms"]))
        for n, v in data.items()
        if n in FUSED
    )
    return {
        "onset": onset_table(data),
        "onset_ideal_with": _rms(ideal[0]),
        "onset_ideal_without": _rms(ideal[1]),
        "onset_of_noisy_with": _rms(of[2]),
        "onset_of_noisy_without": _rms(of[3]),
        "onset_fused_moved": f"{1e3 * moved:.1f}",
    }


PARTS = (
    Part("traction", _traction, ("traction",), seconds=6),
    Part("slip", _slip, ("slip", "slip_*"), seconds=12),
    Part("slip-mujoco", _slip_mujoco, ("slip-mujoco", "mujoco_*"), 70, ("mujoco",)),
    Part("noisy", _noisy, ("noisy", "noisy_*"), seconds=14),
    Part("false-alarms", _false_alarms, ("false-alarms", "robot_*"), seconds=10),
    Part("onset", _onset, ("onset", "onset_*"), seconds=30),
)
