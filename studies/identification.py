"""The figures of docs/identification.md, from a fresh run.

    python -m studies --write identification     # rewrite every table (--check: compare)
    python -m studies --write identification.default identification.study

(about a minute; MuJoCo's parts, ``mujoco`` and ``radius``, need
``pip install ".[mujoco]"`` and are skipped, their tables kept, without
it.) Every log is 30 s of the shipped identification experiment
(``twmr.presets.excitation``: the multi-sine with 1024-count encoders and
0.01 rad/s gyro noise, balanced by
``twmr.identification.excitation_controller``). The parts, each a
``<!--gen:identification.NAME-->`` table of the page:

- ``default``: a robot of another geometry (wheels, tread, gears, lengths,
  masses: :func:`other_geometry`), balanced by a PFC that believes the
  reference robot's inertias with that robot's kinematics, and identified
  with the **default prior** (``twmr identify LOG``): the base parameters,
  the accelerations against the true robot's, the identified robot as a
  scenario's ``[robot]`` and ``[model]`` file and in ``twmr design``.
- ``robots``: the default prior on five robots.
- ``study``: the reference robot (3 kg load) and another robot
  (:func:`other_robot`) with a prior 20 % off that says so: the base
  parameters, the accelerations, a PFC designed from the identified robot
  on the paper scenario, the filter window, other noise seeds, the replay.
- ``experiment``: the shipped experiment (the default PFC) against a PFC
  on the encoders' speed (``preset="ideal"``): the saturation, each
  parameter group's condition number from a simulation of the prior
  (before recording) and on the log, whether identify warns.
- ``implausible``: robots whose least-squares estimate, mapped onto a robot
  one field per base parameter, is no rigid body.
- ``mujoco``, ``radius``: logs made by MuJoCo (its rigid bodies and soft
  contacts, not twmr's equations), identified with the default prior; the
  effective wheel radius calibrated from them against the contact's
  rolling radius.
- ``bench``: measured by ``scripts/bench_identify.py --write`` (timings of
  this machine), never rerun here.

``tests/test_identification.py`` checks the tables of the doc against a
fresh run within their uncertainty.
"""

from __future__ import annotations

import math
import re
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part
from twmr import identification as idn

FRICTION = ("b_w", "c_w", "b_a", "c_a")

INERTIAL = (
    "wheel_mass",
    "wheel_spin_inertia",
    "wheel_diametral_inertia",
    "body_mass",
    "body_com_height",
    "body_inertia",
    "arm_mass",
    "arm_com_length",
    "arm_inertia",
)


def reference_robot() -> twmr.RobotParams:
    """The reference robot with the paper's 3 kg load."""
    return twmr.RobotParams()


def other_robot() -> twmr.RobotParams:
    """A robot other than the reference one: lighter body, different arm and
    load, rotor inertias and friction at the wheels and the arm (the
    reference robot's wheels, tread and gears)."""
    return twmr.RobotParams(
        body_mass=8.0,
        body_com_height=0.22,
        body_inertia=(0.25, 0.22, 0.06),
        arm_mass=1.5,
        arm_inertia=(0.022, 0.02, 0.003),
        load_mass=2.0,
        load_distance=0.35,
        wheel_rotor_inertia=2e-5,
        arm_rotor_inertia=1e-5,
        wheel_viscous_friction=0.05,
        wheel_coulomb_friction=0.03,
        arm_viscous_friction=0.05,
        arm_coulomb_friction=0.02,
    )


def other_geometry() -> twmr.RobotParams:
    """A robot of another geometry: smaller wheels (75 mm) on a narrower
    tread, other gear ratios and torque limits, a 6 kg body with a lower
    centre of gravity, a shorter arm, a 1 kg load, rotor inertias and
    friction; nothing of it the reference robot's."""
    return twmr.RobotParams(
        wheel_radius=0.075,
        tread=0.32,
        wheel_mass=0.6,
        wheel_spin_inertia=0.0015,
        wheel_diametral_inertia=0.0009,
        body_mass=6.0,
        body_com_height=0.16,
        body_inertia=(0.12, 0.10, 0.04),
        arm_joint_height=0.38,
        arm_mass=1.2,
        arm_com_length=0.14,
        arm_inertia=(0.012, 0.011, 0.0015),
        load_mass=1.0,
        load_distance=0.3,
        wheel_gear_ratio=15.0,
        arm_gear_ratio=30.0,
        wheel_rotor_inertia=3e-5,
        arm_rotor_inertia=1e-5,
        wheel_torque_limit=1.2,
        arm_torque_limit=1.0,
        wheel_viscous_friction=0.04,
        wheel_coulomb_friction=0.02,
        arm_viscous_friction=0.03,
        arm_coulomb_friction=0.015,
    )


