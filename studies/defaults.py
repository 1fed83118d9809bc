"""The study that chose every kind's defaults: docs/defaults.md.

Candidate configurations of the PFC, the LQR and the MPC (each given by
every option studied, so the study does not depend on the code's defaults)
are scored over one matrix of what a robot meets:

- ideal sensing: the paper scenario (3 kg unknown) and the paper's grab;
- quantized encoders (1024 counts) with a noisy (0.01 rad/s), biased
  (0.005 rad/s) gyro, on the paper scenario;
- examples/slip.toml's sensors (encoder odometry, 1024-count encoders, the
  biased noisy gyro) in twmr's slip model, 30 s, friction 2.0, 0.8 and 0.6,
  with the pitch measured and from the raw IMU channels;
- the same with the IMU at friction 0.8 and unknown loads of 0, 2.5 and 5 kg,
  and examples/robot.toml (a lighter body with wheel friction and a 3 kg load
  it does not know) as the file runs it;
- a robot of another geometry with wheel friction, on the paper scenario with
  the friction known to the controller and not, and on slip.toml's sensors;
- the robustness map at up to 30 % model error (ideal sensing; the map of
  docs/comparison.md restricted to those rows);
- commands on slip.toml's sensors on a grippy floor (friction 2.0: steps of
  2 and 10 m, a 10 m/s^2 trapezoid, waypoints) and pushes and sensor faults
  at friction 0.8
  (examples/push_and_drop.toml, examples/faults.toml), on two robots other
  than the reference one;
- the MuJoCo check with encoder odometry and the raw IMU, friction 2.0 and
  0.6, on the reference robot and a heavier one (skipped with --no-mujoco).

A candidate passes when it meets every target (docs/defaults.md lists them);
among those that pass, each kind's default is the one with the smallest
geometric mean of the true-position RMS over the tracking cells.

    python -m studies --write defaults                      # run it, rewrite the page
    python -m studies.defaults --json /tmp/defaults.json    # run it, keep the results
    python -m studies.defaults --from /tmp/defaults.json    # print the tables of a kept run

About an hour on two cores. ``tests/test_defaults.py`` checks that the
code's defaults are the chosen candidates and reruns the done-when cells of
the defaults against the doc.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part
from studies.identification import other_geometry

ROOT = Path(__file__).resolve().parents[1]

KINDS = ("pfc", "lqr", "mpc")
LABEL = {"pfc": "PFC", "lqr": "LQR", "mpc": "MPC"}

# The designs each kind is studied with (the sensing options come on top).
DESIGNS: dict[str, dict[str, dict[str, Any]]] = {
    "pfc": {
        "offset-free, T_CLRT 0.6 s": {"preset": "offset_free"},
        "offset-free, T_CLRT 0.7 s": {"preset": "offset_free", "t_clrt": 0.7},
        "offset-free, T_CLRT 0.8 s": {"preset": "offset_free", "t_clrt": 0.8},
        "no integral action, T_CLRT 0.4 s": {"preset": "ideal"},
    },
    "lqr": {
        "inversion": {"preset": "ideal", "reference": "inversion"},
        "balanced": {"preset": "ideal", "reference": "balanced"},
    },
    "mpc": {"MPC": {"preset": "ideal"}},
}

# The sensing options studied: every one given in every candidate.
EXACT: dict[str, Any] = {
    "slip_speed": math.inf,
    "speed_estimate": "encoders",
    "acceleration_model": "balance",
    "traction_limit": math.inf,
    "slip_traction": math.inf,
    "slip_time_constant": 0.2,
    "acceleration_bias_time_constant": math.inf,
    "attitude_time_constant": 0.5,
    "pitch_rate_time_constant": 0.0,
}
ROBOT: dict[str, Any] = {
    "slip_speed": 0.3,
    "speed_estimate": "fused",
    "acceleration_model": "force",
    "traction_limit": math.inf,
    "slip_traction": 0.5,
    "slip_time_constant": 0.1,
    "acceleration_bias_time_constant": 0.2,
    "attitude_time_constant": 2.0,
    "pitch_rate_time_constant": 0.0,
}
# One option of ROBOT changed at a time, around each kind's best design
# (stage 2 of the study).
ABLATIONS: dict[str, dict[str, Any]] = {
    "no slip detection": {"slip_speed": math.inf},
    "slip_speed 0.5": {"slip_speed": 0.5},
    "encoders' speed": {"speed_estimate": "encoders"},
    "balance model": {"acceleration_model": "balance"},
    "no acceleration bias": {"acceleration_bias_time_constant": math.inf},
    "acceleration bias 0.5 s": {"acceleration_bias_time_constant": 0.5},
    "speed pull 0.2 s": {"slip_time_constant": 0.2},
    "no slip traction": {"slip_traction": math.inf},
    "slip traction 0.3": {"slip_traction": 0.3},
    "traction bound 1.0": {"traction_limit": 1.0},
    "traction bound 0.6": {"traction_limit": 0.6},
    "attitude T 0.5 s": {"attitude_time_constant": 0.5},
    "fused pitch rate 10 ms": {"pitch_rate_time_constant": 0.01},
}


def stage1() -> dict[str, dict[str, dict[str, Any]]]:
    """``{kind: {name: options}}``: every design with the robot's sensing
    and with exact sensing."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for kind, designs in DESIGNS.items():
        c: dict[str, dict[str, Any]] = {}
        for dname, design in designs.items():
            c[f"{dname}, robot sensing"] = {**design, **ROBOT}
            c[f"{dname}, exact sensing"] = {**design, **EXACT}
        out[kind] = c
    return out


