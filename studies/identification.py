"""The figures of docs/identification.md, from a fresh run.

    python -m studies --write identification   # rewrite the tables (--check: compare)

For the reference robot (with the paper's 3 kg load) and for another robot
(lighter, with rotor inertias and friction): record a 30 s log of the
excitation command (1024-count encoders, 0.01 rad/s gyro noise) with a PFC
that knows only a prior robot (every inertial field off by 20 %, no load, no
friction), identify it, and measure

- the base parameters: true, identified, standard error, error;
- the accelerations of the identified robot against the true robot's at
  random states of the operating range (median relative error);
- the paper scenario on the true robot with a PFC designed from the
  identified robot (``recommend_design``, the identified robot as its model);
- the time to identify the 30 s log (median of 5);
- whether the log replays bit-identically (PFC, cascade, LQR, MPC).

``tests/test_identification.py`` checks the tables of the doc against
:func:`study` on the reference robot.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part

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


def other_robot() -> twmr.RobotParams:
    """A robot other than the reference one: lighter body, different arm and
    load, rotor inertias and friction at the wheels and the arm."""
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


def prior_of(true: twmr.RobotParams, error: float = 0.2) -> twmr.RobotParams:
    """The prior: the true geometry, every inertial field times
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
    """Median relative error of each acceleration (d, yaw, pitch, arm) and of
    their vector, identified against true, at ``n`` random states."""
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
        "p95_vector": float(np.percentile(vec, 95)),
    }


def record(true: twmr.RobotParams, prior: twmr.RobotParams, duration: float = 30.0) -> Any:
    """The excitation run on ``true`` with a PFC that believes ``prior``."""
    sc = twmr.presets.excitation(params=true, duration=duration)
    return twmr.simulate(sc, twmr.PfcController(prior))