def more_robots() -> dict[str, twmr.RobotParams]:
    """Two further robots with friction: the reference robot with rotor
    inertias and friction, and a heavier, taller body."""
    return {
        "reference + friction": twmr.RobotParams(
            wheel_viscous_friction=0.03,
            wheel_coulomb_friction=0.05,
            arm_viscous_friction=0.02,
            arm_coulomb_friction=0.04,
            wheel_rotor_inertia=1e-5,
            arm_rotor_inertia=2e-5,
        ),
        "heavy (14 kg body)": twmr.RobotParams(
            body_mass=14.0,
            body_com_height=0.3,
            body_inertia=(0.5, 0.45, 0.12),
            load_mass=1.0,
            wheel_viscous_friction=0.08,
            wheel_coulomb_friction=0.02,
            arm_viscous_friction=0.03,
            arm_coulomb_friction=0.03,
            wheel_rotor_inertia=3e-5,
            arm_rotor_inertia=1e-5,
        ),
    }


def prior_of(true: twmr.RobotParams, error: float = 0.2) -> twmr.RobotParams:
    """A prior robot: the true geometry, every inertial field times
    ``1 + error``, no load, no rotor inertia, no friction."""
    changes: dict[str, Any] = {}
    for name in INERTIAL:
        v = getattr(true, name)
        changes[name] = (
            tuple(x * (1 + error) for x in v) if isinstance(v, tuple) else v * (1 + error)
        )
    return true.replace(
        **changes,
        load_mass=0.0,
        wheel_rotor_inertia=0.0,
        arm_rotor_inertia=0.0,
        wheel_viscous_friction=0.0,
        wheel_coulomb_friction=0.0,
        arm_viscous_friction=0.0,
        arm_coulomb_friction=0.0,
    )


def stated_prior(true: twmr.RobotParams, error: float = 0.2) -> idn.Prior:
    """:func:`prior_of` as a Prior that says how far off it is."""
    return idn.Prior(robot=prior_of(true, error), default_uncertainty=error)


def default_model(true: twmr.RobotParams) -> twmr.RobotParams:
    """What a user without a CAD model gives the controller: the reference
    robot's masses and inertias (no load) with the robot's own kinematics
    and limits (wheel radius, tread, gear ratios, torque limits)."""
    return twmr.RobotParams(
        load_mass=0.0, **{k: getattr(true, k) for k in idn.GEOMETRY if k != "gravity"}
    )


def random_states(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """States and torques of the operating range: pitch -0.6 to 0.3 rad, the
    arm within 0.1 rad of horizontal (the arm loop (47) holds it there),
    speed +-1.5 m/s, yaw rate +-2 rad/s, pitch and arm rates +-1 rad/s,
    torques within the limits of the reference robot."""
    rng = np.random.default_rng(seed)
    tp = rng.uniform(-0.6, 0.3, n)
    ta = np.pi / 2 - tp + rng.uniform(-0.1, 0.1, n)
    x = np.column_stack(
        [
            rng.uniform(-1, 1, n),
            rng.uniform(-1, 1, n),
            tp,
            ta,
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-2, 2, n),
            rng.uniform(-1, 1, n),
            rng.uniform(-1, 1, n),
        ]
    )
    tau = np.column_stack(
        [rng.uniform(-1.25, 1.25, n), rng.uniform(-1.25, 1.25, n), rng.uniform(-2, 2, n)]
    )
    return x, tau


def acceleration_error(true: twmr.RobotParams, ident: twmr.RobotParams, n: int = 1000) -> dict:
    """Relative error of each acceleration (d, yaw, pitch, arm) and of their
    vector, identified against true, at ``n`` random states: medians, and the
    vector's 90th and 95th percentiles."""
    x, tau = random_states(n)
    pt, pi = twmr.Plant(true), twmr.Plant(ident)
    a_t = np.array([pt.dynamics(xi, ti)[4:] for xi, ti in zip(x, tau, strict=True)])
    a_i = np.array([pi.dynamics(xi, ti)[4:] for xi, ti in zip(x, tau, strict=True)])
    rel = np.abs(a_i - a_t) / np.abs(a_t)
    vec = np.linalg.norm(a_i - a_t, axis=1) / np.linalg.norm(a_t, axis=1)
    return {
        "median_d": float(np.median(rel[:, 0])),
        "median_yaw": float(np.median(rel[:, 1])),
        "median_pitch": float(np.median(rel[:, 2])),
        "median_arm": float(np.median(rel[:, 3])),
        "median_vector": float(np.median(vec)),
        "p90_vector": float(np.percentile(vec, 90)),
        "p95_vector": float(np.percentile(vec, 95)),
    }


SEED = 1

# The PFC designed for an identified robot: recommend_design's design is for a
# PFC without integral action (its offset_free=False), and the paper scenario
# measures exactly (no sensor model), so the design runs over the preset of
# exact measurements without integral action. (Over the robot-ready defaults
# the robot of other geometry falls on the paper's trapezoid, with its true
# robot as the model too: the slip detection raises wheel_slip on the rolling
# robot near 6 m/s.)
EXACT: dict[str, Any] = {"preset": "ideal"}
"""The noise seed of the logs (the encoders' quantization is deterministic;
the gyro's noise is seeded)."""


def record(
    true: twmr.RobotParams,
    model: twmr.RobotParams,
    *,
    duration: float = 30.0,
    seed: int | None = None,
) -> Any:
    """The shipped experiment on ``true`` with its PFC believing ``model``
    (noise seed ``seed``, default :data:`SEED`)."""
    sc = twmr.presets.excitation(
        params=true, duration=duration, sensor_seed=SEED if seed is None else seed
    )
    return twmr.simulate(sc, idn.excitation_controller(model))