def stage2(best: dict[str, str]) -> dict[str, dict[str, dict[str, Any]]]:
    """The ablations around each kind's stage-1 choice ``best[kind]`` (a
    design name with the robot's sensing)."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for kind, name in best.items():
        dname = name.removesuffix(", robot sensing").removesuffix(", exact sensing")
        design = DESIGNS[kind][dname]
        out[kind] = {
            f"{dname}, robot sensing, {aname}": {**design, **ROBOT, **change}
            for aname, change in ABLATIONS.items()
        }
    return out


# Robots other than the reference one.
HEAVY = twmr.RobotParams(
    body_mass=14.0, body_com_height=0.3, wheel_radius=0.12, arm_mass=2.5, load_mass=3.0
)
LIGHT = twmr.RobotParams(
    body_mass=7.0,
    body_com_height=0.22,
    body_inertia=(0.2, 0.2, 0.04),
    arm_joint_height=0.42,
    arm_mass=1.5,
    load_distance=0.32,
    wheel_radius=0.085,
    load_mass=1.5,
)


# A robot of another geometry with wheel and arm friction (the reference
# robot and the two above have none): the identification study's, smaller
# wheels on a narrower tread, other gears and limits, a 6 kg body, a 1 kg
# load.
FRICTION = other_geometry()


def _frictionless(p: twmr.RobotParams) -> twmr.RobotParams:
    """``p`` without its load and without friction: what a controller that
    was not told the friction believes."""
    return p.replace(
        load_mass=0.0,
        wheel_viscous_friction=0.0,
        wheel_coulomb_friction=0.0,
        arm_viscous_friction=0.0,
        arm_coulomb_friction=0.0,
    )


def _slip_file() -> twmr.config.ScenarioFile:
    return twmr.config.load(ROOT / "examples" / "slip.toml")


def slip_scenario(mu: float, imu: bool, duration: float = 30.0, **kw: Any) -> twmr.Scenario:
    """examples/slip.toml's scenario for ``duration`` s at friction ``mu``,
    with its raw IMU or the pitch measured (with the gyro's noise and bias)."""
    sc = _slip_file().scenario
    sc = dataclasses.replace(sc, duration=duration, friction=mu, **kw)
    if not imu:
        sc = dataclasses.replace(sc, imu=None)
    return sc


def _robot_sensing(sc: twmr.Scenario, mu: float) -> twmr.Scenario:
    """``sc`` measured as examples/slip.toml measures, at friction ``mu``."""
    s = _slip_file().scenario
    return dataclasses.replace(
        sc,
        encoder_counts=s.encoder_counts,
        gyro_noise=s.gyro_noise,
        gyro_bias=s.gyro_bias,
        odometry=True,
        imu=s.imu,
        friction=mu,
        slip_velocity=s.slip_velocity,
        physics_dt=s.physics_dt,
    )


def _commands() -> dict[str, tuple[Any, float]]:
    rng = np.random.default_rng(2)
    d = np.concatenate([[0.0], np.cumsum(rng.uniform(-2.0, 2.0, 5))])
    way = twmr.Samples(
        t=tuple((1.0 + np.arange(6.0)).tolist()), d=tuple(d.tolist()), interpolation="pchip"
    )
    return {
        "step 2 m": (twmr.Step(start=1.0, distance=2.0), 25.0),
        "step 10 m": (twmr.Step(start=1.0, distance=10.0), 30.0),
        "trapezoid 10 m/s^2": (
            twmr.Trapezoid(start=1.0, accel=10.0, t_accel=1.0, t_cruise=1.0),
            25.0,
        ),
        "waypoints": (way, 25.0),
    }


@dataclasses.dataclass(frozen=True)
class Cell:
    """One scenario of the matrix: its group, name and how it is run."""

    group: str
    name: str
    scenario: twmr.Scenario
    model: twmr.RobotParams
    mujoco: bool = False
    # The command's final position, for cells scored by their final error.
    final_target: float | None = None


def cells(mujoco: bool = True) -> list[Cell]:
    """The matrix (module docs), without the robustness map."""
    out: list[Cell] = []

    def add(group: str, name: str, sc: twmr.Scenario, model: Any = None, **kw: Any) -> None:
        m = sc.params.replace(load_mass=0.0) if model is None else model
        out.append(Cell(group, name, sc, m, **kw))

    add("ideal", "paper", twmr.presets.paper())
    grab = twmr.config.load(ROOT / "examples" / "paper_grab.toml")
    add("ideal", "paper_grab", grab.scenario, grab.model)
    noisy = twmr.presets.paper().replace(encoder_counts=1024, gyro_noise=0.01, gyro_bias=0.005)
    add("noisy", "paper, 1024 counts, gyro 0.01 rad/s, bias 0.005 rad/s", noisy)
    for imu in (False, True):
        for mu in (2.0, 0.8, 0.6):
            add(
                "slip",
                f"mu {mu:g}, {'raw IMU' if imu else 'pitch measured'}",
                slip_scenario(mu, imu),
            )
    paper = twmr.presets.paper().replace(params=FRICTION)
    add("friction", "paper, friction known", paper)
    add("friction", "paper, friction unknown", paper, _frictionless(FRICTION))
    sc = slip_scenario(0.8, True).replace(params=FRICTION)
    add("friction", "slip.toml, mu 0.8, raw IMU, friction unknown", sc, _frictionless(FRICTION))
    for load in (0.0, 2.5, 5.0):
        sc = slip_scenario(0.8, True)
        add(
            "load",
            f"{load:g} kg unknown, mu 0.8, raw IMU",
            sc.replace(params=sc.params.replace(load_mass=load)),
        )
    # examples/robot.toml: a lighter body with wheel friction balancing a
    # 3 kg load it does not know at a lean of 0.4 rad, on the paper
    # scenario as the file runs it (on slip.toml's sensors: a limit of its
    # own, docs/defaults.md "Limits").
    rt = twmr.config.load(ROOT / "examples" / "robot.toml")
    add("load", "robot.toml, 3 kg unknown", rt.scenario, rt.model)
    for rname, robot in (("heavy", HEAVY), ("light", LIGHT)):
        for cname, (cmd, duration) in _commands().items():
            # On a grippy floor (friction 2.0): shaping assumes 1.0, but the
            # transient force of a balancing robot exceeds that traction on
            # the light robot's 10 m step (docs/defaults.md, "Limits").
            sc = _robot_sensing(twmr.Scenario(command=cmd, params=robot, duration=duration), 2.0)
            if robot is HEAVY:
                # The heavy robot's contact at friction 2.0 is stiffer than
                # slip.toml's 50 us can follow (lambda dt 1.7, over RK4's
                # limit of 1: twmr_core::slip::SlipPlant::max_stiff_step).
                sc = sc.replace(physics_dt=sc.physics_dt / 2)
            end = cmd.distance if isinstance(cmd, twmr.Step) else None
            if isinstance(cmd, twmr.Trapezoid):
                end = cmd.accel * cmd.t_accel * (cmd.t_accel + cmd.t_cruise)
            if isinstance(cmd, twmr.Samples):
                end = cmd.d[-1]
            add("commands", f"{rname}: {cname}", sc, final_target=end)
        for fname in ("push_and_drop", "faults"):
            f = twmr.config.load(ROOT / "examples" / f"{fname}.toml")
            load = f.scenario.params.load_mass
            sc = _robot_sensing(f.scenario.replace(params=robot.replace(load_mass=load)), 0.8)
            add("events", f"{rname}: {fname}.toml", sc)
    if mujoco:
        for rname, robot in (("reference", twmr.RobotParams()), ("heavy", HEAVY)):
            for mu in (2.0, 0.6):
                sc = slip_scenario(mu, True).replace(params=robot)
                add("mujoco", f"{rname}, mu {mu:g}, raw IMU", sc, mujoco=True)
    return out


def _metrics(t: np.ndarray, x: np.ndarray, sc: twmr.Scenario, tau: np.ndarray) -> dict[str, Any]:
    """True-position RMS and final error against the command as given,
    fall time, saturation (wheel torque at its limit) and the torque noise:
    the RMS of the right wheel's torque change from tick to tick (N m)."""
    ref = np.asarray(sc.command.position(t), dtype=float)
    e = x[:, 0] - ref
    fell = np.flatnonzero(np.abs(x[:, 2]) > sc.fall_angle)
    lim = sc.params.wheel_torque_limit
    sat = np.mean(np.max(np.abs(tau[:, :2]), axis=1) >= lim * (1 - 1e-9))
    dtau = np.diff(tau[:, 0])
    return {
        "rms": float(np.sqrt(np.mean(e * e))),
        "final": float(abs(e[-1])),
        "fall": float(t[fell[0]]) if len(fell) else None,
        "sat": float(sat),
        "dtau": float(np.sqrt(np.mean(dtau * dtau))) if len(dtau) else 0.0,
    }


def run_cell(kind: str, options: dict[str, Any], cell: Cell) -> dict[str, Any]:
    """The metrics of one candidate on one cell."""
    c = twmr.kinds.get(kind).cls(cell.model, **options)
    if cell.mujoco:
        from twmr import mujoco_check as mc

        r = mc.run_closed_loop(cell.scenario, c, odometry=True, stop_on_fall=True)
        m = _metrics(np.asarray(r.t), np.asarray(r.state), cell.scenario, np.asarray(r.tau))
    else:
        res = twmr.simulate(cell.scenario, c)
        m = _metrics(np.asarray(res.t), np.asarray(res.state), cell.scenario, np.asarray(res.tau))
        if res.fallen:
            m["fall"] = float(res.fall_time)
    if cell.final_target is not None:
        m["final"] = (
            float(abs(cell.final_target - res.state[-1, 0])) if not cell.mujoco else m["final"]
        )
    return m


def map_cases() -> list[tuple[twmr.Scenario, twmr.RobotParams]]:
    """The robustness map's cases up to 30 % model error (docs/comparison.md)."""
    from studies import comparison as cs

    return [(sc, m) for i, _, _, sc, m in cs.robustness_cases() if cs.ERRORS[i] <= 0.3 + 1e-9]


def run_map_case(kind: str, options: dict[str, Any], sc: twmr.Scenario, model: Any) -> bool:
    r = twmr.simulate(sc, twmr.kinds.get(kind).cls(model, **options))
    return (not r.fallen) and r.metrics()["final_position_error"] <= 0.05


def _job(a: tuple[Any, ...]) -> Any:
    if a[0] == "cell":
        return run_cell(a[1], a[2], a[3])
    return run_map_case(a[1], a[2], a[3], a[4])


def run_candidates(
    cands: dict[str, dict[str, dict[str, Any]]], mujoco: bool, jobs: int
) -> dict[str, Any]:
    """Every candidate over the matrix: ``{kind: {candidate: {"options",
    "cells": {group/name: metrics}, "map": fraction}}}``."""
    cs = cells(mujoco)
    mc = map_cases()
    work: list[tuple[Any, ...]] = []
    keys: list[tuple[str, str, str]] = []
    for kind, cc in cands.items():
        for name, opts in cc.items():
            for cell in cs:
                work.append(("cell", kind, opts, cell))
                keys.append((kind, name, f"{cell.group}/{cell.name}"))
            for sc, m in mc:
                work.append(("map", kind, opts, sc, m))
                keys.append((kind, name, "map"))
    with ProcessPoolExecutor(jobs) as ex:
        results = list(ex.map(_job, work, chunksize=4))
    out: dict[str, Any] = {
        kind: {name: {"options": opts, "cells": {}, "map": []} for name, opts in cc.items()}
        for kind, cc in cands.items()
    }
    for (kind, name, key), r in zip(keys, results, strict=True):
        if key == "map":
            out[kind][name]["map"].append(bool(r))
        else:
            out[kind][name]["cells"][key] = r
    for cc in out.values():
        for c in cc.values():
            c["map"] = float(np.mean(c["map"]))
    return out


def run(mujoco: bool, jobs: int) -> dict[str, Any]:
    """Both stages: the designs, then the ablations around each kind's
    best; the results of every candidate of both."""
    first = run_candidates(stage1(), mujoco, jobs)
    second = run_candidates(stage2(chosen(first)), mujoco, jobs)
    return {k: {**first[k], **second[k]} for k in first}


# The targets (docs/defaults.md): (what, test on the cells of a group).
TARGETS: dict[str, str] = {
    "no fall": "no cell falls",
    "ideal": "paper RMS <= 0.02 m, paper_grab RMS <= 0.05 m (the PFC)",
    "noisy": "RMS <= 0.025 m, saturated <= 5 % of ticks",
    "slip": "RMS <= 0.03 m, saturated <= 5 %",
    "load": "RMS <= 0.03 m, saturated <= 5 %",
    "commands": "final error <= 0.05 m",
    "events": "final error <= 0.05 m",
    "friction": "RMS <= 0.03 m, saturated <= 5 %",
    "mujoco": "RMS and final error <= 0.03 m",
    "map": ">= 99 % of the cases up to 30 % model error",
}


def misses(kind: str, c: dict[str, Any]) -> list[str]:
    """The targets candidate ``c`` misses."""
    out: list[str] = []
    cells_ = c["cells"]
    if any(m["fall"] is not None for m in cells_.values()):
        out.append("no fall")

    def group(g: str) -> list[dict[str, Any]]:
        return [m for k, m in cells_.items() if k.startswith(g + "/")]

    paper = cells_["ideal/paper"]
    grab = cells_["ideal/paper_grab"]
    if kind == "pfc" and (paper["rms"] > 0.02 or grab["rms"] > 0.05):
        out.append("ideal")
    for g, rms in (("noisy", 0.025), ("slip", 0.03), ("load", 0.03), ("friction", 0.03)):
        if any(m["rms"] > rms or m["sat"] > 0.05 for m in group(g)):
            out.append(g)
    for g in ("commands", "events"):
        if any(m["final"] > 0.05 for m in group(g)):
            out.append(g)
    if any(m["rms"] > 0.03 or m["final"] > 0.03 for m in group("mujoco")):
        out.append("mujoco")
    if c["map"] < 0.99:
        out.append("map")
    return out


def _gm(v: list[float]) -> float:
    return float(np.exp(np.mean(np.log(np.maximum(v, 1e-9)))))


def score(c: dict[str, Any]) -> float:
    """The geometric mean of the true-position RMS over the tracking cells
    (every cell but the commands and events, which are scored by their
    final error); a fall counts as 1 m."""
    return _gm(
        [
            1.0 if m["fall"] is not None else m["rms"]
            for k, m in c["cells"].items()
            if not k.startswith(("commands/", "events/"))
        ]
    )


ROBOT_GROUPS = ("noisy/", "slip/", "load/", "friction/", "mujoco/")


def noise(c: dict[str, Any]) -> float:
    """The torque noise on what a robot measures: the geometric mean of the
    tick-to-tick torque change (N m) over the noisy, slip, load and MuJoCo
    cells; a fall counts as 1 N m."""
    return _gm(
        [
            1.0 if m["fall"] is not None else m["dtau"]
            for k, m in c["cells"].items()
            if k.startswith(ROBOT_GROUPS)
        ]
    )


def chosen(results: dict[str, Any]) -> dict[str, str]:
    """Each kind's default: among the candidates that meet every target,
    the smoothest (the least torque noise), then the smallest score."""
    out = {}
    for kind, cc in results.items():
        passing = [n for n, c in cc.items() if not misses(kind, c)]
        if not passing:
            raise SystemExit(f"no {kind} candidate meets every target")
        out[kind] = min(passing, key=lambda n: (round(noise(cc[n]), 4), score(cc[n])))
    return out


def _fmt(m: dict[str, Any]) -> str:
    if m["fall"] is not None:
        return f"fell at {m['fall']:.2f} s"
    return f"{m['rms']:.4f}"


def candidates_table(results: dict[str, Any]) -> str:
    """One row per candidate: score, worst cell per group, targets missed."""
    pick = chosen(results)
    groups = ["ideal", "noisy", "slip", "load", "friction", "commands", "events", "mujoco"]
    head = ["kind", "candidate", "torque noise (N m)", "score (m)"]
    head += [f"worst {g}" for g in groups] + ["map <= 30 %", "misses"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for kind, cc in results.items():
        for name, c in sorted(cc.items(), key=lambda kv: (len(misses(kind, kv[1])), noise(kv[1]))):
            cells_ = c["cells"]
            worst = []
            for g in groups:
                ms = [m for k, m in cells_.items() if k.startswith(g + "/")]
                if not ms:
                    worst.append("-")
                    continue
                key = "final" if g in ("commands", "events") else "rms"
                falls = [m for m in ms if m["fall"] is not None]
                if falls:
                    worst.append(f"{len(falls)} fell")
                else:
                    worst.append(f"{max(m[key] for m in ms):.4f}")
            miss = ", ".join(misses(kind, c)) or "none"
            mark = " **(default)**" if pick[kind] == name else ""
            rows.append(
                f"| {LABEL[kind]} | {name}{mark} | {noise(c):.4f} | {score(c):.4f} | "
                + " | ".join(worst)
                + f" | {100 * c['map']:.0f} % | {miss} |"
            )
    return "\n".join(rows) + "\n"


def format_cell(m: dict[str, Any]) -> str:
    """A cell of :func:`defaults_table`: RMS / final (m), saturated, torque
    noise (N m), or the fall time."""
    if m["fall"] is not None:
        return f"fell at {m['fall']:.2f} s"
    return f"{m['rms']:.4f} / {m['final']:.4f}, {100 * m['sat']:.1f} %, {m['dtau']:.4f}"


def defaults_table(results: dict[str, Any]) -> str:
    """Every cell of each kind's chosen default: RMS / final (m), saturated
    fraction and torque noise (N m)."""
    pick = chosen(results)
    kinds = list(results)
    head = ["cell"] + [f"{LABEL[k]}: RMS / final (m), saturated, torque noise (N m)" for k in kinds]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    names = list(next(iter(results.values()))[pick[kinds[0]]]["cells"])
    for key in names:
        row = [key] + [format_cell(results[k][pick[k]]["cells"][key]) for k in kinds]
        rows.append("| " + " | ".join(row) + " |")
    row = ["robustness map, <= 30 % model error"]
    row += [f"{100 * results[k][pick[k]]['map']:.0f} %" for k in kinds]
    rows.append("| " + " | ".join(row) + " |")
    return "\n".join(rows) + "\n"


def chosen_options(results: dict[str, Any]) -> str:
    pick = chosen(results)
    lines = []
    for k, name in pick.items():
        opts = results[k][name]["options"]
        lines.append(f"- {LABEL[k]}: {name}: `{json.dumps(opts)}`")
    return "\n".join(lines) + "\n"


def tables(results: dict[str, Any]) -> dict[str, str]:
    """The page's generated texts of a run's results."""
    return {
        "chosen": chosen_options(results),
        "candidates": candidates_table(results),
        "cells": defaults_table(results),
    }


# The light robot's 10 m step at the traction limit: the defaults and a few
# one-option variants of theirs, on floors of friction 1.0, 1.5 and 2.0.
LIMIT_VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "slip_time_constant 0.2 s": {"slip_time_constant": 0.2},
    "slip_time_constant 0.15 s": {"slip_time_constant": 0.15},
    "slip_traction 0.5 (the LQR's and the MPC's)": {"slip_traction": 0.5},
    "slip_traction 0.7": {"slip_traction": 0.7},
    "shaping_friction 0.6": {"shaping_friction": 0.6},
    "shaping_force_fraction 0.05": {"shaping_force_fraction": 0.05},
    "shaping_max_accel 1 m/s^2": {"shaping_max_accel": 1.0},
}
LIMIT_FRICTIONS = (0.8, 1.0, 1.5, 2.0)


def limits_table() -> str:
    """The PFC on the light robot's 10 m step (slip.toml's sensors) per
    floor friction and variant of the defaults: RMS / final error, or the
    fall."""
    cmd, duration = _commands()["step 10 m"]
    head = "| PFC | " + " | ".join(f"friction {mu:g}" for mu in LIMIT_FRICTIONS) + " |"
    rows = [head, "|" + "---|" * (1 + len(LIMIT_FRICTIONS))]
    for name, change in LIMIT_VARIANTS.items():
        cells_ = []
        for mu in LIMIT_FRICTIONS:
            sc = _robot_sensing(twmr.Scenario(command=cmd, params=LIGHT, duration=duration), mu)
            r = twmr.simulate(sc, twmr.PfcController(LIGHT.replace(load_mass=0.0), **change))
            if r.fallen:
                cells_.append(f"fell at {r.fall_time:.2f} s")
            else:
                cells_.append(f"final {abs(cmd.distance - r.state[-1, 0]):.4f} m")
        rows.append(f"| {name} | " + " | ".join(cells_) + " |")
    return "\n".join(rows) + "\n"


ROBOT_TOML_FRICTIONS = (0.6, 0.8, 1.0, 2.0)
ROBOT_TOML_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "PFC (default)": ("pfc", {}),
    "PFC, T_CLRT 0.8 s": ("pfc", {"t_clrt": 0.8}),
    "PFC, no traction bound while slipping": ("pfc", {"slip_traction": math.inf}),
    "LQR (default)": ("lqr", {}),
    "MPC (default)": ("mpc", {}),
}