def study(
    true: twmr.RobotParams, *, duration: float = 30.0, design: bool = True, timing_runs: int = 5
) -> dict:
    """Everything the doc reports for one robot."""
    prior = prior_of(true)
    run = record(true, prior, duration)
    log = twmr.log.result_log(run)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = twmr.identify(log, prior=prior)
    times = []
    for _ in range(timing_runs):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            twmr.identify(log, prior=prior)
        times.append(time.perf_counter() - t0)
    out: dict[str, Any] = {
        "true_robot": true,
        "run": run,
        "ident": ident,
        "table": ident.table(true),
        "warnings": [str(w.message) for w in caught],
        "accel": acceleration_error(true, ident.robot),
        "time": float(np.median(times)),
        "fallen": run.fallen,
        "max_pitch_deg": float(np.degrees(np.max(np.abs(run.state[:, 2])))),
    }
    if design:
        d = twmr.analysis.recommend_design(ident.robot)
        # The paper's command on the logged robot (its own load).
        paper = twmr.presets.paper().replace(params=true)
        res = twmr.simulate(paper, twmr.PfcController(ident.robot, **d["options"]))
        out["design"] = d["options"]
        out["paper"] = res.metrics()
    # The filter window's trade: the largest error of the inertial base
    # parameters the log identifies, and the friction errors.
    windows = {}
    for win in (0.1, 0.15, 0.2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            iw = twmr.identify(log, prior=prior, window=win)
        rows = {row["name"]: row for row in iw.table(true)}
        inertial = [
            abs(row["error"])
            for n, row in rows.items()
            if row["identified"]
            and n not in FRICTION
            and math.isfinite(row["error"])
            and n not in iw.at_zero
        ]
        windows[win] = {
            "inertial": max(inertial),
            **{n: rows[n]["error"] for n in FRICTION},
        }
    out["windows"] = windows
    # Repeatability: the same experiment with other noise seeds; the
    # largest error of the identified inertial parameters and of the
    # friction (the log's true value non-zero).
    worst = []
    for seed in (2, 3, 4, 5):
        sc = twmr.presets.excitation(params=true, duration=duration, sensor_seed=seed)
        lg = twmr.log.result_log(twmr.simulate(sc, twmr.PfcController(prior)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            iw = twmr.identify(lg, prior=prior)
        errs = {
            row["name"]: abs(row["error"])
            for row in iw.table(true)
            if row["identified"] and row["name"] not in iw.at_zero and math.isfinite(row["error"])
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
    for c in (twmr.PfcController(prior), twmr.CascadeController(prior)):
        sc = twmr.presets.excitation(params=true, duration=6.0)
        r = twmr.simulate(sc, c)
        replays[type(c).__name__] = twmr.replay(twmr.log.result_log(r), c).identical()
    replays["PfcController (30 s log)"] = twmr.replay(log, twmr.PfcController(prior)).identical()
    out["replay"] = replays
    return out


def encoder_log(
    run: Any,
    params: twmr.RobotParams,
    *,
    counts: int = 1024,
    gyro_noise: float = 0.01,
    seed: int = 1,
) -> twmr.Log:
    """A log of a MuJoCo run (true states) as 1024-count encoders and a noisy
    gyro would have measured it: the sensor model of twmr's simulator
    (wheel angles relative to the body and the arm angle quantized to a
    count, velocities differenced from the counts, Gaussian gyro noise)
    applied afterwards. The controller of the run saw the true state."""
    x = run.state
    r, tread = params.wheel_radius, params.tread
    sw = 2 * np.pi / (counts * params.wheel_gear_ratio)
    sa = 2 * np.pi / (counts * params.arm_gear_ratio)
    wr = np.round(((x[:, 0] + 0.5 * tread * x[:, 1]) / r - x[:, 2]) / sw) * sw
    wl = np.round(((x[:, 0] - 0.5 * tread * x[:, 1]) / r - x[:, 2]) / sw) * sw
    m = x.copy()
    m[:, 0] = 0.5 * r * (wr + wl) + r * x[:, 2]
    m[:, 1] = r / tread * (wr - wl)
    m[:, 3] = np.round(x[:, 3] / sa) * sa
    dt = float(np.median(np.diff(run.t)))
    for i, j in ((0, 4), (1, 5), (3, 7)):
        m[1:, j] = np.diff(m[:, i]) / dt
        m[0, j] = 0.0
    m[:, 6] += gyro_noise * np.random.default_rng(seed).standard_normal(len(m))
    return twmr.Log(t=run.t, state=m, tau=run.tau, meta={"robot": params.to_dict()})


def mujoco_study(true: twmr.RobotParams, *, duration: float = 30.0) -> dict:
    """The excitation run in MuJoCo (its contact physics, not twmr's
    equations), identified from its encoder log; and the PFC designed from
    that identification on the paper scenario in MuJoCo."""
    from twmr import mujoco_check as mc

    prior = prior_of(true)
    sc = twmr.presets.excitation(params=true, duration=duration)
    # The controller on the exact state (the run docs/identification.md
    # documents); the log's encoders and gyro are applied to it afterwards.
    run = mc.run_closed_loop(sc, twmr.PfcController(prior), sensors=False)
    log = encoder_log(run, true)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ident = twmr.identify(log, prior=prior)
    d = twmr.analysis.recommend_design(ident.robot)
    paper = twmr.presets.paper().replace(params=true)
    track = mc.tracking(
        mc.run_closed_loop(paper, twmr.PfcController(ident.robot, **d["options"])), paper
    )
    return {
        "true_robot": true,
        "ident": ident,
        "table": ident.table(true),
        "accel": acceleration_error(true, ident.robot),
        "max_pitch_deg": float(np.degrees(np.max(np.abs(run.state[:, 2])))),
        "max_slip": float(np.max(np.abs(run.slip))),
        "paper": track,
        "design": d["options"],
    }


def per_robot(results: dict[str, dict], section: Callable[[str, dict], list[str]]) -> str:
    """The Markdown of ``section(name, result)`` for every robot of ``results``,
    one after the other."""
    lines = [line for name, r in results.items() for line in section(name, r)]
    return "\n".join(lines).rstrip() + "\n"


def percent(err: float, digits: int = 2) -> str:
    """A relative error as a signed percentage, ``-`` when it is not finite."""
    return f"{100 * err:+.{digits}f} %" if math.isfinite(err) else "-"


def mujoco_section(name: str, r: dict) -> list[str]:
    """The MuJoCo section of one robot (a result of :func:`mujoco_study`)."""
    lines = [
        f"**{name}, in MuJoCo** ({r['ident'].samples} regression rows; pitch within "
        f"{r['max_pitch_deg']:.1f} deg, wheel slip up to {r['max_slip']:.3f} m/s)",
        "",
        "| base parameter | true | identified | std. error | error |",
        "| --- | --- | --- | --- | --- |",
    ]
    for row in r["table"]:
        ok = row["identified"] or row["name"] in r["ident"].at_zero
        se = f"{row['stderr']:.2g}" if ok else "prior"
        lines.append(
            f"| `{row['name']}` | {row['true']:.6g} | {row['value']:.6g} | {se} "
            f"| {percent(row['error'])} |"
        )
    lines += combination_rows(r, unit=False)
    a, m, o = r["accel"], r["paper"], r["design"]
    lines.append("")
    lines.append(
        f"Accelerations against the true robot (twmr's plant) at 1000 random states: "
        f"median relative error of the vector {100 * a['median_vector']:.3f} % "
        f"(95th percentile {100 * a['p95_vector']:.3f} %). PFC designed from this "
        f"identification (n_h = {o['n_h']}, n_b = {o['n_b']}, T_CLRT = {o['t_clrt']:g} s, "
        f"weights {tuple(o['output_weights'])}) on the paper scenario in MuJoCo: RMS "
        f"position error {m['rms_position_error']:.4f} m, "
        f"{'fell' if m['fallen'] else 'no fall'}."
    )
    lines.append("")
    return lines


def mujoco_tables(results: dict[str, dict]) -> str:
    """The MuJoCo section's Markdown."""
    return per_robot(results, mujoco_section)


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
        tb = twmr.identification.base_parameters(r["true_robot"])
        true_c = ci * tb[i] + cj * tb[j]
        got_c = ci * ident.value[i] + cj * ident.value[j]
        names = f"{ci:.3f} {ident.names[i]} {cj:+.3f} {ident.names[j]}"
        u = " kg m^2 |" if unit else ""
        lines.append(
            f"| `{names}` (identified combination) |{u} {true_c:.6g} | "
            f"{got_c:.6g} | - | {100 * (got_c - true_c) / abs(true_c):+.2f} % |"
        )
    return lines


def section(name: str, r: dict) -> list[str]:
    """The tables of one robot (a result of :func:`study`)."""
    lines = [
        f"**{name}** (identified in {r['time'] * 1000:.0f} ms; "
        f"{r['ident'].samples} regression rows, condition number "
        f"{r['ident'].condition_number:.3g}; the robot "
        f"{'fell' if r['fallen'] else 'stayed balanced'}, pitch within "
        f"{r['max_pitch_deg']:.1f} deg)",
        "",
        "| base parameter | unit | true | identified | std. error | error |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    zero = set(r["ident"].at_zero)
    for row in r["table"]:
        if row["identified"] or row["name"] in zero:
            se = f"{row['stderr']:.2g}"
            field = twmr.identification.FREE[row["name"]][0]
            note = f" (`{field}` set to 0)" if row["name"] in zero else ""
        else:
            weak = any(
                abs(w[r["ident"].names.index(row["name"])]) > 0 for w in r["ident"].weak_directions
            )
            se = "split from the prior" if weak else "fixed (prior)"
            note = ""
        lines.append(
            f"| `{row['name']}` | {row['unit']} | {row['true']:.6g} | "
            f"{row['value']:.6g}{note} | {se} | {percent(row['error'])} |"
        )
    lines += combination_rows(r, unit=True)
    lines.append("")
    a = r["accel"]
    lines.append(
        f"Accelerations of the identified robot against the true robot at 1000 random "
        f"states: median relative error d'' {100 * a['median_d']:.3f} %, yaw "
        f"{100 * a['median_yaw']:.3f} %, pitch {100 * a['median_pitch']:.3f} %, arm "
        f"{100 * a['median_arm']:.3f} %; of the acceleration vector "
        f"{100 * a['median_vector']:.3f} % (95th percentile {100 * a['p95_vector']:.3f} %)."
    )
    if "paper" in r:
        m, o = r["paper"], r["design"]
        lines.append("")
        lines.append(
            f"PFC designed from the identified robot (n_h = {o['n_h']}, n_b = {o['n_b']}, "
            f"T_CLRT = {o['t_clrt']:g} s, weights {tuple(o['output_weights'])}, "
            f"b3_scale = {o['b3_scale']:g}), the identified robot as its model, on the "
            f"paper scenario with the true robot (its load): RMS position error "
            f"{m['rms_position_error']:.4f} m, final {m['final_position_error']:.4f} m, "
            f"{'fell' if m['fallen'] else 'no fall'}."
        )
    lines.append("")
    lines.append("| window | largest inertial error | b_w | c_w | b_a | c_a |")
    lines.append("| --- | --- | --- | --- | --- | --- |")
    for win, wr in r["windows"].items():
        fr = " | ".join(percent(wr[n], 1) for n in FRICTION)
        lines.append(f"| {win:g} s | {100 * wr['inertial']:.2f} % | {fr} |")
    lines.append("")
    friction = [f for _, f in r["seeds"] if math.isfinite(f)]
    lines.append(
        "With the noise seeds 2 to 5 instead of 1, the largest inertial error is "
        + ", ".join(f"{100 * v:.2f} %" for v, _ in r["seeds"])
        + (
            "; the largest friction error " + ", ".join(f"{100 * f:.2f} %" for f in friction)
            if friction
            else ""
        )
        + "."
    )
    lines.append("")
    lines.append(
        "Replay bit-identical: "
        + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in r["replay"].items())
        + "."
    )
    lines.append("")
    return lines


def tables(results: dict[str, dict]) -> str:
    """The Markdown tables of the doc (between the markers)."""
    return per_robot(results, section)


def more_robots() -> dict[str, twmr.RobotParams]:
    """Two further robots with friction, beyond the doc's two: the reference
    robot with rotor inertias and friction, and a heavier, taller body."""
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


def more_table(seeds: tuple[int, ...] = (1, 2)) -> str:
    """The four largest errors of the identified base parameters of
    :func:`more_robots` (30 s excitation logs, the 20 %-off prior), with the
    default condition limit (100: the m22c/q22 split kept at the prior) and
    with 1000 (the split estimated)."""
    lines = [
        "| robot | seed | condition limit | largest errors (std. error) "
        "| warned as poorly determined |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, true in more_robots().items():
        prior = prior_of(true)
        tb = twmr.identification.base_parameters(true)
        for seed in seeds:
            sc = twmr.scenarios.excitation(params=true, sensor_seed=seed)
            lg = twmr.log.result_log(twmr.simulate(sc, twmr.PfcController(prior)))
            for limit in (100.0, 1000.0):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = twmr.identify(lg, prior=prior, condition_limit=limit)
                rows = [
                    (n, (r.value[i] - tb[i]) / abs(tb[i]), r.stderr[i] / abs(tb[i]))
                    for i, n in enumerate(r.names)
                    if r.identified[i] and n not in r.at_zero and tb[i] != 0
                ]
                rows.sort(key=lambda x: -abs(x[1]))
                shown = ", ".join(
                    f"`{n}` {100 * e:+.2f} % ({100 * se:.1f} %)" for n, e, se in rows[:4]
                )
                poor = [w for w in r.warnings if w.startswith("poorly determined")]
                flagged = poor[0].split(": ", 1)[1] if poor else "-"
                lines.append(f"| {name} | {seed} | {limit:g} | {shown} | {flagged} |")
    return "\n".join(lines) + "\n"


# The markers of the tables in docs/identification.md.
BEGIN, END = "<!--gen:identification.tables-->", "<!--/gen-->"
MJ_BEGIN, MJ_END = "<!--gen:identification.mujoco-->", "<!--/gen-->"
MORE_BEGIN, MORE_END = "<!--gen:identification.more-->", "<!--/gen-->"


def _tables(_figures: Path | None) -> dict[str, str]:
    results = {
        "Reference robot, 3 kg load": study(twmr.RobotParams()),
        "Other robot (8 kg body, 2 kg load, rotor inertia, friction)": study(other_robot()),
    }
    return {"tables": tables(results)}


def _mujoco(_figures: Path | None) -> dict[str, str]:
    return {
        "mujoco": mujoco_tables(
            {
                "Reference robot, 3 kg load": mujoco_study(twmr.RobotParams()),
                "Other robot": mujoco_study(other_robot()),
            }
        )
    }


# The time to identify a log is the machine's: not compared.
_TIMING = r"identified in [0-9.]+ ms"
PARTS = (
    Part("tables", _tables, ("tables",), seconds=25, volatile=_TIMING),
    Part("more", lambda _f: {"more": more_table()}, ("more",), seconds=5),
    Part("mujoco", _mujoco, ("mujoco",), seconds=12, needs=("mujoco",), volatile=_TIMING),
)