def quiet_identify(log: Any, **options: Any) -> tuple[idn.Identification, list[str]]:
    """identify, and the warnings it issued."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = twmr.identify(log, **options)
    return ident, [str(w.message) for w in caught]


def plausible(robot: twmr.RobotParams) -> bool:
    """Whether ``robot`` loads without ``allow_implausible``."""
    try:
        twmr.RobotParams(**robot.to_dict())
    except twmr.exceptions.TwmrError:
        return False
    return True


def study(
    true: twmr.RobotParams,
    *,
    prior: idn.Prior | None,
    model: twmr.RobotParams,
    duration: float = 30.0,
    design: bool = True,
    timing_runs: int = 5,
    extras: bool = True,
) -> dict:
    """Everything the doc reports for one robot: ``true`` balanced by the
    experiment's PFC believing ``model``, identified with ``prior``."""
    run = record(true, model, duration=duration)
    log = twmr.log.result_log(run)
    ident, caught = quiet_identify(log, prior=prior)
    times = []
    for _ in range(timing_runs):
        t0 = time.perf_counter()
        quiet_identify(log, prior=prior)
        times.append(time.perf_counter() - t0)
    out: dict[str, Any] = {
        "true_robot": true,
        "run": run,
        "log": log,
        "ident": ident,
        "table": ident.table(true),
        "warnings": caught,
        "accel": acceleration_error(true, ident.robot),
        "time": float(np.median(times)),
        "fallen": run.fallen,
        "max_pitch_deg": float(np.degrees(np.max(np.abs(run.state[:, 2])))),
        "plausible": plausible(ident.robot),
    }
    if design:
        d = twmr.analysis.recommend_design(ident.robot)
        # The paper's command on the logged robot (its own load).
        paper = twmr.presets.paper().replace(params=true)
        res = twmr.simulate(paper, twmr.PfcController(ident.robot, **EXACT, **d["options"]))
        out["design"] = d["options"]
        out["paper"] = res.metrics()
    if not extras:
        return out
    # The filter window's trade: the largest error of the inertial base
    # parameters the log identifies, and the friction errors.
    windows = {}
    for win in (0.1, 0.15, 0.2):
        iw, _ = quiet_identify(log, prior=prior, window=win)
        rows = {row["name"]: row for row in iw.table(true)}
        inertial = [
            abs(row["error"])
            for n, row in rows.items()
            if row["identified"] and n not in FRICTION and math.isfinite(row["error"])
        ]
        windows[win] = {"inertial": max(inertial), **{n: rows[n]["error"] for n in FRICTION}}
    out["windows"] = windows
    # Repeatability: the same experiment with other noise seeds; the largest
    # error of the identified inertial parameters and of the friction (the
    # true value non-zero).
    worst = []
    for seed in (2, 3, 4, 5):
        lg = twmr.log.result_log(record(true, model, duration=duration, seed=seed))
        iw, _ = quiet_identify(lg, prior=prior)
        errs = {
            row["name"]: abs(row["error"])
            for row in iw.table(true)
            if row["identified"] and math.isfinite(row["error"])
        }
        friction = [e for n, e in errs.items() if n in FRICTION]
        worst.append(
            (
                max(e for n, e in errs.items() if n not in FRICTION),
                max(friction) if friction else float("nan"),
            )
        )
    out["seeds"] = worst
    replays = {}
    for c in (idn.excitation_controller(model), twmr.CascadeController(model)):
        sc = twmr.presets.excitation(params=true, duration=6.0)
        r = twmr.simulate(sc, c)
        replays[type(c).__name__] = twmr.replay(twmr.log.result_log(r), c).identical()
    replays["PfcController (30 s log)"] = twmr.replay(
        log, idn.excitation_controller(model)
    ).identical()
    out["replay"] = replays
    return out


def usable(r: dict) -> dict:
    """The identified robot of ``r`` as files: written by ``to_toml``, read
    back strictly, ``twmr design``'s recommendation for it, and the paper
    scenario from a scenario file whose ``[model] file`` is the identified
    robot (with the design's ``[pfc]``), on the identified robot itself
    (``[robot] file``) and on the true robot."""
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "robot.toml").write_text(r["ident"].robot.to_toml(), encoding="utf-8")
        (folder / "true.toml").write_text(r["true_robot"].to_toml(), encoding="utf-8")
        robot = twmr.RobotParams.from_toml(folder / "robot.toml")  # strict
        d = twmr.analysis.recommend_design(robot)
        o = d["options"]
        out["design"] = o
        pfc = (
            f"preset = {EXACT['preset']!r}\n"
            f"n_h = {o['n_h']}\nn_b = {o['n_b']}\nt_clrt = {o['t_clrt']!r}\n"
            f"output_weights = [{', '.join(repr(float(w)) for w in o['output_weights'])}]\n"
            f"b3_scale = {o['b3_scale']!r}\n"
        )
        for plant in ("robot", "true"):
            text = (
                'name = "paper, identified robot"\nduration = 20.0\n'
                '[command]\nkind = "trapezoid"\nstart = 1.0\naccel = 1.5\n'
                "t_accel = 5.0\nt_cruise = 5.0\n"
                f'[robot]\nfile = "{plant}.toml"\n[model]\nfile = "robot.toml"\nload_mass = 0.0\n'
                f"[pfc]\n{pfc}"
            )
            path = folder / f"scenario_{plant}.toml"
            path.write_text(text, encoding="utf-8")
            spec = twmr.load_scenario(path)
            res = twmr.simulate(spec.scenario, spec.make_controller("pfc"))
            out[plant] = res.metrics()
    return out