def robot_toml_table() -> str:
    """examples/robot.toml's robot (3 kg unknown, leaning 0.4 rad at rest)
    on the paper scenario with slip.toml's sensors, per floor friction:
    RMS / final error, or the fall."""
    rt = twmr.config.load(ROOT / "examples" / "robot.toml")
    head = "| controller | " + " | ".join(f"friction {mu:g}" for mu in ROBOT_TOML_FRICTIONS)
    rows = [head + " |", "|" + "---|" * (1 + len(ROBOT_TOML_FRICTIONS))]
    for name, (kind, change) in ROBOT_TOML_VARIANTS.items():
        cells_ = []
        for mu in ROBOT_TOML_FRICTIONS:
            sc = _robot_sensing(rt.scenario, mu)
            r = twmr.simulate(sc, twmr.kinds.get(kind).cls(rt.model, **change))
            if r.fallen:
                cells_.append(f"fell at {r.fall_time:.2f} s")
            else:
                m = r.metrics()
                cells_.append(f"{m['rms_position_error']:.4f} / {m['final_position_error']:.4f}")
        rows.append(f"| {name} | " + " | ".join(cells_) + " |")
    return "\n".join(rows) + "\n"


PARTS = (
    Part(
        "robot-toml",
        lambda _figures: {"robot-toml": robot_toml_table().rstrip("\n")},
        ("robot-toml",),
        seconds=30,
        about="examples/robot.toml's robot on slip.toml's sensors per friction",
    ),
    Part(
        "limits",
        lambda _figures: {"limits": limits_table().rstrip("\n")},
        ("limits",),
        seconds=60,
        about="the light robot's 10 m step at the traction limit",
    ),
    Part(
        "run",
        lambda _figures: {k: v.rstrip("\n") for k, v in tables(run(True, 2)).items()},
        ("chosen", "candidates", "cells"),
        seconds=3600,
        needs=("mujoco",),
        about="every candidate of every kind over the matrix, both stages",
    ),
)


def _plain(o: Any) -> Any:
    if isinstance(o, float) and math.isinf(o):
        return "inf"
    return o


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--from", dest="source", help="read the results from here instead of running")
    ap.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo cells")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    if args.source:
        results = json.loads(Path(args.source).read_text(), parse_constant=float)
        for cc in results.values():
            for c in cc.values():
                c["options"] = {k: (math.inf if v == "inf" else v) for k, v in c["options"].items()}
    else:
        results = run(not args.no_mujoco, args.jobs)
    if args.json:
        plain = {
            k: {
                n: {**c, "options": {o: _plain(v) for o, v in c["options"].items()}}
                for n, c in cc.items()
            }
            for k, cc in results.items()
        }
        Path(args.json).write_text(json.dumps(plain, indent=1))
    for name, text in tables(results).items():
        print(f"<!--gen:defaults.{name}-->\n{text}<!--/gen-->\n")


if __name__ == "__main__":
    main()