def per_robot(results: dict[str, dict], section: Callable[[str, dict], list[str]]) -> str:
    """The Markdown of ``section(name, result)`` for every robot of ``results``."""
    lines = [line for name, r in results.items() for line in section(name, r)]
    return "\n".join(lines).rstrip() + "\n"


def percent(err: float, digits: int = 2) -> str:
    """A relative error as a signed percentage, ``-`` when it is not finite."""
    return f"{100 * err:+.{digits}f} %" if math.isfinite(err) else "-"


def combination_rows(r: dict, *, unit: bool) -> list[str]:
    """Table rows of the combinations of weakly identified parameter pairs
    that the log does identify (the one orthogonal to the weak direction)."""
    lines = []
    ident = r["ident"]
    for w in ident.weak_directions:
        big = [i for i in range(len(w)) if abs(w[i]) >= 0.2]
        if len(big) != 2:
            continue
        i, j = big
        ci, cj = (w[j], -w[i]) if w[j] > 0 else (-w[j], w[i])
        tb = idn.base_parameters(r["true_robot"])
        true_c = ci * tb[i] + cj * tb[j]
        got_c = ci * ident.value[i] + cj * ident.value[j]
        names = f"{ci:.3f} {ident.names[i]} {cj:+.3f} {ident.names[j]}"
        u = " kg m^2 |" if unit else ""
        lines.append(
            f"| `{names}` (identified combination) |{u} {true_c:.6g} | "
            f"{got_c:.6g} | - | {100 * (got_c - true_c) / abs(true_c):+.2f} % |"
        )
    return lines


def parameter_rows(r: dict, *, unit: bool = True) -> list[str]:
    """The base-parameter table of one identification."""
    head = "| base parameter | unit | true | identified | std. error | error |"
    lines = [head if unit else head.replace(" unit |", ""), ""]
    lines[1] = "| --- " * (6 if unit else 5) + "|"
    ident = r["ident"]
    zero = {
        "m13c": "wheel_rotor_inertia",
        "b_w": "wheel_viscous_friction",
        "c_w": "wheel_coulomb_friction",
        "b_a": "arm_viscous_friction",
        "c_a": "arm_coulomb_friction",
    }
    for row in r["table"]:
        field = zero.get(row["name"])
        note = f" (`{field}` set to 0)" if field in ident.at_zero else ""
        u = f" {row['unit']} |" if unit else ""
        lines.append(
            f"| `{row['name']}` |{u} {row['true']:.6g} | {row['value']:.6g}{note} | "
            f"{row['stderr']:.2g} | {percent(row['error'])} |"
        )
    return lines + combination_rows(r, unit=unit)


def accel_line(a: dict, what: str = "of the identified robot against the true robot") -> str:
    return (
        f"Accelerations {what} at 1000 random states: median relative error d'' "
        f"{100 * a['median_d']:.3f} %, yaw {100 * a['median_yaw']:.3f} %, pitch "
        f"{100 * a['median_pitch']:.3f} %, arm {100 * a['median_arm']:.3f} %; of the "
        f"acceleration vector {100 * a['median_vector']:.3f} % (90th percentile "
        f"{100 * a['p90_vector']:.3f} %, 95th {100 * a['p95_vector']:.3f} %)."
    )


def section(name: str, r: dict) -> list[str]:
    """The tables of one robot (a result of :func:`study`)."""
    ident = r["ident"]
    lines = [
        f"**{name}** (identified in {r['time'] * 1000:.0f} ms; "
        f"{ident.samples} regression rows, condition number "
        f"{ident.condition_number:.3g}; the robot "
        f"{'fell' if r['fallen'] else 'stayed balanced'}, pitch within "
        f"{r['max_pitch_deg']:.1f} deg)",
        "",
        *parameter_rows(r),
        "",
        accel_line(r["accel"]),
        "",
        "Plausible rigid bodies (loads without `allow_implausible`): "
        + ("yes" if r["plausible"] else "NO")
        + "; warnings: "
        + ("; ".join(r["warnings"]) if r["warnings"] else "none")
        + ".",
    ]
    if "paper" in r:
        m, o = r["paper"], r["design"]
        lines.append("")
        lines.append(
            f"PFC designed from the identified robot (preset {EXACT['preset']}, "
            f"n_h = {o['n_h']}, n_b = {o['n_b']}, "
            f"T_CLRT = {o['t_clrt']:g} s, weights {tuple(o['output_weights'])}, "
            f"b3_scale = {o['b3_scale']:g}), the identified robot as its model, on the "
            f"paper scenario with the true robot (its load): RMS position error "
            f"{m['rms_position_error']:.4f} m, final {m['final_position_error']:.4f} m, "
            f"{'fell' if m['fallen'] else 'no fall'}."
        )
    if "windows" in r:
        lines += ["", "| window | largest inertial error | b_w | c_w | b_a | c_a |"]
        lines.append("| --- | --- | --- | --- | --- | --- |")
        for win, wr in r["windows"].items():
            fr = " | ".join(percent(wr[n], 1) for n in FRICTION)
            lines.append(f"| {win:g} s | {100 * wr['inertial']:.2f} % | {fr} |")
        friction = [f for _, f in r["seeds"] if math.isfinite(f)]
        lines += [
            "",
            "With the noise seeds 2 to 5 instead of 1, the largest inertial error is "
            + ", ".join(f"{100 * v:.2f} %" for v, _ in r["seeds"])
            + (
                "; the largest friction error " + ", ".join(f"{100 * f:.2f} %" for f in friction)
                if friction
                else ""
            )
            + ".",
            "",
            "Replay bit-identical: "
            + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in r["replay"].items())
            + ".",
        ]
    lines.append("")
    return lines


def usable_lines(u: dict) -> list[str]:
    o = u["design"]
    return [
        "The identified robot as files: written by `twmr identify --out robot.toml`, read "
        "back without `allow_implausible`; `twmr design robot.toml` recommends n_h = "
        f"{o['n_h']}, n_b = {o['n_b']}, T_CLRT = {o['t_clrt']:g} s, weights "
        f"{tuple(o['output_weights'])}, b3_scale = {o['b3_scale']:g}. A scenario file with "
        f'that `[pfc]` over `preset = "{EXACT["preset"]}"` and `[model] file = "robot.toml"` '
        "on the paper command: with "
        '`[robot] file = "robot.toml"` RMS position error '
        f"{u['robot']['rms_position_error']:.4f} m, "
        f"{'fell' if u['robot']['fallen'] else 'no fall'}; on the true robot "
        f"{u['true']['rms_position_error']:.4f} m, "
        f"{'fell' if u['true']['fallen'] else 'no fall'}.",
        "",
    ]


def robots_table() -> tuple[str, dict[str, dict]]:
    """The default prior on five robots (each balanced by the experiment's
    PFC believing :func:`default_model`): acceleration errors, the largest
    error of an identified base parameter, warnings, plausibility."""
    robots = {
        "reference (3 kg load)": reference_robot(),
        "other robot": other_robot(),
        "other geometry": other_geometry(),
        **more_robots(),
    }
    lines = [
        "| robot | f_d saturated | acceleration error: median | 90th percentile "
        "| largest errors (std. error) | warnings | plausible |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    out = {}
    for name, true in robots.items():
        run = record(true, default_model(true))
        ident, caught = quiet_identify(twmr.log.result_log(run))
        a = acceleration_error(true, ident.robot)
        tb = idn.base_parameters(true)
        rows = [
            (n, (ident.value[i] - tb[i]) / abs(tb[i]), ident.stderr[i] / abs(tb[i]))
            for i, n in enumerate(ident.names)
            if ident.identified[i] and tb[i] != 0
        ]
        rows.sort(key=lambda x: -abs(x[1]))
        shown = ", ".join(f"`{n}` {100 * e:+.2f} % ({100 * se:.1f} %)" for n, e, se in rows[:3])
        sat = run.metrics()["saturation_fraction"]
        lines.append(
            f"| {name} | {100 * sat:.1f} % | {100 * a['median_vector']:.3f} % "
            f"| {100 * a['p90_vector']:.3f} % | {shown} | {len(caught)} "
            f"| {'yes' if plausible(ident.robot) else 'NO'} |"
        )
        out[name] = {"accel": a, "warnings": caught, "plausible": plausible(ident.robot)}
    return "\n".join(lines) + "\n", out


def experiment_table() -> tuple[str, dict[str, dict]]:
    """The shipped experiment against a PFC on the encoders' speed
    (``preset="ideal"``, which chatters), per robot: the share
    of ticks with f_d at its limit, each group's condition number from a
    simulation of the prior (the robot 20 % off, before recording) and on
    the log of the true robot, and whether identify warns of the log."""
    robots = {
        "reference (3 kg load)": reference_robot(),
        "other robot": other_robot(),
        "other geometry": other_geometry(),
    }
    groups = list(idn.GROUPS)
    lines = [
        "| robot | controller | f_d saturated | groups' condition numbers before recording "
        f"({', '.join(groups)}) | on the log | identify warns |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    out = {}
    for name, true in robots.items():
        model = prior_of(true)
        for label, ctrl in (
            ("preset ideal", twmr.PfcController(model, preset="ideal")),
            ("shipped", idn.excitation_controller(model)),
        ):
            sc = twmr.presets.excitation(params=true, sensor_seed=SEED)
            run = twmr.simulate(sc, ctrl)
            ident, caught = quiet_identify(twmr.log.result_log(run))
            before = idn.experiment_information(
                twmr.presets.excitation(sensor_seed=SEED),
                prior=idn.Prior(robot=model, geometry=frozenset(idn.GEOMETRY)),
                controller=type(ctrl)(model, **ctrl.options),
            )
            sat = run.metrics()["saturation_fraction"]
            lines.append(
                f"| {name} | {label} | {100 * sat:.1f} % | "
                + ", ".join(f"{before.group_condition[g]:.3g}" for g in groups)
                + " | "
                + ", ".join(f"{ident.group_condition[g]:.3g}" for g in groups)
                + f" | {'yes' if caught else 'no'} |"
            )
            out[f"{name}, {label}"] = {
                "saturation": sat,
                "warns": bool(caught),
                "before": before,
                "groups": ident.group_condition,
            }
    return "\n".join(lines) + "\n", out


def implausible_table() -> tuple[str, dict[str, dict]]:
    """Robots whose least-squares estimate, mapped onto a robot one field per
    base parameter (``robot_from_base``: the fields it does not match keep
    the prior's values), is no rigid body; and what identify gives."""
    cases = {
        "other robot, prior 20 % off": (other_robot(), stated_prior(other_robot())),
        "other robot, default prior": (other_robot(), None),
        "other geometry, default prior": (other_geometry(), None),
    }
    lines = [
        "| robot, prior | least squares, one field per base parameter | identify: plausible "
        "| acceleration error: median | 90th percentile |",
        "| --- | --- | --- | --- | --- |",
    ]
    out = {}
    for name, (true, prior) in cases.items():
        run = record(true, prior_of(true))
        log = twmr.log.result_log(run)
        ident, _ = quiet_identify(log, prior=prior)
        pr = idn._as_prior(prior)
        geometry, _ = idn.prior_geometry(pr, log)
        try:
            robot, _ = idn.robot_from_base(
                ident.unconstrained,
                prior=geometry,
                identified=ident.identified,
                weak=ident.weak_directions,
            )
            old = "plausible" if plausible(robot) else _why(robot)
        except twmr.exceptions.TwmrError as e:
            old = f"no robot ({str(e).split(';')[0]})"
        a = acceleration_error(true, ident.robot)
        lines.append(
            f"| {name} | {old} | {'yes' if plausible(ident.robot) else 'NO'} | "
            f"{100 * a['median_vector']:.3f} % | {100 * a['p90_vector']:.3f} % |"
        )
        out[name] = {"old": old, "plausible": plausible(ident.robot), "accel": a}
    return "\n".join(lines) + "\n", out


def _why(robot: twmr.RobotParams) -> str:
    try:
        twmr.RobotParams(**robot.to_dict())
    except twmr.exceptions.TwmrError as e:
        field = re.search(r"`(\w+)`", str(e))
        return f"not a rigid body (`{field.group(1) if field else '?'}`)"
    return "plausible"


# ------------------------------------------------------------------ MuJoCo

SOFT = 0.06
"""A soft tyre: MuJoCo's contact time constant (s) that sinks the axle of
the robot of other geometry by about 3.5 mm."""


def mujoco_log(
    sc: twmr.Scenario,
    controller: Any,
    *,
    timeconst: float = 0.005,
    mocap_noise: float = 5e-4,
    seed: int = 1,
) -> tuple[twmr.Log, np.ndarray, np.ndarray]:
    """``sc`` run in MuJoCo (:class:`twmr.mujoco_check.MujocoRobot`, contact
    time constant ``timeconst``), the controller given what the robot's own
    sensors measure: ``d`` and ``phi_v`` from the wheel hinges' encoder
    counts assuming the nominal wheel radius (odometry), differenced rates,
    the gyro with its noise (the simulator's sensor model,
    :meth:`twmr.sensing.Sensors.read`). The log holds those measurements, the
    torques, and a motion-capture reference ``ref_d`` of the true travel
    (Gaussian noise ``mocap_noise``, m); its sensor description gives the
    nominal geometry. Returns the log, the true states and the wheels'
    angles and rates."""
    from twmr import mujoco_check as mc
    from twmr.sensing import Sensors

    p = sc.params
    x0 = sc.resolved_initial_state()
    ts = float(controller.ts)
    sub = int(round(ts / sc.physics_dt))
    n = int(round(sc.duration / ts))
    robot = mc.MujocoRobot(p, x0, timestep=sc.physics_dt, contact=mc.Contact(timeconst=timeconst))
    meter = Sensors(sc.replace(odometry=True))
    controller.reset(sc.command, x0)
    t_, m_, u_, x_, w_ = [], [], [], [], []
    for k in range(n):
        t = k * ts
        x, w = robot.state(), robot.wheels()
        meas, imu = meter.read(x, w, ts)  # no raw IMU here: imu is None
        u = np.asarray(controller.tick(t, meas, imu), dtype=float)
        t_.append(t)
        m_.append(meas)
        u_.append(u)
        x_.append(x)
        w_.append(w)
        robot.step(u, sub)
    xs, ws = np.array(x_), np.array(w_)
    rng = np.random.default_rng(seed)
    meta = {
        "source": f"MuJoCo, contact time constant {timeconst:g} s",
        "sensor": {
            "encoder_counts": sc.encoder_counts,
            "wheel_radius": p.wheel_radius,
            "tread": p.tread,
            "wheel_gear_ratio": p.wheel_gear_ratio,
            "arm_gear_ratio": p.arm_gear_ratio,
            "gyro_noise": sc.gyro_noise,
            "odometry": True,
        },
        "controller": {"kind": "pfc", "model": controller.model.to_dict()},
        "robot": p.to_dict(),
    }
    log = twmr.Log(
        t=np.array(t_),
        state=np.array(m_),
        tau=np.array(u_),
        extra={"ref_d": xs[:, 0] + mocap_noise * rng.standard_normal(len(xs))},
        meta=meta,
    )
    return log, xs, ws


def rolling_radius(xs: np.ndarray, ws: np.ndarray, rows: np.ndarray) -> float:
    """The contact's rolling radius on ``rows``: the axle's speed over the
    wheels' absolute spin rate (least squares), from MuJoCo's true state."""
    v = xs[rows, 4]
    spin = 0.5 * (ws[rows, 2] + ws[rows, 3]) + xs[rows, 6]
    return float(v @ spin / (spin @ spin))


def mujoco_study(true: twmr.RobotParams, *, timeconst: float = 0.005) -> dict:
    """The shipped experiment in MuJoCo on ``true`` (its PFC believing
    :func:`default_model`), identified with the default prior (the wheel
    radius calibrated from the log's ``ref_d``); the PFC designed from it on
    the paper scenario in MuJoCo."""
    from twmr import mujoco_check as mc

    sc = twmr.presets.excitation(params=true)
    log, xs, _ = mujoco_log(sc, idn.excitation_controller(default_model(true)), timeconst=timeconst)
    ident, caught = quiet_identify(log)
    nominal, _ = quiet_identify(log, wheel_radius=true.wheel_radius)
    d = twmr.analysis.recommend_design(ident.robot)
    paper = twmr.presets.paper().replace(params=true)
    track = mc.tracking(
        mc.run_closed_loop(
            paper,
            twmr.PfcController(ident.robot, **EXACT, **d["options"]),
            contact=mc.Contact(timeconst=timeconst),
        ),
        paper,
    )
    return {
        "true_robot": true,
        "ident": ident,
        "table": ident.table(true),
        "warnings": caught,
        "accel": acceleration_error(true, ident.robot),
        "accel_nominal": acceleration_error(true, nominal.robot),
        "max_pitch_deg": float(np.degrees(np.max(np.abs(xs[:, 2])))),
        "plausible": plausible(ident.robot),
        "paper": track,
        "design": d["options"],
        "timeconst": timeconst,
    }


def mujoco_section(name: str, r: dict) -> list[str]:
    """The MuJoCo section of one robot (a result of :func:`mujoco_study`)."""
    ident = r["ident"]
    calibrated = ident.robot.wheel_radius / r["true_robot"].wheel_radius - 1
    lines = [
        f"**{name}** ({ident.samples} regression rows, condition number "
        f"{ident.condition_number:.3g}; pitch within {r['max_pitch_deg']:.1f} deg; wheel "
        f"radius calibrated {100 * calibrated:+.3f} %)",
        "",
        *parameter_rows(r, unit=False),
        "",
        accel_line(r["accel"], "against the true robot (twmr's plant)")
        + " With the nominal wheel radius instead of the calibrated one: median "
        f"{100 * r['accel_nominal']['median_vector']:.3f} %, 90th percentile "
        f"{100 * r['accel_nominal']['p90_vector']:.3f} %.",
    ]
    m, o = r["paper"], r["design"]
    lines += [
        "",
        "Plausible: "
        + ("yes" if r["plausible"] else "NO")
        + "; warnings: "
        + ("; ".join(r["warnings"]) if r["warnings"] else "none")
        + ". PFC designed from "
        f"this identification (preset {EXACT['preset']}, n_h = {o['n_h']}, n_b = {o['n_b']}, "
        f"T_CLRT = {o['t_clrt']:g} s, "
        f"weights {tuple(o['output_weights'])}) on the paper scenario in MuJoCo: RMS "
        f"position error {m['rms_position_error']:.4f} m, "
        f"{'fell' if m['fallen'] else 'no fall'}.",
        "",
    ]
    return lines


def radius_table(true: twmr.RobotParams | None = None) -> tuple[str, dict[str, dict]]:
    """The effective wheel radius of ``true`` (default :func:`other_geometry`)
    in MuJoCo on a hard and a soft contact: the contact's rolling radius
    (the cruise of a straight run, from MuJoCo's true state), and the radius
    calibrated from that run's end distance (as a tape measures it, to 1 mm)
    and from the excitation log's motion-capture column."""
    true = other_geometry() if true is None else true
    lines = [
        "| contact | static sinkage | rolling radius | from the end distance | error "
        "| from ref_d (excitation log) | error |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    out = {}
    for tc in (0.005, SOFT):
        # The paper's trapezoid at 1 m/s^2 (5 m/s cruise): at its 1.5 m/s^2
        # the robot-ready PFC falls (EXACT's comment).
        straight = twmr.presets.paper().replace(
            params=true,
            encoder_counts=1024,
            gyro_noise=0.01,
            duration=12.0,
            command=twmr.Trapezoid(start=1.0, accel=1.0, t_accel=5.0, t_cruise=5.0),
        )
        ctrl = idn.excitation_controller(default_model(true))
        log, xs, ws = mujoco_log(straight, ctrl, timeconst=tc)
        v = xs[:, 4]
        cruise = np.abs(v - np.median(v[np.abs(v) > 0.5 * np.abs(v).max()])) < 0.01
        r_roll = rolling_radius(xs, ws, cruise)
        sink = true.wheel_radius - float(np.mean(_axle_heights(true, tc)))
        end = round(float(xs[-1, 0] - xs[0, 0]), 3)
        by_end = idn.calibrate_wheel_radius(log, end_distance=end)
        exc, _, _ = mujoco_log(
            twmr.presets.excitation(params=true),
            idn.excitation_controller(default_model(true)),
            timeconst=tc,
        )
        by_ref = idn.calibrate_wheel_radius(exc)
        label = "hard (5 ms)" if tc == 0.005 else f"soft tyre ({1000 * tc:g} ms)"
        lines.append(
            f"| {label} | {1000 * sink:.3f} mm | {1000 * r_roll:.4f} mm "
            f"({100 * (r_roll / true.wheel_radius - 1):+.3f} %) | {1000 * by_end.radius:.4f} mm "
            f"| {100 * (by_end.radius / r_roll - 1):+.3f} % | {1000 * by_ref.radius:.4f} mm "
            f"| {100 * (by_ref.radius / r_roll - 1):+.3f} % |"
        )
        out[label] = {"rolling": r_roll, "end": by_end, "ref": by_ref}
    return "\n".join(lines) + "\n", out


def _axle_heights(true: twmr.RobotParams, timeconst: float) -> np.ndarray:
    """The axle's height above the floor over 1 s at rest (MuJoCo)."""
    from twmr import mujoco_check as mc

    robot = mc.MujocoRobot(true, contact=mc.Contact(timeconst=timeconst))
    x0, tau0 = twmr.Plant(true).equilibrium()
    heights = []
    for _ in range(1000):
        robot.step(tau0, 4)
        heights.append(float(robot.data.qpos[2]))
    return np.array(heights[500:])


# ------------------------------------------------------------------ the doc

DEFAULT_NAME = "Robot of other geometry, default prior"


def study_robots() -> dict[str, twmr.RobotParams]:
    return {
        "Reference robot, 3 kg load, prior 20 % off": reference_robot(),
        "Other robot (8 kg body, 2 kg load, rotor inertia, friction), prior 20 % off": (
            other_robot()
        ),
    }


def default_results(timing_runs: int = 5) -> dict[str, dict]:
    true = other_geometry()
    r = study(true, prior=None, model=default_model(true), timing_runs=timing_runs)
    r["usable"] = usable(r)
    return {DEFAULT_NAME: r}


def default_text(results: dict[str, dict]) -> str:
    return per_robot(results, lambda n, r: section(n, r) + usable_lines(r["usable"]))


def study_results(timing_runs: int = 5) -> dict[str, dict]:
    return {
        name: study(true, prior=stated_prior(true), model=prior_of(true), timing_runs=timing_runs)
        for name, true in study_robots().items()
    }


def study_text(results: dict[str, dict]) -> str:
    return per_robot(results, section)


def mujoco_results() -> dict[str, dict]:
    return {
        "Robot of other geometry in MuJoCo, hard contact (5 ms)": mujoco_study(other_geometry()),
        "Other robot in MuJoCo, hard contact (5 ms)": mujoco_study(other_robot()),
        f"Robot of other geometry in MuJoCo, soft tyre ({1000 * SOFT:g} ms)": mujoco_study(
            other_geometry(), timeconst=SOFT
        ),
    }


def mujoco_text(results: dict[str, dict]) -> str:
    return per_robot(results, mujoco_section)


def _default(_figures: Path | None) -> dict[str, str]:
    return {"default": default_text(default_results()), "robots": robots_table()[0]}


def _mujoco(_figures: Path | None) -> dict[str, str]:
    return {"mujoco": mujoco_text(mujoco_results()), "radius": radius_table()[0]}


def _measured(_figures: Path | None) -> dict[str, str]:
    raise RuntimeError("measured by scripts/bench_identify.py --write, not by python -m studies")


# The time to identify a log is the machine's: not compared.
_TIMING = r"identified in [0-9.]+ ms"
PARTS = (
    Part("default", _default, ("default", "robots"), seconds=40, volatile=_TIMING),
    Part(
        "study",
        lambda _f: {"study": study_text(study_results())},
        ("study",),
        seconds=40,
        volatile=_TIMING,
    ),
    Part(
        "experiment", lambda _f: {"experiment": experiment_table()[0]}, ("experiment",), seconds=20
    ),
    Part(
        "implausible",
        lambda _f: {"implausible": implausible_table()[0]},
        ("implausible",),
        seconds=10,
    ),
    Part("mujoco", _mujoco, ("mujoco", "radius"), seconds=60, needs=("mujoco",)),
    Part("bench", _measured, ("bench",), measured=True, about="scripts/bench_identify.py"),
)
